//! Training: one pass of the GWR rule per sample, epoch after epoch, with
//! per-epoch history, progress reports and cancellation.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::network::{LabelBox, Network};
use super::params::{GwrParams, TrainingRule};
use crate::rng::Rng;

/// Training samples: `dim` features each (normalised), with label boxes.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct TrainData {
    pub dim: usize,
    pub xs: Vec<f64>,
    pub labels: Vec<LabelBox>,
}

impl TrainData {
    pub fn len(&self) -> usize {
        self.labels.len()
    }
    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }
    pub fn x(&self, i: usize) -> &[f64] {
        &self.xs[i * self.dim..(i + 1) * self.dim]
    }
    /// Checks shapes and values before training.
    pub fn validate(&self) -> Result<(), TrainError> {
        if self.dim == 0 {
            return Err(TrainError::NoDimensions);
        }
        if self.xs.len() != self.dim * self.labels.len() {
            return Err(TrainError::Shape { values: self.xs.len(), samples: self.labels.len(), dim: self.dim });
        }
        if self.len() < 2 {
            return Err(TrainError::TooFewSamples(self.len()));
        }
        if let Some(i) = (0..self.len()).find(|&i| self.x(i).iter().chain(&self.labels[i]).any(|v| !v.is_finite())) {
            return Err(TrainError::NotFinite { sample: i });
        }
        Ok(())
    }
}

/// Why training cannot start.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TrainError {
    #[error("features have no dimensions")]
    NoDimensions,
    #[error("{values} feature values for {samples} samples of {dim} features")]
    Shape { values: usize, samples: usize, dim: usize },
    #[error("training needs at least two samples, got {0}")]
    TooFewSamples(usize),
    #[error("sample {sample} has a NaN or infinite value")]
    NotFinite { sample: usize },
    #[error(
        "the authors' training loop keeps dense n×n edge and age matrices and may grow a node per sample: \
         at most {max} samples, got {samples} (train with the paper's loop)"
    )]
    TooManyForAuthorsLoop { samples: usize, max: usize },
    #[error(transparent)]
    Parameter(#[from] crate::params::InvalidParameter),
}

/// What happened in one epoch.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpochStats {
    pub epoch: usize,
    pub nodes: usize,
    pub edges: usize,
    /// Mean distance from each sample to its BMU (the authors' "error").
    pub mean_distance: f64,
    pub insertions: usize,
    pub removed_nodes: usize,
    pub elapsed_ms: f64,
}

/// Whether training goes on after an epoch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    Continue,
    Stop,
}

/// A trained network and how it got there.
#[derive(Clone, Debug, PartialEq)]
pub struct Trained {
    pub network: Network,
    pub history: Vec<EpochStats>,
    /// Training ended before `epochs` (cancelled or stopped by the callback).
    pub stopped_early: bool,
}

/// A training loop's state: what it does per sample and after each
/// epoch. [`drive`] runs the epochs for either loop.
pub(super) trait Learner {
    /// One sample: the BMU distance, whether a node was inserted, and how
    /// many nodes were removed.
    fn step(&mut self, o: &[f64], label: &LabelBox) -> (f64, bool, usize);
    /// After each epoch's samples; returns the nodes removed.
    fn end_epoch(&mut self) -> usize {
        0
    }
    /// The network as [`Network`] (borrowed where it is one already).
    fn network(&self) -> std::borrow::Cow<'_, Network>;
    /// Training cannot go on (the authors' loop with fewer than two nodes).
    fn starved(&self) -> bool {
        false
    }
}

/// Runs `p.epochs` epochs of `learner` over `data`: per-epoch statistics
/// to `on_epoch` (which may stop), `cancel` polled every 256 samples.
/// Returns the history and whether training ended early.
pub(super) fn drive(
    learner: &mut impl Learner,
    data: &TrainData,
    p: &GwrParams,
    on_epoch: &mut dyn FnMut(&EpochStats, &Network) -> Control,
    cancel: Option<&AtomicBool>,
) -> (Vec<EpochStats>, bool) {
    let mut history = Vec::with_capacity(p.epochs);
    let cancelled = || cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    for epoch in 0..p.epochs {
        let t = Instant::now();
        let (mut dist_sum, mut insertions, mut removed) = (0.0, 0, 0);
        for i in 0..data.len() {
            if i % 256 == 0 && cancelled() {
                return (history, true);
            }
            let (d, inserted, r) = learner.step(data.x(i), &data.labels[i]);
            dist_sum += d;
            insertions += inserted as usize;
            removed += r;
        }
        removed += learner.end_epoch();
        let net = learner.network();
        let stats = EpochStats {
            epoch: epoch + 1,
            nodes: net.len(),
            edges: net.edge_count(),
            mean_distance: dist_sum / data.len() as f64,
            insertions,
            removed_nodes: removed,
            elapsed_ms: t.elapsed().as_secs_f64() * 1e3,
        };
        let control = on_epoch(&stats, &net);
        history.push(stats);
        if (control == Control::Stop || learner.starved()) && epoch + 1 < p.epochs {
            return (history, true);
        }
    }
    (history, false)
}

/// The paper's loop: the network and a reusable scratch.
struct Paper<'a> {
    net: Network,
    p: &'a GwrParams,
    touched: Vec<usize>,
}

impl Learner for Paper<'_> {
    fn step(&mut self, o: &[f64], label: &LabelBox) -> (f64, bool, usize) {
        step(&mut self.net, o, *label, self.p, &mut self.touched)
    }
    fn network(&self) -> std::borrow::Cow<'_, Network> {
        std::borrow::Cow::Borrowed(&self.net)
    }
}

/// Trains a network. `on_epoch` sees each epoch's statistics and may stop
/// training; `cancel` is polled every 256 samples. `p.rule` picks the
/// paper's loop or the authors' code's (`super::authors_code`).
pub fn train(
    data: &TrainData,
    p: &GwrParams,
    on_epoch: &mut dyn FnMut(&EpochStats, &Network) -> Control,
    cancel: Option<&AtomicBool>,
) -> Result<Trained, TrainError> {
    if p.rule == TrainingRule::AuthorsCode {
        return super::authors_code::train_dense(data, p, on_epoch, cancel).map(|(_, trained)| trained);
    }
    data.validate()?;
    p.validate()?;
    let mut net = Network::new(data.dim);
    let mut rng = Rng::new(p.seed);
    let first = rng.below(data.len());
    let second = (first + 1 + rng.below(data.len() - 1)) % data.len();
    for i in [first, second] {
        net.add_node(data.x(i), data.labels[i], p.h0);
    }
    let mut learner = Paper { net, p, touched: Vec::new() };
    let (history, stopped_early) = drive(&mut learner, data, p, on_epoch, cancel);
    Ok(Trained { network: learner.net, history, stopped_early })
}

/// h ← h + τ·(α·(h0 − h) − S), the authors' discrete habituation, kept ≥ 0.
fn habituate(h: f64, tau: f64, alpha: f64, p: &GwrParams) -> f64 {
    (h + tau * (alpha * (p.h0 - h) - p.s)).max(0.0)
}

fn centre(b: &LabelBox) -> (f64, f64) {
    ((b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0)
}

/// Moves a label's centre towards `target`'s by `rate`, keeping its size.
fn pull_label(label: &mut LabelBox, target: &LabelBox, rate: f64) {
    let ((cx, cy), (tx, ty)) = (centre(label), centre(target));
    let (dx, dy) = (rate * (tx - cx), rate * (ty - cy));
    label[0] += dx;
    label[2] += dx;
    label[1] += dy;
    label[3] += dy;
}

/// One sample: returns the BMU distance, whether a node was inserted, and
/// how many nodes were removed.
fn step(net: &mut Network, o: &[f64], label: LabelBox, p: &GwrParams, touched: &mut Vec<usize>) -> (f64, bool, usize) {
    let Some(((b, db2), (sb, _))) = net.nearest_two(o) else {
        return (0.0, false, 0);
    };
    let dist = db2.sqrt();
    let activity = (-dist).exp();
    let inserted = activity < p.insertion_threshold && net.habituation(b) < p.habituation_threshold;
    if inserted {
        let w: Vec<f64> = net.weight(b).iter().zip(o).map(|(w, x)| (w + x) / 2.0).collect();
        let lb = net.label(b);
        // Mean centre and mean size: the mean of the two boxes' corners.
        let l: LabelBox = std::array::from_fn(|k| (lb[k] + label[k]) / 2.0);
        let r = net.add_node(&w, l, p.h0);
        net.connect(r, b, p.max_neighbours, touched);
        net.connect(r, sb, p.max_neighbours, touched);
        net.disconnect(b, sb);
        touched.push(sb);
    } else {
        adapt(net, b, o, &label, p.eps_b, net.habituation(b));
        let neighbours: Vec<usize> = net.links(b).iter().map(|l| l.node as usize).collect();
        for &n in &neighbours {
            adapt(net, n, o, &label, p.eps_n, net.habituation(n));
            *net.habituation_mut(n) = habituate(net.habituation(n), p.tau_n, p.alpha_n, p);
        }
        *net.habituation_mut(b) = habituate(net.habituation(b), p.tau_b, p.alpha_b, p);
        net.age_edges(b);
        net.connect(b, sb, p.max_neighbours, touched);
    }
    net.prune_old_edges(b, p.max_age, touched);
    let removed = net.remove_isolated(touched);
    (dist, inserted, removed)
}

fn adapt(net: &mut Network, i: usize, o: &[f64], label: &LabelBox, eps: f64, h: f64) {
    let rate = eps * h;
    net.weight_mut(i).iter_mut().zip(o).for_each(|(w, x)| *w += rate * (x - *w));
    pull_label(net.label_mut(i), label, rate);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn blobs(n: usize, seed: u64) -> TrainData {
        let mut rng = Rng::new(seed);
        let centres = [[0.2, 0.2], [0.8, 0.3], [0.5, 0.8]];
        let mut d = TrainData { dim: 2, ..Default::default() };
        for i in 0..n {
            let c = centres[i % 3];
            d.xs.extend([c[0] + 0.05 * rng.normal(), c[1] + 0.05 * rng.normal()]);
            d.labels.push([c[0], c[1], c[0] + 0.1, c[1] + 0.1]);
        }
        d
    }

    #[test]
    fn invariants_hold_after_every_epoch() {
        let data = blobs(600, 3);
        let p = GwrParams { insertion_threshold: 0.95, epochs: 20, max_age: 30, ..Default::default() };
        let mut check = |s: &EpochStats, net: &Network| {
            for i in 0..net.len() {
                assert!(!net.links(i).is_empty(), "epoch {}: node {i} has no edge", s.epoch);
                assert!(net.links(i).len() <= p.max_neighbours);
                assert!(net.links(i).iter().all(|l| l.age <= p.max_age));
                assert!((0.0..=1.0).contains(&net.habituation(i)));
                assert!(net.weight(i).iter().chain(&net.label(i)).all(|v| v.is_finite()));
                for l in net.links(i) {
                    assert_eq!(net.edge_age(l.node as usize, i), Some(l.age), "edges are symmetric");
                }
            }
            Control::Continue
        };
        let t = train(&data, &p, &mut check, None).unwrap();
        assert_eq!(t.history.len(), 20);
        assert!(t.network.len() > 3);
    }

    #[test]
    fn deterministic_and_cancellable() {
        let data = blobs(300, 5);
        let p = GwrParams { epochs: 5, seed: 9, ..Default::default() };
        let a = train(&data, &p, &mut |_, _| Control::Continue, None).unwrap();
        let b = train(&data, &p, &mut |_, _| Control::Continue, None).unwrap();
        assert_eq!(a.network, b.network);
        let stop = train(
            &data,
            &p,
            &mut |s, _| {
                if s.epoch == 2 {
                    Control::Stop
                } else {
                    Control::Continue
                }
            },
            None,
        )
        .unwrap();
        assert!(stop.stopped_early && stop.history.len() == 2);
        let flag = AtomicBool::new(true);
        let c = train(&data, &p, &mut |_, _| Control::Continue, Some(&flag)).unwrap();
        assert!(c.stopped_early && c.history.is_empty());
    }

    #[test]
    fn bad_data_is_refused() {
        let mut d = blobs(10, 1);
        d.xs[3] = f64::NAN;
        assert_eq!(train(&d, &GwrParams::default(), &mut |_, _| Control::Continue, None).unwrap_err(), TrainError::NotFinite { sample: 1 });
        let one = TrainData { dim: 2, xs: vec![0.0, 0.0], labels: vec![[0.0; 4]] };
        assert_eq!(train(&one, &GwrParams::default(), &mut |_, _| Control::Continue, None).unwrap_err(), TrainError::TooFewSamples(1));
    }
}
