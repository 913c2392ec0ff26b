//! The GWR graph: nodes (weight, label box, habituation) and undirected,
//! aged edges in neighbour lists (each node has at most a handful).

use serde::{Deserialize, Serialize};

/// A label box `[x1, y1, x2, y2]` normalised by the frame's width and height.
pub type LabelBox = [f64; 4];

/// One neighbour entry: the other node and the edge's age.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Link {
    pub node: u32,
    pub age: u32,
}

#[derive(Clone, Debug, PartialEq, Default)]
pub struct Network {
    dim: usize,
    weights: Vec<f64>,
    labels: Vec<LabelBox>,
    habituation: Vec<f64>,
    links: Vec<Vec<Link>>,
}

impl Network {
    pub fn new(dim: usize) -> Self {
        Self { dim, ..Default::default() }
    }

    pub fn dim(&self) -> usize {
        self.dim
    }
    pub fn len(&self) -> usize {
        self.labels.len()
    }
    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }
    pub fn weight(&self, i: usize) -> &[f64] {
        &self.weights[i * self.dim..(i + 1) * self.dim]
    }
    pub fn weight_mut(&mut self, i: usize) -> &mut [f64] {
        &mut self.weights[i * self.dim..(i + 1) * self.dim]
    }
    pub fn label(&self, i: usize) -> LabelBox {
        self.labels[i]
    }
    pub fn label_mut(&mut self, i: usize) -> &mut LabelBox {
        &mut self.labels[i]
    }
    pub fn habituation(&self, i: usize) -> f64 {
        self.habituation[i]
    }
    pub fn habituation_mut(&mut self, i: usize) -> &mut f64 {
        &mut self.habituation[i]
    }
    pub fn links(&self, i: usize) -> &[Link] {
        &self.links[i]
    }

    /// Appends a node without edges; returns its index.
    pub fn add_node(&mut self, weight: &[f64], label: LabelBox, habituation: f64) -> usize {
        debug_assert_eq!(weight.len(), self.dim);
        self.weights.extend_from_slice(weight);
        self.labels.push(label);
        self.habituation.push(habituation);
        self.links.push(Vec::new());
        self.labels.len() - 1
    }

    pub fn edge_age(&self, a: usize, b: usize) -> Option<u32> {
        self.links[a].iter().find(|l| l.node as usize == b).map(|l| l.age)
    }

    /// Creates the edge a–b or resets its age to 0. When a node then has more
    /// than `max_neighbours`, its oldest other edge goes; the nodes that lost
    /// an edge that way are pushed to `dropped`.
    pub fn connect(&mut self, a: usize, b: usize, max_neighbours: usize, dropped: &mut Vec<usize>) {
        if a == b {
            return;
        }
        for (x, y) in [(a, b), (b, a)] {
            match self.links[x].iter_mut().find(|l| l.node as usize == y) {
                Some(l) => l.age = 0,
                None => self.links[x].push(Link { node: y as u32, age: 0 }),
            }
        }
        for (x, keep) in [(a, b), (b, a)] {
            while self.links[x].len() > max_neighbours {
                let oldest = self.links[x]
                    .iter()
                    .filter(|l| l.node as usize != keep)
                    .max_by_key(|l| (l.age, std::cmp::Reverse(l.node)))
                    .map(|l| l.node as usize);
                let Some(o) = oldest else { break };
                self.disconnect(x, o);
                dropped.push(o);
            }
        }
    }

    /// Sets the age of an existing edge a–b (both directions).
    pub fn set_edge_age(&mut self, a: usize, b: usize, age: u32) {
        for (x, y) in [(a, b), (b, a)] {
            if let Some(l) = self.links[x].iter_mut().find(|l| l.node as usize == y) {
                l.age = age;
            }
        }
    }

    pub fn disconnect(&mut self, a: usize, b: usize) {
        self.links[a].retain(|l| l.node as usize != b);
        self.links[b].retain(|l| l.node as usize != a);
    }

    /// Adds 1 to the age of every edge of `a`.
    pub fn age_edges(&mut self, a: usize) {
        for k in 0..self.links[a].len() {
            let other = self.links[a][k].node as usize;
            self.links[a][k].age += 1;
            if let Some(l) = self.links[other].iter_mut().find(|l| l.node as usize == a) {
                l.age += 1;
            }
        }
    }

    /// Removes the edges of `a` older than `max_age`; returns the nodes at
    /// their other ends.
    pub fn prune_old_edges(&mut self, a: usize, max_age: u32, touched: &mut Vec<usize>) {
        let old: Vec<usize> = self.links[a].iter().filter(|l| l.age > max_age).map(|l| l.node as usize).collect();
        for o in old {
            self.disconnect(a, o);
            touched.push(o);
        }
    }

    /// Removes node `i` by moving the last node into its place.
    pub fn remove_node(&mut self, i: usize) {
        let last = self.len() - 1;
        for l in std::mem::take(&mut self.links[i]) {
            self.links[l.node as usize].retain(|x| x.node as usize != i);
        }
        if i != last {
            // Re-point the last node's neighbours to its new index.
            for k in 0..self.links[last].len() {
                let o = self.links[last][k].node as usize;
                if let Some(x) = self.links[o].iter_mut().find(|x| x.node as usize == last) {
                    x.node = i as u32;
                }
            }
        }
        self.links.swap_remove(i);
        self.labels.swap_remove(i);
        self.habituation.swap_remove(i);
        for d in 0..self.dim {
            self.weights[i * self.dim + d] = self.weights[last * self.dim + d];
        }
        self.weights.truncate(last * self.dim);
    }

    /// Removes every node in `candidates` that has no edge left.
    pub fn remove_isolated(&mut self, candidates: &mut Vec<usize>) -> usize {
        candidates.sort_unstable_by(|a, b| b.cmp(a));
        candidates.dedup();
        let mut removed = 0;
        // Descending: a node moved into a freed slot was already looked at.
        for &c in candidates.iter() {
            if c < self.len() && self.links[c].is_empty() && self.len() > 2 {
                self.remove_node(c);
                removed += 1;
            }
        }
        candidates.clear();
        removed
    }

    pub fn edge_count(&self) -> usize {
        self.links.iter().map(Vec::len).sum::<usize>() / 2
    }

    /// All edges `(i, j, age)` with `i < j`, sorted.
    pub fn edges(&self) -> Vec<(usize, usize, u32)> {
        let mut e: Vec<(usize, usize, u32)> = (0..self.len())
            .flat_map(|i| self.links[i].iter().filter(move |l| (l.node as usize) > i).map(move |l| (i, l.node as usize, l.age)))
            .collect();
        e.sort_unstable();
        e
    }

    #[inline]
    fn dist2(&self, i: usize, o: &[f64]) -> f64 {
        self.weight(i).iter().zip(o).map(|(w, x)| (w - x) * (w - x)).sum()
    }

    /// The best and second-best matching units with their squared
    /// distances; ties go to the lower index.
    pub fn nearest_two(&self, o: &[f64]) -> Option<((usize, f64), (usize, f64))> {
        if self.len() < 2 {
            return None;
        }
        let (mut b, mut s) = ((usize::MAX, f64::INFINITY), (usize::MAX, f64::INFINITY));
        for (i, w) in self.weights.chunks_exact(self.dim).enumerate() {
            let d: f64 = w.iter().zip(o).map(|(w, x)| (w - x) * (w - x)).sum();
            if d < b.1 {
                s = b;
                b = (i, d);
            } else if d < s.1 {
                s = (i, d);
            }
        }
        Some((b, s))
    }

    /// The `k` nodes nearest to `o`, nearest first, with their distances.
    pub fn ranked(&self, o: &[f64], k: usize) -> Vec<(usize, f64)> {
        let mut all: Vec<(usize, f64)> = (0..self.len()).map(|i| (i, self.dist2(i, o))).collect();
        let k = k.min(all.len());
        if k == 0 {
            return Vec::new();
        }
        let by = |a: &(usize, f64), b: &(usize, f64)| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0));
        all.select_nth_unstable_by(k - 1, by);
        all.truncate(k);
        all.sort_by(by);
        all.into_iter().map(|(i, d)| (i, d.sqrt())).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn net(n: usize) -> Network {
        let mut g = Network::new(2);
        for i in 0..n {
            g.add_node(&[i as f64, 0.0], [0.0; 4], 1.0);
        }
        g
    }

    #[test]
    fn connect_caps_neighbours_by_dropping_the_oldest() {
        let mut g = net(5);
        let mut dropped = Vec::new();
        g.connect(0, 1, 2, &mut dropped);
        g.age_edges(0);
        g.connect(0, 2, 2, &mut dropped);
        g.connect(0, 3, 2, &mut dropped);
        assert_eq!(dropped, vec![1]);
        assert_eq!(g.edges(), vec![(0, 2, 0), (0, 3, 0)]);
    }

    #[test]
    fn remove_node_repoints_the_moved_node() {
        let mut g = net(4);
        let mut d = Vec::new();
        g.connect(0, 3, 6, &mut d);
        g.connect(1, 3, 6, &mut d);
        g.remove_node(1);
        assert_eq!(g.len(), 3);
        assert_eq!(g.weight(1), &[3.0, 0.0]);
        assert_eq!(g.edges(), vec![(0, 1, 0)]);
    }

    #[test]
    fn nearest_and_ranked() {
        let g = net(6);
        let ((b, db), (s, _)) = g.nearest_two(&[2.2, 0.0]).unwrap();
        assert_eq!((b, s), (2, 3));
        assert!((db - 0.04).abs() < 1e-12);
        let r: Vec<usize> = g.ranked(&[2.2, 0.0], 3).into_iter().map(|x| x.0).collect();
        assert_eq!(r, vec![2, 3, 1]);
    }
}
