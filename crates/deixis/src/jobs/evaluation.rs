//! The evaluation as a background job (feature extraction with progress and
//! cancellation, then the protocol), and the frames behind each table cell.

use std::path::PathBuf;

use super::{extract_cancellable, Job, JobContext, Wake};
use crate::dataset::{summarize, Entry};
use crate::eval::extract::{frames_to_extract, RecordingFeatures};
use crate::eval::gwr_cv::GridConfig;
use crate::eval::metrics::{outcome, Outcome};
use crate::eval::{evaluate, EvalReport, Method};
use crate::gwr::model_file::GwrModel;
use crate::gwr::params::PredictParams;
use crate::pipeline::Analyzer;

pub enum EvalEvent {
    Done(Box<(EvalReport, Vec<RecordingFeatures>)>),
    Failed(String),
    Cancelled,
}

pub struct EvalJob {
    job: Job<EvalEvent>,
}

impl EvalJob {
    pub fn start(entries: Vec<Entry>, analyzer: Analyzer, method: Method, grid: GridConfig, cache: Option<PathBuf>, wake: Wake) -> Self {
        let job = Job::spawn("deixis-eval", frames_to_extract(&entries), wake, EvalEvent::Failed, move |cx: JobContext<EvalEvent>| {
            let recs = match extract_cancellable(&entries, &analyzer, cache.as_deref(), cx.frames_done, cx.cancel, |_| {}) {
                Ok(Some(r)) => r,
                Ok(None) => return (cx.send)(EvalEvent::Cancelled),
                Err(e) => return (cx.send)(EvalEvent::Failed(e.to_string())),
            };
            (cx.send)(match evaluate(&recs, summarize(&entries), &analyzer, method, &grid, &|| {}) {
                _ if cx.cancel.load(std::sync::atomic::Ordering::Relaxed) => EvalEvent::Cancelled,
                Ok(report) => EvalEvent::Done(Box::new((report, recs))),
                Err(e) => EvalEvent::Failed(e.to_string()),
            });
        });
        Self { job }
    }

    pub fn poll(&self) -> Vec<EvalEvent> {
        self.job.poll()
    }

    pub fn wait(&self, timeout: std::time::Duration) -> Option<EvalEvent> {
        self.job.wait(timeout)
    }

    pub fn cancel(&self) {
        self.job.cancel();
    }

    /// Frames analysed so far, and how many will be.
    pub fn progress(&self) -> (usize, usize) {
        self.job.progress()
    }
}

/// A frame behind a table cell: recording (index into the features) and frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CellFrame {
    pub recording: usize,
    pub frame: usize,
}

fn in_class(r: &RecordingFeatures, class: &str) -> bool {
    r.has_targets() && (class == "overall" || r.class().key() == class)
}

/// Frames of `class` ("overall" for all) where the pointing array's answer
/// had `want` as outcome, in recording and frame order.
pub fn array_frames(recs: &[RecordingFeatures], class: &str, want: Outcome) -> Vec<CellFrame> {
    frames_where(recs, class, want, |_, s| {
        s.array_target.as_ref().and_then(|c| s.objects.iter().find(|o| &o.color == c)).map(|o| (o.color.clone(), o.bbox))
    })
}

/// The same for a GWR model with objects (the viewer's model: these frames
/// are not the cross-validated folds).
pub fn gwr_frames(recs: &[RecordingFeatures], model: &GwrModel, pp: &PredictParams, class: &str, want: Outcome) -> Vec<CellFrame> {
    frames_where(recs, class, want, |_, s| {
        let v = s.features.and_then(|f| model.verdict(&f, &s.objects, pp).ok())?;
        let t = v.target.as_ref()?;
        s.objects.iter().find(|o| &o.color == t).map(|o| (o.color.clone(), o.bbox))
    })
}

fn frames_where(
    recs: &[RecordingFeatures],
    class: &str,
    want: Outcome,
    returned: impl Fn(&RecordingFeatures, &crate::eval::extract::FrameSample) -> Option<(String, crate::geometry::BoxPx)>,
) -> Vec<CellFrame> {
    let mut out = Vec::new();
    for (i, r) in recs.iter().enumerate().filter(|(_, r)| in_class(r, class)) {
        for s in &r.samples {
            let Some(truth) = r.annotation.target_at(s.frame) else { continue };
            let got = returned(r, s);
            if outcome(got.as_ref().map(|(c, b)| (c.as_str(), b)), (&truth.color, &truth.bbox)) == want {
                out.push(CellFrame { recording: i, frame: s.frame });
            }
        }
    }
    out
}

/// The report's tables as CSV: one row per method, class and measure.
pub fn report_csv(r: &EvalReport) -> String {
    let f = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x:.4}"));
    let mut out = String::from("method,class,a_T,epochs,tp,fp,fn,miss,precision,recall,f1,precision_std,recall_std,f1_std\n");
    if let Some(a) = &r.array {
        for (class, c) in &a.table.counts {
            let s = &a.table.scores[class];
            out += &format!("array,{class},,,{},{},{},{},{},{},{},,,\n", c.tp, c.fp, c.fn_, c.miss, f(s.precision), f(s.recall), f(s.f1));
        }
    }
    for cell in r.gwr.iter().flatten() {
        for (class, [p, rc, f1, _]) in &cell.with_objects {
            out += &format!(
                "gwr,{class},{},{},,,,,{},{},{},{},{},{}\n",
                cell.insertion_threshold,
                cell.epochs,
                f(p.mean),
                f(rc.mean),
                f(f1.mean),
                f(p.std),
                f(rc.std),
                f(f1.std)
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;
    use std::time::Duration;

    #[test]
    fn the_job_reports_tables_and_cells_list_their_frames() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets/reenactment");
        let entries: Vec<Entry> = crate::dataset::open_dataset(&dir)
            .unwrap()
            .into_iter()
            .filter(|e| e.annotation.configuration.starts_with("amb1_o2_r1"))
            .collect();
        let analyzer = Analyzer::new(Params::default(), crate::vision::skin::builtin_model());
        let job = EvalJob::start(entries, analyzer, Method::Array, GridConfig::default(), None, std::sync::Arc::new(|| {}));
        let Some(EvalEvent::Done(done)) = job.wait(Duration::from_secs(120)) else { panic!("no report") };
        let (report, recs) = *done;
        let a = report.array.clone().unwrap();
        let tp = a.table.counts["a1"].tp;
        assert!(tp > 0);
        let frames = array_frames(&recs, "a1", Outcome::Tp);
        assert_eq!(frames.len(), tp, "the cell lists exactly its frames");
        assert_eq!(array_frames(&recs, "overall", Outcome::Fn).len(), a.table.counts["overall"].fn_);
        let csv = report_csv(&report);
        assert!(csv.lines().any(|l| l.starts_with("array,a1,")), "{csv}");
    }
}
