//! Skin segmentation by the Cb/Cr likelihood ratio (paper Section 4.1).
//!
//! Two 256×256 histograms over (Cb, Cr) count skin and non-skin training
//! pixels; a pixel is skin where P(CbCr|skin) / P(CbCr|¬skin) ≥ Θ.
//!
//! Choices beyond the paper, all in the model file so results can be audited:
//! - **Smoothing.** Both histograms are blurred with a Gaussian of
//!   `smoothing_sigma_bins` so that chroma values near trained ones count as
//!   seen: 12 training frames cannot cover a person's skin under other light.
//! - **Zero counts.** The non-skin histogram gets a pseudo-count of
//!   [`NON_SKIN_PSEUDO_COUNT`] per bin; the skin histogram none. An unseen
//!   colour therefore has ratio 0 (not skin) and no ratio is NaN or infinite.
//! - **White-patch chroma normalisation.** Before lookup, each frame's chroma
//!   is shifted so that its brightest pixels (the white curtain of the scene)
//!   become neutral grey. This undoes colour casts such as the yellow cast the
//!   paper blames for its a4 failures; training applies the same shift.

use image::RgbImage;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::color::{chroma, luma};
use super::mask::BitMask;

pub const BINS: usize = 256;
/// Pseudo-count added to every non-skin bin (see the module docs).
pub const NON_SKIN_PSEUDO_COUNT: f64 = 1.0;

/// Counts per (Cb, Cr) bin, stored at `cr · 256 + cb`.
#[derive(Clone, Debug, PartialEq)]
pub struct ChromaHistogram {
    pub counts: Vec<f64>,
}

impl Default for ChromaHistogram {
    fn default() -> Self {
        Self { counts: vec![0.0; BINS * BINS] }
    }
}

impl ChromaHistogram {
    #[inline]
    pub fn add(&mut self, cb: u8, cr: u8) {
        self.counts[cr as usize * BINS + cb as usize] += 1.0;
    }
    pub fn get(&self, cb: u8, cr: u8) -> f64 {
        self.counts[cr as usize * BINS + cb as usize]
    }
    pub fn total(&self) -> f64 {
        self.counts.iter().sum()
    }
    pub fn merge(&mut self, o: &ChromaHistogram) {
        self.counts.iter_mut().zip(&o.counts).for_each(|(a, b)| *a += b);
    }

    /// Separable Gaussian blur with σ in bins; σ ≤ 0 returns a copy.
    pub fn smoothed(&self, sigma_bins: f64) -> ChromaHistogram {
        if sigma_bins <= 0.0 {
            return self.clone();
        }
        let radius = (3.0 * sigma_bins).ceil() as i64;
        let kernel: Vec<f64> = (-radius..=radius).map(|i| (-(i * i) as f64 / (2.0 * sigma_bins * sigma_bins)).exp()).collect();
        let norm: f64 = kernel.iter().sum();
        let kernel: Vec<f64> = kernel.iter().map(|k| k / norm).collect();
        let blur = |src: &[f64], stride_a: usize, stride_b: usize| {
            let mut dst = vec![0.0; BINS * BINS];
            for a in 0..BINS {
                for b in 0..BINS {
                    let mut acc = 0.0;
                    for (k, w) in kernel.iter().enumerate() {
                        let j = b as i64 + k as i64 - radius;
                        if (0..BINS as i64).contains(&j) {
                            acc += w * src[a * stride_a + j as usize * stride_b];
                        }
                    }
                    dst[a * stride_a + b * stride_b] = acc;
                }
            }
            dst
        };
        let along_cb = blur(&self.counts, BINS, 1);
        ChromaHistogram { counts: blur(&along_cb, 1, BINS) }
    }
}

/// How a frame's chroma is normalised before lookup.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ChromaNormalization {
    /// Raw Cb/Cr, as the paper.
    None,
    /// Shift chroma so the brightest pixels become neutral (see module docs).
    #[default]
    WhitePatch,
}

/// A chroma offset added to a frame's (Cb, Cr) before lookup.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ChromaShift {
    pub cb: i32,
    pub cr: i32,
}

/// Share of the brightest pixels taken as the white patch.
const WHITE_PATCH_SHARE: f64 = 0.05;
/// Largest correction applied, in chroma units: larger casts are not undone.
pub const MAX_CHROMA_SHIFT: i32 = 24;

/// The white-patch shift of a frame: minus the mean chroma offset from 128 of
/// its brightest 5 % (sampled every 4th pixel and row).
pub fn white_patch_shift(img: &RgbImage) -> ChromaShift {
    let mut luma_hist = [0u32; 256];
    let sample = |f: &mut dyn FnMut(u8, u8, u8)| {
        for y in (0..img.height()).step_by(4) {
            for x in (0..img.width()).step_by(4) {
                let p = img.get_pixel(x, y).0;
                f(p[0], p[1], p[2]);
            }
        }
    };
    sample(&mut |r, g, b| luma_hist[luma(r, g, b).clamp(0, 255) as usize] += 1);
    let total: u32 = luma_hist.iter().sum();
    if total == 0 {
        return ChromaShift::default();
    }
    let want = ((total as f64 * WHITE_PATCH_SHARE).ceil() as u32).max(1);
    let (mut seen, mut cut) = (0u32, 255i32);
    while cut > 0 && seen + luma_hist[cut as usize] < want {
        seen += luma_hist[cut as usize];
        cut -= 1;
    }
    let (mut sum_cb, mut sum_cr, mut n) = (0i64, 0i64, 0i64);
    sample(&mut |r, g, b| {
        if luma(r, g, b) >= cut {
            let (cb, cr) = chroma(r, g, b);
            sum_cb += cb as i64 - 128;
            sum_cr += cr as i64 - 128;
            n += 1;
        }
    });
    let mean = |s: i64| -((s as f64 / n.max(1) as f64).round() as i32).clamp(-MAX_CHROMA_SHIFT, MAX_CHROMA_SHIFT);
    ChromaShift { cb: mean(sum_cb), cr: mean(sum_cr) }
}

/// A trained skin model: the two histograms and how to read them.
#[derive(Clone, Debug, PartialEq)]
pub struct SkinModel {
    pub skin: ChromaHistogram,
    pub non_skin: ChromaHistogram,
    pub normalization: ChromaNormalization,
    pub smoothing_sigma_bins: f64,
    /// The likelihood ratio per bin, derived from the fields above.
    ratio: Vec<f32>,
}

impl SkinModel {
    pub fn new(skin: ChromaHistogram, non_skin: ChromaHistogram, normalization: ChromaNormalization, smoothing_sigma_bins: f64) -> Self {
        let ratio = likelihood_ratio(&skin, &non_skin, smoothing_sigma_bins);
        Self { skin, non_skin, normalization, smoothing_sigma_bins, ratio }
    }

    /// P(CbCr|skin) / P(CbCr|¬skin) at normalised chroma; always finite.
    pub fn ratio(&self, cb: u8, cr: u8) -> f32 {
        self.ratio[cr as usize * BINS + cb as usize]
    }

    /// The decision table for threshold Θ (65 536 comparisons, ~20 µs).
    pub fn table(&self, theta: f64) -> SkinTable {
        let theta = theta as f32;
        SkinTable { bits: self.ratio.iter().map(|&r| (r >= theta) as u8).collect() }
    }

    /// The chroma shift this model applies to `img`.
    pub fn shift_for(&self, img: &RgbImage) -> ChromaShift {
        match self.normalization {
            ChromaNormalization::None => ChromaShift::default(),
            ChromaNormalization::WhitePatch => white_patch_shift(img),
        }
    }
}

fn likelihood_ratio(skin: &ChromaHistogram, non_skin: &ChromaHistogram, sigma: f64) -> Vec<f32> {
    let (s, n) = (skin.smoothed(sigma), non_skin.smoothed(sigma));
    let ts = s.total().max(1.0);
    let tn = n.total() + NON_SKIN_PSEUDO_COUNT * (BINS * BINS) as f64;
    s.counts.iter().zip(&n.counts).map(|(&sc, &nc)| ((sc / ts) / ((nc + NON_SKIN_PSEUDO_COUNT) / tn)) as f32).collect()
}

/// Skin decision per (Cb, Cr) bin: 1 where the ratio ≥ Θ.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SkinTable {
    bits: Vec<u8>,
}

impl SkinTable {
    pub fn is_skin(&self, cb: u8, cr: u8) -> bool {
        self.bits[cr as usize * BINS + cb as usize] == 1
    }

    /// The table read at shifted chroma, so a frame's lookups need no
    /// per-pixel arithmetic for the shift.
    pub fn shifted(&self, shift: ChromaShift) -> SkinTable {
        if shift == ChromaShift::default() {
            return self.clone();
        }
        let mut bits = vec![0u8; BINS * BINS];
        for cr in 0..BINS as i32 {
            let scr = (cr + shift.cr).clamp(0, 255) as usize;
            for cb in 0..BINS as i32 {
                let scb = (cb + shift.cb).clamp(0, 255) as usize;
                bits[cr as usize * BINS + cb as usize] = self.bits[scr * BINS + scb];
            }
        }
        SkinTable { bits }
    }
}

/// Classifies every pixel of `img` with a table already shifted for it.
pub fn classify_skin(img: &RgbImage, table: &SkinTable) -> BitMask {
    let mut mask = BitMask::new(img.width(), img.height());
    classify_skin_mut(img, table, &mut mask);
    mask
}

/// [`classify_skin`] into an existing mask of the same size (no allocation).
pub fn classify_skin_mut(img: &RgbImage, table: &SkinTable, mask: &mut BitMask) {
    let width = img.width() as usize;
    let words_per_row = mask.words_per_row();
    if width == 0 || img.height() == 0 {
        return;
    }
    mask.words_mut()
        .par_chunks_exact_mut(words_per_row)
        .zip(img.as_raw().par_chunks_exact(width * 3))
        .with_min_len(32)
        .for_each(|(row_bits, px)| classify_row(px, &table.bits, row_bits));
}

#[inline]
fn classify_row(px: &[u8], bits: &[u8], out: &mut [u64]) {
    for (wi, chunk) in px.chunks(64 * 3).enumerate() {
        let mut word = 0u64;
        for (k, p) in chunk.chunks_exact(3).enumerate() {
            let (cb, cr) = chroma(p[0], p[1], p[2]);
            word |= (bits[((cr as usize) << 8) | cb as usize] as u64) << k;
        }
        out[wi] = word;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SKIN_RGB: [u8; 3] = [200, 140, 110];

    fn toy_model() -> SkinModel {
        let (mut s, mut n) = (ChromaHistogram::default(), ChromaHistogram::default());
        let (cb, cr) = chroma(SKIN_RGB[0], SKIN_RGB[1], SKIN_RGB[2]);
        for _ in 0..100 {
            s.add(cb, cr);
            n.add(128, 128);
        }
        n.add(cb, cr);
        SkinModel::new(s, n, ChromaNormalization::None, 0.0)
    }

    #[test]
    fn ratio_is_finite_everywhere_and_zero_where_unseen() {
        let m = toy_model();
        assert!(m.ratio.iter().all(|r| r.is_finite()));
        assert_eq!(m.ratio(0, 0), 0.0);
        let (cb, cr) = chroma(SKIN_RGB[0], SKIN_RGB[1], SKIN_RGB[2]);
        assert!(m.ratio(cb, cr) > 5.0);
        assert!(m.ratio(128, 128) < 1.0);
    }

    #[test]
    fn classify_marks_trained_skin_colour() {
        let m = toy_model();
        let table = m.table(5.0);
        let skin_rgb = SKIN_RGB;
        let mut img = RgbImage::from_pixel(70, 2, image::Rgb([128, 128, 128]));
        img.put_pixel(65, 1, image::Rgb(skin_rgb));
        let mask = classify_skin(&img, &table);
        assert_eq!(mask.count_ones(), 1);
        assert!(mask.get(65, 1));
    }

    #[test]
    fn smoothing_preserves_mass_inside() {
        let mut h = ChromaHistogram::default();
        h.add(128, 128);
        let s = h.smoothed(2.0);
        assert!((s.total() - 1.0).abs() < 1e-9);
        assert!(s.get(129, 128) > 0.0);
    }

    #[test]
    fn white_patch_undoes_a_cast() {
        // A white top half under a yellow cast (blue reduced), dark bottom half.
        let img = RgbImage::from_fn(40, 40, |_, y| if y < 20 { image::Rgb([250, 245, 200]) } else { image::Rgb([40, 40, 60]) });
        let shift = white_patch_shift(&img);
        let (cb, cr) = chroma(250, 245, 200);
        assert_eq!((cb as i32 + shift.cb, cr as i32 + shift.cr), (128, 128));
        assert_eq!(white_patch_shift(&RgbImage::from_pixel(8, 8, image::Rgb([200, 200, 200]))), ChromaShift::default());
    }
}

/// Robust (trimmed) mean and covariance of (Cb, Cr) over the 391 706 skin
/// pixels the authors annotated (`skin_pixels.npy`), fitted once offline.
pub const SKIN_CHROMA_MEAN: [f64; 2] = [94.0, 162.8];
pub const SKIN_CHROMA_COV: [[f64; 2]; 2] = [[35.9, -11.2], [-11.2, 56.2]];

/// A model that needs no training data: skin is the Gaussian fitted to the
/// authors' skin pixels, non-skin is uniform, raw chroma. It is what deixis
/// uses when no `--skin` model is given; a model trained on your own frames
/// is better.
pub fn builtin_model() -> SkinModel {
    let [mcb, mcr] = SKIN_CHROMA_MEAN;
    let [[a, b], [_, d]] = SKIN_CHROMA_COV;
    let det = a * d - b * b;
    let (ia, ib, id) = (d / det, -b / det, a / det);
    let norm = 1.0 / (2.0 * std::f64::consts::PI * det.sqrt());
    let mut skin = ChromaHistogram::default();
    for cr in 0..BINS {
        for cb in 0..BINS {
            let (x, y) = (cb as f64 - mcb, cr as f64 - mcr);
            let q = ia * x * x + 2.0 * ib * x * y + id * y * y;
            skin.counts[cr * BINS + cb] = 1e6 * norm * (-q / 2.0).exp();
        }
    }
    let non_skin = ChromaHistogram { counts: vec![16.0; BINS * BINS] };
    SkinModel::new(skin, non_skin, ChromaNormalization::None, 0.0)
}
