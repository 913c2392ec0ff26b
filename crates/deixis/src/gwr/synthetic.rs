//! The fixed benchmark set: samples from Gaussian clusters in [0, 1]^d, each
//! cluster with its own label box.

use super::train::TrainData;
use crate::rng::Rng;

/// `n` samples from `clusters` Gaussian clusters (σ per dimension) in
/// [0, 1]^dim, in seeded random order.
pub fn gaussian_clusters(n: usize, clusters: usize, dim: usize, sigma: f64, seed: u64) -> TrainData {
    let mut rng = Rng::new(seed);
    let centres: Vec<Vec<f64>> = (0..clusters.max(1)).map(|_| (0..dim).map(|_| rng.range(0.1, 0.9)).collect()).collect();
    let boxes: Vec<[f64; 4]> = (0..clusters.max(1))
        .map(|_| {
            let (x, y) = (rng.range(0.0, 0.8), rng.range(0.0, 0.8));
            [x, y, x + 0.12, y + 0.1]
        })
        .collect();
    let mut data = TrainData { dim, ..Default::default() };
    for _ in 0..n {
        let c = rng.below(centres.len());
        data.xs.extend(centres[c].iter().map(|m| m + sigma * rng.normal()));
        data.labels.push(boxes[c]);
    }
    data
}

/// The benchmark of `deixis bench gwr`: 5000 samples, 40 clusters, σ 0.03.
pub fn bench_set() -> TrainData {
    gaussian_clusters(5000, 40, 5, 0.03, 2020)
}
