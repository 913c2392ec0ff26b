//! The annotation document and its sidecar file.
//!
//! Layout (`"format": "deixis-annotations"`, `"version": 1`): `configuration`
//! (name), `ambiguity_class` (`none`, `a1`…`a4`; derived from the name unless
//! `class_overridden`), `kind` (`configuration`, `edge_case`, `noise`),
//! `frame_size` `[w, h]`, `frames` (count, when known), `objects` `[{"color",
//! "box": [x1, y1, x2, y2]}]` in pixels, `intervals` `[{"object", "first",
//! "last"}]` (frames, inclusive), and `source_row` (position in the authors'
//! table, kept so that export reproduces it).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::naming::parse_name;
use crate::fsutil::write_atomic;
use crate::geometry::BoxPx;

pub const FORMAT: &str = "deixis-annotations";
pub const VERSION: u32 = 1;
/// Colours the authors' scene has; others must be declared with `--colors`.
pub const KNOWN_COLORS: [&str; 3] = ["red", "yellow", "green"];

pub use super::class::AmbiguityClass;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RecordingKind {
    /// One of the paper's object configurations.
    #[default]
    Configuration,
    /// An edge case (pointing outside the table, a hand resting …): no target.
    EdgeCase,
    /// Unintentional gestures (waving, open hand, fist): no target.
    Noise,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnnotatedObject {
    pub color: String,
    #[serde(rename = "box")]
    pub bbox: BoxPx,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Interval {
    pub object: String,
    pub first: usize,
    pub last: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnnotationDoc {
    pub format: String,
    pub version: u32,
    pub configuration: String,
    pub ambiguity_class: AmbiguityClass,
    #[serde(default)]
    pub class_overridden: bool,
    #[serde(default)]
    pub kind: RecordingKind,
    pub frame_size: [u32; 2],
    #[serde(default)]
    pub frames: Option<usize>,
    pub objects: Vec<AnnotatedObject>,
    pub intervals: Vec<Interval>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source_row: Option<usize>,
    /// Colours beyond the authors' three that this document declares (the
    /// viewer adds a colour here when a box gets one).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub colors: Vec<String>,
    /// The skin model this recording is analysed with (a path relative to
    /// the sidecar's folder), e.g. one taught in the viewer.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skin_model: Option<String>,
}

#[derive(Debug, thiserror::Error)]
pub enum AnnotationError {
    #[error("{path}: cannot read: {source}")]
    Read { path: String, source: std::io::Error },
    #[error("{path}: cannot save ({source}); the previous file is unchanged")]
    Write { path: String, source: std::io::Error },
    /// Not JSON of an annotation document.
    #[error("{path}: {reason}")]
    Invalid { path: String, reason: String },
    /// A document that reads but breaks a rule.
    #[error("{path}: {problem}")]
    Problem { path: String, problem: Box<DocProblem> },
}

/// A rule an annotation document breaks, with the place named
/// (`objects[1]`, `intervals[0]`).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DocProblem {
    #[error("\"format\" must be \"{FORMAT}\"")]
    Format,
    #[error("annotation version {0} is not supported (this deixis reads version {VERSION})")]
    Version(u32),
    #[error("objects[{index}]: unknown colour {colour:?} (known: {known})")]
    UnknownColour { index: usize, colour: String, known: String },
    #[error("objects[{index}] ({colour}): box {bbox:?} is inverted or empty (need x1 < x2 and y1 < y2)")]
    InvertedBox { index: usize, colour: String, bbox: [f64; 4] },
    #[error("objects[{index}] ({colour}): box {bbox:?} is not inside the {width}×{height} frame")]
    BoxOutside { index: usize, colour: String, bbox: [f64; 4], width: f64, height: f64 },
    #[error("objects[{index}]: a second {colour} object")]
    SecondObject { index: usize, colour: String },
    #[error("intervals[{index}]: object {object:?} has no box")]
    NoBox { index: usize, object: String },
    #[error("intervals[{index}] ({object}): first frame {first} is after the last {last}")]
    Reversed { index: usize, object: String, first: usize, last: usize },
    #[error("intervals[{index}] ({object}): last frame {last} is out of range (0–{most})")]
    OutOfRange { index: usize, object: String, last: usize, most: usize },
    #[error("intervals[{index}] ({object}): last frame {last} is past the recording's last frame {final_frame}")]
    PastEnd { index: usize, object: String, last: usize, final_frame: usize },
}

impl AnnotationDoc {
    /// A document for a configuration name, its class taken from the name.
    pub fn new(configuration: &str, frame_size: [u32; 2]) -> Self {
        let (class, _) = parse_name(configuration);
        AnnotationDoc {
            format: FORMAT.into(),
            version: VERSION,
            configuration: configuration.into(),
            ambiguity_class: class.unwrap_or_default(),
            class_overridden: false,
            kind: RecordingKind::Configuration,
            frame_size,
            frames: None,
            objects: Vec::new(),
            intervals: Vec::new(),
            source_row: None,
            colors: Vec::new(),
            skin_model: None,
        }
    }

    /// Frames inside pointing intervals.
    pub fn pointing_frames(&self) -> usize {
        self.intervals.iter().map(|i| if i.first <= i.last { (i.last - i.first).saturating_add(1) } else { 0 }).sum()
    }

    /// The object pointed at in frame `n`.
    pub fn target_at(&self, n: usize) -> Option<&AnnotatedObject> {
        let iv = self.intervals.iter().find(|i| (i.first..=i.last).contains(&n))?;
        self.objects.iter().find(|o| o.color == iv.object)
    }

    /// Every check, with the place named: version, boxes inside the frame,
    /// intervals inside the recording, known colours, one box per colour.
    pub fn validate(&self, colors: &[&str]) -> Result<(), DocProblem> {
        if self.format != FORMAT {
            return Err(DocProblem::Format);
        }
        if self.version != VERSION {
            return Err(DocProblem::Version(self.version));
        }
        let [w, h] = self.frame_size.map(f64::from);
        for (index, o) in self.objects.iter().enumerate() {
            let colour = o.color.clone();
            if !colors.contains(&o.color.as_str()) {
                return Err(DocProblem::UnknownColour { index, colour, known: colors.join(", ") });
            }
            let b = &o.bbox;
            let bbox = <[f64; 4]>::from(*b);
            if b.is_finite() && (b.x1 >= b.x2 || b.y1 >= b.y2) {
                return Err(DocProblem::InvertedBox { index, colour, bbox });
            }
            if !b.is_finite() || b.x1 < 0.0 || b.y1 < 0.0 || b.x2 > w || b.y2 > h {
                return Err(DocProblem::BoxOutside { index, colour, bbox, width: w, height: h });
            }
            if self.objects[..index].iter().any(|p| p.color == o.color) {
                return Err(DocProblem::SecondObject { index, colour });
            }
        }
        for (index, iv) in self.intervals.iter().enumerate() {
            let object = iv.object.clone();
            if !self.objects.iter().any(|o| o.color == iv.object) {
                return Err(DocProblem::NoBox { index, object });
            }
            if iv.first > iv.last {
                return Err(DocProblem::Reversed { index, object, first: iv.first, last: iv.last });
            }
            if iv.last >= crate::recording::video::MAX_FRAMES {
                let most = crate::recording::video::MAX_FRAMES - 1;
                return Err(DocProblem::OutOfRange { index, object, last: iv.last, most });
            }
            if let Some(n) = self.frames.filter(|&n| iv.last >= n) {
                return Err(DocProblem::PastEnd { index, object, last: iv.last, final_frame: n.saturating_sub(1) });
            }
        }
        Ok(())
    }

    /// The authors' colours and those the document declares.
    pub fn allowed_colors(&self) -> Vec<&str> {
        KNOWN_COLORS.iter().copied().chain(self.colors.iter().map(String::as_str)).collect()
    }

    pub fn to_json_pretty(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| unreachable!("annotations serialise: {e}"))
    }

    /// Saves atomically after validating: a failed save leaves the old file.
    pub fn save(&self, path: &Path) -> Result<(), AnnotationError> {
        let p = path.display().to_string();
        self.validate(&self.allowed_colors())
            .map_err(|problem| AnnotationError::Problem { path: p.clone(), problem: Box::new(problem) })?;
        write_atomic(path, self.to_json_pretty().as_bytes()).map_err(|source| AnnotationError::Write { path: p, source })
    }

    pub fn load(path: &Path) -> Result<AnnotationDoc, AnnotationError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| AnnotationError::Read { path: p.clone(), source })?;
        let doc: AnnotationDoc =
            serde_json::from_str(&text).map_err(|e| AnnotationError::Invalid { path: p.clone(), reason: e.to_string() })?;
        doc.validate(&doc.allowed_colors()).map_err(|problem| AnnotationError::Problem { path: p, problem: Box::new(problem) })?;
        Ok(doc)
    }
}

/// The sidecar file of a recording: `<recording>.deixis.json` beside it
/// (for a folder `frames/`, the file `frames.deixis.json`).
pub fn sidecar_path(recording: &Path) -> PathBuf {
    let name = recording.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "recording".into());
    recording.with_file_name(format!("{name}.deixis.json"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn doc() -> AnnotationDoc {
        let mut d = AnnotationDoc::new("amb2_o2_r1_m", [700, 950]);
        d.frames = Some(200);
        d.objects.push(AnnotatedObject { color: "red".into(), bbox: BoxPx::new(220.0, 507.0, 307.0, 617.0) });
        d.objects.push(AnnotatedObject { color: "yellow".into(), bbox: BoxPx::new(370.0, 508.0, 458.0, 617.0) });
        d.intervals.push(Interval { object: "red".into(), first: 90, last: 128 });
        d
    }

    #[test]
    fn class_from_name_targets_and_counts() {
        let d = doc();
        assert_eq!(d.ambiguity_class, AmbiguityClass::A2);
        assert_eq!(d.pointing_frames(), 39);
        assert_eq!(d.target_at(100).unwrap().color, "red");
        assert!(d.target_at(129).is_none());
        d.validate(&KNOWN_COLORS).unwrap();
    }

    #[test]
    fn each_bad_field_is_named() {
        let mut d = doc();
        d.objects[1].bbox = BoxPx::new(650.0, 508.0, 720.0, 617.0);
        let e = d.validate(&KNOWN_COLORS).unwrap_err();
        assert!(matches!(e, DocProblem::BoxOutside { index: 1, .. }) && e.to_string().contains("objects[1] (yellow)"), "{e}");
        let mut d = doc();
        d.intervals[0].last = 250;
        assert!(d.validate(&KNOWN_COLORS).unwrap_err().to_string().contains("past the recording"));
        let mut d = doc();
        d.objects[0].color = "purple".into();
        assert!(d.validate(&KNOWN_COLORS).unwrap_err().to_string().contains("unknown colour \"purple\""));
        // Found by the fuzzer: a last frame of usize::MAX overflowed the count.
        let mut d = doc();
        d.frames = None;
        d.intervals[0] = Interval { object: "red".into(), first: 0, last: usize::MAX };
        assert_eq!(d.pointing_frames(), usize::MAX);
        assert!(d.validate(&KNOWN_COLORS).unwrap_err().to_string().contains("last frame 18446744073709551615 is out of range"));
    }

    #[test]
    fn save_is_atomic_and_refuses_invalid_documents() {
        let dir = crate::fsutil::ScratchDir::new("unit-ann").unwrap();
        let path = dir.join("a.deixis.json");
        doc().save(&path).unwrap();
        assert_eq!(AnnotationDoc::load(&path).unwrap(), doc());
        let mut bad = doc();
        bad.intervals[0].first = 500;
        assert!(bad.save(&path).is_err());
        assert_eq!(AnnotationDoc::load(&path).unwrap(), doc(), "the old file is intact");
        assert_eq!(sidecar_path(Path::new("/x/frames")), PathBuf::from("/x/frames.deixis.json"));
    }
}
