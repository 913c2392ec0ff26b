//! GWR training on a dataset as a background job: feature extraction (with
//! progress, cancellable between recordings, using the feature cache), then
//! training that reports every epoch with a copy of the network, and can be
//! cancelled or stopped early (the model up to that epoch is kept).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use super::{extract_cancellable, Job, JobContext, Wake};
use crate::dataset::Entry;
use crate::eval::extract::{frames_to_extract, RecordingFeatures};
use crate::eval::gwr_cv::training_data;
use crate::gwr::model_file::{FeatureNormalization, GwrModel};
use crate::gwr::network::Network;
use crate::gwr::params::GwrParams;
use crate::gwr::train::{train, Control, EpochStats, TrainData};
use crate::pipeline::Analyzer;

pub enum TrainEvent {
    /// Features of this many recordings extracted.
    Extracted {
        recordings: usize,
        of: usize,
    },
    /// Training samples found, and how features are normalised; training starts.
    Samples {
        count: usize,
        normalization: FeatureNormalization,
        frame_size: [u32; 2],
    },
    Epoch {
        stats: EpochStats,
        network: Network,
    },
    /// Finished (or stopped early): the model.
    Done(Box<GwrModel>),
    Failed(String),
    Cancelled,
}

pub struct TrainJob {
    job: Job<TrainEvent>,
    stop: Arc<AtomicBool>,
}

impl TrainJob {
    /// Starts extraction and training on a thread of its own; `wake` is
    /// called after every event.
    pub fn start(entries: Vec<Entry>, analyzer: Analyzer, params: GwrParams, cache: Option<PathBuf>, wake: Wake) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        let job = Job::spawn("deixis-train", frames_to_extract(&entries), wake, TrainEvent::Failed, move |cx: JobContext<TrainEvent>| {
            let of = entries.len();
            let extracted = extract_cancellable(&entries, &analyzer, cache.as_deref(), cx.frames_done, cx.cancel, |recordings| {
                (cx.send)(TrainEvent::Extracted { recordings, of })
            });
            let recs = match extracted {
                Ok(Some(r)) => r,
                Ok(None) => return (cx.send)(TrainEvent::Cancelled),
                Err(e) => return (cx.send)(TrainEvent::Failed(e.to_string())),
            };
            (cx.send)(train_on(&recs, params, &s, cx.cancel, cx.send));
        });
        Self { job, stop }
    }

    pub fn poll(&self) -> Vec<TrainEvent> {
        self.job.poll()
    }

    /// Waits for the next event (tests).
    pub fn wait(&self, timeout: std::time::Duration) -> Option<TrainEvent> {
        self.job.wait(timeout)
    }

    /// Abandons the job; nothing is kept.
    pub fn cancel(&self) {
        self.job.cancel();
    }

    /// Ends training after the current epoch; the model so far is kept.
    pub fn stop_early(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    /// Frames analysed so far, and how many will be.
    pub fn progress(&self) -> (usize, usize) {
        self.job.progress()
    }
}

/// Trains on every pointing frame of `recs`; reports each epoch through
/// `send` and returns the final event.
fn train_on(
    recs: &[RecordingFeatures],
    params: GwrParams,
    stop: &AtomicBool,
    cancel: &AtomicBool,
    send: &dyn Fn(TrainEvent),
) -> TrainEvent {
    let all: Vec<usize> = (0..recs.len()).collect();
    let (xs, labels, frame_size) = training_data(recs, &all);
    if xs.len() < 2 {
        return TrainEvent::Failed(format!("only {} pointing frames with features: annotate pointing intervals first", xs.len()));
    }
    let normalization = FeatureNormalization::fit(&xs);
    send(TrainEvent::Samples { count: xs.len(), normalization: normalization.clone(), frame_size });
    let data = TrainData { dim: 5, xs: xs.iter().flat_map(|x| normalization.apply(x).unwrap_or_default()).collect(), labels };
    let result = train(
        &data,
        &params,
        &mut |stats, net| {
            send(TrainEvent::Epoch { stats: stats.clone(), network: net.clone() });
            if stop.load(Ordering::Relaxed) {
                Control::Stop
            } else {
                Control::Continue
            }
        },
        Some(cancel),
    );
    match result {
        _ if cancel.load(Ordering::Relaxed) => TrainEvent::Cancelled,
        Ok(t) => TrainEvent::Done(Box::new(GwrModel { params, normalization, frame_size, network: t.network, history: t.history })),
        Err(e) => TrainEvent::Failed(e.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;
    use std::time::Duration;

    fn tiny_dataset() -> Vec<Entry> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets/reenactment");
        let all = crate::dataset::open_dataset(&dir).unwrap();
        all.into_iter().filter(|e| e.annotation.configuration.starts_with("amb1_o2_r1")).collect()
    }

    #[test]
    fn trains_on_a_tiny_dataset_reporting_every_epoch_and_stops_early() {
        let entries = tiny_dataset();
        assert!(!entries.is_empty());
        let analyzer = Analyzer::new(Params::default(), crate::vision::skin::builtin_model());
        let params = GwrParams { epochs: 50, ..GwrParams::default() };
        let job = TrainJob::start(entries, analyzer, params, None, Arc::new(|| {}));
        // Asked before training starts (extraction comes first): the first
        // epoch is the last. Asking later races with a fast trainer.
        job.stop_early();
        let (mut epochs, mut model) = (0, None);
        while let Some(e) = job.wait(Duration::from_secs(120)) {
            match e {
                TrainEvent::Epoch { stats, network } => {
                    epochs += 1;
                    assert_eq!(stats.nodes, network.len());
                }
                TrainEvent::Done(m) => {
                    model = Some(m);
                    break;
                }
                TrainEvent::Failed(e) => panic!("{e}"),
                _ => {}
            }
        }
        let model = model.expect("a model");
        assert_eq!(epochs, 1, "stopped early after the first epoch");
        assert_eq!(model.history.len(), epochs);
        assert!(model.network.len() >= 2);
    }

    #[test]
    fn cancelling_ends_the_job_without_a_model() {
        let analyzer = Analyzer::new(Params::default(), crate::vision::skin::builtin_model());
        let job = TrainJob::start(tiny_dataset(), analyzer, GwrParams::default(), None, Arc::new(|| {}));
        job.cancel();
        let mut last = None;
        while let Some(e) = job.wait(Duration::from_secs(120)) {
            let end = matches!(e, TrainEvent::Cancelled | TrainEvent::Done(_) | TrainEvent::Failed(_));
            last = Some(e);
            if end {
                break;
            }
        }
        assert!(matches!(last, Some(TrainEvent::Cancelled)));
    }
}
