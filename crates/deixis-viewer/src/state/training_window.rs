//! The training panel's state: the GWR parameters, the running job and
//! what it reported (per-epoch history, the latest network), and the model
//! it produced.

use std::sync::Arc;

use deixis::dataset::Entry;
use deixis::gwr::model_file::{FeatureNormalization, GwrModel};
use deixis::gwr::network::Network;
use deixis::gwr::params::GwrParams;
use deixis::gwr::train::EpochStats;
use deixis::jobs::training::{TrainEvent, TrainJob};
use deixis::pipeline::Analyzer;

#[derive(Default)]
pub struct Training {
    pub open: bool,
    pub params: GwrParams,
    pub job: Option<TrainJob>,
    pub history: Vec<EpochStats>,
    /// The network after the latest epoch, and how to read it.
    pub live: Option<(Network, FeatureNormalization, [u32; 2])>,
    pub samples: usize,
    pub extracted: (usize, usize),
    pub model: Option<Arc<GwrModel>>,
    pub status: String,
}

impl Training {
    pub fn running(&self) -> bool {
        self.job.is_some()
    }

    pub fn start(&mut self, entries: Vec<Entry>, analyzer: Analyzer, cache: Option<std::path::PathBuf>, wake: Arc<dyn Fn() + Send + Sync>) {
        self.history.clear();
        self.live = None;
        self.model = None;
        self.samples = 0;
        self.extracted = (0, entries.len());
        self.status = format!("extracting features of {} recordings…", entries.len());
        self.job = Some(TrainJob::start(entries, analyzer, self.params.clone(), cache, wake));
    }

    /// Takes in the job's events; returns an error to show, if any.
    pub fn update(&mut self) -> Option<String> {
        let events = self.job.as_ref()?.poll();
        let mut error = None;
        for e in events {
            match e {
                TrainEvent::Extracted { recordings, of } => self.extracted = (recordings, of),
                TrainEvent::Samples { count, normalization, frame_size } => {
                    self.samples = count;
                    self.status = format!("training on {count} pointing frames…");
                    self.live = Some((Network::new(5), normalization, frame_size));
                }
                TrainEvent::Epoch { stats, network } => {
                    self.status = format!(
                        "epoch {}/{}: {} nodes, {} edges, error {:.4}",
                        stats.epoch, self.params.epochs, stats.nodes, stats.edges, stats.mean_distance
                    );
                    if let Some(live) = &mut self.live {
                        live.0 = network;
                    }
                    self.history.push(stats);
                }
                TrainEvent::Done(m) => {
                    self.status = format!("done: {} nodes after {} epochs", m.network.len(), m.history.len());
                    self.model = Some(Arc::from(m));
                    self.job = None;
                }
                TrainEvent::Failed(e) => {
                    self.status = format!("failed: {e}");
                    error = Some(format!("training: {e}"));
                    self.job = None;
                }
                TrainEvent::Cancelled => {
                    self.status = "cancelled".into();
                    self.job = None;
                }
            }
        }
        error
    }
}
