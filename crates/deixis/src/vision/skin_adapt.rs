//! Unsupervised per-frame adaptation of the skin model (a second pass).
//!
//! A model trained on a few frames meets skin under other light, clipped
//! highlights and skin-like clutter. The second pass fits the frame's own
//! skin colour without labels:
//! 1. the base model classifies the frame (at half resolution);
//! 2. its large regions, eroded, and only where the ratio is well above Θ,
//!    are the *confident core* of the hand and arm;
//! 3. pixels far from anything even faintly skin-like are *background*;
//! 4. a frame histogram of core against background gives a frame ratio, and
//!    a pixel is skin where `frame_ratio · base_ratio^w ≥ Θ^(1+w)`: the frame
//!    says what this hand looks like now, the base model (weight `w`) keeps
//!    the frame from adopting colours that never were skin.
//!
//! Measured on the 12 shared frames (leave-one-out, README): the refit
//! raises IoU under every synthetic light condition and on the plain frames.

use image::RgbImage;
use serde::{Deserialize, Serialize};

use super::mask::BitMask;
use super::regions::regions;
use super::skin::{CbRows, ChromaGains, ChromaTransform, SkinModel, SkinTable, BINS};
use frame_model::WindowCounts;

mod frame_model;

/// Statistics are taken on every 2nd pixel of every 2nd row.
const STEP: u32 = 2;

/// How the skin stage adapts to a frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SkinAdaptation {
    /// The model as trained (the paper).
    None,
    /// The second pass of this module.
    #[default]
    Refit,
}

/// Tunables of the second pass.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RefitParams {
    /// The core needs a base ratio of at least this many times Θ.
    pub core_theta_factor: f64,
    /// The candidate regions are eroded by this radius to get the core.
    pub core_erode_px: u32,
    /// Background is at least this far from any pixel with ratio ≥ seed_theta_factor·Θ.
    pub background_gap_px: u32,
    /// Θ factor of "faintly skin-like" for the background gap.
    pub seed_theta_factor: f64,
    /// Regions smaller than this (full-resolution pixels) are not hand candidates.
    pub min_region_px: u64,
    /// Fewer core pixels than this (full resolution): the base model is kept.
    pub min_core_px: u64,
    /// Gaussian smoothing of the frame histograms, in bins.
    pub smoothing_bins: f64,
    /// Weight w of the base model's ratio in the decision.
    pub prior_weight: f64,
}

impl Default for RefitParams {
    fn default() -> Self {
        Self {
            core_theta_factor: 4.0,
            core_erode_px: 4,
            background_gap_px: 20,
            seed_theta_factor: 0.25,
            min_region_px: 2000,
            min_core_px: 200,
            smoothing_bins: 2.0,
            prior_weight: 0.5,
        }
    }
}

/// What the second pass did on a frame (reported per frame).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RefitReport {
    /// The frame model replaced the base model.
    pub applied: bool,
    /// Core and background pixels sampled (at half resolution).
    pub core_samples: u64,
    pub background_samples: u64,
}

/// The refit's statistics of a frame: the chroma lookup index of every
/// `STEP`th pixel of every `STEP`th row, row by row.
#[derive(Clone, Debug, PartialEq)]
pub struct Samples {
    width: u32,
    height: u32,
    index: Vec<u16>,
}

impl Samples {
    /// Room for the samples of a `width × height` frame, none taken yet.
    pub(crate) fn for_frame(width: u32, height: u32) -> Self {
        let (width, height) = (width.div_ceil(STEP), height.div_ceil(STEP));
        Samples { width, height, index: Vec::with_capacity(width as usize * height as usize) }
    }

    /// The next sampled row's slots (zeros until written): grown row by
    /// row, so the zeros are written where the row's indices overwrite them
    /// next, in the first-level cache (one 332 KB zeroing of a 700×950
    /// frame's samples cost ~8 µs).
    pub(crate) fn next_row(&mut self) -> &mut [u16] {
        let at = self.index.len();
        self.index.resize(at + self.width as usize, 0);
        &mut self.index[at..]
    }

    /// All slots at once, zeros (for passes that fill rows in parallel).
    pub(crate) fn all_rows(&mut self) -> &mut [u16] {
        self.index.resize(self.width as usize * self.height as usize, 0);
        &mut self.index
    }

    pub(crate) fn row_len(&self) -> usize {
        self.width as usize
    }
}

/// The samples of `img`, chroma computed with `gains`.
pub fn sample(img: &RgbImage, gains: ChromaGains) -> Samples {
    sample_with(img, &ChromaTransform::new(gains), Samples::for_frame(img.width(), img.height()))
}

/// [`sample`] by transform `t` into `s` (made for the frame, empty).
pub(crate) fn sample_with(img: &RgbImage, t: &ChromaTransform, mut s: Samples) -> Samples {
    let row_bytes = img.width() as usize * 3;
    for row in img.as_raw().chunks_exact(row_bytes.max(1)).step_by(STEP as usize) {
        sample_row(t, row, s.next_row());
    }
    s
}

/// The samples of one frame row into `out` (one per sample).
fn sample_row(t: &ChromaTransform, row: &[u8], out: &mut [u16]) {
    #[cfg(target_arch = "x86_64")]
    if super::simd::has_avx512_vbmi() {
        // SAFETY: the CPU supports AVX-512 F, BW, VL and VBMI, checked just above.
        return unsafe { sample_row_avx512_vbmi(t, row, out) };
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { sample_row_avx2(t, row, out) };
    }
    sample_row_scalar(t, row, out);
}

/// The samples of one block's even pixels (its planes, split) as stored by
/// [`sample_row_avx512_vbmi`]: `dst` holds 32, or fewer for a row's last block.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512vl,avx512vbmi,avx2")]
pub(crate) fn store_block_samples_avx512(t: &ChromaTransform, even: [std::arch::x86_64::__m256i; 3], dst: &mut [u16]) {
    use super::simd::BLOCK;
    use std::arch::x86_64::*;
    const { assert!(STEP == 2, "the split keeps every 2nd pixel") };
    let [cb, cr] = t.chroma_avx512(even);
    let index = _mm512_or_si512(_mm512_slli_epi16::<8>(cr), cb);
    if dst.len() == BLOCK / 2 {
        // SAFETY: a 64-byte store of 32 u16 into `dst`, which holds 32.
        unsafe { _mm512_storeu_si512(dst.as_mut_ptr().cast(), index) };
    } else {
        let mut buf = [0u16; BLOCK / 2];
        // SAFETY: a 64-byte store into the 32 u16 of the buffer.
        unsafe { _mm512_storeu_si512(buf.as_mut_ptr().cast(), index) };
        let n = dst.len().min(BLOCK / 2);
        dst[..n].copy_from_slice(&buf[..n]);
    }
}

/// The index of every `STEP`th pixel of one row into `out` (one per sample).
fn sample_row_scalar(t: &ChromaTransform, row: &[u8], out: &mut [u16]) {
    for (o, p) in out.iter_mut().zip(row.chunks_exact(3).step_by(STEP as usize)) {
        *o = t.index(p[0], p[1], p[2]) as u16;
    }
}

/// [`sample_row_scalar`] 16 samples per step: the even pixels of a block's
/// split planes are the low bytes of their 16-bit words, so only they are
/// transformed (blocks are 64 wide, so the kept columns stay the even ones
/// of the row); a block's 32 indices go into `out` through a buffer, which
/// also serves a row's last, short block.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn sample_row_avx2(t: &ChromaTransform, row: &[u8], out: &mut [u16]) {
    use super::simd::{deinterleave_avx2, Planes, BLOCK};
    let mut planes = Planes::default();
    for (chunk, dst) in row.chunks(BLOCK * 3).zip(out.chunks_mut(BLOCK / 2)) {
        deinterleave_avx2(chunk, &mut planes);
        store_block_samples_avx2(t, &planes, dst);
    }
}

/// The samples of one block's even pixels from its split planes, as
/// [`sample_row_avx2`] stores them: `dst` holds 32, or fewer for a row's
/// last block.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx2")]
pub(crate) fn store_block_samples_avx2(t: &ChromaTransform, planes: &super::simd::Planes, dst: &mut [u16]) {
    use super::simd::BLOCK;
    use std::arch::x86_64::*;
    const { assert!(STEP == 2, "the low bytes are every 2nd pixel") };
    let low_bytes = _mm256_set1_epi16(0xFF);
    // A full block's 32 samples go straight into `dst`; a row's last, short
    // one through a buffer (a copy of varying length is a call to memcpy).
    let mut buf = [0u16; BLOCK / 2];
    let out: &mut [u16] = if dst.len() >= BLOCK / 2 { &mut dst[..BLOCK / 2] } else { &mut buf };
    for h in 0..2 {
        // SAFETY: 32-byte loads at 32h < 64 inside the 64-byte planes, a
        // 32-byte store of 16 u16 at 16h inside the 32 of `out`.
        unsafe {
            let even = |c: &[u8; BLOCK]| _mm256_and_si256(_mm256_loadu_si256(c.as_ptr().add(32 * h).cast()), low_bytes);
            let index = t.index_lanes_avx2([even(&planes.r), even(&planes.g), even(&planes.b)]);
            _mm256_storeu_si256(out.as_mut_ptr().add(16 * h).cast(), index);
        }
    }
    if dst.len() < BLOCK / 2 {
        let n = dst.len();
        dst.copy_from_slice(&buf[..n]);
    }
}

/// [`sample_row_avx2`] with the even pixels of a block (a row's last one
/// padded) split into registers by byte permutes and transformed 32 at a
/// time, their indices stored straight into `out` (through a buffer for a
/// row's last, short block).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vl,avx512vbmi,avx2")]
fn sample_row_avx512_vbmi(t: &ChromaTransform, row: &[u8], out: &mut [u16]) {
    use super::simd::{deinterleave_even_avx512_vbmi, BLOCK};
    for (chunk, dst) in row.chunks(BLOCK * 3).zip(out.chunks_mut(BLOCK / 2)) {
        store_block_samples_avx512(t, deinterleave_even_avx512_vbmi(chunk), dst);
    }
}

/// Which of the refit's three thresholds each chroma index reaches: bit 0
/// ratio ≥ Θ (the seed), bit 1 ≥ core·Θ, bit 2 ≥ seed·Θ (faintly skin-like).
/// One 64 KB lookup per sample instead of three into the 256 KB ratios; 3
/// zero bytes of padding let a vector gather read 4 bytes at any index.
fn threshold_classes(ratios: &[f32], theta: f64, p: &RefitParams) -> Vec<u8> {
    let (core, faint) = (theta * p.core_theta_factor, theta * p.seed_theta_factor);
    // Compared in f32, the same as in f64 (see `least_f32_at_least`), so
    // that the loop vectorises: it was ~50 µs of each change of Θ.
    let [theta, core, faint] = [theta, core, faint].map(least_f32_at_least);
    let mut classes = Vec::with_capacity(ratios.len() + CLASS_PADDING);
    classes.extend(ratios.iter().map(|&r| (r >= theta) as u8 | ((r >= core) as u8) << 1 | ((r >= faint) as u8) << 2));
    classes.extend([0; CLASS_PADDING]);
    classes
}

/// The least f32 at least `x` (NaN for NaN): for every f32 `r`,
/// `r >= least_f32_at_least(x)` exactly when `r as f64 >= x`.
fn least_f32_at_least(x: f64) -> f32 {
    let t = x as f32;
    if (t as f64) < x {
        t.next_up()
    } else {
        t
    }
}

const CLASS_PADDING: usize = 3;

/// The three class bits of up to 64 samples, as three words.
fn class_words_scalar(chunk: &[u16], classes: &[u8]) -> [u64; 3] {
    let mut words = [0u64; 3];
    for (k, &i) in chunk.iter().enumerate() {
        let c = classes[i as usize] as u64;
        words[0] |= (c & 1) << k;
        words[1] |= ((c >> 1) & 1) << k;
        words[2] |= ((c >> 2) & 1) << k;
    }
    words
}

/// [`class_words_scalar`] with 8 samples per gather.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn class_words_avx2(chunk: &[u16], classes: &[u8]) -> [u64; 3] {
    use std::arch::x86_64::*;
    assert!(classes.len() >= BINS * BINS + CLASS_PADDING, "class table without its gather padding");
    let mut words = [0u64; 3];
    let full = chunk.len() / 8 * 8;
    for (q, eight) in chunk[..full].chunks_exact(8).enumerate() {
        // SAFETY: a 16-byte load of 8 u16; the indices are < 65536 and the
        // table has 3 bytes of padding past them, so each 4-byte gather
        // stays inside it.
        let [a, b, c] = unsafe {
            let i = _mm256_cvtepu16_epi32(_mm_loadu_si128(eight.as_ptr().cast()));
            let g = _mm256_i32gather_epi32::<1>(classes.as_ptr().cast(), i);
            let bit = |s: i32| _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_sllv_epi32(g, _mm256_set1_epi32(31 - s)))) as u32 as u64;
            [bit(0), bit(1), bit(2)]
        };
        words[0] |= a << (8 * q);
        words[1] |= b << (8 * q);
        words[2] |= c << (8 * q);
    }
    if full < chunk.len() {
        let tail = class_words_scalar(&chunk[full..], classes);
        words.iter_mut().zip(tail).for_each(|(w, t)| *w |= t << full);
    }
    words
}

/// [`class_words_scalar`] with 16 samples per gather, each class bit
/// tested straight into a mask register (a short chunk's missing lanes masked off).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vl")]
fn class_words_avx512(chunk: &[u16], classes: &[u8]) -> [u64; 3] {
    use std::arch::x86_64::*;
    assert!(chunk.len() <= 64, "a word holds 64 samples");
    let mut words = [0u64; 3];
    for q in 0..chunk.len().div_ceil(16) {
        let lanes = super::simd::valid_bits(chunk.len() - 16 * q) as u16;
        // SAFETY: the masked load reads only the chunk's samples 16q … 16q+15 that exist.
        let index = unsafe { _mm256_maskz_loadu_epi16(lanes, chunk.as_ptr().add(16 * q).cast()) };
        let bits = gathered_classes_avx512(index, lanes, classes);
        words.iter_mut().zip(bits).for_each(|(w, b)| *w |= (b as u64) << (16 * q));
    }
    words
}

/// The three class bits of the 16 samples `index` in `lanes` (the others 0).
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512vl")]
fn gathered_classes_avx512(index: std::arch::x86_64::__m256i, lanes: u16, classes: &[u8]) -> [u16; 3] {
    use std::arch::x86_64::*;
    assert!(classes.len() >= BINS * BINS + CLASS_PADDING, "class table without its gather padding");
    // SAFETY: the indices are < 65536 and the table has 3 bytes of padding
    // past them (asserted above), so each 4-byte gather stays inside it;
    // masked-off lanes load nothing.
    let g =
        unsafe { _mm512_mask_i32gather_epi32::<1>(_mm512_setzero_si512(), lanes, _mm512_cvtepu16_epi32(index), classes.as_ptr().cast()) };
    [0, 1, 2].map(|bit| _mm512_mask_test_epi32_mask(lanes, g, _mm512_set1_epi32(1 << bit)))
}

/// [`class_words_avx512`] looking up only the samples inside their Cr
/// row's Cb bounds in `rows` (every other sample is class 0), 32 samples
/// per screen; a quarter with none inside is not gathered.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vl,avx512vbmi")]
fn class_words_avx512_vbmi(chunk: &[u16], classes: &[u8], rows: &CbRows) -> [u64; 3] {
    use std::arch::x86_64::*;
    assert!(chunk.len() <= 64, "a word holds 64 samples");
    let mut words = [0u64; 3];
    for h in 0..chunk.len().div_ceil(32) {
        let valid = super::simd::valid_bits(chunk.len() - 32 * h) as u32;
        // SAFETY: the masked load reads only the chunk's samples 32h … 32h+31 that exist.
        let index = unsafe { _mm512_maskz_loadu_epi16(valid, chunk.as_ptr().add(32 * h).cast()) };
        let (cb, cr) = (_mm512_and_si512(index, _mm512_set1_epi16(0xFF)), _mm512_srli_epi16::<8>(index));
        let inside = rows.lanes_inside_avx512_vbmi(cb, cr) & valid;
        for (q, index) in super::simd::halves_avx512(index).into_iter().enumerate() {
            let lanes = (inside >> (16 * q)) as u16;
            if lanes != 0 {
                let bits = gathered_classes_avx512(index, lanes, classes);
                words.iter_mut().zip(bits).for_each(|(w, b)| *w |= (b as u64) << (32 * h + 16 * q));
            }
        }
    }
    words
}

/// The three class bits of up to 64 samples; `rows` bound every bin whose
/// class is not 0 (the AVX-512 VBMI path looks up only samples inside them).
fn class_words(chunk: &[u16], classes: &[u8], rows: &CbRows) -> [u64; 3] {
    #[cfg(target_arch = "x86_64")]
    if super::simd::has_avx512_vbmi() {
        // SAFETY: the CPU supports AVX-512 F, BW, VL and VBMI, checked just above.
        return unsafe { class_words_avx512_vbmi(chunk, classes, rows) };
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512bw") && std::arch::is_x86_feature_detected!("avx512vl") {
        // SAFETY: the CPU supports AVX-512 F, BW and VL (BW implies F), checked just above.
        return unsafe { class_words_avx512(chunk, classes) };
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { class_words_avx2(chunk, classes) };
    }
    let _ = rows; // Only the AVX-512 VBMI path screens.
    class_words_scalar(chunk, classes)
}

impl Samples {
    /// The masks of samples whose class has bit 0, 1 and 2, packed word by
    /// word (no sample has a class when no bin has one).
    fn class_masks(&self, classes: &RefitClasses) -> [BitMask; 3] {
        let mut m = std::array::from_fn(|_| BitMask::new(self.width, self.height));
        let Some(rows) = &classes.rows else { return m };
        let w = self.width as usize;
        for (y, row) in self.index.chunks_exact(w.max(1)).enumerate() {
            for (wi, chunk) in row.chunks(64).enumerate() {
                for (mask, word) in m.iter_mut().zip(class_words(chunk, &classes.classes, rows)) {
                    mask.row_mut(y as u32)[wi] = word;
                }
            }
        }
        m
    }

    /// The mask of samples whose index satisfies `on`, packed word by word.
    #[cfg(test)]
    fn mask(&self, on: impl Fn(u16) -> bool) -> BitMask {
        let mut m = BitMask::new(self.width, self.height);
        let w = self.width as usize;
        for (y, row) in self.index.chunks_exact(w.max(1)).enumerate() {
            for (word, chunk) in m.row_mut(y as u32).iter_mut().zip(row.chunks(64)) {
                *word = chunk.iter().enumerate().fold(0u64, |acc, (k, &i)| acc | ((on(i) as u64) << k));
            }
        }
        m
    }
}

/// Odd kernel side at half resolution for a full-resolution radius.
fn kernel(radius_px: u32) -> u32 {
    2 * (radius_px / STEP) + 1
}

/// The seed's large regions: at least `min_px` (half resolution) and 15 % of the largest.
fn large_regions(seed: &BitMask, min_px: u64) -> BitMask {
    let all = regions(seed);
    let largest = all.iter().map(|r| r.area).max().unwrap_or(0);
    let keep = min_px.max(largest * 15 / 100);
    let mut out = BitMask::new(seed.width(), seed.height());
    for r in all.iter().filter(|r| r.area >= keep) {
        r.runs.iter().for_each(|run| out.set_span(run.y, run.x1, run.x2));
    }
    out
}

/// The refit's class of every chroma bin (see [`threshold_classes`]) for a
/// model, Θ and parameters: a 64 KB table that analysers make once per
/// change of these instead of once per frame.
#[derive(Clone, Debug, PartialEq)]
pub struct RefitClasses {
    theta: f64,
    factors: [f64; 2],
    classes: Vec<u8>,
    /// Where the classes are not 0 (`None`: nowhere).
    rows: Option<Box<CbRows>>,
}

impl RefitClasses {
    pub fn new(model: &SkinModel, theta: f64, p: &RefitParams) -> Self {
        let classes = threshold_classes(model.ratios(), theta, p);
        let rows = CbRows::of(&classes[..BINS * BINS]).map(Box::new);
        Self { theta, factors: [p.core_theta_factor, p.seed_theta_factor], classes, rows }
    }

    /// Whether these are the classes of Θ and `p` (for the model they were made from).
    pub fn fits(&self, theta: f64, p: &RefitParams) -> bool {
        self.theta == theta && self.factors == [p.core_theta_factor, p.seed_theta_factor]
    }
}

/// The frame-adapted decision table, or `None` (and why, in the report)
/// when the frame has too little confident skin to learn from.
pub fn refit_table(img: &RgbImage, model: &SkinModel, gains: ChromaGains, theta: f64, p: &RefitParams) -> (Option<SkinTable>, RefitReport) {
    refit_table_with(img, model, &RefitClasses::new(model, theta, p), gains, theta, p)
}

/// [`refit_table`] with the model's classes already made (made anew when
/// they are not those of Θ and `p`).
pub fn refit_table_with(
    img: &RgbImage,
    model: &SkinModel,
    classes: &RefitClasses,
    gains: ChromaGains,
    theta: f64,
    p: &RefitParams,
) -> (Option<SkinTable>, RefitReport) {
    if !classes.fits(theta, p) {
        return refit_table(img, model, gains, theta, p);
    }
    refit_table_from_samples(&sample(img, gains), model, classes, theta, p)
}

/// [`refit_table_with`] from the frame's samples, taken with the frame's
/// gains ([`sample`], or a pass that takes them on its way).
pub fn refit_table_from_samples(
    s: &Samples,
    model: &SkinModel,
    classes: &RefitClasses,
    theta: f64,
    p: &RefitParams,
) -> (Option<SkinTable>, RefitReport) {
    if !classes.fits(theta, p) {
        return refit_table_from_samples(s, model, &RefitClasses::new(model, theta, p), theta, p);
    }
    let ratios = model.ratios();
    let [seed, sure, faint] = s.class_masks(classes);
    let seed = seed.open(3, 3);
    let area_scale = (STEP * STEP) as u64;
    let large = large_regions(&seed, p.min_region_px / area_scale);
    // Holes in the hand (clipped highlights) are its colours too.
    let mut filled = large.clone();
    super::hand::fill_holes(&mut filled);
    let mut holes = filled.clone();
    holes.and_not_assign(&large);
    let mut core = filled;
    if p.core_erode_px > 0 {
        core = core.erode(kernel(p.core_erode_px), kernel(p.core_erode_px));
    }
    let mut sure = sure;
    sure.or_assign(&holes);
    core.and_assign(&sure);
    let background = faint.dilate(kernel(p.background_gap_px), kernel(p.background_gap_px)).inverted();
    table_from_masks(s, ratios, &core, &background, theta, p)
}

/// The frame-adapted table learnt from known hands: skin inside each
/// polygon (the landmarks' hull; eroded by `core_erode_px`), non-skin at
/// least `background_gap_px` from every polygon. The decision is the frame
/// model's alone (`prior_weight` 0): the landmarks vouch for the skin, so a
/// cast the base model misses entirely is still learnt.
pub fn refit_table_seeded(
    img: &RgbImage,
    model: &SkinModel,
    gains: ChromaGains,
    theta: f64,
    p: &RefitParams,
    hulls: &[Vec<crate::geometry::Point>],
) -> (Option<SkinTable>, RefitReport) {
    let ratios = model.ratios();
    let s = sample(img, gains);
    let mut inside = BitMask::new(s.width, s.height);
    for h in hulls {
        let half: Vec<crate::geometry::Point> = h.iter().map(|q| q.scale(1.0 / STEP as f64)).collect();
        inside.fill_convex_polygon(&half);
    }
    let background = inside.dilate(kernel(p.background_gap_px), kernel(p.background_gap_px)).inverted();
    let core = if p.core_erode_px > 0 { inside.erode(kernel(p.core_erode_px), kernel(p.core_erode_px)) } else { inside };
    let frame_only = RefitParams { prior_weight: 0.0, ..p.clone() };
    table_from_masks(&s, ratios, &core, &background, theta, &frame_only)
}

fn table_from_masks(
    s: &Samples,
    ratios: &[f32],
    core: &BitMask,
    background: &BitMask,
    theta: f64,
    p: &RefitParams,
) -> (Option<SkinTable>, RefitReport) {
    let area_scale = (STEP * STEP) as u64;
    let mut report = RefitReport { applied: false, core_samples: core.count_ones(), background_samples: background.count_ones() };
    if report.core_samples * area_scale < p.min_core_px || report.background_samples == 0 {
        return (None, report);
    }
    let w = s.width as usize;
    let rows = || s.index.chunks_exact(w.max(1)).enumerate();
    // Bits past a row's last sample are ignored.
    let valid = |chunk: &[u16], bits: u64| bits & super::simd::valid_bits(chunk.len());
    let mut skin_samples = Vec::with_capacity(report.core_samples as usize);
    for (y, row) in rows() {
        for (chunk, &bits) in row.chunks(64).zip(core.row(y as u32)) {
            skin_samples.extend(super::simd::set_bits(valid(chunk, bits)).map(|k| chunk[k]));
        }
    }
    let skin_total = skin_samples.len() as u64;
    let bounds = |of: fn(u16) -> usize| skin_samples.iter().map(|&i| of(i)).fold([usize::MAX, 0], |[lo, hi], v| [lo.min(v), hi.max(v)]);
    let ([cb1, cb2], [cr1, cr2]) = (bounds(|i| i as usize % BINS), bounds(|i| i as usize / BINS));
    let support = (skin_total > 0).then_some([cb1, cr1, cb2, cr2]);
    // Integer counts (a quarter of the cache of f64 ones), exact as f64
    // later, over the bins the frame table reads: the skin's support, and
    // two blur radii around it for non-skin (the rest counts towards the
    // total alone).
    let mut skin_n = WindowCounts::new(support.unwrap_or([0; 4]));
    skin_n.add_all(skin_samples.iter().copied());
    let reach = 2 * (super::skin::gaussian_kernel(p.smoothing_bins).len() / 2);
    let near = support
        .map(|[a, b, c, d]| [a.saturating_sub(reach), b.saturating_sub(reach), (c + reach).min(BINS - 1), (d + reach).min(BINS - 1)]);
    let mut non_skin_n = WindowCounts::new(near.unwrap_or([0; 4]));
    let mut non_skin_total = 0u64;
    for (y, row) in rows() {
        let (c, b) = (core.row(y as u32), background.row(y as u32));
        for (wi, chunk) in row.chunks(64).enumerate() {
            let bits = valid(chunk, b[wi] & !c[wi]);
            non_skin_total += bits.count_ones() as u64;
            let Some(near) = near.filter(|_| bits != 0) else { continue };
            non_skin_n.add_all(super::simd::set_bits(bits & within(chunk, near)).map(|k| chunk[k]));
        }
    }
    let counts = frame_model::Counts { skin: &skin_n, non_skin: &non_skin_n, skin_total, non_skin_total, skin_support: support };
    let table = frame_model::frame_table_counted(&counts, ratios, p.smoothing_bins, p.prior_weight, theta);
    report.applied = true;
    (Some(table), report)
}

/// Bit k set where sample k's bin lies in `[cb1, cr1, cb2, cr2]` (inclusive).
fn within(chunk: &[u16], [cb1, cr1, cb2, cr2]: [usize; 4]) -> u64 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512bw") {
        // SAFETY: the CPU supports AVX-512 F and BW (BW implies F), checked just above.
        return unsafe { within_avx512(chunk, [cb1, cr1, cb2, cr2]) };
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { within_avx2(chunk, [cb1, cr1, cb2, cr2]) };
    }
    within_scalar(chunk, [cb1, cr1, cb2, cr2])
}

/// [`within`] sample by sample.
fn within_scalar(chunk: &[u16], [cb1, cr1, cb2, cr2]: [usize; 4]) -> u64 {
    let inside = |i: u16| (cb1..=cb2).contains(&(i as usize % BINS)) && (cr1..=cr2).contains(&(i as usize / BINS));
    chunk.iter().enumerate().fold(0u64, |m, (k, &i)| m | (inside(i) as u64) << k)
}

/// [`within`] of up to 64 samples with 16-bit compares (a row's last,
/// short chunk by masked loads: it was a sixth of the counting's time).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw")]
fn within_avx512(chunk: &[u16], window: [usize; 4]) -> u64 {
    use std::arch::x86_64::*;
    assert!(chunk.len() <= 64, "a word holds 64 samples");
    let [cb1, cr1, cb2, cr2] = window.map(|v| v as i16);
    let valid = super::simd::valid_bits(chunk.len());
    let half = |h: usize| {
        let lanes = (valid >> (32 * h)) as u32;
        // SAFETY: a masked load of the samples 32h … 32h+31 that the chunk
        // has (masked-off lanes read nothing and are zero).
        let v = unsafe { _mm512_maskz_loadu_epi16(lanes, chunk.as_ptr().wrapping_add(32 * h).cast()) };
        let (cb, cr) = (_mm512_and_si512(v, _mm512_set1_epi16(0xFF)), _mm512_srli_epi16::<8>(v));
        let span =
            |x: __m512i, lo: i16, hi: i16| _mm512_cmple_epu16_mask(_mm512_sub_epi16(x, _mm512_set1_epi16(lo)), _mm512_set1_epi16(hi - lo));
        (span(cb, cb1, cb2) & span(cr, cr1, cr2) & lanes) as u64
    };
    half(0) | half(1) << 32
}

/// [`within`] of up to 64 samples, 16 per 16-bit compare (the scalar test
/// was half of the refit's counting on CPUs without AVX-512). A short
/// chunk is copied into a zeroed word first; its missing lanes are masked.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn within_avx2(chunk: &[u16], window: [usize; 4]) -> u64 {
    use std::arch::x86_64::*;
    assert!(chunk.len() <= 64, "a word holds 64 samples");
    let mut padded = [0u16; 64];
    let full: &[u16] = if chunk.len() == 64 {
        chunk
    } else {
        padded[..chunk.len()].copy_from_slice(chunk);
        &padded
    };
    let [cb1, cr1, cb2, cr2] = window.map(|v| v as i16);
    // x − lo ≤ hi − lo as unsigned 16-bit: the minimum of the two is x − lo.
    let span = |x: __m256i, lo: i16, hi: i16| {
        let d = _mm256_sub_epi16(x, _mm256_set1_epi16(lo));
        _mm256_cmpeq_epi16(_mm256_min_epu16(d, _mm256_set1_epi16(hi.wrapping_sub(lo))), d)
    };
    let lanes = |q: usize| {
        // SAFETY: `full` holds 64 samples, so 16q … 16q+15 (q < 4) are in it.
        let v = unsafe { _mm256_loadu_si256(full.as_ptr().add(16 * q).cast()) };
        let (cb, cr) = (_mm256_and_si256(v, _mm256_set1_epi16(0xFF)), _mm256_srli_epi16::<8>(v));
        _mm256_and_si256(span(cb, cb1, cb2), span(cr, cr1, cr2))
    };
    // Packing two 16-lane masks interleaves their 128-bit halves; the
    // permute puts the 32 bytes back in sample order.
    let bits = |q: usize| {
        let packed = _mm256_permute4x64_epi64::<0b11_01_10_00>(_mm256_packs_epi16(lanes(q), lanes(q + 1)));
        _mm256_movemask_epi8(packed) as u32 as u64
    };
    (bits(0) | bits(2) << 32) & super::simd::valid_bits(chunk.len())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::skin::{classify_skin, ChromaHistogram, ChromaNormalization};

    /// A model that knows skin only as one colour, and a frame whose "hand"
    /// is a lighter shade of it beside a non-skin background.
    fn scene() -> (SkinModel, RgbImage) {
        let t = ChromaTransform::new(ChromaGains::default());
        let (mut s, mut n) = (ChromaHistogram::default(), ChromaHistogram::default());
        let (cb, cr) = t.chroma(200, 140, 110);
        for _ in 0..1000 {
            s.add(cb, cr);
            n.add(128, 128);
        }
        let model = SkinModel::new(s, n, ChromaNormalization::None, 3.0);
        let img = RgbImage::from_fn(200, 200, |x, y| {
            let inside = (60..140).contains(&x) && (40..180).contains(&y);
            let rim = inside && !((66..134).contains(&x) && (46..174).contains(&y));
            match (inside, rim) {
                (true, false) => image::Rgb([200, 140, 110]),
                (true, true) => image::Rgb([206, 140, 104]), // the hand's edge: shifted chroma
                _ => image::Rgb([120, 120, 120]),
            }
        });
        (model, img)
    }

    #[test]
    fn refit_learns_the_frames_own_skin() {
        let (model, img) = scene();
        let (table, report) = refit_table(&img, &model, ChromaGains::default(), 5.0, &RefitParams::default());
        assert!(report.applied && report.core_samples > 0 && report.background_samples > 0, "{report:?}");
        let adapted = classify_skin(&img, &table.expect("applied"), ChromaGains::default());
        assert!(!adapted.get(10, 10), "background stays background");
        assert!(adapted.get(100, 100));
    }

    /// Classes made once give the table made per call; classes of another
    /// Θ or factor are not used.
    #[test]
    fn cached_classes_give_the_per_call_table() {
        let (model, img) = scene();
        let p = RefitParams::default();
        let classes = RefitClasses::new(&model, 5.0, &p);
        let want = refit_table(&img, &model, ChromaGains::default(), 5.0, &p);
        assert!(want.1.applied);
        assert_eq!(refit_table_with(&img, &model, &classes, ChromaGains::default(), 5.0, &p), want);
        let other = RefitParams { core_theta_factor: 2.0, ..p.clone() };
        assert!(!classes.fits(5.0, &other) && !classes.fits(4.0, &p) && classes.fits(5.0, &p));
        assert_eq!(
            refit_table_with(&img, &model, &classes, ChromaGains::default(), 5.0, &other),
            refit_table(&img, &model, ChromaGains::default(), 5.0, &other)
        );
    }

    /// Pseudo-random pixels, `w` wide (ragged blocks and rows).
    fn noise(w: u32, h: u32, seed: u64) -> RgbImage {
        let mut x = seed | 1;
        RgbImage::from_fn(w, h, |_, _| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            image::Rgb([(x >> 8) as u8, (x >> 16) as u8, (x >> 24) as u8])
        })
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn vector_sampling_equals_scalar_sampling() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let t = ChromaTransform::new(ChromaGains { rgb: [1.1, 0.95, 1.3] });
        for w in [1, 2, 63, 64, 65, 127, 128, 129, 700] {
            let img = noise(w, 1, w as u64 * 7919);
            // Every sample written, none past the row's end.
            let fresh = || vec![0xABCDu16; (w as usize).div_ceil(STEP as usize)];
            let (mut a, mut b) = (fresh(), fresh());
            sample_row_scalar(&t, img.as_raw(), &mut a);
            let want: Vec<u16> = img.pixels().step_by(STEP as usize).map(|p| t.index(p.0[0], p.0[1], p.0[2]) as u16).collect();
            assert_eq!(a, want, "width {w}");
            // SAFETY: AVX2 is present, checked above.
            unsafe { sample_row_avx2(&t, img.as_raw(), &mut b) };
            assert_eq!(a, b, "width {w}");
            if crate::vision::simd::has_avx512_vbmi() {
                let mut c = fresh();
                // SAFETY: AVX-512 F, BW, VL and VBMI are present, checked just above.
                unsafe { sample_row_avx512_vbmi(&t, img.as_raw(), &mut c) };
                assert_eq!(a, c, "width {w}");
            }
        }
    }

    #[test]
    fn one_class_lookup_equals_three_threshold_masks() {
        let (model, _) = scene();
        let img = noise(131, 37, 42);
        let s = sample(&img, ChromaGains::default());
        let (theta, p) = (0.02, RefitParams::default());
        let at = |k: u16| model.ratios()[k as usize] as f64;
        let [seed, sure, faint] = s.class_masks(&RefitClasses::new(&model, theta, &p));
        let want_seed = s.mask(|k| at(k) >= theta);
        assert!(want_seed.count_ones() > 0, "the test reaches the thresholds");
        assert_eq!(seed, want_seed);
        assert_eq!(sure, s.mask(|k| at(k) >= theta * p.core_theta_factor));
        assert_eq!(faint, s.mask(|k| at(k) >= theta * p.seed_theta_factor));
    }

    /// On the shared frames with the reference model, most samples lie
    /// outside their row's bounds (so are not looked up), and the class
    /// masks are the thresholds of the ratios.
    #[test]
    fn class_masks_of_real_frames_are_the_thresholds() {
        let root = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../datasets/nico"));
        let model = crate::vision::skin_file::load_any(Some(&root.join("reference-skin"))).expect("the reference model");
        let (theta, p) = (crate::params::Params::default().skin.theta, RefitParams::default());
        let classes = RefitClasses::new(&model, theta, &p);
        let rows = classes.rows.as_deref().expect("classes");
        let at = |k: u16| model.ratios()[k as usize] as f64;
        for k in [1, 5, 9] {
            let img = crate::imageio::load_rgb(&root.join(format!("skin/images/frame{k}.jpg"))).expect("a shared frame");
            let s = sample(&img, model.gains_for(&img));
            let inside = s.index.iter().filter(|&&i| rows.holds(i as usize)).count();
            assert!(inside * 2 < s.index.len(), "frame {k}: {inside} of {} samples inside", s.index.len());
            let [seed, sure, faint] = s.class_masks(&classes);
            assert!(faint.count_ones() > 1000, "frame {k} has skin-like samples");
            assert_eq!(seed, s.mask(|k| at(k) >= theta));
            assert_eq!(sure, s.mask(|k| at(k) >= theta * p.core_theta_factor));
            assert_eq!(faint, s.mask(|k| at(k) >= theta * p.seed_theta_factor));
        }
    }

    /// Thresholds compared in f32 decide every ratio as in f64: ratios at,
    /// next to and between the thresholds, thresholds between two f32s, on
    /// one, at the ends of the range, infinite and NaN.
    #[test]
    fn f32_thresholds_equal_f64_comparisons() {
        let mut rng = crate::rng::Rng::new(5);
        let mut xs: Vec<f64> =
            vec![0.0, -0.0, 1.0, 5.0, 0.1, 1.0 / 3.0, f32::MAX as f64, f64::MAX, f64::INFINITY, f64::NEG_INFINITY, f64::NAN];
        xs.extend((0..200).map(|_| rng.below(1 << 30) as f64 / 1e6));
        xs.extend([1e-40, f32::MIN_POSITIVE as f64 / 3.0, -1e-40]);
        for &x in &xs {
            let t = least_f32_at_least(x);
            let near = (x as f32, t);
            let mut rs =
                vec![near.0, near.1, near.0.next_up(), near.0.next_down(), t.next_down(), t.next_up(), 0.0, -0.0, f32::INFINITY, f32::NAN];
            rs.extend((0..50).map(|_| rng.below(1 << 30) as f32 / 1e6));
            for r in rs {
                assert_eq!(r >= t, r as f64 >= x, "ratio {r:e} against {x:e} (f32 {t:e})");
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn vector_class_words_equal_scalar_ones() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let mut rng = crate::rng::Rng::new(3);
        let ratios: Vec<f32> = (0..BINS * BINS).map(|_| rng.below(400) as f32 / 10.0).collect();
        let classes = threshold_classes(&ratios, 5.0, &RefitParams::default());
        let all_rows = CbRows::of(&classes[..BINS * BINS]).expect("classes");
        // The same classes in a band around a diagonal alone (each Cr row
        // its own Cb interval, none in some rows), read by the screened path.
        let mut sparse = classes.clone();
        sparse[..BINS * BINS].iter_mut().enumerate().for_each(|(i, c)| {
            let (cb, cr) = ((i % BINS) as i32, (i / BINS) as i32);
            *c *= u8::from((cb - cr).abs() < 20 && cr % 9 != 0);
        });
        let sparse_rows = CbRows::of(&sparse[..BINS * BINS]).expect("classes");
        assert_eq!((sparse_rows.lo[100], sparse_rows.hi[100], sparse_rows.lo[9], sparse_rows.hi[9]), (81, 119, 255, 0));
        // Chunks of every length up to a word, with indices up to the last bin.
        for len in 0..=64 {
            let chunk: Vec<u16> = (0..len).map(|k| if k % 7 == 0 { u16::MAX } else { rng.below(BINS * BINS) as u16 }).collect();
            // SAFETY: AVX2 is present, checked above.
            assert_eq!(unsafe { class_words_avx2(&chunk, &classes) }, class_words_scalar(&chunk, &classes), "{len} samples");
            if std::arch::is_x86_feature_detected!("avx512bw") && std::arch::is_x86_feature_detected!("avx512vl") {
                // SAFETY: AVX-512 F, BW and VL are present, checked just above.
                assert_eq!(unsafe { class_words_avx512(&chunk, &classes) }, class_words_scalar(&chunk, &classes), "{len} samples");
            }
            if crate::vision::simd::has_avx512_vbmi() {
                for (classes, rows) in [(&classes, &all_rows), (&sparse, &sparse_rows)] {
                    // SAFETY: AVX-512 F, BW, VL and VBMI are present, checked just above.
                    let screened = unsafe { class_words_avx512_vbmi(&chunk, classes, rows) };
                    assert_eq!(screened, class_words_scalar(&chunk, classes), "{len} samples");
                }
            }
        }
    }

    /// The frame table from counting only the non-skin samples near the skin
    /// bins equals the one from counting every sample into whole histograms.
    #[test]
    fn counting_near_the_skin_gives_the_whole_counts_table() {
        let mut rng = crate::rng::Rng::new(5);
        let ratios: Vec<f32> = (0..BINS * BINS).map(|_| rng.below(1000) as f32 / 50.0).collect();
        for (case, &(skin_at, sigma)) in
            [((120usize, 150usize), 2.0), ((1, 2), 3.0), ((254, 253), 1.0), ((128, 128), 0.0)].iter().enumerate()
        {
            let (width, height) = (131u32, 23u32);
            let index: Vec<u16> = (0..width * height)
                .map(|k| {
                    let (cb, cr) = if k % 3 == 0 {
                        ((skin_at.0 + rng.below(9)).saturating_sub(4).min(255), (skin_at.1 + rng.below(9)).saturating_sub(4).min(255))
                    } else {
                        (rng.below(BINS), rng.below(BINS))
                    };
                    (cr * BINS + cb) as u16
                })
                .collect();
            let s = Samples { width, height, index };
            let (mut core, mut background) = (BitMask::new(width, height), BitMask::new(width, height));
            for k in 0..width * height {
                let (x, y) = (k % width, k / width);
                core.set(x, y, k % 3 == 0 && rng.below(4) > 0);
                background.set(x, y, rng.below(3) > 0);
            }
            let p = RefitParams { smoothing_bins: sigma, min_core_px: 0, ..RefitParams::default() };
            let (table, _) = table_from_masks(&s, &ratios, &core, &background, 2.0, &p);
            let (mut skin_n, mut non_skin_n) = (vec![0u32; BINS * BINS], vec![0u32; BINS * BINS]);
            for (k, &i) in s.index.iter().enumerate() {
                let (x, y) = (k as u32 % width, k as u32 / width);
                if core.get(x, y) {
                    skin_n[i as usize] += 1;
                } else if background.get(x, y) {
                    non_skin_n[i as usize] += 1;
                }
            }
            let want = frame_model::frame_table(&skin_n, &non_skin_n, &ratios, sigma, p.prior_weight, 2.0);
            assert_ne!(want, SkinTable::from_fn(|_| false), "case {case} marks some skin");
            assert_eq!(table.expect("enough core"), want, "case {case}");
        }
    }

    /// The window test of 64 samples, vector and scalar, on windows at the
    /// chroma plane's edges and corners.
    #[test]
    fn the_window_test_takes_every_sample_in_it() {
        let mut rng = crate::rng::Rng::new(11);
        for window in [[0, 0, 255, 255], [10, 20, 30, 40], [0, 250, 5, 255], [255, 0, 255, 0], [100, 100, 100, 100]] {
            for _ in 0..50 {
                let chunk: Vec<u16> = (0..64)
                    .map(|k| if k % 5 == 0 { (window[3] * BINS + window[2]) as u16 } else { rng.below(BINS * BINS) as u16 })
                    .collect();
                let [cb1, cr1, cb2, cr2] = window;
                let want = chunk.iter().enumerate().fold(0u64, |m, (k, &i)| {
                    let (cb, cr) = (i as usize % BINS, i as usize / BINS);
                    m | ((cb1 <= cb && cb <= cb2 && cr1 <= cr && cr <= cr2) as u64) << k
                });
                for len in [64, 63, 33, 32, 31, 1, 0] {
                    let short = want & crate::vision::simd::valid_bits(len);
                    assert_eq!(within(&chunk[..len], window), short, "{window:?}, {len} samples");
                    assert_eq!(within_scalar(&chunk[..len], window), short, "{window:?}, {len} samples, scalar");
                    #[cfg(target_arch = "x86_64")]
                    if std::arch::is_x86_feature_detected!("avx2") {
                        // SAFETY: AVX2 is present, checked just above.
                        assert_eq!(unsafe { within_avx2(&chunk[..len], window) }, short, "{window:?}, {len} samples, AVX2");
                    }
                }
            }
        }
    }

    #[test]
    fn too_little_skin_keeps_the_base_model() {
        let (model, _) = scene();
        let grey = RgbImage::from_pixel(100, 100, image::Rgb([120, 120, 120]));
        let (table, report) = refit_table(&grey, &model, ChromaGains::default(), 5.0, &RefitParams::default());
        assert!(table.is_none() && !report.applied);
    }
}
