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
use serde::{Deserialize, Serialize};

use super::color::luma;
use super::mask::BitMask;
#[cfg(target_arch = "x86_64")]
use super::simd::deinterleave_avx2;
use super::simd::{deinterleave_scalar, pack_flags_scalar, Planes, BLOCK};
pub(crate) use cb_rows::CbRows;
use cr_screen::CrScreen;

mod cb_rows;
mod cr_screen;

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

    /// The inclusive bin bounds `[cb1, cr1, cb2, cr2]` of the non-zero
    /// counts, `None` when every count is zero.
    pub fn support(&self) -> Option<[usize; 4]> {
        bin_bounds(|i| self.counts[i] != 0.0)
    }

    /// Separable Gaussian blur with σ in bins; σ ≤ 0 returns a copy. Only
    /// the bins within 3σ of the non-zero ones are touched (the rest stay 0).
    pub fn smoothed(&self, sigma_bins: f64) -> ChromaHistogram {
        self.smoothed_within(sigma_bins, None)
    }

    /// [`Self::smoothed`], computed only inside the inclusive bin bounds
    /// `[cb1, cr1, cb2, cr2]` when given (the rest stay 0): a frame's
    /// non-skin counts are needed only where its skin counts are.
    pub fn smoothed_within(&self, sigma_bins: f64, bounds: Option<[usize; 4]>) -> ChromaHistogram {
        if sigma_bins <= 0.0 {
            return self.clone();
        }
        let radius = (3.0 * sigma_bins).ceil() as i64;
        let Some([cb1, cr1, cb2, cr2]) = self.support() else {
            return self.clone();
        };
        let r = radius as usize;
        let (mut cb_span, mut cr_span) = (cb1.saturating_sub(r)..(cb2 + r + 1).min(BINS), cr1.saturating_sub(r)..(cr2 + r + 1).min(BINS));
        if let Some([a, b, c, d]) = bounds {
            cb_span = cb_span.start.max(a)..cb_span.end.min(c + 1);
            cr_span = cr_span.start.max(b)..cr_span.end.min(d + 1);
        }
        let kernel = gaussian_kernel(sigma_bins);
        // Blur along Cb (rows of the support, widened along Cb), then along Cr.
        let blur_at = |src: &[f64], cb: usize, cr: usize, along_cb: bool| {
            let mut acc = 0.0;
            for (k, w) in kernel.iter().enumerate() {
                let j = if along_cb { cb } else { cr } as i64 + k as i64 - radius;
                if (0..BINS as i64).contains(&j) {
                    let j = j as usize;
                    acc += w * if along_cb { src[cr * BINS + j] } else { src[j * BINS + cb] };
                }
            }
            acc
        };
        let mut along_cb = vec![0.0; BINS * BINS];
        let rows = cr1.max(cr_span.start.saturating_sub(r))..=cr2.min(cr_span.end + r);
        for cr in rows {
            for cb in cb_span.clone() {
                along_cb[cr * BINS + cb] = blur_at(&self.counts, cb, cr, true);
            }
        }
        let mut out = vec![0.0; BINS * BINS];
        for cr in cr_span {
            for cb in cb_span.clone() {
                out[cr * BINS + cb] = blur_at(&along_cb, cb, cr, false);
            }
        }
        ChromaHistogram { counts: out }
    }
}

/// The inclusive bounds `[cb1, cr1, cb2, cr2]` of the bins `cr · 256 + cb`
/// where `set(bin)`, `None` when there is none.
pub(crate) fn bin_bounds(set: impl Fn(usize) -> bool) -> Option<[usize; 4]> {
    (0..BINS * BINS).filter(|&i| set(i)).fold(None, |b, i| {
        let (cb, cr) = (i % BINS, i / BINS);
        Some(b.map_or([cb, cr, cb, cr], |[a, c, d, e]: [usize; 4]| [a.min(cb), c.min(cr), d.max(cb), e.max(cr)]))
    })
}

/// The normalised Gaussian of σ `sigma_bins` sampled out to ⌈3σ⌉ bins each
/// side (the identity `[1.0]` for σ ≤ 0).
pub(crate) fn gaussian_kernel(sigma_bins: f64) -> Vec<f64> {
    if sigma_bins <= 0.0 {
        return vec![1.0];
    }
    let radius = (3.0 * sigma_bins).ceil() as i64;
    let kernel: Vec<f64> = (-radius..=radius).map(|i| (-(i * i) as f64 / (2.0 * sigma_bins * sigma_bins)).exp()).collect();
    let norm: f64 = kernel.iter().sum();
    kernel.iter().map(|k| k / norm).collect()
}

/// How a frame's chroma is normalised before lookup.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ChromaNormalization {
    /// Raw Cb/Cr, as the paper.
    None,
    /// Channel gains that make the brightest 5 % of pixels grey (see module docs).
    WhitePatch,
    /// Grey-edge illuminant (the mean colour of edges is grey) over unclipped
    /// pixels, times an exposure gain towards the model's reference luma; see
    /// [`super::illuminant`].
    #[default]
    GreyEdge,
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
/// White-patch gains are kept inside this range: stronger casts are only partly undone.
pub const GAIN_RANGE: (f32, f32) = (0.7, 1.4);
/// Any gain [`ChromaTransform`] takes must lie in this range: above 1.95 its
/// 16-bit terms could overflow (see there).
pub const TRANSFORM_GAIN_RANGE: (f32, f32) = (0.25, 1.95);

/// White-patch gains of a frame: the gains that make the mean colour of its
/// brightest 5 % grey (sampled every 8th pixel of every 8th row). Unlike a chroma
/// offset this undoes a multiplicative cast at every brightness.
pub fn white_patch_gains(img: &RgbImage) -> ChromaGains {
    // One pass: per luma level, the pixel count and RGB sums.
    let mut count = [0u32; 256];
    let mut sums = [[0u64; 3]; 256];
    let (w, raw) = (img.width() as usize, img.as_raw());
    for row in raw.chunks_exact((w * 3).max(1)).step_by(8) {
        for p in row.chunks_exact(3).step_by(8) {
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
///
/// The arithmetic is 16-bit so that vector code does it 16 pixels at a time
/// and scalar code gets the same bits: each term is `mulhrs(v·2^7, c·2^15)`
/// (a rounding high multiply, x86's `pmulhrsw`), i.e. v·c in units of 2^-7;
/// the sum is rounded to whole levels. |c·gain| ≤ 0.7 and the terms of one
/// sign add up to at most 0.7·255·2^7 < 2^15, so nothing overflows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChromaTransform {
    cb: [i16; 3],
    cr: [i16; 3],
}

/// The rounding high multiply of `pmulhrsw`: (a·b + 2^14) >> 15.
#[inline(always)]
fn mulhrs(a: i16, b: i16) -> i16 {
    ((a as i32 * b as i32 + (1 << 14)) >> 15) as i16
}

impl ChromaTransform {
    pub fn new(gains: ChromaGains) -> Self {
        // Cb = 128 + 0.564 (B − Y), Cr = 128 + 0.713 (R − Y), Y = 0.299 R + 0.587 G + 0.114 B.
        let y = [0.299, 0.587, 0.114];
        let cb = [-0.564 * y[0], -0.564 * y[1], 0.564 * (1.0 - y[2])];
        let cr = [0.713 * (1.0 - y[0]), -0.713 * y[1], -0.713 * y[2]];
        let (lo, hi) = TRANSFORM_GAIN_RANGE;
        let g = gains.rgb.map(|g| if g.is_finite() { g.clamp(lo, hi) as f64 } else { 1.0 });
        let fix = |c: [f64; 3]| std::array::from_fn(|i| (c[i] * g[i] * 32768.0).round().clamp(-32767.0, 32767.0) as i16);
        Self { cb: fix(cb), cr: fix(cr) }
    }

    #[inline(always)]
    fn channel(c: &[i16; 3], r: u8, g: u8, b: u8) -> i32 {
        let t = |v: u8, k: i16| mulhrs((v as i16) << 7, k);
        level_of_sum(t(r, c[0]).wrapping_add(t(g, c[1])).wrapping_add(t(b, c[2])))
    }

    /// The lookup index `cr · 256 + cb` of one pixel.
    #[inline(always)]
    pub fn index(&self, r: u8, g: u8, b: u8) -> usize {
        ((Self::channel(&self.cr, r, g, b) as usize) << 8) | Self::channel(&self.cb, r, g, b) as usize
    }

    pub fn chroma(&self, r: u8, g: u8, b: u8) -> (u8, u8) {
        let i = self.index(r, g, b);
        ((i & 255) as u8, (i >> 8) as u8)
    }

    /// [`Self::index`] of a whole block of planes, 16 pixels per step: the
    /// vector rows' arithmetic ([`Self::index_lanes_avx2`]) checked against
    /// the scalar one in the tests.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(all(test, target_arch = "x86_64"))]
    #[target_feature(enable = "avx2")]
    fn index_block_avx2(&self, p: &Planes, idx: &mut [u16; BLOCK]) {
        use std::arch::x86_64::*;
        for q in 0..BLOCK / 16 {
            // SAFETY: 16-byte loads and 32-byte stores inside 64-element arrays.
            unsafe {
                let load = |plane: &[u8; BLOCK]| _mm256_cvtepu8_epi16(_mm_loadu_si128(plane.as_ptr().add(16 * q).cast()));
                let index = self.index_lanes_avx2([load(&p.r), load(&p.g), load(&p.b)]);
                _mm256_storeu_si256(idx.as_mut_ptr().add(16 * q).cast(), index);
            }
        }
    }

    /// [`Self::index`] of 16 pixels whose R, G, B are 16-bit lanes (0–255).
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn index_lanes_avx2(&self, rgb: [std::arch::x86_64::__m256i; 3]) -> std::arch::x86_64::__m256i {
        use std::arch::x86_64::*;
        let scaled = Self::scaled_lanes_avx2(rgb);
        _mm256_or_si256(_mm256_slli_epi16::<8>(Self::level_lanes_avx2(&self.cr, scaled)), Self::level_lanes_avx2(&self.cb, scaled))
    }

    /// R, G, B lanes (0–255) times 2⁷, as [`Self::level_lanes_avx2`] takes them.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx2")]
    fn scaled_lanes_avx2(rgb: [std::arch::x86_64::__m256i; 3]) -> [std::arch::x86_64::__m256i; 3] {
        rgb.map(|c| std::arch::x86_64::_mm256_slli_epi16::<7>(c))
    }

    /// One channel's levels ([`Self::channel`] with weights `c`) of 16
    /// pixels scaled by [`Self::scaled_lanes_avx2`].
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx2")]
    fn level_lanes_avx2(c: &[i16; 3], scaled: [std::arch::x86_64::__m256i; 3]) -> std::arch::x86_64::__m256i {
        Self::level_of_sum_avx2(Self::sum_lanes_avx2(c, scaled))
    }

    /// The sum of one channel's terms ([`Self::channel`]'s `sum`) of 16
    /// pixels scaled by [`Self::scaled_lanes_avx2`].
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx2")]
    fn sum_lanes_avx2(c: &[i16; 3], [r, g, b]: [std::arch::x86_64::__m256i; 3]) -> std::arch::x86_64::__m256i {
        use std::arch::x86_64::*;
        let k = |i: usize| _mm256_set1_epi16(c[i]);
        _mm256_add_epi16(_mm256_add_epi16(_mm256_mulhrs_epi16(r, k(0)), _mm256_mulhrs_epi16(g, k(1))), _mm256_mulhrs_epi16(b, k(2)))
    }

    /// The levels of 16 sums ([`level_of_sum`] in lanes).
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx2")]
    fn level_of_sum_avx2(sum: std::arch::x86_64::__m256i) -> std::arch::x86_64::__m256i {
        use std::arch::x86_64::*;
        let level = _mm256_add_epi16(_mm256_srai_epi16::<7>(_mm256_add_epi16(sum, _mm256_set1_epi16(64))), _mm256_set1_epi16(128));
        _mm256_min_epi16(_mm256_max_epi16(level, _mm256_setzero_si256()), _mm256_set1_epi16(255))
    }
}

/// A channel's level from the sum of its terms: whole levels, offset by
/// 128, clamped to bytes (sums stay within ±0.7·255·2⁷, so `sum + 64`
/// cannot overflow 16 bits).
fn level_of_sum(sum: i16) -> i32 {
    (((sum as i32 + 64) >> 7) + 128).clamp(0, 255)
}

/// The least and the greatest sum whose level lies in `lo..=hi` (`None`:
/// no bound on that side); levels rise with the sum, so the sums of a
/// window of levels are one interval.
fn sum_bounds(lo: u8, hi: u8) -> [Option<i32>; 2] {
    // level ≥ lo ⇔ s + 64 ≥ 128 (lo − 128); level ≤ hi ⇔ s + 64 < 128 (hi − 127).
    [(lo > 0).then(|| 128 * (lo as i32 - 128) - 64), (hi < 255).then(|| 128 * (hi as i32 - 127) - 65)]
}

/// [`sum_bounds`] as `(first, span)`: a sum s is in them where `s − first`,
/// wrapped to 16 bits, is at most `span`.
#[cfg(any(test, target_arch = "x86_64"))]
fn sum_window(lo: u8, hi: u8) -> (i16, u16) {
    let [first, last] = sum_bounds(lo, hi);
    let (first, last) = (first.unwrap_or(i16::MIN as i32), last.unwrap_or(i16::MAX as i32));
    (first as i16, (last - first).max(0) as u16)
}

#[cfg(target_arch = "x86_64")]
impl ChromaTransform {
    /// The Cb and Cr levels of 32 pixels (bytes widened to 16 bits), as
    /// [`Self::index_lanes_avx2`] computes them.
    #[inline]
    #[target_feature(enable = "avx512f,avx512bw")]
    pub(crate) fn chroma_avx512(&self, [r, g, b]: [std::arch::x86_64::__m256i; 3]) -> [std::arch::x86_64::__m512i; 2] {
        use std::arch::x86_64::*;
        let load = |v: __m256i| _mm512_slli_epi16::<7>(_mm512_cvtepu8_epi16(v));
        let (r, g, b) = (load(r), load(g), load(b));
        let channel = |c: &[i16; 3]| {
            let k = |i: usize| _mm512_set1_epi16(c[i]);
            let sum = _mm512_add_epi16(
                _mm512_add_epi16(_mm512_mulhrs_epi16(r, k(0)), _mm512_mulhrs_epi16(g, k(1))),
                _mm512_mulhrs_epi16(b, k(2)),
            );
            let level = _mm512_add_epi16(_mm512_srai_epi16::<7>(_mm512_add_epi16(sum, _mm512_set1_epi16(64))), _mm512_set1_epi16(128));
            _mm512_min_epi16(_mm512_max_epi16(level, _mm512_setzero_si512()), _mm512_set1_epi16(255))
        };
        [channel(&self.cb), channel(&self.cr)]
    }

    /// One full block's skin word: bit k set where pixel k's bin is skin in
    /// `table`, bins outside its `window` (`[cb1, cr1, cb2, cr2]`, inclusive)
    /// and then outside their row's bounds (`rows`) being non-skin without a
    /// lookup (and those inside skin without one where the rows are
    /// filled; else those outside their column's bounds non-skin too), and
    /// halves of the block without a bit in `may` (a superset of the skin)
    /// not transformed.
    #[inline]
    #[target_feature(enable = "avx512f,avx512bw,avx512vbmi")]
    fn lookup_block_avx512_vbmi(&self, rgb: [std::arch::x86_64::__m512i; 3], table: &SkinTable, may: u64) -> u64 {
        use std::arch::x86_64::*;
        let (Some(rows), bits) = (table.rows.as_deref(), &table.bits) else {
            return 0;
        };
        assert!(bits.len() >= BINS * BINS + TABLE_PADDING, "skin table without its gather padding");
        let [cb1, cr1, cb2, cr2] = rows.window.map(|v| v as i16);
        let within =
            |x: __m512i, lo: i16, hi: i16| _mm512_cmple_epu16_mask(_mm512_sub_epi16(x, _mm512_set1_epi16(lo)), _mm512_set1_epi16(hi - lo));
        let mut word = 0u64;
        for half in 0..2 {
            if (may >> (32 * half)) as u32 == 0 {
                continue;
            }
            let [cb, cr] = self.chroma_avx512(rgb.map(|v| super::simd::halves_avx512(v)[half]));
            let inside = within(cb, cb1, cb2) & within(cr, cr1, cr2);
            if inside == 0 {
                continue;
            }
            if rows.filled {
                word |= ((inside & rows.lanes_in_rows_avx512_vbmi(cb, cr)) as u64) << (32 * half);
                continue;
            }
            let inside = inside & rows.lanes_inside_avx512_vbmi(cb, cr);
            let index = _mm512_or_si512(_mm512_slli_epi16::<8>(cr), cb);
            for q in 0..2 {
                let lanes = (inside >> (16 * q)) as u16;
                if lanes == 0 {
                    continue;
                }
                let i = _mm512_cvtepu16_epi32(super::simd::halves_avx512(index)[q]);
                // SAFETY: indices are < 65536 and the table has 3 bytes of
                // padding past them (asserted above), so every 4-byte
                // gather stays inside it; masked-off lanes load nothing.
                let g = unsafe { _mm512_mask_i32gather_epi32::<1>(_mm512_setzero_si512(), lanes, i, bits.as_ptr().cast()) };
                let on = _mm512_mask_test_epi32_mask(lanes, g, _mm512_set1_epi32(0xFF));
                word |= (on as u64) << (32 * half + 16 * q);
            }
        }
        word
    }
}

/// A trained skin model: the two histograms and how to read them.
#[derive(Clone, Debug, PartialEq)]
pub struct SkinModel {
    pub skin: ChromaHistogram,
    pub non_skin: ChromaHistogram,
    pub normalization: ChromaNormalization,
    pub smoothing_sigma_bins: f64,
    /// Median luma of the training frames after their gains: the exposure
    /// that [`ChromaNormalization::GreyEdge`] brings frames to.
    pub reference_luma: f64,
    /// The likelihood ratio per bin, derived from the fields above.
    ratio: Vec<f32>,
}

impl SkinModel {
    pub fn new(skin: ChromaHistogram, non_skin: ChromaHistogram, normalization: ChromaNormalization, smoothing_sigma_bins: f64) -> Self {
        let ratio = likelihood_ratio(&skin, &non_skin, smoothing_sigma_bins);
        Self { skin, non_skin, normalization, smoothing_sigma_bins, reference_luma: super::illuminant::DEFAULT_REFERENCE_LUMA, ratio }
    }

    /// The same model with another reference exposure (see [`Self::reference_luma`]).
    pub fn with_reference_luma(mut self, luma: f64) -> Self {
        self.reference_luma = luma;
        self
    }

    /// The likelihood ratio of every bin, indexed `cr · 256 + cb`.
    pub fn ratios(&self) -> &[f32] {
        &self.ratio
    }

    /// P(CbCr|skin) / P(CbCr|¬skin) at normalised chroma; always finite.
    pub fn ratio(&self, cb: u8, cr: u8) -> f32 {
        self.ratio[cr as usize * BINS + cb as usize]
    }

    /// Whether bin (cb, cr) is skin at threshold Θ: the decision
    /// [`Self::table`] tabulates (readouts and plots use it, so that they
    /// show what is classified, ties included).
    pub fn is_skin_at(&self, cb: u8, cr: u8, theta: f64) -> bool {
        skin_at(self.ratio(cb, cr), theta)
    }

    /// The decision table for threshold Θ (65 536 comparisons, ~20 µs).
    pub fn table(&self, theta: f64) -> SkinTable {
        SkinTable::from_bytes(self.ratio.iter().map(|&r| if skin_at(r, theta) { 0xFF } else { 0 }).collect())
    }

    /// The colour correction this model applies to `img`.
    pub fn gains_for(&self, img: &RgbImage) -> ChromaGains {
        self.gains_with(self.normalization, img)
    }

    /// The colour correction `normalization` gives `img` for this model.
    pub fn gains_with(&self, normalization: ChromaNormalization, img: &RgbImage) -> ChromaGains {
        match normalization {
            ChromaNormalization::None => ChromaGains::default(),
            ChromaNormalization::WhitePatch => white_patch_gains(img),
            ChromaNormalization::GreyEdge => super::illuminant::grey_edge_exposure_gains(img, self.reference_luma),
        }
    }
}

/// A bin of ratio `r` is skin at Θ: compared with Θ in f32, the ratios' type.
#[inline(always)]
fn skin_at(r: f32, theta: f64) -> bool {
    r >= theta as f32
}

/// P(CbCr|skin) / P(CbCr|¬skin) per bin after smoothing both (see the module docs).
pub fn likelihood_ratio(skin: &ChromaHistogram, non_skin: &ChromaHistogram, sigma: f64) -> Vec<f32> {
    let (s, n) = (skin.smoothed(sigma), non_skin.smoothed(sigma));
    let ts = s.total().max(1.0);
    let tn = n.total() + NON_SKIN_PSEUDO_COUNT * (BINS * BINS) as f64;
    s.counts.iter().zip(&n.counts).map(|(&sc, &nc)| ((sc / ts) / ((nc + NON_SKIN_PSEUDO_COUNT) / tn)) as f32).collect()
}

/// Skin decision per (Cb, Cr) bin: 0xFF where the ratio ≥ Θ, else 0 (byte
/// masks pack into bits with one instruction per 32 pixels).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SkinTable {
    /// 256×256 bytes, then [`TABLE_PADDING`] zero bytes.
    bits: Vec<u8>,
    /// Each Cr row's Cb bounds of the skin bins, each Cb column's Cr
    /// bounds, and their bounding box, the table's window (`None`: no bin
    /// is skin). A frame's own skin fills a small window of the chroma
    /// plane, so most pixels are ruled out before any lookup; a third of
    /// the pixels inside the window of a shared frame's table lie outside
    /// the rows, and where they fill their rows, a pixel inside is skin
    /// without a lookup.
    rows: Option<Box<CbRows>>,
}

const TABLE_PADDING: usize = 3;

impl SkinTable {
    /// A table that marks bin `cr · 256 + cb` as skin where `skin(bin)`;
    /// three bytes of padding follow, as vector gathers read four bytes.
    pub fn from_fn(skin: impl Fn(usize) -> bool) -> SkinTable {
        Self::from_bytes((0..BINS * BINS).map(|i| if skin(i) { 0xFF } else { 0 }).collect())
    }

    /// The table of 256×256 bytes (0 or 0xFF), padded here.
    fn from_bytes(mut bits: Vec<u8>) -> SkinTable {
        let rows = CbRows::of(&bits).map(Box::new);
        bits.extend([0; TABLE_PADDING]);
        SkinTable { bits, rows }
    }

    /// [`Self::from_fn`] of a table whose skin bins all lie in the window of
    /// `w` Cb bins from `cb0` and the Cr rows from `cr0` that `skin` holds
    /// row by row, made without visiting the bins outside it.
    pub(crate) fn from_window(cb0: usize, cr0: usize, w: usize, skin: &[bool]) -> SkinTable {
        let mut bits = vec![0u8; BINS * BINS + TABLE_PADDING];
        for (k, _) in skin.iter().enumerate().filter(|(_, &on)| on) {
            bits[(cr0 + k / w) * BINS + cb0 + k % w] = 0xFF;
        }
        let rows = CbRows::of_rows(cb0, cr0, skin.chunks(w.max(1)), |&on| on).map(Box::new);
        SkinTable { bits, rows }
    }

    /// The inclusive bounds `[cb1, cr1, cb2, cr2]` of the skin bins (`None`: no bin is skin).
    pub(crate) fn window(&self) -> Option<[u8; 4]> {
        self.rows.as_ref().map(|r| r.window)
    }

    pub fn is_skin(&self, cb: u8, cr: u8) -> bool {
        self.bits[cr as usize * BINS + cb as usize] != 0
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
    let screen = cr_screen(table, &transform);
    let width = img.width() as usize;
    let words_per_row = mask.words_per_row();
    if width == 0 || img.height() == 0 {
        return;
    }
    let classify = |row_bits: &mut [u64], px: &[u8]| classify_row(table, px, &transform, screen.as_ref(), row_bits);
    super::rows::zip_rows(mask.words_mut(), words_per_row, img.as_raw(), width * 3, 32, classify);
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
    let screen = cr_screen(table, &transform);
    let (w, wpr) = (img.width() as usize, mask.words_per_row());
    let (b1, b2) = (x1 as usize / BLOCK, (x2 as usize).div_ceil(BLOCK));
    let rows = y1 as usize..y2 as usize;
    let out = &mut mask.words_mut()[rows.start * wpr..rows.end * wpr];
    let src = &img.as_raw()[rows.start * w * 3..rows.end * w * 3];
    super::rows::zip_rows(out, wpr, src, w * 3, 16, |row_bits, px| {
        let bytes = &px[b1 * BLOCK * 3..(b2 * BLOCK * 3).min(px.len())];
        classify_row(table, bytes, &transform, screen.as_ref(), &mut row_bits[b1..b2]);
    });
    mask
}

/// One row on any CPU: pixels in blocks of 64, split into planes, looked
/// up, packed into words. (The AVX2 row below does the same with vectors.)
fn classify_row_scalar(px: &[u8], bits: &[u8; BINS * BINS], t: &ChromaTransform, out: &mut [u64]) {
    let mut idx = [0u16; BLOCK];
    let mut flags = [0u8; BLOCK];
    let mut planes = Planes::default();
    for (wi, chunk) in px.chunks(BLOCK * 3).enumerate() {
        let n = deinterleave_scalar(chunk, &mut planes);
        index_block_scalar(t, &planes, &mut idx);
        for (f, &i) in flags.iter_mut().zip(&idx) {
            *f = bits[i as usize];
        }
        flags[n..].fill(0);
        out[wi] = pack_flags_scalar(&flags);
    }
}

/// [`ChromaTransform::index`] over a block, one pixel at a time.
fn index_block_scalar(t: &ChromaTransform, p: &Planes, idx: &mut [u16; BLOCK]) {
    for (k, i) in idx.iter_mut().enumerate() {
        *i = t.index(p.r[k], p.g[k], p.b[k]) as u16;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn classify_row_avx2(px: &[u8], table: &SkinTable, t: &ChromaTransform, out: &mut [u64]) {
    use std::arch::x86_64::*;
    let padded = &table.bits;
    // The gathers below rely on this; checked in release too (once per row).
    assert!(padded.len() >= BINS * BINS + TABLE_PADDING, "skin table without its gather padding");
    let Some([cb1, cr1, cb2, cr2]) = table.window() else {
        out.fill(0);
        return;
    };
    // A lane is in the window where (x − lo) ≤ span, unsigned.
    let (cb_lo, cb_span) = (_mm256_set1_epi16(cb1 as i16), _mm256_set1_epi16((cb2 - cb1) as i16));
    // Cr is tested on the sums of its terms, before they become levels.
    let (cr_first, cr_span) = sum_window(cr1, cr2);
    let (cr_lo, cr_span) = (_mm256_set1_epi16(cr_first), _mm256_set1_epi16(cr_span as i16));
    let within = |x: __m256i, lo: __m256i, span: __m256i| {
        let d = _mm256_sub_epi16(x, lo);
        _mm256_cmpeq_epi16(_mm256_min_epu16(d, span), d)
    };
    let mut planes = Planes::default();
    for (wi, chunk) in px.chunks(BLOCK * 3).enumerate() {
        let n = deinterleave_avx2(chunk, &mut planes);
        let mut word = 0u64;
        for q in 0..BLOCK / 16 {
            // SAFETY: 16-byte loads at 16q < 64 inside the 64-byte planes.
            let load = |plane: &[u8; BLOCK]| _mm256_cvtepu8_epi16(unsafe { _mm_loadu_si128(plane.as_ptr().add(16 * q).cast()) });
            // Kept in registers: a store read back by narrower loads had to wait for it.
            let scaled = ChromaTransform::scaled_lanes_avx2([load(&planes.r), load(&planes.g), load(&planes.b)]);
            // Cr first: most pixels' Cr is outside the window, and then Cb is not needed.
            let cr_sum = ChromaTransform::sum_lanes_avx2(&t.cr, scaled);
            let in_cr = within(cr_sum, cr_lo, cr_span);
            if _mm256_movemask_epi8(in_cr) == 0 {
                continue;
            }
            let cr = ChromaTransform::level_of_sum_avx2(cr_sum);
            let cb = ChromaTransform::level_lanes_avx2(&t.cb, scaled);
            if _mm256_movemask_epi8(_mm256_and_si256(within(cb, cb_lo, cb_span), in_cr)) == 0 {
                continue;
            }
            let v = _mm256_or_si256(_mm256_slli_epi16::<8>(cr), cb);
            for (h, half) in [_mm256_castsi256_si128(v), _mm256_extracti128_si256::<1>(v)].into_iter().enumerate() {
                // SAFETY: indices are < 65536 and the table has 3 bytes of
                // padding past them, so every 4-byte gather stays inside it.
                let g = unsafe { _mm256_i32gather_epi32::<1>(padded.as_ptr().cast(), _mm256_cvtepu16_epi32(half)) };
                let on = _mm256_cmpgt_epi32(_mm256_and_si256(g, _mm256_set1_epi32(0xFF)), _mm256_setzero_si256());
                word |= (_mm256_movemask_ps(_mm256_castsi256_ps(on)) as u32 as u64) << (16 * q + 8 * h);
            }
        }
        out[wi] = word & super::simd::valid_bits(n);
    }
}

/// [`classify_row_avx2`] with blocks (a row's last one padded) split by byte permutes into
/// registers and transformed 32 pixels per vector; only lanes inside the
/// table's window are gathered (masked gathers), and nothing is stored
/// but the words.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vl,avx512vbmi,avx2")]
fn classify_row_avx512_vbmi(px: &[u8], table: &SkinTable, t: &ChromaTransform, out: &mut [u64]) {
    use super::simd::{deinterleave_avx512_vbmi, valid_bits};
    if table.rows.is_none() {
        out.fill(0);
        return;
    }
    for (word, chunk) in out.iter_mut().zip(px.chunks(BLOCK * 3)) {
        let n = chunk.len() / 3;
        let bits = t.lookup_block_avx512_vbmi(deinterleave_avx512_vbmi(chunk), table, u64::MAX);
        *word = bits & valid_bits(n);
    }
}

/// [`classify_row_avx512_vbmi`] with the Cr screen ahead of it: blocks
/// with no pixel that may reach the table's Cr rows are non-skin without
/// the transform.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vl,avx512vbmi,avx512vnni,avx2")]
fn classify_row_avx512_vnni(px: &[u8], table: &SkinTable, t: &ChromaTransform, screen: &CrScreen, out: &mut [u64]) {
    use super::simd::{load_block_avx512, split_block_avx512_vbmi, valid_bits};
    if table.rows.is_none() {
        out.fill(0);
        return;
    }
    for (word, chunk) in out.iter_mut().zip(px.chunks(BLOCK * 3)) {
        let block = load_block_avx512(chunk);
        let may = screen.block_avx512(block);
        *word =
            if may == 0 { 0 } else { t.lookup_block_avx512_vbmi(split_block_avx512_vbmi(block), table, may) & valid_bits(chunk.len() / 3) };
    }
}

/// The Cr screen of a table's window for a transform (`None`: no window,
/// or a transform the screen cannot bound).
fn cr_screen(table: &SkinTable, t: &ChromaTransform) -> Option<CrScreen> {
    table.window().and_then(|[_, cr1, _, cr2]| CrScreen::new(t, [cr1, cr2]))
}

fn classify_row(table: &SkinTable, px: &[u8], t: &ChromaTransform, screen: Option<&CrScreen>, out: &mut [u64]) {
    #[cfg(target_arch = "x86_64")]
    if let Some(screen) = screen.filter(|_| super::simd::has_avx512_vbmi_vnni()) {
        // SAFETY: the CPU supports AVX-512 F, BW, VL, VBMI and VNNI, checked just above.
        return unsafe { classify_row_avx512_vnni(px, table, t, screen, out) };
    }
    #[cfg(target_arch = "x86_64")]
    if super::simd::has_avx512_vbmi() {
        // SAFETY: the CPU supports AVX-512 F, BW, VL and VBMI, checked just above.
        return unsafe { classify_row_avx512_vbmi(px, table, t, out) };
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { classify_row_avx2(px, table, t, out) };
    }
    let bits: &[u8; BINS * BINS] = table.bits[..BINS * BINS].try_into().unwrap_or_else(|_| unreachable!("tables are 256×256"));
    classify_row_scalar(px, bits, t, out)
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
    fn bounded_smoothing_equals_full_smoothing_inside_the_bounds() {
        let mut h = ChromaHistogram::default();
        for (cb, cr) in [(100u8, 150u8), (104, 149), (130, 170), (90, 200)] {
            h.add(cb, cr);
        }
        let full = h.smoothed(2.0);
        let part = h.smoothed_within(2.0, Some([98, 145, 110, 160]));
        for cr in 0..BINS {
            for cb in 0..BINS {
                let inside = (98..=110).contains(&cb) && (145..=160).contains(&cr);
                let want = if inside { full.counts[cr * BINS + cb] } else { 0.0 };
                assert!((part.counts[cr * BINS + cb] - want).abs() < 1e-12, "({cb}, {cr})");
            }
        }
        // The support-bounded blur equals a plain blur over every bin.
        let naive = |src: &ChromaHistogram| {
            let k: Vec<f64> = (-6i64..=6).map(|i| (-(i * i) as f64 / 8.0).exp()).collect();
            let n: f64 = k.iter().sum();
            let mut out = vec![0.0; BINS * BINS];
            for cr in 0..BINS as i64 {
                for cb in 0..BINS as i64 {
                    let mut acc = 0.0;
                    for (a, wa) in k.iter().enumerate() {
                        for (b, wb) in k.iter().enumerate() {
                            let (y, x) = (cr + a as i64 - 6, cb + b as i64 - 6);
                            if (0..BINS as i64).contains(&y) && (0..BINS as i64).contains(&x) {
                                acc += wa * wb / (n * n) * src.counts[y as usize * BINS + x as usize];
                            }
                        }
                    }
                    out[cr as usize * BINS + cb as usize] = acc;
                }
            }
            out
        };
        let want = naive(&h);
        assert!(full.counts.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-12));
    }

    #[test]
    fn smoothing_preserves_mass_inside() {
        let mut h = ChromaHistogram::default();
        h.add(128, 128);
        let s = h.smoothed(2.0);
        assert!((s.total() - 1.0).abs() < 1e-9);
        assert!(s.get(129, 128) > 0.0);
    }

    /// A table made from a window of bins is the table made from all of them.
    #[test]
    fn a_window_table_equals_the_whole_table() {
        let mut rng = crate::rng::Rng::new(7);
        for (cb0, cr0, w, h, n) in [(0, 0, 1, 1, 1), (100, 120, 30, 40, 200), (200, 250, 56, 6, 300), (10, 10, 20, 20, 0)] {
            let skin: Vec<bool> = {
                let mut v = vec![false; w * h];
                (0..n).for_each(|_| v[rng.below(w * h)] = true);
                v
            };
            let inside = |i: usize| {
                let (cb, cr) = (i % BINS, i / BINS);
                (cb0..cb0 + w).contains(&cb) && (cr0..cr0 + h).contains(&cr) && skin[(cr - cr0) * w + cb - cb0]
            };
            assert_eq!(SkinTable::from_window(cb0, cr0, w, &skin), SkinTable::from_fn(inside), "{w}×{h} at {cb0}, {cr0}");
        }
    }

    #[test]
    fn the_table_window_bounds_its_skin_bins() {
        let mut rng = crate::rng::Rng::new(3);
        for n in [0usize, 1, 2, 40, 3000] {
            let on: Vec<bool> = {
                let mut v = vec![false; BINS * BINS];
                (0..n).for_each(|_| v[rng.below(BINS * BINS)] = true);
                v
            };
            let t = SkinTable::from_fn(|i| on[i]);
            assert_eq!(t.window(), bin_bounds(|i| on[i]).map(|b| b.map(|v| v as u8)), "{n} bins");
        }
    }

    /// A sum is in a window's sums exactly where its level is in the window
    /// (every 16-bit sum, windows at the ends and inside).
    #[test]
    fn the_sum_window_holds_the_sums_of_the_window_levels() {
        for (lo, hi) in [(0, 255), (0, 0), (255, 255), (0, 140), (120, 255), (135, 184), (128, 128), (200, 201)] {
            let (first, span) = sum_window(lo, hi);
            for s in i16::MIN..=i16::MAX {
                // Sums past ±0.7·255·2⁷ do not occur, and `sum + 64` would overflow there.
                if (s as i32).abs() > 22848 {
                    continue;
                }
                let inside = (lo as i32..=hi as i32).contains(&level_of_sum(s));
                assert_eq!((s.wrapping_sub(first) as u16) <= span, inside, "{lo}–{hi}: sum {s}");
            }
        }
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
    fn vector_and_scalar_indices_agree_bit_for_bit() {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            let mut x = 99u32;
            for gains in [ChromaGains::default(), ChromaGains { rgb: [1.4, 0.7, 1.2] }, ChromaGains { rgb: [0.7, 1.4, 0.7] }] {
                let t = ChromaTransform::new(gains);
                for _ in 0..200 {
                    let mut p = Planes::default();
                    for k in 0..BLOCK {
                        x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                        (p.r[k], p.g[k], p.b[k]) = ((x >> 8) as u8, (x >> 16) as u8, (x >> 24) as u8);
                    }
                    p.r[0] = 255;
                    p.g[1] = 255;
                    p.b[2] = 255;
                    let (mut a, mut b) = ([0u16; BLOCK], [0u16; BLOCK]);
                    index_block_scalar(&t, &p, &mut a);
                    // SAFETY: AVX2 is present, checked above.
                    unsafe { t.index_block_avx2(&p, &mut b) };
                    assert_eq!(a, b);
                }
            }
        }
    }

    /// The AVX-512 row's words, when the CPU can run it; the row with the
    /// Cr screen ahead (on CPUs with VNNI) must give the same words.
    #[cfg(target_arch = "x86_64")]
    fn avx512_row(px: &[u8], table: &SkinTable, t: &ChromaTransform) -> Option<Vec<u64>> {
        let mut out = vec![0u64; (px.len() / 3).div_ceil(BLOCK)];
        // SAFETY: AVX-512 F, BW, VL and VBMI are present, checked first.
        let out =
            crate::vision::simd::has_avx512_vbmi().then(|| unsafe { classify_row_avx512_vbmi(px, table, t, &mut out) }).map(|_| out)?;
        if let Some(screen) = cr_screen(table, t).filter(|_| crate::vision::simd::has_avx512_vbmi_vnni()) {
            let mut screened = vec![!0u64; out.len()];
            // SAFETY: AVX-512 F, BW, VL, VBMI and VNNI are present, checked first.
            unsafe { classify_row_avx512_vnni(px, table, t, &screen, &mut screened) };
            assert_eq!(screened, out, "the Cr-screened row differs");
        }
        Some(out)
    }

    #[test]
    fn gathered_rows_equal_scalar_rows() {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            let table = toy_model().table(5.0);
            let t = ChromaTransform::new(ChromaGains::default());
            let mut x = 5u32;
            let px: Vec<u8> = (0..130 * 3)
                .map(|i| {
                    x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                    if i % 7 < 3 {
                        SKIN_RGB[i % 3]
                    } else {
                        (x >> 24) as u8
                    }
                })
                .collect();
            let (mut a, mut b) = (vec![0u64; 3], vec![0u64; 3]);
            let bits: &[u8; BINS * BINS] = table.bits[..BINS * BINS].try_into().unwrap();
            classify_row_scalar(&px, bits, &t, &mut a);
            // SAFETY: AVX2 is present, checked above.
            unsafe { classify_row_avx2(&px, &table, &t, &mut b) };
            assert_eq!(a, b);
            assert!(a.iter().any(|&w| w != 0));
            assert_eq!(avx512_row(&px, &table, &t).unwrap_or(a.clone()), a);
        }
    }

    #[test]
    fn the_window_pretest_keeps_every_skin_pixel() {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            let t = ChromaTransform::new(ChromaGains::default());
            let (cb0, cr0) = t.chroma(SKIN_RGB[0], SKIN_RGB[1], SKIN_RGB[2]);
            // A window of a few bins, a table with no bin, one with every bin.
            let narrow = SkinTable::from_fn(|i| (i % BINS).abs_diff(cb0 as usize) <= 2 && (i / BINS).abs_diff(cr0 as usize) <= 1);
            // The same with a gap in its rows, and in a diagonal band (rows
            // of their own bounds).
            let gapped = SkinTable::from_fn(|i| narrow.bits[i] != 0 && i % BINS != cb0 as usize);
            let band = SkinTable::from_fn(|i| ((i % BINS) as i64 - (i / BINS) as i64 - (cb0 as i64 - cr0 as i64)).abs() <= 3);
            assert!(narrow.rows.as_ref().is_some_and(|r| r.filled) && gapped.rows.as_ref().is_some_and(|r| !r.filled));
            let (none, all) = (SkinTable::from_fn(|_| false), SkinTable::from_fn(|_| true));
            assert_eq!(none.window(), None);
            assert_eq!(all.window(), Some([0, 0, 255, 255]));
            let mut x = 9u32;
            let px: Vec<u8> = (0..200 * 3)
                .map(|i| {
                    x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                    if (i / 3) % 37 == 5 || (i / 3) % 64 == 63 {
                        SKIN_RGB[i % 3].wrapping_add((x >> 30) as u8)
                    } else {
                        (x >> 24) as u8
                    }
                })
                .collect();
            for table in [&narrow, &gapped, &band, &none, &all] {
                let (mut a, mut b) = (vec![0u64; 4], vec![0u64; 4]);
                let bits: &[u8; BINS * BINS] = table.bits[..BINS * BINS].try_into().unwrap();
                classify_row_scalar(&px, bits, &t, &mut a);
                // SAFETY: AVX2 is present, checked above.
                unsafe { classify_row_avx2(&px, table, &t, &mut b) };
                assert_eq!(a, b);
                assert_eq!(avx512_row(&px, table, &t).unwrap_or(a.clone()), a);
            }
            let (mut a, bits) = (vec![0u64; 4], narrow.bits[..BINS * BINS].try_into().unwrap());
            classify_row_scalar(&px, bits, &t, &mut a);
            assert!(a.iter().any(|&w| w != 0), "the narrow window holds some pixels");
        }
    }

    /// Rows of any length (word boundaries, ragged tails), any pixels, any
    /// white-balance gains and threshold: the AVX2 and AVX-512 rows equal the scalar one.
    #[cfg(target_arch = "x86_64")]
    mod simd_props {
        use super::*;
        use proptest::prelude::*;

        fn arbitrary_row() -> impl Strategy<Value = Vec<u8>> {
            (1usize..300).prop_flat_map(|n| proptest::collection::vec(any::<u8>(), 3 * n))
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(300))]
            #[test]
            fn avx2_row_equals_scalar_row(px in arbitrary_row(), gains in [0.5f32..2.0, 0.5f32..2.0, 0.5f32..2.0], theta in 0.2f64..40.0) {
                if std::arch::is_x86_feature_detected!("avx2") {
                    let table = toy_model().table(theta);
                    let t = ChromaTransform::new(ChromaGains { rgb: gains });
                    let words = (px.len() / 3).div_ceil(BLOCK);
                    let (mut a, mut b) = (vec![0u64; words], vec![0u64; words]);
                    let bits: &[u8; BINS * BINS] = table.bits[..BINS * BINS].try_into().unwrap();
                    classify_row_scalar(&px, bits, &t, &mut a);
                    // SAFETY: AVX2 is present, checked above.
                    unsafe { classify_row_avx2(&px, &table, &t, &mut b) };
                    prop_assert_eq!(&a, &b);
                    prop_assert_eq!(avx512_row(&px, &table, &t).unwrap_or(a.clone()), a);
                }
            }
        }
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
