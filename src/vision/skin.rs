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

use super::color::luma;
use super::mask::BitMask;
#[cfg(target_arch = "x86_64")]
use super::simd::deinterleave_avx2;
use super::simd::{deinterleave_scalar, Planes, BLOCK};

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

/// Per-channel gains applied to a frame's RGB before its chroma is computed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChromaGains {
    pub rgb: [f32; 3],
}

impl Default for ChromaGains {
    fn default() -> Self {
        Self { rgb: [1.0; 3] }
    }
}

/// Share of the brightest pixels taken as the white patch.
const WHITE_PATCH_SHARE: f64 = 0.05;
/// Gains are kept inside this range: stronger casts are only partly undone.
pub const GAIN_RANGE: (f32, f32) = (0.7, 1.4);

/// White-patch gains of a frame: the gains that make the mean colour of its
/// brightest 5 % grey (sampled every 4th pixel of every 8th row). Unlike a chroma
/// offset this undoes a multiplicative cast at every brightness.
pub fn white_patch_gains(img: &RgbImage) -> ChromaGains {
    // One pass: per luma level, the pixel count and RGB sums.
    let mut count = [0u32; 256];
    let mut sums = [[0u64; 3]; 256];
    let (w, raw) = (img.width() as usize, img.as_raw());
    for row in raw.chunks_exact((w * 3).max(1)).step_by(8) {
        for p in row.chunks_exact(3).step_by(4) {
            let l = luma(p[0], p[1], p[2]).clamp(0, 255) as usize;
            count[l] += 1;
            sums[l][0] += p[0] as u64;
            sums[l][1] += p[1] as u64;
            sums[l][2] += p[2] as u64;
        }
    }
    let total: u32 = count.iter().sum();
    let want = ((total as f64 * WHITE_PATCH_SHARE).ceil() as u32).max(1);
    let (mut seen, mut sum) = (0u32, [0u64; 3]);
    for l in (0..256).rev() {
        if seen >= want {
            break;
        }
        seen += count[l];
        (0..3).for_each(|c| sum[c] += sums[l][c]);
    }
    let grey = (sum[0] + sum[1] + sum[2]) as f64 / 3.0;
    if total == 0 || grey <= 0.0 {
        return ChromaGains::default();
    }
    ChromaGains { rgb: sum.map(|c| if c > 0 { (grey / c as f64) as f32 } else { 1.0 }.clamp(GAIN_RANGE.0, GAIN_RANGE.1)) }
}

/// (Cb, Cr) as a fixed-point linear map of RGB with gains folded in, so a
/// corrected lookup costs what an uncorrected one does. With unit gains it
/// is BT.601 as OpenCV (within one level of OpenCV's two-step rounding).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChromaTransform {
    cb: [i32; 3],
    cr: [i32; 3],
}

const CT_SHIFT: i32 = 16;
const CT_OFFSET: i32 = (128 << CT_SHIFT) + (1 << (CT_SHIFT - 1));

impl ChromaTransform {
    pub fn new(gains: ChromaGains) -> Self {
        // Cb = 128 + 0.564 (B − Y), Cr = 128 + 0.713 (R − Y), Y = 0.299 R + 0.587 G + 0.114 B.
        let y = [0.299, 0.587, 0.114];
        let cb = [-0.564 * y[0], -0.564 * y[1], 0.564 * (1.0 - y[2])];
        let cr = [0.713 * (1.0 - y[0]), -0.713 * y[1], -0.713 * y[2]];
        let fix = |c: [f64; 3]| std::array::from_fn(|i| (c[i] * gains.rgb[i] as f64 * (1 << CT_SHIFT) as f64).round() as i32);
        Self { cb: fix(cb), cr: fix(cr) }
    }

    /// The lookup index `cr · 256 + cb` of one pixel.
    #[inline(always)]
    pub fn index(&self, r: u8, g: u8, b: u8) -> usize {
        let (r, g, b) = (r as i32, g as i32, b as i32);
        let cb = (self.cb[0] * r + self.cb[1] * g + self.cb[2] * b + CT_OFFSET) >> CT_SHIFT;
        let cr = (self.cr[0] * r + self.cr[1] * g + self.cr[2] * b + CT_OFFSET) >> CT_SHIFT;
        ((cr.clamp(0, 255) as usize) << 8) | cb.clamp(0, 255) as usize
    }

    pub fn chroma(&self, r: u8, g: u8, b: u8) -> (u8, u8) {
        let i = self.index(r, g, b);
        ((i & 255) as u8, (i >> 8) as u8)
    }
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

    /// The colour correction this model applies to `img`.
    pub fn gains_for(&self, img: &RgbImage) -> ChromaGains {
        match self.normalization {
            ChromaNormalization::None => ChromaGains::default(),
            ChromaNormalization::WhitePatch => white_patch_gains(img),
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
}

/// Classifies every pixel of `img`, its chroma computed with `gains`.
pub fn classify_skin(img: &RgbImage, table: &SkinTable, gains: ChromaGains) -> BitMask {
    let mut mask = BitMask::new(img.width(), img.height());
    classify_skin_mut(img, table, gains, &mut mask);
    mask
}

/// [`classify_skin`] into an existing mask of the same size (no allocation).
pub fn classify_skin_mut(img: &RgbImage, table: &SkinTable, gains: ChromaGains, mask: &mut BitMask) {
    let transform = ChromaTransform::new(gains);
    let width = img.width() as usize;
    let words_per_row = mask.words_per_row();
    if width == 0 || img.height() == 0 {
        return;
    }
    mask.words_mut()
        .par_chunks_exact_mut(words_per_row)
        .zip(img.as_raw().par_chunks_exact(width * 3))
        .with_min_len(32)
        .for_each(|(row_bits, px)| classify_row(px, &table.bits, &transform, row_bits));
}

/// [`classify_skin`] inside `[x1, y1, x2, y2)` only (whole 64-pixel blocks
/// that overlap it); the rest of the mask stays empty. Recordings track the
/// hand in a window around its last box, so most of the frame is skipped.
pub fn classify_skin_region(img: &RgbImage, table: &SkinTable, gains: ChromaGains, region: [u32; 4]) -> BitMask {
    let mut mask = BitMask::new(img.width(), img.height());
    let [x1, y1, x2, y2] = region;
    let (x2, y2) = (x2.min(img.width()), y2.min(img.height()));
    if x1 >= x2 || y1 >= y2 {
        return mask;
    }
    let transform = ChromaTransform::new(gains);
    let (w, wpr) = (img.width() as usize, mask.words_per_row());
    let (b1, b2) = (x1 as usize / BLOCK, (x2 as usize).div_ceil(BLOCK));
    let rows = y1 as usize..y2 as usize;
    mask.words_mut()
        .par_chunks_exact_mut(wpr)
        .zip(img.as_raw().par_chunks_exact(w * 3))
        .skip(rows.start)
        .take(rows.len())
        .with_min_len(16)
        .for_each(|(row_bits, px)| {
            let bytes = &px[b1 * BLOCK * 3..(b2 * BLOCK * 3).min(px.len())];
            classify_row(bytes, &table.bits, &transform, &mut row_bits[b1..b2]);
        });
    mask
}

/// One row: pixels in blocks of 64, first the lookup indices (straight-line
/// integer arithmetic on planes, which the compiler vectorises), then the
/// table reads.
#[inline(always)]
fn classify_row_body(
    px: &[u8],
    bits: &[u8; BINS * BINS],
    t: &ChromaTransform,
    out: &mut [u64],
    split: impl Fn(&[u8], &mut Planes) -> usize,
) {
    let mut idx = [0u16; BLOCK];
    let mut planes = Planes::default();
    for (wi, chunk) in px.chunks(BLOCK * 3).enumerate() {
        let n = split(chunk, &mut planes);
        #[expect(clippy::needless_range_loop, reason = "lane-indexed planes keep the loop vectorisable")]
        for k in 0..BLOCK {
            idx[k] = t.index(planes.r[k], planes.g[k], planes.b[k]) as u16;
        }
        let mut word = 0u64;
        for (k, &i) in idx[..n].iter().enumerate() {
            word |= (bits[i as usize] as u64) << k;
        }
        out[wi] = word;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn classify_row_avx2(px: &[u8], bits: &[u8; BINS * BINS], t: &ChromaTransform, out: &mut [u64]) {
    classify_row_body(px, bits, t, out, |c, p| deinterleave_avx2(c, p))
}

fn classify_row(px: &[u8], bits: &[u8], t: &ChromaTransform, out: &mut [u64]) {
    let bits: &[u8; BINS * BINS] = bits.try_into().unwrap_or_else(|_| unreachable!("tables are 256×256"));
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { classify_row_avx2(px, bits, t, out) };
    }
    classify_row_body(px, bits, t, out, deinterleave_scalar)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::color::chroma;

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
        let mask = classify_skin(&img, &table, ChromaGains::default());
        assert_eq!(mask.count_ones(), 1);
        assert!(mask.get(65, 1));
    }

    #[test]
    fn region_classification_matches_full_inside_and_is_empty_outside() {
        let m = toy_model();
        let table = m.table(5.0);
        let img = RgbImage::from_fn(200, 50, |x, y| if (x + y) % 3 == 0 { image::Rgb(SKIN_RGB) } else { image::Rgb([40, 90, 200]) });
        let full = classify_skin(&img, &table, ChromaGains::default());
        let part = classify_skin_region(&img, &table, ChromaGains::default(), [70, 10, 130, 40]);
        for y in 0..50 {
            for x in 0..200 {
                let inside_blocks = (64..192).contains(&x) && (10..40).contains(&y);
                assert_eq!(part.get(x, y), inside_blocks && full.get(x, y), "({x}, {y})");
            }
        }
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
        let img = RgbImage::from_fn(40, 40, |_, y| if y < 20 { image::Rgb([250, 240, 200]) } else { image::Rgb([40, 40, 60]) });
        let gains = white_patch_gains(&img);
        let t = ChromaTransform::new(gains);
        assert_eq!(t.chroma(250, 240, 200), (128, 128));
        // The same cast on a darker grey is undone as well.
        assert_eq!(t.chroma(125, 120, 100), (128, 128));
        assert_eq!(white_patch_gains(&RgbImage::from_pixel(8, 8, image::Rgb([200, 200, 200]))), ChromaGains::default());
    }

    #[test]
    fn unit_transform_is_opencv_within_one_level() {
        let t = ChromaTransform::new(ChromaGains::default());
        for (r, g, b) in [(255u8, 0u8, 0u8), (0, 0, 255), (200, 140, 110), (17, 99, 230), (128, 128, 128)] {
            let (cb, cr) = t.chroma(r, g, b);
            let (ocb, ocr) = chroma(r, g, b);
            assert!((cb as i32 - ocb as i32).abs() <= 1 && (cr as i32 - ocr as i32).abs() <= 1, "{r},{g},{b}");
        }
    }
}
