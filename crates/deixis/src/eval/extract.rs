//! Feature extraction for the evaluation: the pipeline over the frames that
//! are scored (pointing intervals; every frame of recordings without a
//! target), recordings in parallel, each cached per parameter set.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::annotation::{AmbiguityClass, AnnotationDoc, RecordingKind};
use crate::dataset::Entry;
use crate::eval::EvalError;
use crate::pipeline::{Analyzer, Tracker};
use crate::vision::objects::DetectedObject;

/// Frames the tracker runs before an interval, so the search window and the
/// α average are warm at its first frame.
const WARMUP_FRAMES: usize = 5;
/// Bump when what is extracted changes: old cache files are then ignored.
const CACHE_VERSION: u32 = 2;

/// What the evaluation needs of one frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameSample {
    pub frame: usize,
    /// V = (α averaged over the recording's last frames, c_x, c_y, ρ_x, ρ_y).
    pub features: Option<[f64; 5]>,
    pub pointing: bool,
    /// The pointing array's target colour.
    pub array_target: Option<String>,
    pub objects: Vec<DetectedObject>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordingFeatures {
    pub name: String,
    pub annotation: AnnotationDoc,
    pub samples: Vec<FrameSample>,
}

impl RecordingFeatures {
    pub fn class(&self) -> AmbiguityClass {
        self.annotation.ambiguity_class
    }
    pub fn has_targets(&self) -> bool {
        self.annotation.kind == RecordingKind::Configuration
    }
}

/// The frames scored for one recording: merged interval ranges (with warm-up)
/// for configurations, everything for edge cases and noise.
fn frame_ranges(a: &AnnotationDoc, frames: usize) -> Vec<std::ops::Range<usize>> {
    if a.kind != RecordingKind::Configuration {
        return std::iter::once(0..frames).collect();
    }
    let mut r: Vec<std::ops::Range<usize>> =
        a.intervals.iter().map(|i| i.first.saturating_sub(WARMUP_FRAMES)..(i.last + 1).min(frames)).collect();
    r.sort_by_key(|x| x.start);
    let mut merged: Vec<std::ops::Range<usize>> = Vec::new();
    for x in r {
        match merged.last_mut() {
            Some(m) if x.start <= m.end => m.end = m.end.max(x.end),
            _ => merged.push(x),
        }
    }
    merged
}

fn is_scored(a: &AnnotationDoc, n: usize) -> bool {
    a.kind != RecordingKind::Configuration || a.target_at(n).is_some()
}

fn sample(n: usize, fa: &crate::pipeline::FrameAnalysis) -> FrameSample {
    let features = fa.hand.as_ref().and_then(|h| {
        let mut v = h.features?.vector();
        v[0] = h.alpha_smoothed_deg.unwrap_or(v[0]);
        Some(v)
    });
    FrameSample {
        frame: n,
        features,
        pointing: fa.hand.as_ref().is_some_and(|h| h.pointing),
        array_target: fa.array.as_ref().and_then(|a| a.target.clone()),
        objects: fa.objects.clone(),
    }
}

/// Extracts one recording, frame by frame with tracking.
pub fn extract_recording(entry: &Entry, analyzer: &Analyzer, done: &AtomicUsize) -> Result<RecordingFeatures, EvalError> {
    let annotation = || entry.annotation_path.display().to_string();
    let rec = crate::recording::open(&entry.recording).map_err(|source| EvalError::Open { annotation: annotation(), source })?;
    let a = &entry.annotation;
    let frames = rec.info().frames;
    if let Some(last) = a.intervals.iter().map(|i| i.last).max().filter(|&l| l >= frames) {
        return Err(EvalError::IntervalPastEnd { annotation: annotation(), last, frames });
    }
    let mut samples = Vec::new();
    for range in frame_ranges(a, frames) {
        let mut tracker = Tracker::new();
        for (n, img) in rec.frames(range) {
            let img = img.map_err(EvalError::Frame)?;
            let fa = tracker.step(analyzer, &img);
            if is_scored(a, n) {
                samples.push(sample(n, &fa));
            }
            done.fetch_add(1, Ordering::Relaxed);
        }
    }
    Ok(RecordingFeatures { name: a.configuration.clone(), annotation: a.clone(), samples })
}

/// FNV-1a, enough to tell parameter sets apart.
fn fnv(bytes: &[u8], mut h: u64) -> u64 {
    for &b in bytes {
        h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The cache file of one recording under one parameter set.
fn cache_path(dir: &Path, entry: &Entry, key: u64) -> PathBuf {
    let stamp = std::fs::metadata(&entry.recording).ok().and_then(|m| m.modified().ok()).map(|t| format!("{t:?}")).unwrap_or_default();
    let h = fnv(format!("{}|{}|{stamp}", entry.recording.display(), entry.annotation.to_json_pretty()).as_bytes(), key);
    dir.join(format!("{}-{h:016x}.json", entry.annotation.configuration.replace(['/', '\\'], "_")))
}

/// A key for everything that changes the features: parameters, skin model, version.
pub fn parameter_key(analyzer: &Analyzer) -> u64 {
    let params = serde_json::to_string(analyzer.params()).unwrap_or_default();
    let skin = crate::vision::skin_file::to_json(analyzer.skin_model());
    fnv(format!("{CACHE_VERSION}|{}|{params}|{skin}", env!("CARGO_PKG_VERSION")).as_bytes(), 0xcbf2_9ce4_8422_2325)
}

/// Frames that extraction will analyse (for a progress bar).
pub fn frames_to_extract(entries: &[Entry]) -> usize {
    entries
        .iter()
        .map(|e| {
            let frames = e.annotation.frames.unwrap_or_else(|| crate::recording::open(&e.recording).map(|r| r.info().frames).unwrap_or(0));
            frame_ranges(&e.annotation, frames).iter().map(|r| r.len()).sum::<usize>()
        })
        .sum()
}

/// Extracts every recording in parallel; with `cache`, reuses and writes
/// per-recording files keyed by the parameters.
pub fn extract_dataset(
    entries: &[Entry],
    analyzer: &Analyzer,
    cache: Option<&Path>,
    done: &AtomicUsize,
) -> Result<Vec<RecordingFeatures>, EvalError> {
    let key = parameter_key(analyzer);
    if let Some(dir) = cache {
        std::fs::create_dir_all(dir).map_err(|source| EvalError::Cache { dir: dir.display().to_string(), source })?;
    }
    entries
        .par_iter()
        .map(|e| {
            let path = cache.map(|d| cache_path(d, e, key));
            if let Some(f) = path.as_ref().and_then(|p| std::fs::read_to_string(p).ok()).and_then(|t| serde_json::from_str(&t).ok()) {
                return Ok(f);
            }
            let f = extract_recording(e, analyzer, done)?;
            if let Some(p) = path {
                // A cache that cannot be written only costs time next run.
                let _ = crate::fsutil::write_atomic(&p, serde_json::to_string(&f).unwrap_or_default().as_bytes());
            }
            Ok(f)
        })
        .collect()
}
