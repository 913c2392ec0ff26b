//! Ground truth per recording: the objects and their boxes, when each is
//! pointed at, and the configuration's name and ambiguity class; stored as a
//! versioned JSON sidecar next to the recording, and exchanged with the
//! authors' CSV table.

pub mod boxes;
pub mod class;
pub mod csv_io;
pub mod doc;
pub mod editor;
pub mod naming;
pub mod skin_labels;

pub use doc::{AmbiguityClass, AnnotatedObject, AnnotationDoc, Interval, RecordingKind};
