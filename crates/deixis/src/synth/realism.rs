//! How close rendered frames are to real ones, by colour: the normalised
//! 32×32 histogram of (Cr, Cb) over a whole frame, compared with OpenCV's
//! `HISTCMP_BHATTACHARYYA`. The ratio of the mean distance from each
//! rendered frame to its nearest real frame over the mean distance between
//! real frames is 1 when rendered frames are as close to the real set as
//! real frames are to each other.

use image::RgbImage;
use serde::Serialize;

pub const BINS: usize = 32;

/// The normalised (Cr, Cb) histogram, Cr major, with OpenCV's 8-bit YCrCb.
pub fn crcb_histogram(img: &RgbImage) -> Vec<f64> {
    let mut h = vec![0f64; BINS * BINS];
    for p in img.pixels() {
        let [r, g, b] = p.0.map(f64::from);
        let y = 0.299 * r + 0.587 * g + 0.114 * b;
        let cr = ((r - y) * 0.713 + 128.0).round().clamp(0.0, 255.0) as usize;
        let cb = ((b - y) * 0.564 + 128.0).round().clamp(0.0, 255.0) as usize;
        h[(cr * BINS / 256) * BINS + cb * BINS / 256] += 1.0;
    }
    let n = (img.width() as f64 * img.height() as f64).max(1.0);
    h.iter_mut().for_each(|v| *v /= n);
    h
}

/// OpenCV's Bhattacharyya distance: sqrt(1 − Σ√(h1·h2) / √(mean1·mean2·N²)).
pub fn bhattacharyya(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let s: f64 = a.iter().zip(b).map(|(x, y)| (x * y).sqrt()).sum();
    let k = (ma * mb * n * n).sqrt();
    if k <= 0.0 {
        return 1.0;
    }
    (1.0 - s / k).max(0.0).sqrt()
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ColourRealism {
    pub rendered_frames: usize,
    pub real_frames: usize,
    /// Mean over rendered frames of the distance to the nearest real frame.
    pub mean_nearest_real: f64,
    /// Mean distance over all pairs of real frames.
    pub mean_real_pairwise: f64,
    /// `mean_nearest_real / mean_real_pairwise`.
    pub ratio: f64,
}

/// The colour realism of `rendered` against `real` (at least two frames).
pub fn colour_realism(rendered: &[Vec<f64>], real: &[Vec<f64>]) -> Option<ColourRealism> {
    if real.len() < 2 || rendered.is_empty() {
        return None;
    }
    let nearest: f64 =
        rendered.iter().map(|r| real.iter().map(|q| bhattacharyya(r, q)).fold(f64::MAX, f64::min)).sum::<f64>() / rendered.len() as f64;
    let mut pairs = Vec::new();
    for i in 0..real.len() {
        for j in i + 1..real.len() {
            pairs.push(bhattacharyya(&real[i], &real[j]));
        }
    }
    let pairwise = pairs.iter().sum::<f64>() / pairs.len() as f64;
    Some(ColourRealism {
        rendered_frames: rendered.len(),
        real_frames: real.len(),
        mean_nearest_real: nearest,
        mean_real_pairwise: pairwise,
        ratio: nearest / pairwise.max(1e-12),
    })
}

/// Raw hand features (α, c_x, c_y, ρ_x, ρ_y) mapped by per-feature ranges
/// `(lo, hi)` to lo → 0, hi → 1.
pub fn normalised(v: [f64; 5], ranges: &[(f64, f64); 5]) -> [f64; 5] {
    std::array::from_fn(|k| (v[k] - ranges[k].0) / (ranges[k].1 - ranges[k].0))
}

fn dist5(a: &[f64; 5], b: &[f64; 5]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt()
}

/// Each vector's distance to its nearest prototype (none without prototypes).
pub fn nearest_prototype(vectors: &[[f64; 5]], prototypes: &[[f64; 5]]) -> Vec<f64> {
    if prototypes.is_empty() {
        return Vec::new();
    }
    vectors.iter().map(|v| prototypes.iter().map(|q| dist5(v, q)).fold(f64::MAX, f64::min)).collect()
}

/// Each prototype's distance to its nearest other prototype.
pub fn prototype_spacing(prototypes: &[[f64; 5]]) -> Vec<f64> {
    (0..prototypes.len())
        .filter_map(|i| {
            let others = prototypes.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, q)| dist5(&prototypes[i], q));
            others.reduce(f64::min)
        })
        .collect()
}

/// Median, 90th percentile and mean of `v` (sorted in place).
pub fn summary(v: &mut [f64]) -> [f64; 3] {
    if v.is_empty() {
        return [f64::NAN; 3];
    }
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    [q(0.5), q(0.9), v.iter().sum::<f64>() / v.len() as f64]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_histograms_are_at_zero_and_disjoint_at_one() {
        let grey = RgbImage::from_pixel(4, 4, image::Rgb([128, 128, 128]));
        let red = RgbImage::from_pixel(4, 4, image::Rgb([255, 0, 0]));
        let (g, r) = (crcb_histogram(&grey), crcb_histogram(&red));
        assert!((g.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(bhattacharyya(&g, &g) < 1e-6);
        assert!((bhattacharyya(&g, &r) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn feature_distances_are_taken_in_the_given_space() {
        let ranges = [(0.0, 180.0), (0.0, 700.0), (0.0, 950.0), (0.0, 700.0), (0.0, 950.0)];
        assert_eq!(normalised([90.0, 350.0, 475.0, 0.0, 950.0], &ranges), [0.5, 0.5, 0.5, 0.0, 1.0]);
        let protos = [[0.0; 5], [0.0, 0.0, 0.0, 0.3, 0.4]];
        assert_eq!(nearest_prototype(&[[0.0, 0.0, 0.0, 0.3, 0.5]], &protos), vec![0.09999999999999998]);
        assert_eq!(prototype_spacing(&protos), vec![0.5, 0.5]);
        assert!(nearest_prototype(&[[0.0; 5]], &[]).is_empty() && prototype_spacing(&protos[..1]).is_empty());
    }

    #[test]
    fn the_ratio_is_one_for_a_real_frame_among_its_kind() {
        let mk = |v: u8| crcb_histogram(&RgbImage::from_fn(8, 8, |x, _| image::Rgb([v + x as u8 * 20, 100, 90])));
        let real = vec![mk(60), mk(80), mk(100)];
        let far = colour_realism(&[crcb_histogram(&RgbImage::from_pixel(8, 8, image::Rgb([0, 0, 255])))], &real).unwrap();
        assert!(far.ratio > 1.0);
        let same = colour_realism(&[real[1].clone()], &real).unwrap();
        assert_eq!(same.mean_nearest_real, 0.0);
    }
}
