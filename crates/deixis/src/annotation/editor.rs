//! The annotation editor: every change to a document as an [`Edit`], with
//! undo and redo, validation before anything is accepted, and saving
//! (atomic; a failed save leaves the previous file and keeps the edits).
//! Drags coalesce into one undo step through a group number.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::doc::{AmbiguityClass, AnnotatedObject, AnnotationDoc, DocProblem, Interval};
use crate::fsutil::write_atomic;
use crate::geometry::BoxPx;

/// Edits are written this long after the last one.
pub const AUTOSAVE_DELAY: Duration = Duration::from_millis(800);

#[derive(Clone, Debug, PartialEq)]
pub enum Edit {
    AddBox {
        color: String,
        bbox: BoxPx,
    },
    SetBox {
        index: usize,
        bbox: BoxPx,
    },
    RemoveBox {
        index: usize,
    },
    SetColor {
        index: usize,
        color: String,
    },
    /// `[`: pointing at `object` starts at `frame`.
    MarkFirst {
        object: String,
        frame: usize,
    },
    /// `]`: pointing at `object` ends at `frame`.
    MarkLast {
        object: String,
        frame: usize,
    },
    SetInterval {
        index: usize,
        first: usize,
        last: usize,
    },
    RemoveInterval {
        index: usize,
    },
    SetConfiguration(String),
    SetClass(AmbiguityClass),
    /// Names the skin model the recording is analysed with (relative to the sidecar).
    SetSkinModel(Option<String>),
    /// The whole document (an import).
    Replace(Box<AnnotationDoc>),
}

pub struct AnnotationEditor {
    doc: AnnotationDoc,
    /// Where saves go; `None` until a path is chosen.
    pub path: Option<PathBuf>,
    /// The colours boxes may have.
    pub colors: Vec<String>,
    saved: Option<AnnotationDoc>,
    undo: Vec<(AnnotationDoc, Option<u64>)>,
    redo: Vec<AnnotationDoc>,
    changed_at: Option<Instant>,
    /// The last save's failure, until a save succeeds.
    pub save_error: Option<String>,
    /// Quiet time before an autosave ([`AUTOSAVE_DELAY`]).
    pub autosave_delay: Duration,
}

const UNDO_MAX: usize = 500;

impl AnnotationEditor {
    /// `doc` as loaded from `path` (or new): nothing to save until an edit.
    pub fn new(doc: AnnotationDoc, path: Option<PathBuf>, colors: Vec<String>) -> Self {
        let saved = Some(doc.clone());
        Self {
            doc,
            path,
            colors,
            saved,
            undo: Vec::new(),
            redo: Vec::new(),
            changed_at: None,
            save_error: None,
            autosave_delay: AUTOSAVE_DELAY,
        }
    }

    pub fn doc(&self) -> &AnnotationDoc {
        &self.doc
    }

    /// Applies `edit` as its own undo step.
    pub fn apply(&mut self, edit: Edit, now: Instant) -> Result<(), EditError> {
        self.apply_in(edit, None, now)
    }

    /// Applies `edit`; consecutive edits of the same `group` (one drag) are
    /// one undo step. Nothing changes when the result would be invalid.
    pub fn apply_in(&mut self, edit: Edit, group: Option<u64>, now: Instant) -> Result<(), EditError> {
        let mut next = self.doc.clone();
        apply_to(&mut next, edit)?;
        let colors: Vec<&str> = self.colors.iter().map(String::as_str).collect();
        next.validate(&colors).map_err(EditError::Invalid)?;
        if next == self.doc {
            return Ok(());
        }
        let same_group = group.is_some() && self.undo.last().is_some_and(|(_, g)| *g == group);
        if !same_group {
            self.undo.push((self.doc.clone(), group));
            if self.undo.len() > UNDO_MAX {
                self.undo.remove(0);
            }
        }
        self.redo.clear();
        self.doc = next;
        self.changed_at = Some(now);
        Ok(())
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    pub fn undo(&mut self, now: Instant) -> bool {
        let Some((prev, _)) = self.undo.pop() else { return false };
        self.redo.push(std::mem::replace(&mut self.doc, prev));
        self.changed_at = Some(now);
        true
    }

    pub fn redo(&mut self, now: Instant) -> bool {
        let Some(next) = self.redo.pop() else { return false };
        self.undo.push((std::mem::replace(&mut self.doc, next), None));
        self.changed_at = Some(now);
        true
    }

    /// Edits not on disk yet.
    pub fn is_unsaved(&self) -> bool {
        self.saved.as_ref() != Some(&self.doc)
    }

    /// An autosave is due: unsaved edits, a path, and quiet for the delay.
    pub fn autosave_due(&self, now: Instant) -> bool {
        self.path.is_some() && self.is_unsaved() && self.changed_at.is_some_and(|t| now.duration_since(t) >= self.autosave_delay)
    }

    /// Writes the document to its path, atomically.
    pub fn save(&mut self) -> Result<(), SaveError> {
        let Some(path) = self.path.clone() else { return Err(SaveError::NoPath) };
        let result = self.write(&path);
        self.changed_at = None;
        match &result {
            Ok(()) => {
                self.saved = Some(self.doc.clone());
                self.save_error = None;
            }
            Err(e) => self.save_error = Some(e.to_string()),
        }
        result
    }

    /// Saves to `path` from now on.
    pub fn save_as(&mut self, path: &Path) -> Result<(), SaveError> {
        self.path = Some(path.to_path_buf());
        self.saved = None;
        self.save()
    }

    fn write(&self, path: &Path) -> Result<(), SaveError> {
        let colors: Vec<&str> = self.colors.iter().map(String::as_str).collect();
        let p = || path.display().to_string();
        self.doc.validate(&colors).map_err(|problem| SaveError::Invalid { path: p(), problem })?;
        write_atomic(path, self.doc.to_json_pretty().as_bytes()).map_err(|source| SaveError::Write { path: p(), source })
    }
}

/// An edit that cannot be applied; the document is unchanged.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EditError {
    #[error("no {what} {index}")]
    NoSuch { what: &'static str, index: usize },
    /// The result would not be a valid annotation.
    #[error("{0}")]
    Invalid(DocProblem),
}

/// The annotation could not be written; the edits are kept.
#[derive(Debug, thiserror::Error)]
pub enum SaveError {
    #[error("choose where to save the annotation first (Save as…)")]
    NoPath,
    #[error("{path}: not saved: {problem}")]
    Invalid { path: String, problem: DocProblem },
    #[error("{path}: cannot save ({source}); the previous file is unchanged and the edits are kept")]
    Write { path: String, source: std::io::Error },
}

/// Declares a colour the authors' table does not have, so the file loads again.
fn declare(doc: &mut AnnotationDoc, color: &str) {
    if !super::doc::KNOWN_COLORS.contains(&color) && !doc.colors.iter().any(|c| c == color) {
        doc.colors.push(color.to_string());
    }
}

fn apply_to(doc: &mut AnnotationDoc, edit: Edit) -> Result<(), EditError> {
    let boxes = doc.objects.len();
    let check = |index: usize, n: usize, what: &'static str| if index < n { Ok(()) } else { Err(EditError::NoSuch { what, index }) };
    match edit {
        Edit::AddBox { color, bbox } => {
            declare(doc, &color);
            doc.objects.push(AnnotatedObject { color, bbox });
        }
        Edit::SetBox { index, bbox } => {
            check(index, boxes, "box")?;
            doc.objects[index].bbox = bbox;
        }
        Edit::RemoveBox { index } => {
            check(index, boxes, "box")?;
            let gone = doc.objects.remove(index).color;
            // Its intervals point at nothing now.
            doc.intervals.retain(|iv| iv.object != gone);
        }
        Edit::SetColor { index, color } => {
            check(index, boxes, "box")?;
            declare(doc, &color);
            let old = std::mem::replace(&mut doc.objects[index].color, color.clone());
            for iv in doc.intervals.iter_mut().filter(|iv| iv.object == old) {
                iv.object = color.clone();
            }
        }
        Edit::MarkFirst { object, frame } => {
            match doc.intervals.iter_mut().find(|iv| iv.object == object && (iv.first..=iv.last).contains(&frame)) {
                Some(iv) => iv.first = frame,
                None => doc.intervals.push(Interval { object, first: frame, last: frame }),
            }
        }
        Edit::MarkLast { object, frame } => {
            // The latest interval of that object that starts at or before the frame.
            let i = doc
                .intervals
                .iter()
                .enumerate()
                .filter(|(_, iv)| iv.object == object && iv.first <= frame)
                .max_by_key(|(_, iv)| iv.first)
                .map(|(i, _)| i);
            match i {
                Some(i) => doc.intervals[i].last = frame,
                None => doc.intervals.push(Interval { object, first: frame, last: frame }),
            }
        }
        Edit::SetInterval { index, first, last } => {
            check(index, doc.intervals.len(), "interval")?;
            let iv = &mut doc.intervals[index];
            (iv.first, iv.last) = (first.min(last), first.max(last));
        }
        Edit::RemoveInterval { index } => {
            check(index, doc.intervals.len(), "interval")?;
            doc.intervals.remove(index);
        }
        Edit::SetConfiguration(name) => doc.configuration = name,
        Edit::Replace(new) => *doc = *new,
        Edit::SetClass(c) => {
            doc.ambiguity_class = c;
            doc.class_overridden = true;
        }
        Edit::SetSkinModel(m) => doc.skin_model = m,
    }
    doc.intervals.sort_by_key(|iv| (iv.first, iv.last));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn colors() -> Vec<String> {
        ["red", "yellow", "green"].map(String::from).to_vec()
    }

    fn editor(path: Option<PathBuf>) -> AnnotationEditor {
        let mut d = AnnotationDoc::new("amb1_o2_r1_m", [700, 950]);
        d.frames = Some(300);
        AnnotationEditor::new(d, path, colors())
    }

    fn red_box() -> Edit {
        Edit::AddBox { color: "red".into(), bbox: BoxPx::new(10.0, 10.0, 50.0, 60.0) }
    }

    #[test]
    fn undo_and_redo_walk_the_edits_and_a_drag_is_one_step() {
        let now = Instant::now();
        let mut e = editor(None);
        e.apply(red_box(), now).unwrap();
        for k in 1..=5 {
            e.apply_in(Edit::SetBox { index: 0, bbox: BoxPx::new(10.0 + k as f64, 10.0, 50.0, 60.0) }, Some(7), now).unwrap();
        }
        assert_eq!(e.doc().objects[0].bbox.x1, 15.0);
        assert!(e.undo(now));
        assert_eq!(e.doc().objects[0].bbox.x1, 10.0, "the whole drag undone at once");
        assert!(e.undo(now));
        assert!(e.doc().objects.is_empty());
        assert!(!e.undo(now));
        assert!(e.redo(now) && e.redo(now));
        assert_eq!(e.doc().objects[0].bbox.x1, 15.0);
        assert!(!e.redo(now));
    }

    #[test]
    fn brackets_mark_an_interval_and_invalid_edits_change_nothing() {
        let now = Instant::now();
        let mut e = editor(None);
        e.apply(red_box(), now).unwrap();
        e.apply(Edit::MarkFirst { object: "red".into(), frame: 40 }, now).unwrap();
        e.apply(Edit::MarkLast { object: "red".into(), frame: 90 }, now).unwrap();
        assert_eq!(e.doc().intervals, vec![Interval { object: "red".into(), first: 40, last: 90 }]);
        e.apply(Edit::MarkFirst { object: "red".into(), frame: 50 }, now).unwrap();
        assert_eq!((e.doc().intervals[0].first, e.doc().intervals[0].last), (50, 90), "[ inside an interval moves its start");
        let before = e.doc().clone();
        let err = e.apply(red_box(), now).unwrap_err();
        assert!(matches!(&err, EditError::Invalid(DocProblem::SecondObject { colour, .. }) if colour == "red"), "{err}");
        assert!(e.apply(Edit::MarkLast { object: "red".into(), frame: 400 }, now).unwrap_err().to_string().contains("past the recording"));
        assert!(
            e.apply(Edit::AddBox { color: "blue".into(), bbox: BoxPx::new(0.0, 0.0, 5.0, 5.0) }, now).is_err(),
            "not a colour of the editor"
        );
        assert_eq!(e.doc(), &before);
        e.apply(Edit::RemoveBox { index: 0 }, now).unwrap();
        assert!(e.doc().intervals.is_empty(), "a removed box takes its intervals");
    }

    #[test]
    fn configuration_and_class_are_edits_too() {
        let now = Instant::now();
        let mut e = editor(None);
        assert_eq!(e.doc().ambiguity_class, AmbiguityClass::A1, "from the name");
        e.apply(Edit::SetConfiguration("amb3_o3_r1_li1".into()), now).unwrap();
        e.apply(Edit::SetClass(AmbiguityClass::A3), now).unwrap();
        assert_eq!(
            (e.doc().configuration.as_str(), e.doc().ambiguity_class, e.doc().class_overridden),
            ("amb3_o3_r1_li1", AmbiguityClass::A3, true)
        );
        assert!(e.undo(now) && e.undo(now));
        assert_eq!((e.doc().configuration.as_str(), e.doc().ambiguity_class), ("amb1_o2_r1_m", AmbiguityClass::A1));
    }

    #[test]
    fn a_colour_beyond_the_authors_three_is_declared_and_loads_back() {
        let dir = std::env::temp_dir().join(format!("deixis-editor-colors-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("r.deixis.json");
        let mut e = editor(Some(path.clone()));
        e.colors.push("blue".into());
        e.apply(Edit::AddBox { color: "blue".into(), bbox: BoxPx::new(0.0, 0.0, 5.0, 5.0) }, Instant::now()).unwrap();
        e.save().unwrap();
        let back = AnnotationDoc::load(&path).unwrap();
        assert_eq!((back.objects[0].color.as_str(), back.colors.clone()), ("blue", vec!["blue".to_string()]));
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn autosave_writes_after_the_delay_and_a_failed_write_keeps_the_old_file() {
        let dir = std::env::temp_dir().join(format!("deixis-editor-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("rec.avi.deixis.json");
        let t0 = Instant::now();
        let mut e = editor(Some(path.clone()));
        e.apply(red_box(), t0).unwrap();
        assert!(e.is_unsaved() && !e.autosave_due(t0));
        assert!(e.autosave_due(t0 + AUTOSAVE_DELAY));
        e.save().unwrap();
        assert!(!e.is_unsaved());
        assert_eq!(AnnotationDoc::load(&path).unwrap().objects.len(), 1);
        // Block the temporary file's place: the write fails.
        let before = std::fs::read(&path).unwrap();
        let blocker = dir.join(format!(".rec.avi.deixis.json.tmp-{}", std::process::id()));
        std::fs::create_dir_all(blocker.join("x")).unwrap();
        e.apply(Edit::SetConfiguration("renamed".into()), t0).unwrap();
        let err = e.save().unwrap_err();
        assert!(matches!(err, SaveError::Write { .. }) && err.to_string().contains("previous file is unchanged"), "{err}");
        assert_eq!(std::fs::read(&path).unwrap(), before);
        assert!(e.is_unsaved() && e.save_error.is_some(), "the edit is kept and marked unsaved");
        std::fs::remove_dir_all(&blocker).unwrap();
        e.save().unwrap();
        assert_eq!(AnnotationDoc::load(&path).unwrap().configuration, "renamed");
        let _ = std::fs::remove_dir_all(dir);
    }
}
