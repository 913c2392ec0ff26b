//! The authors' training loop as their code runs it (`gwr/agwr_class.py` of
//! the paper's repository, Parisi's associative GWR), for reproducing the
//! paper's Table 4. It is not the paper's algorithm: `train::train` is.
//!
//! What differs from Marsland et al. and from `train::train`:
//! - edges and ages are dense n×n matrices grown with NumPy's in-place
//!   `ndarray.resize`, which keeps the flat buffer and re-reads it with the
//!   new row length, so every insertion scrambles both matrices;
//! - the two seed nodes start with edges to themselves, and the edge update
//!   sets one direction at a time (the matrix becomes asymmetric);
//! - ageing touches only the BMU's row; when the BMU has 6 neighbours the
//!   oldest goes, or the last node's edge when every age is 0 (index −1);
//! - old edges are removed once per epoch, comparing the age at the
//!   neighbour's position in the neighbour list, not at the neighbour;
//! - isolated nodes are removed once per epoch, in index order;
//! - a neighbour's label moves at the BMU's habituation, and a label's size
//!   becomes the mean of its size and the sample's at every update.
//!
//! With the resize done properly, the same loop grows networks of
//! `train::train`'s size: the scrambling is what makes Table 4's networks
//! large (see the README's evaluation section).

use std::borrow::Cow;
use std::sync::atomic::AtomicBool;

use super::network::{LabelBox, Network};
use super::params::GwrParams;
use super::train::{drive, Control, EpochStats, Learner, TrainData, TrainError, Trained};

/// The authors' network state: n nodes, row-major n×n edges and ages.
#[derive(Clone, Debug, PartialEq)]
pub struct DenseGwr {
    pub dim: usize,
    pub weights: Vec<f64>,
    pub labels: Vec<LabelBox>,
    pub habituation: Vec<f64>,
    pub edges: Vec<u8>,
    pub ages: Vec<u32>,
}

impl DenseGwr {
    pub fn len(&self) -> usize {
        self.labels.len()
    }
    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }
    fn edge(&self, i: usize, j: usize) -> bool {
        self.edges[i * self.len() + j] != 0
    }
    fn set_edge(&mut self, i: usize, j: usize, on: bool) {
        let n = self.len();
        self.edges[i * n + j] = on as u8;
    }
    fn age_mut(&mut self, i: usize, j: usize) -> &mut u32 {
        let n = self.len();
        &mut self.ages[i * n + j]
    }
    /// `np.nonzero(edges[i])`: the columns set in row i, ascending.
    fn neighbours(&self, i: usize) -> Vec<usize> {
        let n = self.len();
        (0..n).filter(|&j| self.edges[i * n + j] != 0).collect()
    }
    fn weight(&self, i: usize) -> &[f64] {
        &self.weights[i * self.dim..(i + 1) * self.dim]
    }

    /// The graph as deixis keeps it: an edge where either direction is set,
    /// no self-edges, the larger of the two ages.
    pub fn to_network(&self) -> Network {
        let mut net = Network::new(self.dim);
        for i in 0..self.len() {
            net.add_node(self.weight(i), self.labels[i], self.habituation[i]);
        }
        let n = self.len();
        let mut dropped = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                if self.edge(i, j) || self.edge(j, i) {
                    net.connect(i, j, usize::MAX, &mut dropped);
                    net.set_edge_age(i, j, self.ages[i * n + j].max(self.ages[j * n + i]));
                }
            }
        }
        net
    }

    /// Appends a node the way the authors' code does: the vectors grow
    /// properly, the matrices by `ndarray.resize` (flat buffer kept, zeros
    /// appended, rows re-read at the new length).
    fn push_node(&mut self, weight: &[f64], label: LabelBox) -> usize {
        let n = self.len() + 1;
        self.weights.extend_from_slice(weight);
        self.labels.push(label);
        self.habituation.push(1.0);
        self.edges.resize(n * n, 0);
        self.ages.resize(n * n, 0);
        n - 1
    }

    /// `np.delete` of row and column k in both matrices, and of node k.
    fn remove_node(&mut self, k: usize) {
        let n = self.len();
        self.edges = without_row_and_column(&self.edges, n, k);
        self.ages = without_row_and_column(&self.ages, n, k);
        self.weights.drain(k * self.dim..(k + 1) * self.dim);
        self.labels.remove(k);
        self.habituation.remove(k);
    }
}

/// An n×n row-major matrix without row and column `k`.
fn without_row_and_column<T: Copy>(m: &[T], n: usize, k: usize) -> Vec<T> {
    (0..n).filter(|&i| i != k).flat_map(|i| (0..n).filter(|&j| j != k).map(move |j| m[i * n + j])).collect()
}

/// A box's centre, width and height as the authors compute them.
fn centre_size(b: &LabelBox) -> ([f64; 2], f64, f64) {
    let (w, h) = (b[2] - b[0], b[3] - b[1]);
    ([b[0] + w / 2.0, b[1] + h / 2.0], w, h)
}

/// `compute_new_label_pos`: a new node's label (centre the mean of both),
/// or an update moving the node's centre towards the sample's by ε·h; the
/// size is the mean of both in either case. The products are grouped as
/// theirs are, so the floating-point results are the same.
fn new_label(sample: &LabelBox, node: &LabelBox, rate: Option<(f64, f64)>) -> LabelBox {
    let ((c1, w1, h1), (c2, w2, h2)) = (centre_size(sample), centre_size(node));
    let c = match rate {
        None => [(c1[0] + c2[0]) * 0.5, (c1[1] + c2[1]) * 0.5],
        Some((eps, h)) => [c2[0] + (c1[0] - c2[0]) * eps * h, c2[1] + (c1[1] - c2[1]) * eps * h],
    };
    let (w, h) = ((w1 + w2) / 2.0, (h1 + h2) / 2.0);
    [c[0] - w / 2.0, c[1] - h / 2.0, c[0] + w / 2.0, c[1] + h / 2.0]
}

fn habituate(h: &mut f64, tau: f64, alpha: f64, p: &GwrParams) {
    *h += tau * alpha * (p.h0 - *h) - tau * p.s;
}

fn adapt_weight(g: &mut DenseGwr, i: usize, o: &[f64], eps: f64) {
    let h = g.habituation[i];
    let w = &mut g.weights[i * g.dim..(i + 1) * g.dim];
    w.iter_mut().zip(o).for_each(|(w, x)| *w += (x - *w) * eps * h);
}

/// The two nodes nearest `o` (ties to the lower index) and the distance to the first.
fn best_two(g: &DenseGwr, o: &[f64]) -> (usize, usize, f64) {
    let d = |i: usize| g.weight(i).iter().zip(o).map(|(w, x)| (w - x) * (w - x)).sum::<f64>().sqrt();
    let (mut b, mut s) = ((0, f64::INFINITY), (0, f64::INFINITY));
    for i in 0..g.len() {
        let di = d(i);
        if di < b.1 {
            s = b;
            b = (i, di);
        } else if di < s.1 {
            s = (i, di);
        }
    }
    (b.0, s.0, b.1)
}

/// `updateEdges(fi, si)`: with `max_neighbours` neighbours or more, the one
/// of the greatest age above 0 loses its edge (the last node when none is);
/// then fi → si is set, one direction only.
fn update_edges(g: &mut DenseGwr, fi: usize, si: usize, p: &GwrParams) {
    let nb = g.neighbours(fi);
    if nb.len() >= p.max_neighbours {
        let (mut rem, mut oldest) = (g.len() - 1, 0);
        for &u in &nb {
            let a = g.ages[fi * g.len() + u];
            if a > oldest {
                (oldest, rem) = (a, u);
            }
        }
        g.set_edge(fi, rem, false);
        g.set_edge(rem, fi, false);
    }
    g.set_edge(fi, si, true);
}

/// One sample; returns the BMU distance and whether a node was inserted.
fn step(g: &mut DenseGwr, o: &[f64], label: &LabelBox, p: &GwrParams, max_nodes: usize) -> (f64, bool) {
    let (b, s, dist) = best_two(g, o);
    let activity = (-dist).exp();
    if activity < p.insertion_threshold && g.habituation[b] < p.habituation_threshold && g.len() < max_nodes {
        let w: Vec<f64> = g.weight(b).iter().zip(o).map(|(w, x)| (w + x) * 0.5).collect();
        let l = new_label(label, &g.labels[b], None);
        let r = g.push_node(&w, l);
        g.set_edge(b, s, false);
        g.set_edge(s, b, false);
        for (x, y) in [(b, r), (r, b), (r, s), (s, r)] {
            g.set_edge(x, y, true);
        }
        for nb in g.neighbours(b) {
            *g.age_mut(b, nb) += 1;
        }
        for (x, y) in [(b, r), (r, b), (r, s), (s, r)] {
            *g.age_mut(x, y) = 0;
        }
        return (dist, true);
    }
    adapt_weight(g, b, o, p.eps_b);
    g.labels[b] = new_label(label, &g.labels[b], Some((p.eps_b, g.habituation[b])));
    habituate(&mut g.habituation[b], p.tau_b, p.alpha_b, p);
    for nb in g.neighbours(b) {
        *g.age_mut(b, nb) += 1;
    }
    *g.age_mut(b, s) = 0;
    *g.age_mut(s, b) = 0;
    update_edges(g, b, s, p);
    update_edges(g, s, b, p);
    for nb in g.neighbours(b) {
        adapt_weight(g, nb, o, p.eps_n);
        habituate(&mut g.habituation[nb], p.tau_n, p.alpha_n, p);
        g.labels[nb] = new_label(label, &g.labels[nb], Some((p.eps_n, g.habituation[b])));
    }
    (dist, false)
}

/// `removeOldEdges`: row i's age is read at the neighbour's position j in
/// the neighbour list, and edge i–j (j that position) is what goes.
fn remove_old_edges(g: &mut DenseGwr, max_age: u32) {
    for i in 0..g.len() {
        let count = g.neighbours(i).len();
        for j in 0..count {
            if g.ages[i * g.len() + j] >= max_age {
                g.set_edge(i, j, false);
                g.set_edge(j, i, false);
            }
        }
    }
}

/// `removeIsolatedNeurons`: nodes whose row has no edge, in index order.
fn remove_isolated(g: &mut DenseGwr) -> usize {
    let (mut i, mut removed) = (0, 0);
    while i < g.len() {
        if g.neighbours(i).is_empty() {
            g.remove_node(i);
            removed += 1;
        } else {
            i += 1;
        }
    }
    removed
}

/// The most samples the authors' loop takes: it may grow a node per sample,
/// and 20 000 nodes hold 2 GB of edge and age matrices.
pub const MAX_SAMPLES: usize = 20_000;

/// The authors' loop over [`DenseGwr`], with the sample count that caps
/// the nodes (their `maxNodes`).
struct Authors<'a> {
    g: DenseGwr,
    p: &'a GwrParams,
    max_nodes: usize,
}

impl Learner for Authors<'_> {
    fn step(&mut self, o: &[f64], label: &LabelBox) -> (f64, bool, usize) {
        let (d, inserted) = step(&mut self.g, o, label, self.p, self.max_nodes);
        (d, inserted, 0)
    }
    fn end_epoch(&mut self) -> usize {
        remove_old_edges(&mut self.g, self.p.max_age);
        remove_isolated(&mut self.g)
    }
    fn network(&self) -> Cow<'_, Network> {
        Cow::Owned(self.g.to_network())
    }
    /// Their code fails on the next sample with fewer than two nodes.
    fn starved(&self) -> bool {
        self.g.len() < 2
    }
}

/// Trains as the authors' code does; the first two samples seed the network
/// (their `initMethod = 1`), so `p.seed` is not used. Returns the dense
/// state beside the usual result.
pub fn train_dense(
    data: &TrainData,
    p: &GwrParams,
    on_epoch: &mut dyn FnMut(&EpochStats, &Network) -> Control,
    cancel: Option<&AtomicBool>,
) -> Result<(DenseGwr, Trained), TrainError> {
    data.validate()?;
    p.validate()?;
    if data.len() > MAX_SAMPLES {
        return Err(TrainError::TooManyForAuthorsLoop { samples: data.len(), max: MAX_SAMPLES });
    }
    let mut g =
        DenseGwr { dim: data.dim, weights: Vec::new(), labels: Vec::new(), habituation: Vec::new(), edges: Vec::new(), ages: Vec::new() };
    for i in 0..2 {
        g.push_node(data.x(i), data.labels[i]);
    }
    g.edges = vec![1; 4];
    let mut learner = Authors { g, p, max_nodes: data.len() };
    let (history, stopped_early) = drive(&mut learner, data, p, on_epoch, cancel);
    let network = learner.g.to_network();
    Ok((learner.g, Trained { network, history, stopped_early }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dense(n: usize) -> DenseGwr {
        DenseGwr {
            dim: 1,
            weights: (0..n).map(|i| i as f64).collect(),
            labels: vec![[0.0; 4]; n],
            habituation: vec![1.0; n],
            edges: vec![0; n * n],
            ages: vec![0; n * n],
        }
    }

    #[test]
    fn a_new_node_rereads_the_matrices_at_the_new_row_length() {
        // 2×2 [[a, b], [c, d]] resized to 3×3 reads [[a, b, c], [d, 0, 0], [0, 0, 0]].
        let mut g = dense(2);
        g.ages = vec![1, 2, 3, 4];
        g.edges = vec![1, 0, 0, 1];
        g.push_node(&[5.0], [0.0; 4]);
        assert_eq!(g.ages, vec![1, 2, 3, 4, 0, 0, 0, 0, 0]);
        assert_eq!(g.neighbours(0), vec![0]);
        assert_eq!(g.neighbours(1), vec![0]);
        assert!(g.neighbours(2).is_empty());
    }

    #[test]
    fn removing_a_node_keeps_the_other_rows_and_columns() {
        let mut g = dense(3);
        g.ages = (1..=9).collect();
        g.remove_node(1);
        assert_eq!(g.ages, vec![1, 3, 7, 9]);
        assert_eq!(g.weights, vec![0.0, 2.0]);
    }

    #[test]
    fn a_full_node_with_no_aged_edge_drops_the_last_nodes_edge() {
        let mut g = dense(8);
        let p = GwrParams::default();
        for j in 1..7 {
            g.set_edge(0, j, true);
        }
        g.set_edge(0, 7, true);
        g.set_edge(7, 0, true);
        update_edges(&mut g, 0, 3, &p);
        assert!(!g.edge(0, 7) && !g.edge(7, 0), "index −1 is the last node");
        *g.age_mut(0, 2) = 5;
        update_edges(&mut g, 0, 4, &p);
        assert!(!g.edge(0, 2), "the oldest neighbour goes");
    }

    #[test]
    fn old_edges_are_found_at_their_position_in_the_neighbour_list() {
        let mut g = dense(4);
        g.set_edge(0, 3, true);
        g.set_edge(0, 2, true);
        // Row 0's neighbours are [1, 2, 3]: the ages at columns 0, 1 and 2
        // are read, so edge 0–1 goes and column 3's age is never looked at.
        *g.age_mut(0, 1) = 200;
        g.set_edge(0, 1, true);
        g.set_edge(1, 0, true);
        *g.age_mut(0, 3) = 500;
        remove_old_edges(&mut g, 200);
        assert!(!g.edge(0, 1) && !g.edge(1, 0));
        assert!(g.edge(0, 3), "the old edge itself stays");
    }

    #[test]
    fn the_graph_keeps_either_direction_without_self_edges() {
        let mut g = dense(3);
        g.set_edge(0, 0, true);
        g.set_edge(0, 1, true);
        g.set_edge(2, 1, true);
        *g.age_mut(1, 2) = 7;
        let net = g.to_network();
        assert_eq!(net.edges(), vec![(0, 1, 0), (1, 2, 7)]);
        assert_eq!(net.edge_count(), 2);
    }
}
