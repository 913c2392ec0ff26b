//! The evaluation window's state: protocol settings, the running job, the
//! report and features it produced, and the cell whose frames are listed.

use std::sync::Arc;

use deixis::eval::extract::RecordingFeatures;
use deixis::eval::gwr_cv::GridConfig;
use deixis::eval::metrics::Outcome;
use deixis::eval::{EvalReport, Method};
use deixis::gwr::model_file::GwrModel;
use deixis::gwr::params::PredictParams;
use deixis::jobs::evaluation::{array_frames, gwr_frames, CellFrame, EvalEvent, EvalJob};

/// The protocol as the window's fields hold it (lists as typed).
#[derive(Clone, Debug, PartialEq)]
pub struct EvaluationSetup {
    pub method: Method,
    pub folds: usize,
    /// Insertion thresholds a_T, comma-separated.
    pub thresholds: String,
    /// Epoch counts, comma-separated.
    pub epochs: String,
}

impl Default for EvaluationSetup {
    fn default() -> Self {
        Self { method: Method::Both, folds: 3, thresholds: "0.85, 0.90, 0.95".into(), epochs: "30, 50, 100".into() }
    }
}

/// A clicked cell: which method, class and outcome.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    pub gwr: bool,
    pub class: String,
    pub outcome: Outcome,
}

#[derive(Default)]
pub struct Evaluation {
    pub open: bool,
    pub setup: EvaluationSetup,
    pub job: Option<EvalJob>,
    pub result: Option<(EvalReport, Vec<RecordingFeatures>)>,
    /// The GWR grid cell shown (index into the report's cells).
    pub gwr_cell: usize,
    pub cell: Option<Cell>,
    pub frames: Vec<CellFrame>,
    pub status: String,
}

fn list<T: std::str::FromStr>(s: &str, what: &str) -> Result<Vec<T>, String> {
    s.split(',').map(|v| v.trim().parse::<T>().map_err(|_| format!("{what}: {v:?} is not a number"))).collect()
}

impl Evaluation {
    /// The grid from the typed settings, or what is wrong with them.
    pub fn grid(&self, predict: PredictParams) -> Result<GridConfig, String> {
        let insertion_thresholds = list(&self.setup.thresholds, "insertion thresholds")?;
        let epochs = list(&self.setup.epochs, "epochs")?;
        if insertion_thresholds.is_empty() || epochs.is_empty() {
            return Err("give at least one insertion threshold and one epoch count".into());
        }
        Ok(GridConfig { folds: self.setup.folds, insertion_thresholds, epochs, predict, ..GridConfig::default() })
    }

    pub fn running(&self) -> bool {
        self.job.is_some()
    }

    /// Takes in the job's events; returns an error to show.
    pub fn update(&mut self) -> Option<String> {
        let events = self.job.as_ref()?.poll();
        let mut error = None;
        for e in events {
            self.job = None;
            match e {
                EvalEvent::Done(d) => {
                    let (report, recs) = *d;
                    // The paper's best-known cell when present: a_T 0.90, 30 epochs.
                    self.gwr_cell =
                        report.gwr.iter().flatten().position(|c| (c.insertion_threshold - 0.9).abs() < 1e-9 && c.epochs == 30).unwrap_or(0);
                    self.status = format!("{} recordings evaluated", recs.len());
                    self.result = Some((report, recs));
                    self.cell = None;
                    self.frames.clear();
                }
                EvalEvent::Failed(e) => {
                    self.status = format!("failed: {e}");
                    error = Some(format!("evaluation: {e}"));
                }
                EvalEvent::Cancelled => self.status = "cancelled".into(),
            }
        }
        error
    }

    /// Lists the frames of `cell`; GWR frames need a model in the viewer.
    pub fn select(&mut self, cell: Cell, model: Option<&Arc<GwrModel>>, pp: &PredictParams) {
        let Some((_, recs)) = &self.result else { return };
        self.frames = match (cell.gwr, model) {
            (false, _) => array_frames(recs, &cell.class, cell.outcome),
            (true, Some(m)) => gwr_frames(recs, m, pp, &cell.class, cell.outcome),
            (true, None) => Vec::new(),
        };
        self.cell = Some(cell);
    }
}
