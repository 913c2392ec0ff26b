//! Datasets: a folder of recordings, each with its annotation sidecar
//! (`<recording>.deixis.json`), or a manifest file listing them.
//!
//! Manifest (`"format": "deixis-dataset"`, `"version": 1`): `recordings`
//! `[{"recording": "path", "annotations": "path"}]`, paths relative to it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::annotation::doc::{sidecar_path, AnnotationError};
use crate::annotation::{AmbiguityClass, AnnotationDoc, RecordingKind};
use crate::imageio::natural_cmp;

pub const SIDECAR_SUFFIX: &str = ".deixis.json";

/// One recording of a dataset; its file may be absent (annotations only).
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    pub recording: PathBuf,
    pub annotation_path: PathBuf,
    pub annotation: AnnotationDoc,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    format: String,
    version: u32,
    recordings: Vec<ManifestEntry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ManifestEntry {
    recording: PathBuf,
    annotations: Option<PathBuf>,
}

/// A dataset that cannot be opened; each names the folder or manifest.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("{path}: no annotated recordings (expected <recording>{SIDECAR_SUFFIX} files)")]
    Empty { path: String },
    #[error("{path}: cannot list: {source}")]
    List { path: String, source: std::io::Error },
    #[error("{path}: cannot read: {source}")]
    Read { path: String, source: std::io::Error },
    #[error("{path}: not a dataset folder or manifest: {reason}")]
    NotAManifest { path: String, reason: String },
    #[error("{path}: expected \"format\": \"deixis-dataset\", \"version\": 1")]
    Version { path: String },
    /// A sidecar of a folder's recording.
    #[error(transparent)]
    Annotation(#[from] AnnotationError),
    /// The annotation of a manifest's entry.
    #[error("{path}: recordings[{index}]: {source}")]
    Entry { path: String, index: usize, source: AnnotationError },
}

/// The entries of a dataset folder or manifest, in natural order of names.
pub fn open_dataset(path: &Path) -> Result<Vec<Entry>, DatasetError> {
    let p = path.display().to_string();
    let mut entries = if path.is_dir() { from_folder(path)? } else { from_manifest(path)? };
    if entries.is_empty() {
        return Err(DatasetError::Empty { path: p });
    }
    entries.sort_by(|a, b| natural_cmp(&a.annotation.configuration, &b.annotation.configuration).then(a.recording.cmp(&b.recording)));
    Ok(entries)
}

fn from_folder(dir: &Path) -> Result<Vec<Entry>, DatasetError> {
    let read = std::fs::read_dir(dir).map_err(|source| DatasetError::List { path: dir.display().to_string(), source })?;
    let mut out = Vec::new();
    for e in read.flatten() {
        let path = e.path();
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let Some(stem) = name.strip_suffix(SIDECAR_SUFFIX) else { continue };
        let annotation = AnnotationDoc::load(&path)?;
        out.push(Entry { recording: dir.join(stem), annotation_path: path, annotation });
    }
    Ok(out)
}

fn from_manifest(path: &Path) -> Result<Vec<Entry>, DatasetError> {
    let p = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| DatasetError::Read { path: p.clone(), source })?;
    let m: Manifest = serde_json::from_str(&text).map_err(|e| DatasetError::NotAManifest { path: p.clone(), reason: e.to_string() })?;
    if m.format != "deixis-dataset" || m.version != 1 {
        return Err(DatasetError::Version { path: p });
    }
    let base = path.parent().unwrap_or(Path::new("."));
    m.recordings
        .into_iter()
        .enumerate()
        .map(|(i, r)| {
            let recording = base.join(&r.recording);
            let annotation_path = r.annotations.map(|a| base.join(a)).unwrap_or_else(|| sidecar_path(&recording));
            let annotation =
                AnnotationDoc::load(&annotation_path).map_err(|source| DatasetError::Entry { path: p.clone(), index: i, source })?;
            Ok(Entry { recording, annotation_path, annotation })
        })
        .collect()
}

/// The dataset summary of `deixis dataset info`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DatasetSummary {
    pub recordings: usize,
    pub by_class: BTreeMap<String, usize>,
    pub by_objects: BTreeMap<String, usize>,
    pub edge_cases: usize,
    pub pointing_frames: usize,
}

/// Configurations count by class and object number; edge cases and noise
/// recordings only as `edge_cases`.
pub fn summarize(entries: &[Entry]) -> DatasetSummary {
    let mut by_class: BTreeMap<String, usize> = AmbiguityClass::ALL.iter().map(|c| (c.key().to_string(), 0)).collect();
    let mut by_objects: BTreeMap<String, usize> = ["1", "2", "3"].iter().map(|k| (k.to_string(), 0)).collect();
    let mut edge_cases = 0;
    for e in entries {
        let a = &e.annotation;
        if a.kind == RecordingKind::Configuration {
            *by_class.entry(a.ambiguity_class.key().to_string()).or_default() += 1;
            *by_objects.entry(a.objects.len().to_string()).or_default() += 1;
        } else {
            edge_cases += 1;
        }
    }
    DatasetSummary {
        recordings: entries.len(),
        by_class,
        by_objects,
        edge_cases,
        pointing_frames: entries.iter().map(|e| e.annotation.pointing_frames()).sum(),
    }
}
