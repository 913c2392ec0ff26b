//! Painted skin labels of one recording: tri-state masks per frame (255
//! skin, 0 not skin, 128 unlabelled), painted with a round brush, undoable
//! stroke by stroke, saved as one PNG per labelled frame in
//! `<recording>.skin/` (written atomically; a frame whose labels were all
//! erased loses its file).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use image::{GrayImage, Luma};

use crate::fsutil::write_atomic;
use crate::geometry::Point;
use crate::imageio::{file_stem, list_images, load_max_channel};
use crate::vision::skin_train::{MaskedImage, MASK_NON_SKIN_MAX, MASK_SKIN_MIN, MASK_UNLABELLED};

/// What the brush paints.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Brush {
    Skin,
    NotSkin,
    Erase,
}

impl Brush {
    fn value(self) -> u8 {
        match self {
            Brush::Skin => 255,
            Brush::NotSkin => 0,
            Brush::Erase => MASK_UNLABELLED,
        }
    }
}

/// The brush radius range, in image pixels.
pub const BRUSH_RADIUS_PX: (f64, f64) = (1.0, 200.0);

#[derive(Debug, thiserror::Error)]
pub enum SkinLabelError {
    #[error("{path}: the labels are {lw}×{lh} but the recording's frames are {fw}×{fh}")]
    Size { path: String, lw: u32, lh: u32, fw: u32, fh: u32 },
    #[error("{path}: no frame of this recording is named {stem:?} (a label folder of another recording?)")]
    Foreign { path: String, stem: String },
    #[error("{path}: {reason}")]
    Io { path: String, reason: String },
    #[error("stroke at ({x:.0}, {y:.0}) is outside the {w}×{h} frame")]
    Outside { x: f64, y: f64, w: u32, h: u32 },
    #[error("frame {frame} is past the recording's last frame ({last})")]
    NoFrame { frame: usize, last: usize },
}

/// One undo step: the pixels a stroke changed, before and after.
#[derive(Clone, Debug)]
struct Change {
    frame: usize,
    pixels: Vec<(u32, u8, u8)>,
}

/// The labels of one recording and their undo history.
#[derive(Clone, Debug)]
pub struct SkinLabels {
    /// Where they are saved (`None` for recordings without a file).
    pub dir: Option<PathBuf>,
    width: u32,
    height: u32,
    /// The file stem of every frame, by index.
    stems: Vec<String>,
    frames: BTreeMap<usize, GrayImage>,
    undo: Vec<Change>,
    redo: Vec<Change>,
    /// The stroke being painted (not yet an undo step).
    open: Option<Change>,
    dirty: std::collections::BTreeSet<usize>,
}

/// The label folder of a recording at `path`: `<path>.skin`.
pub fn labels_dir(recording: &Path) -> PathBuf {
    let mut s = recording.as_os_str().to_owned();
    s.push(".skin");
    PathBuf::from(s)
}

/// A frame name made safe as a file stem.
fn stem_of(frame_name: &str) -> String {
    let stem = file_stem(Path::new(frame_name));
    stem.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}

impl SkinLabels {
    /// No labels yet, for frames of `width × height` named `frame_names`.
    pub fn new(dir: Option<PathBuf>, width: u32, height: u32, frame_names: &[String]) -> Self {
        let stems = frame_names.iter().map(|n| stem_of(n)).collect();
        Self {
            dir,
            width,
            height,
            stems,
            frames: BTreeMap::new(),
            undo: Vec::new(),
            redo: Vec::new(),
            open: None,
            dirty: Default::default(),
        }
    }

    /// The labels saved in `dir` (none when it does not exist).
    pub fn load(dir: PathBuf, width: u32, height: u32, frame_names: &[String]) -> Result<Self, SkinLabelError> {
        let mut labels = Self::new(Some(dir.clone()), width, height, frame_names);
        if !dir.is_dir() {
            return Ok(labels);
        }
        let files = list_images(&dir).unwrap_or_default();
        for f in files {
            let path = f.display().to_string();
            let stem = file_stem(&f);
            let n = labels.stems.iter().position(|s| *s == stem).ok_or_else(|| SkinLabelError::Foreign { path: path.clone(), stem })?;
            let mask = load_max_channel(&f).map_err(|e| SkinLabelError::Io { path: path.clone(), reason: e.to_string() })?;
            if mask.dimensions() != (width, height) {
                return Err(SkinLabelError::Size { path, lw: mask.width(), lh: mask.height(), fw: width, fh: height });
            }
            labels.frames.insert(n, mask);
        }
        Ok(labels)
    }

    /// The tri-state mask of frame `n`, when it has labels.
    pub fn frame(&self, n: usize) -> Option<&GrayImage> {
        self.frames.get(&n)
    }

    /// The file stem frame `n`'s labels are saved under.
    pub fn stem(&self, n: usize) -> Option<&str> {
        self.stems.get(n).map(String::as_str)
    }

    /// Frames with labels, ascending.
    pub fn labelled_frames(&self) -> Vec<usize> {
        self.frames.iter().filter(|(_, m)| has_labels(m)).map(|(&n, _)| n).collect()
    }

    /// Starts a stroke on frame `n` (ending any open one).
    pub fn begin_stroke(&mut self, n: usize) -> Result<(), SkinLabelError> {
        if n >= self.stems.len() {
            return Err(SkinLabelError::NoFrame { frame: n, last: self.stems.len().saturating_sub(1) });
        }
        self.end_stroke();
        self.open = Some(Change { frame: n, pixels: Vec::new() });
        Ok(())
    }

    /// Paints a disc of `radius_px` at `at` (image pixels) into the open stroke.
    pub fn paint(&mut self, at: Point, radius_px: f64, brush: Brush) -> Result<(), SkinLabelError> {
        let (w, h) = (self.width, self.height);
        if !(at.x.is_finite() && at.y.is_finite()) || at.x < 0.0 || at.y < 0.0 || at.x >= w as f64 || at.y >= h as f64 {
            return Err(SkinLabelError::Outside { x: at.x, y: at.y, w, h });
        }
        let Some(change) = self.open.as_mut() else { return Ok(()) };
        let r = radius_px.clamp(BRUSH_RADIUS_PX.0, BRUSH_RADIUS_PX.1);
        let mask = self.frames.entry(change.frame).or_insert_with(|| GrayImage::from_pixel(w, h, Luma([MASK_UNLABELLED])));
        let value = brush.value();
        let (x1, x2) = ((at.x - r).floor().max(0.0) as u32, ((at.x + r).ceil() as u32).min(w - 1));
        let (y1, y2) = ((at.y - r).floor().max(0.0) as u32, ((at.y + r).ceil() as u32).min(h - 1));
        for y in y1..=y2 {
            for x in x1..=x2 {
                let inside = (x as f64 + 0.5 - at.x).powi(2) + (y as f64 + 0.5 - at.y).powi(2) <= r * r;
                let old = mask.get_pixel(x, y).0[0];
                if inside && old != value {
                    mask.put_pixel(x, y, Luma([value]));
                    change.pixels.push((y * w + x, old, value));
                }
            }
        }
        self.dirty.insert(change.frame);
        Ok(())
    }

    /// Ends the open stroke: one undo step, when it changed anything.
    /// Returns whether it did.
    pub fn end_stroke(&mut self) -> bool {
        match self.open.take() {
            Some(c) if !c.pixels.is_empty() => {
                self.undo.push(c);
                self.redo.clear();
                true
            }
            _ => false,
        }
    }

    fn replay(&mut self, c: &Change, forward: bool) {
        let (w, h) = (self.width, self.height);
        let mask = self.frames.entry(c.frame).or_insert_with(|| GrayImage::from_pixel(w, h, Luma([MASK_UNLABELLED])));
        let pixels: Box<dyn Iterator<Item = &(u32, u8, u8)>> =
            if forward { Box::new(c.pixels.iter()) } else { Box::new(c.pixels.iter().rev()) };
        for &(i, old, new) in pixels {
            mask.put_pixel(i % w, i / w, Luma([if forward { new } else { old }]));
        }
        self.dirty.insert(c.frame);
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    /// Takes back the last stroke; the frame it was on.
    pub fn undo(&mut self) -> Option<usize> {
        self.end_stroke();
        let c = self.undo.pop()?;
        self.replay(&c, false);
        let n = c.frame;
        self.redo.push(c);
        Some(n)
    }

    pub fn redo(&mut self) -> Option<usize> {
        let c = self.redo.pop()?;
        self.replay(&c, true);
        let n = c.frame;
        self.undo.push(c);
        Some(n)
    }

    /// Edits not yet written.
    pub fn is_unsaved(&self) -> bool {
        !self.dirty.is_empty()
    }

    /// Writes every changed frame atomically; a failure keeps the old file
    /// and the frame marked unsaved.
    pub fn save(&mut self) -> Result<(), SkinLabelError> {
        let Some(dir) = self.dir.clone() else {
            return Err(SkinLabelError::Io { path: "(no file)".into(), reason: "this recording has no folder to keep labels in".into() });
        };
        let io = |p: &Path, e: &dyn std::fmt::Display| SkinLabelError::Io { path: p.display().to_string(), reason: e.to_string() };
        std::fs::create_dir_all(&dir).map_err(|e| io(&dir, &e))?;
        for n in self.dirty.clone() {
            let path = dir.join(format!("{}.png", self.stems[n]));
            match self.frames.get(&n).filter(|m| has_labels(m)) {
                Some(m) => {
                    let mut bytes = Vec::new();
                    m.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png).map_err(|e| io(&path, &e))?;
                    write_atomic(&path, &bytes).map_err(|e| io(&path, &e))?;
                }
                None if path.exists() => std::fs::remove_file(&path).map_err(|e| io(&path, &e))?,
                None => {}
            }
            self.dirty.remove(&n);
        }
        Ok(())
    }

    /// The labelled frames with their images, for [`crate::vision::skin_train::adapt_skin_model`].
    pub fn masked_images(&self, image_of: impl Fn(usize) -> Option<image::RgbImage>) -> Vec<MaskedImage> {
        self.labelled_frames()
            .into_iter()
            .filter_map(|n| Some(MaskedImage { name: self.stems[n].clone(), image: image_of(n)?, mask: self.frames[&n].clone() }))
            .collect()
    }
}

fn has_labels(m: &GrayImage) -> bool {
    m.as_raw().iter().any(|&v| v >= MASK_SKIN_MIN || v <= MASK_NON_SKIN_MAX)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(n: usize) -> Vec<String> {
        (0..n).map(|i| format!("f{i}.png")).collect()
    }

    #[test]
    fn a_stroke_paints_discs_and_undo_takes_it_back() {
        let mut l = SkinLabels::new(None, 40, 30, &names(2));
        l.begin_stroke(1).unwrap();
        l.paint(Point::new(10.0, 10.0), 3.0, Brush::Skin).unwrap();
        l.paint(Point::new(14.0, 10.0), 3.0, Brush::Skin).unwrap();
        assert!(l.end_stroke());
        assert_eq!(l.frame(1).unwrap().get_pixel(12, 10).0[0], 255);
        assert_eq!(l.labelled_frames(), vec![1]);
        l.begin_stroke(1).unwrap();
        l.paint(Point::new(12.0, 10.0), 2.0, Brush::NotSkin).unwrap();
        l.end_stroke();
        assert_eq!(l.frame(1).unwrap().get_pixel(12, 10).0[0], 0);
        assert_eq!(l.undo(), Some(1));
        assert_eq!(l.frame(1).unwrap().get_pixel(12, 10).0[0], 255);
        assert_eq!(l.undo(), Some(1));
        assert!(l.labelled_frames().is_empty());
        assert_eq!(l.redo(), Some(1));
        assert_eq!(l.frame(1).unwrap().get_pixel(12, 10).0[0], 255);
    }

    #[test]
    fn strokes_outside_the_frame_or_recording_are_errors() {
        let mut l = SkinLabels::new(None, 40, 30, &names(2));
        assert!(matches!(l.begin_stroke(5), Err(SkinLabelError::NoFrame { .. })));
        l.begin_stroke(0).unwrap();
        let e = l.paint(Point::new(50.0, 10.0), 3.0, Brush::Skin).unwrap_err().to_string();
        assert!(e.contains("outside the 40×30 frame"), "{e}");
        assert!(l.paint(Point::new(f64::NAN, 1.0), 3.0, Brush::Skin).is_err());
    }

    #[test]
    fn saved_labels_load_back_and_foreign_or_misfit_files_are_named() {
        let dir = std::env::temp_dir().join(format!("deixis-skin-labels-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut l = SkinLabels::new(Some(dir.clone()), 40, 30, &names(3));
        l.begin_stroke(2).unwrap();
        l.paint(Point::new(20.0, 15.0), 4.0, Brush::Skin).unwrap();
        l.end_stroke();
        l.save().unwrap();
        assert!(!l.is_unsaved() && dir.join("f2.png").exists());
        let back = SkinLabels::load(dir.clone(), 40, 30, &names(3)).unwrap();
        assert_eq!(back.frame(2), l.frame(2));
        let e = SkinLabels::load(dir.clone(), 41, 30, &names(3)).unwrap_err().to_string();
        assert!(e.contains("f2.png") && e.contains("40×30") && e.contains("41×30"), "{e}");
        let e = SkinLabels::load(dir.clone(), 40, 30, &["a.png".into()]).unwrap_err().to_string();
        assert!(e.contains("another recording"), "{e}");
        // All labels erased: the file goes.
        let mut l = back;
        l.begin_stroke(2).unwrap();
        l.paint(Point::new(20.0, 15.0), 10.0, Brush::Erase).unwrap();
        l.end_stroke();
        l.save().unwrap();
        assert!(!dir.join("f2.png").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_failed_save_keeps_the_old_file_and_the_unsaved_mark() {
        let dir = std::env::temp_dir().join(format!("deixis-skin-labels-fail-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut l = SkinLabels::new(Some(dir.clone()), 40, 30, &names(1));
        l.begin_stroke(0).unwrap();
        l.paint(Point::new(5.0, 5.0), 2.0, Brush::Skin).unwrap();
        l.end_stroke();
        l.save().unwrap();
        let before = std::fs::read(dir.join("f0.png")).unwrap();
        l.begin_stroke(0).unwrap();
        l.paint(Point::new(25.0, 5.0), 2.0, Brush::NotSkin).unwrap();
        l.end_stroke();
        // Block the temporary file's place (see `write_atomic`) with a folder.
        let tmp = dir.join(format!(".f0.png.tmp-{}", std::process::id()));
        std::fs::create_dir_all(&tmp).unwrap();
        let e = l.save().unwrap_err().to_string();
        assert!(e.contains("f0.png"), "{e}");
        assert!(l.is_unsaved());
        assert_eq!(std::fs::read(dir.join("f0.png")).unwrap(), before);
        std::fs::remove_dir_all(&tmp).unwrap();
        l.save().unwrap();
        assert!(!l.is_unsaved());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
