//! GWR training on a dataset as a background job: feature extraction (with
//! progress, cancellable between recordings, using the feature cache), then
//! training that reports every epoch with a copy of the network, and can be
//! cancelled or stopped early (the model up to that epoch is kept).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{channel, Receiver};
use std::sync::Arc;

use super::extract::{extract_dataset, frames_to_extract};
use super::gwr_cv::training_data;
use crate::dataset::Entry;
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
    events: Receiver<TrainEvent>,
    cancel: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
    /// Frames analysed so far, and how many will be.
    pub frames_done: Arc<AtomicUsize>,
    pub frames_total: usize,
}

/// Recordings extracted per step between cancellation checks.
const CHUNK: usize = 2;

impl TrainJob {
    /// Starts extraction and training on a thread of its own; `wake` is
    /// called after every event.
    pub fn start(
        entries: Vec<Entry>,
        analyzer: Analyzer,
        params: GwrParams,
        cache: Option<PathBuf>,
        wake: Arc<dyn Fn() + Send + Sync>,
    ) -> Self {
        let (tx, events) = channel();
        let (cancel, stop) = (Arc::new(AtomicBool::new(false)), Arc::new(AtomicBool::new(false)));
        let frames_done = Arc::new(AtomicUsize::new(0));
        let frames_total = frames_to_extract(&entries);
        let (c, s, done) = (cancel.clone(), stop.clone(), frames_done.clone());
        let spawned = std::thread::Builder::new().name("deixis-train".into()).spawn(move || {
            let send = |e: TrainEvent| {
                let _ = tx.send(e);
                wake();
            };
            let mut recs = Vec::new();
            for chunk in entries.chunks(CHUNK) {
                if c.load(Ordering::Relaxed) {
                    return send(TrainEvent::Cancelled);
                }
                match extract_dataset(chunk, &analyzer, cache.as_deref(), &done) {
                    Ok(r) => recs.extend(r),
                    Err(e) => return send(TrainEvent::Failed(e)),
                }
                send(TrainEvent::Extracted { recordings: recs.len(), of: entries.len() });
            }
            let all: Vec<usize> = (0..recs.len()).collect();
            let (xs, labels, frame_size) = training_data(&recs, &all);
            if xs.len() < 2 {
                return send(TrainEvent::Failed(format!(
                    "only {} pointing frames with features: annotate pointing intervals first",
                    xs.len()
                )));
            }
            let normalization = FeatureNormalization::fit(&xs);
            send(TrainEvent::Samples { count: xs.len(), normalization: normalization.clone(), frame_size });
            let data = TrainData { dim: 5, xs: xs.iter().flat_map(|x| normalization.apply(x).unwrap_or_default()).collect(), labels };
            let result = train(
                &data,
                &params,
                &mut |stats, net| {
                    send(TrainEvent::Epoch { stats: stats.clone(), network: net.clone() });
                    if s.load(Ordering::Relaxed) {
                        Control::Stop
                    } else {
                        Control::Continue
                    }
                },
                Some(&c),
            );
            match result {
                _ if c.load(Ordering::Relaxed) => send(TrainEvent::Cancelled),
                Ok(t) => {
                    send(TrainEvent::Done(Box::new(GwrModel { params, normalization, frame_size, network: t.network, history: t.history })))
                }
                Err(e) => send(TrainEvent::Failed(e)),
            }
        });
        if let Err(e) = spawned {
            let (tx, rx) = channel();
            let _ = tx.send(TrainEvent::Failed(format!("cannot start training: {e}")));
            return Self { events: rx, cancel, stop, frames_done, frames_total };
        }
        Self { events, cancel, stop, frames_done, frames_total }
    }

    pub fn poll(&self) -> Vec<TrainEvent> {
        self.events.try_iter().collect()
    }

    /// Waits for the next event (tests).
    pub fn wait(&self, timeout: std::time::Duration) -> Option<TrainEvent> {
        self.events.recv_timeout(timeout).ok()
    }

    /// Abandons the job; nothing is kept.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// Ends training after the current epoch; the model so far is kept.
    pub fn stop_early(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

impl Drop for TrainJob {
    fn drop(&mut self) {
        self.cancel();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;
    use std::time::Duration;

    fn tiny_dataset() -> Vec<Entry> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/reenactment");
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
