//! The paper's evaluation (Section 6) on any annotated dataset: the pointing
//! array baseline and the GWR's cross-validated grid, with every count kept.

pub mod array;
pub mod extract;
pub mod gwr_cv;
pub mod markdown;
pub mod metrics;
pub mod plots;

use std::sync::atomic::AtomicUsize;

use serde::{Deserialize, Serialize};

use crate::dataset::{summarize, DatasetSummary, Entry};
use crate::pipeline::Analyzer;
use array::{evaluate_array, ArrayReport};
use extract::{extract_dataset, RecordingFeatures};
use gwr_cv::{evaluate_gwr, CellResult, GridConfig};

/// Why an evaluation (or its feature extraction) stopped; each names the
/// file or the setting at fault.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A recording of the dataset cannot be opened.
    #[error("{source} (annotated in {annotation})")]
    Open { annotation: String, source: crate::recording::RecordingError },
    #[error("{annotation}: interval ends at frame {last} but the recording has {frames} frames")]
    IntervalPastEnd { annotation: String, last: usize, frames: usize },
    /// A frame cannot be read.
    #[error(transparent)]
    Frame(crate::recording::RecordingError),
    #[error("{dir}: cannot create the feature cache: {source}")]
    Cache { dir: String, source: std::io::Error },
    #[error("the dataset has no annotated pointing intervals to evaluate")]
    NothingToEvaluate,
    #[error("--folds {0}: cross-validation needs at least 2 folds")]
    TooFewFolds(usize),
    #[error("{folds} folds need at least {folds} annotated configuration recordings; the dataset has {recordings}: a fold would have no test data")]
    TooFewRecordings { folds: usize, recordings: usize },
    #[error("no epoch counts given")]
    NoEpochs,
    #[error("fold {fold}, a_T {insertion_threshold}: {source}")]
    Training { fold: usize, insertion_threshold: f64, source: crate::gwr::train::TrainError },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    Array,
    Gwr,
    Both,
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "array" => Ok(Method::Array),
            "gwr" => Ok(Method::Gwr),
            "both" => Ok(Method::Both),
            _ => Err(format!("unknown method {s:?}: expected array, gwr or both")),
        }
    }
}

/// The paper's figures, printed next to ours.
#[derive(Clone, Debug, Serialize)]
pub struct PaperFigures {
    pub array_f1_overall: f64,
    pub array_f1_a4: f64,
    pub array_precision: f64,
    pub array_recall: f64,
    pub array_miss: f64,
    pub gwr_objects_recall_090_30: f64,
    pub gwr_objects_recall_by_class_090_30: [f64; 4],
}

pub const PAPER: PaperFigures = PaperFigures {
    array_f1_overall: 90.26,
    array_f1_a4: 80.27,
    array_precision: 96.8,
    array_recall: 84.55,
    array_miss: 12.65,
    gwr_objects_recall_090_30: 93.94,
    gwr_objects_recall_by_class_090_30: [100.0, 98.33, 91.5, 90.77],
};

#[derive(Clone, Debug, Serialize)]
pub struct EvalReport {
    pub deixis_version: String,
    pub method: Method,
    pub dataset: DatasetSummary,
    pub params: crate::params::Params,
    pub grid: Option<GridConfig>,
    pub array: Option<ArrayReport>,
    pub gwr: Option<Vec<CellResult>>,
    pub paper: PaperFigures,
}

/// Runs the evaluation on extracted features.
pub fn evaluate(
    recs: &[RecordingFeatures],
    summary: DatasetSummary,
    analyzer: &Analyzer,
    method: Method,
    grid: &GridConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<EvalReport, EvalError> {
    if !recs.iter().any(|r| r.has_targets() && !r.annotation.intervals.is_empty()) {
        return Err(EvalError::NothingToEvaluate);
    }
    let array = matches!(method, Method::Array | Method::Both).then(|| evaluate_array(recs));
    let gwr = match method {
        Method::Gwr | Method::Both => Some(evaluate_gwr(recs, grid, progress)?),
        Method::Array => None,
    };
    Ok(EvalReport {
        deixis_version: env!("CARGO_PKG_VERSION").into(),
        method,
        dataset: summary,
        params: analyzer.params().clone(),
        grid: gwr.as_ref().map(|_| grid.clone()),
        array,
        gwr,
        paper: PAPER,
    })
}

/// Extracts (or loads cached) features and evaluates: the library entry
/// point the app runs in the background.
pub fn run(
    entries: &[Entry],
    analyzer: &Analyzer,
    method: Method,
    grid: &GridConfig,
    cache: Option<&std::path::Path>,
    frames_done: &AtomicUsize,
    progress: &(dyn Fn() + Sync),
) -> Result<EvalReport, EvalError> {
    let recs = extract_dataset(entries, analyzer, cache, frames_done)?;
    evaluate(&recs, summarize(entries), analyzer, method, grid, progress)
}
