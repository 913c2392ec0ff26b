//! The in-range masks of all object colours in one pass over a frame, with
//! OpenCV's exact 8-bit HSV arithmetic: on CPUs with AVX-512 VBMI as byte
//! thresholds ([`super::hsv_thresholds`]), elsewhere a block screen and the
//! conversion itself, written so the compiler vectorises it.

use image::RgbImage;

use super::color::HSV_SHIFT;
use super::hsv_screen::Screen;
use super::hsv_thresholds::RangeTests;
use super::mask::BitMask;
use super::objects::{HsvRange, ObjectColor};
#[cfg(target_arch = "x86_64")]
use super::simd::{deinterleave_avx2, deinterleave_avx512_vbmi, pack_flags_avx2};
use super::simd::{deinterleave_scalar, pack_flags_scalar, valid_bits, Planes, BLOCK};
use super::skin::{ChromaGains, ChromaTransform};
use super::skin_adapt::{self, Samples};

/// One range as lower bound and span per channel (x in range ⇔
/// x − lo ≤ span in wrapping u8 arithmetic), with its colour.
#[derive(Clone, Copy, Debug)]
struct Bounds {
    color: usize,
    lo: [u8; 3],
    span: [u8; 3],
}

/// What every row of a pass reads, made once per set of colours: the
/// ranges, the screen and the byte thresholds (which take ~0.15 ms to
/// tabulate, so a recording keeps one [`ColorPass`] while its colours stay).
#[derive(Clone, Debug)]
pub struct ColorPass {
    colors: Vec<ObjectColor>,
    ranges: Vec<Bounds>,
    screen: Screen,
    thresholds: RangeTests,
}

impl ColorPass {
    pub fn new(colors: &[ObjectColor]) -> Self {
        Self { colors: colors.to_vec(), ranges: bounds(colors), screen: Screen::new(colors), thresholds: RangeTests::new(colors) }
    }

    /// Whether the pass was made for `colors`.
    pub fn fits(&self, colors: &[ObjectColor]) -> bool {
        self.colors == colors
    }

    pub fn colors(&self) -> &[ObjectColor] {
        &self.colors
    }

    /// The byte thresholds every pixel is decided by on AVX-512 VBMI.
    pub(super) fn thresholds(&self) -> &RangeTests {
        &self.thresholds
    }

    /// The raw in-range mask of every colour (see [`color_masks`]).
    pub fn masks(&self, img: &RgbImage) -> Vec<BitMask> {
        masks_of_pass(img, self, None)
    }

    /// [`Self::masks`], or [`Self::masks_corrected`] under `light`, and
    /// the skin refit's samples of the frame as taken
    /// (`skin_adapt::sample(img, sample_gains)`), the same as the two
    /// passes: on CPUs with AVX-512 VBMI, and with AVX2 when there is no
    /// correction, in one read of the frame, each sampled row's blocks
    /// split into planes once for both (the separate sampling pass cost
    /// ~35 µs more a 700×950 frame on one core with VBMI).
    pub fn masks_and_samples(&self, img: &RgbImage, light: Option<ChromaGains>, sample_gains: ChromaGains) -> (Vec<BitMask>, Samples) {
        #[cfg(target_arch = "x86_64")]
        {
            let t = ChromaTransform::new(sample_gains);
            if super::simd::has_avx512_vbmi() {
                let luts = light.map(super::illuminant::correction_luts);
                let luts = luts.as_ref();
                // SAFETY (both): the CPU supports AVX-512 F, BW, VL and VBMI, checked just above.
                let sampled =
                    |px: &[u8], out: &mut [&mut [u64]], dst: &mut [u16]| unsafe { sampled_row_avx512_vbmi(self, luts, &t, px, out, dst) };
                let plain = |px: &[u8], out: &mut [&mut [u64]]| unsafe { row_avx512_vbmi(self, luts, px, out) };
                return masks_and_samples_of_pass(img, self, &t, sampled, plain);
            }
            // Uncorrected frames only: a correction makes a corrected frame first.
            if light.is_none() && std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY (both): the CPU supports AVX2, checked just above.
                let sampled = |px: &[u8], out: &mut [&mut [u64]], dst: &mut [u16]| unsafe { sampled_row_avx2(self, &t, px, out, dst) };
                let plain = |px: &[u8], out: &mut [&mut [u64]]| unsafe { row_avx2(self, px, out) };
                return masks_and_samples_of_pass(img, self, &t, sampled, plain);
            }
        }
        let masks = match light {
            Some(gains) => self.masks_corrected(img, gains),
            None => self.masks(img),
        };
        (masks, skin_adapt::sample(img, sample_gains))
    }

    /// The masks of `illuminant::corrected(img, gains)`: on CPUs with
    /// AVX-512 VBMI each block is corrected in registers by byte permutes
    /// (no corrected frame is made, which cost more than the pass itself).
    pub fn masks_corrected(&self, img: &RgbImage, gains: super::skin::ChromaGains) -> Vec<BitMask> {
        #[cfg(target_arch = "x86_64")]
        if super::simd::has_avx512_vbmi() {
            return masks_of_pass(img, self, Some(&super::illuminant::correction_luts(gains)));
        }
        self.masks(&super::illuminant::corrected(img, gains))
    }
}

fn bounds(colors: &[ObjectColor]) -> Vec<Bounds> {
    let b = |color: usize, r: &HsvRange| Bounds {
        color,
        lo: [r.h[0], r.s[0], r.v[0]],
        span: [r.h[1].saturating_sub(r.h[0]), r.s[1].saturating_sub(r.s[0]), r.v[1].saturating_sub(r.v[0])],
    };
    colors.iter().enumerate().flat_map(|(c, col)| col.ranges.iter().map(move |r| b(c, r))).collect()
}

/// `round(NUM / d)` in f32, with d clamped to 1..=255.
#[inline(always)]
fn rounded_quotient<const NUM: i32>(d: i32) -> i32 {
    const { assert!(NUM > 0 && NUM < 1 << 21, "NUM must be in 1..2^21") };
    let q = NUM as f32 / d.clamp(1, 255) as f32 + 0.5;
    // SAFETY: 0 < NUM < 2^21 (asserted at compile time) and 1 ≤ d ≤ 255, so
    // q is finite and in 0..2^21 + 1 and fits i32. The unchecked cast is what
    // lets the loop vectorise.
    unsafe { q.to_int_unchecked::<i32>() }
}

/// `TABLES.sdiv[v]` (= round(255·2^12 / v)); for v = 0 any value does, as
/// it is multiplied by diff = 0.
#[inline(always)]
fn sdiv(v: i32) -> i32 {
    rounded_quotient::<{ 255 << HSV_SHIFT }>(v)
}

/// `TABLES.hdiv[d]` (= round(180·2^12 / 6d)); for d = 0 any value does.
#[inline(always)]
fn hdiv(d: i32) -> i32 {
    rounded_quotient::<{ 30 << HSV_SHIFT }>(d)
}

/// H, S, V of one pixel, OpenCV's 8-bit arithmetic.
#[inline(always)]
fn hsv_pixel(r: u8, g: u8, b: u8) -> [u8; 3] {
    let round = 1 << (HSV_SHIFT - 1);
    let (r, g, b) = (r as i32, g as i32, b as i32);
    let v = r.max(g).max(b);
    let diff = v - r.min(g).min(b);
    // OpenCV's division tables, computed in registers (table lookups
    // would be gathers, which the compiler will not vectorise).
    let s = (diff * sdiv(v) + round) >> HSV_SHIFT;
    // Branch-free selects, as OpenCV: all-ones masks where V is R or G.
    let (is_r, is_g) = (-((v == r) as i32), -((v == g) as i32));
    let num = (is_r & (g - b)) | (!is_r & ((is_g & (b - r + 2 * diff)) | (!is_g & (r - g + 4 * diff))));
    let h = (num * hdiv(diff) + round) >> HSV_SHIFT;
    [(h + ((h >> 31) & 180)) as u8, s as u8, v as u8]
}

/// H, S, V of one block of planes into `hsv` (three planes of 64).
#[inline(always)]
#[expect(clippy::needless_range_loop, reason = "indexing six arrays by lane keeps the loop vectorisable")]
fn hsv_block(p: &Planes, hsv: &mut [[u8; BLOCK]; 3]) {
    for k in 0..BLOCK {
        [hsv[0][k], hsv[1][k], hsv[2][k]] = hsv_pixel(p.r[k], p.g[k], p.b[k]);
    }
}

/// [`hsv_block`] of the groups of 8 pixels that hold a bit of `pixels`
/// only; the other groups' entries are left as they were. The AVX2 screen
/// passes about a quarter of the blocks, and not every group of them.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx2")]
fn hsv_groups_avx2(p: &Planes, hsv: &mut [[u8; BLOCK]; 3], pixels: u64) {
    for g in (0..BLOCK / 8).filter(|g| (pixels >> (8 * g)) as u8 != 0) {
        hsv_group_avx2(p, 8 * g, hsv);
    }
}

/// [`hsv_pixel`] of the 8 pixels from `at` (at most 56), in 32-bit lanes:
/// the same integer and f32 operations, so the same bytes.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx2")]
fn hsv_group_avx2(p: &Planes, at: usize, hsv: &mut [[u8; BLOCK]; 3]) {
    use std::arch::x86_64::*;
    assert!(at + 8 <= BLOCK, "a group inside the block");
    // SAFETY: 8-byte loads at `at` ≤ 56 inside the 64-byte planes (asserted).
    let [r, g, b] = [&p.r, &p.g, &p.b].map(|c| _mm256_cvtepu8_epi32(unsafe { _mm_loadl_epi64(c.as_ptr().add(at).cast()) }));
    let v = _mm256_max_epi32(_mm256_max_epi32(r, g), b);
    let diff = _mm256_sub_epi32(v, _mm256_min_epi32(_mm256_min_epi32(r, g), b));
    // round(NUM / d) as `rounded_quotient`: d clamped to 1 (it is ≤ 255).
    let quotient = |num: i32, d: __m256i| {
        let d = _mm256_cvtepi32_ps(_mm256_max_epi32(d, _mm256_set1_epi32(1)));
        _mm256_cvttps_epi32(_mm256_add_ps(_mm256_div_ps(_mm256_set1_ps(num as f32), d), _mm256_set1_ps(0.5)))
    };
    let round = _mm256_set1_epi32(1 << (HSV_SHIFT - 1));
    let scaled = |x: __m256i, q: __m256i| _mm256_srai_epi32::<HSV_SHIFT>(_mm256_add_epi32(_mm256_mullo_epi32(x, q), round));
    let s = scaled(diff, quotient(255 << HSV_SHIFT, v));
    let (is_r, is_g) = (_mm256_cmpeq_epi32(v, r), _mm256_cmpeq_epi32(v, g));
    let at_b = _mm256_add_epi32(_mm256_sub_epi32(r, g), _mm256_slli_epi32::<2>(diff));
    let at_g = _mm256_add_epi32(_mm256_sub_epi32(b, r), _mm256_slli_epi32::<1>(diff));
    let num = _mm256_blendv_epi8(_mm256_blendv_epi8(at_b, at_g, is_g), _mm256_sub_epi32(g, b), is_r);
    let h = scaled(num, quotient(30 << HSV_SHIFT, diff));
    let h = _mm256_add_epi32(h, _mm256_and_si256(_mm256_srai_epi32::<31>(h), _mm256_set1_epi32(180)));
    // Bytes h0–3 s0–3 v0–3 v0–3 | h4–7 s4–7 v4–7 v4–7, then h, s, v in order.
    let bytes = _mm256_packus_epi16(_mm256_packus_epi32(h, s), _mm256_packus_epi32(v, v));
    let hsv8 = _mm256_permutevar8x32_epi32(bytes, _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7));
    let (low, high) = (_mm256_castsi256_si128(hsv8), _mm256_extracti128_si256::<1>(hsv8));
    // SAFETY: 8-byte stores at `at` ≤ 56 inside the 64-byte rows of `hsv` (asserted).
    unsafe {
        _mm_storel_epi64(hsv[0].as_mut_ptr().add(at).cast(), low);
        _mm_storel_epi64(hsv[1].as_mut_ptr().add(at).cast(), _mm_unpackhi_epi64(low, low));
        _mm_storel_epi64(hsv[2].as_mut_ptr().add(at).cast(), high);
    }
}

/// The bits of a block's pixels whose H, S and V lie in one range: byte
/// flags packed by `pack` (the compiler vectorises the flag loop).
#[inline(always)]
fn range_bits_packed(hsv: &[[u8; BLOCK]; 3], r: &Bounds, pack: impl Fn(&[u8; BLOCK]) -> u64) -> u64 {
    let mut flags = [0u8; BLOCK];
    for (k, f) in flags.iter_mut().enumerate() {
        let inside = (hsv[0][k].wrapping_sub(r.lo[0]) <= r.span[0])
            & (hsv[1][k].wrapping_sub(r.lo[1]) <= r.span[1])
            & (hsv[2][k].wrapping_sub(r.lo[2]) <= r.span[2]);
        *f = 0u8.wrapping_sub(inside as u8);
    }
    pack(&flags)
}

/// [`range_bits_packed`] as three byte compares into one mask register
/// (no flag bytes in memory: a masked store read back as a whole cannot be
/// store-forwarded, which had stalled every block the screen passed).
///
/// # Safety
/// The CPU must support AVX-512 F and BW.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f,avx512bw")]
fn range_bits_avx512(hsv: &[[u8; BLOCK]; 3], r: &Bounds) -> u64 {
    use std::arch::x86_64::*;
    (0..3).fold(u64::MAX, |k, ch| {
        // SAFETY: a 64-byte load of a 64-byte array.
        let x = unsafe { _mm512_loadu_si512(hsv[ch].as_ptr().cast()) };
        let d = _mm512_sub_epi8(x, _mm512_set1_epi8(r.lo[ch] as i8));
        _mm512_mask_cmple_epu8_mask(k, d, _mm512_set1_epi8(r.span[ch] as i8))
    })
}

/// One row's masks into `out` (a zeroed row per colour): `screened` splits a block into
/// `planes` and returns its pixel count and the bits of the pixels that may
/// be in a range, or `None` when the screen clears the block (the planes
/// then need not be written); such blocks are skipped. `convert` writes
/// the H, S and V of at least those pixels, and `in_range` gives the bits
/// of a block's pixels inside one range.
#[inline(always)]
fn row_body(
    pass: &ColorPass,
    px: &[u8],
    out: &mut [&mut [u64]],
    mut screened: impl FnMut(&[u8], &mut Planes) -> Option<(usize, u64)>,
    convert: impl Fn(&Planes, &mut [[u8; BLOCK]; 3], u64),
    in_range: impl Fn(&[[u8; BLOCK]; 3], &Bounds) -> u64,
) {
    let mut hsv = [[0u8; BLOCK]; 3];
    let mut planes = Planes::default();
    for (wi, chunk) in px.chunks(BLOCK * 3).enumerate() {
        let Some((n, pixels)) = screened(chunk, &mut planes) else {
            continue;
        };
        convert(&planes, &mut hsv, pixels);
        colour_words(pass, &hsv, n, pixels, out.len(), &in_range, |c, word| out[c][wi] = word);
    }
}

/// `put(c, word)` for colours 0..`colours` in order: the bits of the `pixels`
/// among a block's first `n` whose H, S and V (`hsv`) lie in one of the
/// colour's ranges by `in_range`.
#[inline(always)]
fn colour_words(
    pass: &ColorPass,
    hsv: &[[u8; BLOCK]; 3],
    n: usize,
    pixels: u64,
    colours: usize,
    in_range: impl Fn(&[[u8; BLOCK]; 3], &Bounds) -> u64,
    mut put: impl FnMut(usize, u64),
) {
    for c in 0..colours {
        let bits = pass.ranges.iter().filter(|r| r.color == c).fold(0, |w, r| w | in_range(hsv, r));
        put(c, bits & valid_bits(n) & pixels);
    }
}

/// [`range_bits_packed`] with the AVX2 flag packing: the AVX2 rows' and
/// blocks' range test.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx2")]
fn range_bits_avx2(hsv: &[[u8; BLOCK]; 3], r: &Bounds) -> u64 {
    range_bits_packed(hsv, r, |f| pack_flags_avx2(f))
}

/// A block screen's answer as [`row_body`] takes it: every pixel, or none.
#[inline(always)]
fn whole_block(n: usize, may_hold: bool) -> Option<(usize, u64)> {
    may_hold.then_some((n, u64::MAX))
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn row_avx2(pass: &ColorPass, px: &[u8], out: &mut [&mut [u64]]) {
    row_avx2_sampling(pass, px, out, None)
}

/// [`row_avx2`] of a row the skin refit samples, its samples
/// (`skin_adapt::sample`'s) taken from the same split planes into `samples`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn sampled_row_avx2(pass: &ColorPass, t: &ChromaTransform, px: &[u8], out: &mut [&mut [u64]], samples: &mut [u16]) {
    row_avx2_sampling(pass, px, out, Some((t, samples)))
}

/// [`row_avx2`], and with `sampling` the row's samples by its transform
/// into its destination.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx2")]
fn row_avx2_sampling(pass: &ColorPass, px: &[u8], out: &mut [&mut [u64]], sampling: Option<(&ChromaTransform, &mut [u16])>) {
    let (t, mut dst) = match sampling {
        // The screen sees every block in turn, skipped ones too.
        Some((t, samples)) => (Some(t), Some(samples.chunks_mut(BLOCK / 2))),
        None => (None, None),
    };
    let screened = |c: &[u8], p: &mut Planes| {
        let n = deinterleave_avx2(c, p);
        // Closures here have the function's AVX2: the calls are safe.
        if let (Some(t), Some(d)) = (t, dst.as_mut().and_then(Iterator::next)) {
            skin_adapt::store_block_samples_avx2(t, p, d);
        }
        let pixels = pass.screen.passing_avx2(p, n);
        (pixels != 0).then_some((n, pixels))
    };
    row_body(pass, px, out, screened, |p, hsv, pixels| hsv_groups_avx2(p, hsv, pixels), |hsv, r| range_bits_avx2(hsv, r))
}

/// One block (up to 64 pixels) as the AVX2 rows decide it: `put(c, word)`
/// for every colour c, in order (a word of 0 where the screen clears it).
/// The re-check of a recording's changed blocks on CPUs without AVX-512 VBMI.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(super) fn block_avx2(pass: &ColorPass, px: &[u8], mut put: impl FnMut(usize, u64)) {
    let mut planes = Planes::default();
    let n = deinterleave_avx2(px, &mut planes);
    let pixels = pass.screen.passing_avx2(&planes, n);
    let colours = pass.colors().len();
    if pixels == 0 {
        (0..colours).for_each(|c| put(c, 0));
        return;
    }
    let mut hsv = [[0u8; BLOCK]; 3];
    hsv_groups_avx2(&planes, &mut hsv, pixels);
    colour_words(pass, &hsv, n, pixels, colours, |hsv, r| range_bits_avx2(hsv, r), put);
}

/// [`row_avx2`] compiled for AVX-512: the per-pixel arithmetic runs on
/// 16 lanes of 32 bits, the screen on 32 of 16 bits with compare masks.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vl,avx2")]
fn row_avx512(pass: &ColorPass, px: &[u8], out: &mut [&mut [u64]]) {
    let screened = |c: &[u8], p: &mut Planes| {
        let n = deinterleave_avx2(c, p);
        whole_block(n, pass.screen.may_hold_avx512(p, n))
    };
    row_body(pass, px, out, screened, |p, hsv, _| hsv_block(p, hsv), |hsv, r| range_bits_avx512(hsv, r))
}

/// The row by byte thresholds ([`RangeTests`]): blocks split by byte
/// permutes (a row's last, partial block padded), each pixel corrected by
/// `luts` first when given, 64 pixels per compare, no H or S computed.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vl,avx512vbmi,avx2")]
fn row_avx512_vbmi(pass: &ColorPass, luts: Option<&[[u8; 256]; 3]>, px: &[u8], out: &mut [&mut [u64]]) {
    for (wi, chunk) in px.chunks(BLOCK * 3).enumerate() {
        let mut rgb = deinterleave_avx512_vbmi(chunk);
        if let Some(luts) = luts {
            rgb = [0, 1, 2].map(|k| super::simd::lookup_bytes_avx512_vbmi(rgb[k], &luts[k]));
        }
        pass.thresholds.block_avx512_vbmi(rgb, chunk.len() / 3, |c, bits| out[c][wi] |= bits);
    }
}

/// [`row_avx512_vbmi`] of a row the skin refit samples, its samples
/// (`skin_adapt::sample`'s, of the uncorrected pixels) taken from the same
/// split planes into `samples`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vl,avx512vbmi,avx2")]
fn sampled_row_avx512_vbmi(
    pass: &ColorPass,
    luts: Option<&[[u8; 256]; 3]>,
    t: &ChromaTransform,
    px: &[u8],
    out: &mut [&mut [u64]],
    samples: &mut [u16],
) {
    // The body of `row_avx512_vbmi` again: the mask writes stay inlined
    // only where the closure is made in the row's own loop.
    for (wi, (chunk, dst)) in px.chunks(BLOCK * 3).zip(samples.chunks_mut(BLOCK / 2)).enumerate() {
        let mut rgb = deinterleave_avx512_vbmi(chunk);
        skin_adapt::store_block_samples_avx512(t, super::simd::even_lanes_avx512_vbmi(rgb), dst);
        if let Some(luts) = luts {
            rgb = [0, 1, 2].map(|k| super::simd::lookup_bytes_avx512_vbmi(rgb[k], &luts[k]));
        }
        pass.thresholds.block_avx512_vbmi(rgb, chunk.len() / 3, |c, bits| out[c][wi] |= bits);
    }
}

/// One row's masks; `luts` (given on CPUs with AVX-512 VBMI only)
/// correct each pixel first.
pub(super) fn row(pass: &ColorPass, luts: Option<&[[u8; 256]; 3]>, px: &[u8], out: &mut [&mut [u64]]) {
    #[cfg(target_arch = "x86_64")]
    if super::simd::has_avx512_vbmi() {
        // SAFETY: the CPU supports AVX-512 F, BW, VL and VBMI, checked just above.
        return unsafe { row_avx512_vbmi(pass, luts, px, out) };
    }
    debug_assert!(luts.is_none(), "corrected in registers on AVX-512 VBMI only");
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512bw")
        && std::arch::is_x86_feature_detected!("avx512vl")
    {
        // SAFETY: the CPU supports AVX-512 F, BW and VL, checked just above.
        return unsafe { row_avx512(pass, px, out) };
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { row_avx2(pass, px, out) };
    }
    row_body(pass, px, out, scalar_screened(pass), |p, hsv, _| hsv_block(p, hsv), scalar_in_range)
}

/// The portable range test.
fn scalar_in_range(hsv: &[[u8; BLOCK]; 3], r: &Bounds) -> u64 {
    range_bits_packed(hsv, r, pack_flags_scalar)
}

/// The portable split and screen.
fn scalar_screened(pass: &ColorPass) -> impl Fn(&[u8], &mut Planes) -> Option<(usize, u64)> + '_ {
    |c, p| {
        let n = deinterleave_scalar(c, p);
        whole_block(n, pass.screen.may_hold(p, n, pack_flags_scalar))
    }
}

/// The raw in-range mask of every colour (a pixel is in a colour when any of
/// its ranges holds its H, S and V, bounds included).
pub fn color_masks(img: &RgbImage, colors: &[ObjectColor]) -> Vec<BitMask> {
    ColorPass::new(colors).masks(img)
}

/// [`color_masks`] of `illuminant::corrected(img, gains)`.
pub fn color_masks_corrected(img: &RgbImage, colors: &[ObjectColor], gains: super::skin::ChromaGains) -> Vec<BitMask> {
    ColorPass::new(colors).masks_corrected(img, gains)
}

fn masks_of_pass(img: &RgbImage, pass: &ColorPass, luts: Option<&[[u8; 256]; 3]>) -> Vec<BitMask> {
    let (w, h) = (img.width(), img.height());
    let mut masks: Vec<BitMask> = pass.colors.iter().map(|_| BitMask::new(w, h)).collect();
    if w == 0 || h == 0 || pass.colors.is_empty() {
        return masks;
    }
    let k = pass.colors.len();
    super::rows::zip_rows(&mut mask_rows(&mut masks, h), k, img.as_raw(), w as usize * 3, 16, |out, px| row(pass, luts, px, out));
    masks
}

/// The masks' rows in place, image row by image row: colour c of row y at y·k + c.
fn mask_rows(masks: &mut [BitMask], height: u32) -> Vec<&mut [u64]> {
    let wpr = masks.first().map_or(1, |m| m.words_per_row().max(1));
    let mut by_mask: Vec<_> = masks.iter_mut().map(|m| m.words_mut().chunks_exact_mut(wpr)).collect();
    let mut rows: Vec<&mut [u64]> = Vec::with_capacity(height as usize * by_mask.len());
    for _ in 0..height {
        rows.extend(by_mask.iter_mut().filter_map(|m| m.next()));
    }
    rows
}

/// [`masks_of_pass`] that also takes the skin refit's samples on the rows
/// it samples (row pairs: the first by `sampled`, which also takes its
/// samples, the second by `plain`).
#[cfg(target_arch = "x86_64")]
fn masks_and_samples_of_pass(
    img: &RgbImage,
    pass: &ColorPass,
    t: &ChromaTransform,
    sampled: impl Fn(&[u8], &mut [&mut [u64]], &mut [u16]) + Sync,
    plain: impl Fn(&[u8], &mut [&mut [u64]]) + Sync,
) -> (Vec<BitMask>, Samples) {
    use rayon::prelude::*;
    let (w, h) = (img.width(), img.height());
    let mut masks: Vec<BitMask> = pass.colors.iter().map(|_| BitMask::new(w, h)).collect();
    let mut samples = Samples::for_frame(w, h);
    if w == 0 || h == 0 || pass.colors.is_empty() {
        return (masks, skin_adapt::sample_with(img, t, samples));
    }
    let (k, row_bytes) = (pass.colors.len(), w as usize * 3);
    let mut rows = mask_rows(&mut masks, h);
    let pairs = rows.chunks_mut(2 * k).zip(img.as_raw().chunks(2 * row_bytes));
    let pair = |out: &mut [&mut [u64]], px: &[u8], dst: &mut [u16]| {
        let (first, second) = out.split_at_mut(k);
        sampled(&px[..row_bytes], first, dst);
        if px.len() > row_bytes {
            plain(&px[row_bytes..], second);
        }
    };
    if rayon::current_num_threads() <= 1 {
        pairs.for_each(|(out, px)| pair(out, px, samples.next_row()));
    } else {
        let len = samples.row_len();
        let all = samples.all_rows();
        let par = rows.par_chunks_mut(2 * k).zip(img.as_raw().par_chunks(2 * row_bytes)).zip(all.par_chunks_mut(len));
        par.with_min_len(8).for_each(|((out, px), dst)| pair(out, px, dst));
    }
    (masks, samples)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::color::rgb_to_hsv;
    use crate::vision::objects::default_colors;

    #[test]
    fn register_divisions_equal_opencv_tables() {
        use crate::vision::color::TABLES;
        for i in 1..256 {
            assert_eq!(sdiv(i), TABLES.sdiv[i as usize], "sdiv[{i}]");
            assert_eq!(hdiv(i), TABLES.hdiv[i as usize], "hdiv[{i}]");
        }
    }

    #[test]
    fn agrees_with_scalar_hsv_on_every_pixel() {
        // Pseudo-random colours plus greys and primaries, 130 wide to cross words.
        let mut x = 12345u64;
        let img = RgbImage::from_fn(130, 97, |i, j| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            if (i + j) % 11 == 0 {
                let v = (x % 256) as u8;
                image::Rgb([v, v, v])
            } else {
                image::Rgb([(x >> 8) as u8, (x >> 16) as u8, (x >> 24) as u8])
            }
        });
        let colors = default_colors();
        let masks = color_masks(&img, &colors);
        for (c, color) in colors.iter().enumerate() {
            for (px, py, p) in img.enumerate_pixels() {
                let hsv = rgb_to_hsv(p.0[0], p.0[1], p.0[2]);
                let want = color.ranges.iter().any(|r| r.contains(hsv.h, hsv.s, hsv.v));
                assert_eq!(masks[c].get(px, py), want, "{} at ({px}, {py}) {:?} {hsv:?}", color.name, p.0);
            }
        }
    }

    /// The 8-lane conversion equals `rgb_to_hsv` (OpenCV's tables) on the
    /// whole RGB cube, each group written where it belongs and nowhere else.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn group_conversion_equals_opencv_on_the_whole_cube() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let mut p = Planes::default();
        for first in (0..1u32 << 24).step_by(64) {
            for k in 0..64 {
                [p.r[k], p.g[k], p.b[k], _] = (first + k as u32).to_le_bytes();
            }
            // Groups 1 and 6 only: the others keep their marker bytes.
            let mut hsv = [[7u8; BLOCK]; 3];
            // SAFETY: AVX2 is present, checked above.
            unsafe { hsv_groups_avx2(&p, &mut hsv, 1 << 8 | 1 << 55) };
            (0..BLOCK).for_each(|k| {
                let want = if (8..16).contains(&k) || (48..56).contains(&k) {
                    let c = rgb_to_hsv(p.r[k], p.g[k], p.b[k]);
                    [c.h, c.s, c.v]
                } else {
                    [7; 3]
                };
                assert_eq!([hsv[0][k], hsv[1][k], hsv[2][k]], want, "rgb {:06x}", first + k as u32);
            });
        }
    }

    mod props {
        use super::*;
        use proptest::prelude::*;

        fn rows(v: &mut [Vec<u64>]) -> Vec<&mut [u64]> {
            v.iter_mut().map(|r| r.as_mut_slice()).collect()
        }

        /// An image of any size up to 150×6 (words crossed, ragged tails)
        /// with any pixels.
        fn arbitrary_image() -> impl Strategy<Value = RgbImage> {
            (1u32..150, 1u32..7).prop_flat_map(|(w, h)| {
                proptest::collection::vec(any::<u8>(), (w * h * 3) as usize)
                    .prop_map(move |v| RgbImage::from_raw(w, h, v).expect("w·h·3 bytes"))
            })
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(200))]
            /// The vector pass equals OpenCV's HSV conversion tested pixel by pixel.
            #[test]
            fn masks_equal_per_pixel_hsv(img in arbitrary_image()) {
                let colors = default_colors();
                let masks = color_masks(&img, &colors);
                for (c, color) in colors.iter().enumerate() {
                    for (px, py, p) in img.enumerate_pixels() {
                        let hsv = rgb_to_hsv(p.0[0], p.0[1], p.0[2]);
                        let want = color.ranges.iter().any(|r| r.contains(hsv.h, hsv.s, hsv.v));
                        prop_assert_eq!(masks[c].get(px, py), want);
                    }
                }
            }

            /// Correcting in registers gives the masks of the corrected frame.
            #[test]
            fn corrected_in_registers_equals_the_corrected_frame(img in arbitrary_image(), gains in [0.25f32..1.95, 0.25f32..1.95, 0.25f32..1.95]) {
                let (colors, gains) = (default_colors(), crate::vision::skin::ChromaGains { rgb: gains });
                let want = color_masks(&crate::vision::illuminant::corrected(&img, gains), &colors);
                prop_assert_eq!(color_masks_corrected(&img, &colors, gains), want);
            }

            /// The fused pass gives the two passes' masks and samples, with
            /// and without light, on one thread and on two (sizes with odd
            /// rows and ragged blocks).
            #[test]
            fn masks_and_samples_equal_the_two_passes(
                img in arbitrary_image(),
                gains in [0.25f32..1.95, 0.25f32..1.95, 0.25f32..1.95],
                light in any::<bool>(),
            ) {
                let (colors, gains) = (default_colors(), ChromaGains { rgb: gains });
                let pass = ColorPass::new(&colors);
                let light = light.then_some(gains);
                let masks = match light {
                    Some(g) => pass.masks_corrected(&img, g),
                    None => pass.masks(&img),
                };
                let want = (masks, skin_adapt::sample(&img, gains));
                for threads in [1, 2] {
                    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a pool");
                    prop_assert_eq!(&pool.install(|| pass.masks_and_samples(&img, light, gains)), &want, "{} thread(s)", threads);
                }
            }

            /// The AVX2 and AVX-512 rows equal the scalar row word for word.
            #[cfg(target_arch = "x86_64")]
            #[test]
            fn vector_rows_equal_scalar_row(img in arbitrary_image()) {
                let avx512 = std::arch::is_x86_feature_detected!("avx512bw") && std::arch::is_x86_feature_detected!("avx512vl");
                if std::arch::is_x86_feature_detected!("avx2") {
                    let colors = default_colors();
                    let (k, wpr) = (colors.len(), (img.width() as usize).div_ceil(64));
                    let pass = ColorPass::new(&colors);
                    let fresh = || vec![vec![0u64; wpr]; k];
                    for px in img.as_raw().chunks_exact(img.width() as usize * 3) {
                        let (mut a, mut b, mut c) = (fresh(), fresh(), fresh());
                        row_body(&pass, px, &mut rows(&mut a), scalar_screened(&pass), |p, hsv, _| hsv_block(p, hsv), scalar_in_range);
                        // SAFETY: AVX2 is present, checked above.
                        unsafe { row_avx2(&pass, px, &mut rows(&mut b)) };
                        prop_assert_eq!(&a, &b);
                        if avx512 {
                            // SAFETY: AVX-512 F, BW and VL are present, checked above.
                            unsafe { row_avx512(&pass, px, &mut rows(&mut c)) };
                            prop_assert_eq!(&a, &c);
                        }
                        if crate::vision::simd::has_avx512_vbmi() {
                            let mut d = fresh();
                            // SAFETY: AVX-512 F, BW, VL and VBMI are present, checked above.
                            unsafe { row_avx512_vbmi(&pass, None, px, &mut rows(&mut d)) };
                            prop_assert_eq!(&a, &d);
                        }
                    }
                }
            }
        }
    }
}
