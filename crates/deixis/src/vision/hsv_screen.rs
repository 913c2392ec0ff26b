//! A cheap test that a block of pixels holds no pixel of any object colour,
//! so the HSV pass can skip it. It never rejects a pixel that is in a range
//! (it is a superset test): the masks stay exactly those of the full pass.
//!
//! Per pixel it needs no division. Hue is `base + 30·num/diff` rounded
//! (OpenCV's sextants: base 0, 60, 120 where V is R, G, B), so "hue in
//! [a, b]" becomes `30·num ≥ (a − base)·diff` and `30·num ≤ (b − base)·diff`;
//! S ≥ s₀ becomes `255·diff ≥ (s₀ − 1)·V`. The ranges' hue intervals are
//! merged per sextant into two slots, each with the lowest S bound of what
//! it holds. The one-unit slack covers
//! OpenCV's rounded division tables (their error stays under 0.81 in H and
//! 0.56 in S). Everything fits 16-bit lanes.
//!
//! The AVX-512 rows and the portable one screen so; the AVX2 rows use the
//! slots coarsened to bit tables read by byte shuffles ([`coarse`]), and on
//! CPUs with AVX-512 VBMI the pass decides every pixel exactly by byte
//! thresholds instead ([`super::hsv_thresholds`]).

mod coarse;

use super::objects::{HsvRange, ObjectColor};
use super::simd::{Planes, BLOCK};

/// Hue intervals kept per sextant; more are merged into their hull.
const SLOTS: usize = 2;
/// An interval no pixel with diff > 0 meets, and of diff = 0 only black
/// (its S bound needs 255·diff ≥ 255·V).
const EMPTY: Slot = Slot { lo: 31, hi: -31, s_lo: 255 };

/// Pixels of one sextant with `lo ≤ 30·num/diff ≤ hi` and S ≥ `s_lo` + 1
/// (`s_lo` the least of the ranges merged into it, less one).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Slot {
    lo: i16,
    hi: i16,
    s_lo: i16,
}

/// The screen of a set of colours.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Screen {
    /// Per sextant (V is R, G, B), up to [`SLOTS`] intervals of `30·num/diff`.
    hue: [[Slot; SLOTS]; 3],
    /// `255·diff ≤ s_hi·V`.
    s_hi: u16,
    v: [u8; 2],
    /// The slots coarsened to bit tables: the AVX2 rows' screen.
    coarse: coarse::CoarseScreen,
}

/// The intervals of `x − base` (x = 30·num/diff) where a pixel of sextant
/// `sextant` may have a hue in `r.h`.
fn sextant_intervals(r: &HsvRange, sextant: usize) -> Vec<(i32, i32, i32)> {
    let (lo, hi) = (r.h[0] as i32, r.h[1] as i32);
    let base = 60 * sextant as i32;
    // OpenCV's hue of the sextant before wrapping, with one unit of slack.
    let (h_min, h_max) = (base - 31, base + 31);
    let mut hues = Vec::new();
    let mut add = |a: i32, b: i32| {
        let (a, b) = (a.max(h_min), b.min(h_max));
        if a <= b {
            hues.push((a - 1 - base, b + 1 - base));
        }
    };
    add(lo, hi);
    if sextant == 0 {
        // Negative hues of the red sextant are stored as h + 180.
        add(lo - 180, hi - 180);
    }
    let s_lo = r.s[0].saturating_sub(1) as i32;
    hues.into_iter().map(|(a, b)| (a.clamp(-31, 31), b.clamp(-31, 31), s_lo)).collect()
}

/// Sorted, overlapping ones merged, then the closest merged until `SLOTS`
/// remain; a merged slot keeps the lower S bound.
fn merged(mut v: Vec<(i32, i32, i32)>) -> [Slot; SLOTS] {
    v.sort_unstable();
    let mut out: Vec<(i32, i32, i32)> = Vec::new();
    for (a, b, s) in v {
        match out.last_mut() {
            Some(last) if a <= last.1 + 1 => (last.1, last.2) = (last.1.max(b), last.2.min(s)),
            _ => out.push((a, b, s)),
        }
    }
    while out.len() > SLOTS {
        let i = (0..out.len() - 1).min_by_key(|&i| out[i + 1].0 - out[i].1).unwrap_or(0);
        (out[i].1, out[i].2) = (out[i].1.max(out[i + 1].1), out[i].2.min(out[i + 1].2));
        out.remove(i + 1);
    }
    let mut slots = [EMPTY; SLOTS];
    for (slot, (lo, hi, s_lo)) in slots.iter_mut().zip(out) {
        *slot = Slot { lo: lo as i16, hi: hi as i16, s_lo: s_lo as i16 };
    }
    slots
}

impl Screen {
    pub fn new(colors: &[ObjectColor]) -> Self {
        let ranges: Vec<&HsvRange> = colors.iter().flat_map(|c| &c.ranges).collect();
        let hue = [0, 1, 2].map(|s| merged(ranges.iter().flat_map(|r| sextant_intervals(r, s)).collect()));
        let s_hi = ranges.iter().map(|r| r.s[1]).max().unwrap_or(255) as u16 + 1;
        let v = [ranges.iter().map(|r| r.v[0]).min().unwrap_or(0), ranges.iter().map(|r| r.v[1]).max().unwrap_or(255)];
        Self { hue, s_hi, v, coarse: coarse::CoarseScreen::new(&hue) }
    }

    /// False when none of the first `n` pixels of `p` can be in a range;
    /// `pack` turns 64 flag bytes into a word. Written lane by lane with
    /// masks instead of branches, and into an array (an early exit would
    /// keep it scalar), so that it compiles to 16-bit vector arithmetic.
    #[inline(always)]
    #[expect(clippy::needless_range_loop, reason = "indexing four arrays by lane keeps the loop vectorisable")]
    pub fn may_hold(&self, p: &Planes, n: usize, pack: impl Fn(&[u8; BLOCK]) -> u64) -> bool {
        let mut flags = [0u8; BLOCK];
        for k in 0..BLOCK {
            flags[k] = self.lane(p.r[k] as i16, p.g[k] as i16, p.b[k] as i16) as u8;
        }
        flags[n..].fill(0);
        pack(&flags) != 0
    }

    /// [`Self::may_hold`] in AVX-512 registers: 32 pixels per 16-bit
    /// vector, the lane tests as compare masks (no flag bytes to pack).
    ///
    /// # Safety
    /// The CPU must support AVX-512 F and BW.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx512f,avx512bw")]
    pub fn may_hold_avx512(&self, p: &Planes, n: usize) -> bool {
        self.block_may_hold_avx512(super::simd::load_planes_avx512(p), n)
    }

    /// [`Self::may_hold_avx512`] of a block already in registers (its
    /// first `n` pixels).
    ///
    /// # Safety
    /// The CPU must support AVX-512 F and BW.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx512f,avx512bw")]
    pub fn block_may_hold_avx512(&self, [r, g, b]: [std::arch::x86_64::__m512i; 3], n: usize) -> bool {
        use std::arch::x86_64::{_mm512_castsi512_si256 as low, _mm512_extracti64x4_epi64 as high};
        let lanes =
            self.lanes_avx512(low(r), low(g), low(b)) as u64 | (self.lanes_avx512(high::<1>(r), high::<1>(g), high::<1>(b)) as u64) << 32;
        lanes & super::simd::valid_bits(n) != 0
    }

    /// [`Self::lane`] for 32 pixels: bit k set when pixel k may be in a range.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx512f,avx512bw")]
    fn lanes_avx512(&self, r: std::arch::x86_64::__m256i, g: std::arch::x86_64::__m256i, b: std::arch::x86_64::__m256i) -> u32 {
        use std::arch::x86_64::*;
        let (r, g, b) = (_mm512_cvtepu8_epi16(r), _mm512_cvtepu8_epi16(g), _mm512_cvtepu8_epi16(b));
        let v = _mm512_max_epi16(_mm512_max_epi16(r, g), b);
        let diff = _mm512_sub_epi16(v, _mm512_min_epi16(_mm512_min_epi16(r, g), b));
        let is_r = _mm512_cmpeq_epi16_mask(v, r);
        let is_g = !is_r & _mm512_cmpeq_epi16_mask(v, g);
        // Per lane the value of its sextant: B's, overwritten where G, then R.
        let pick = |at_b: i16, at_g: i16, at_r: i16| {
            let x = _mm512_mask_mov_epi16(_mm512_set1_epi16(at_b), is_g, _mm512_set1_epi16(at_g));
            _mm512_mask_mov_epi16(x, is_r, _mm512_set1_epi16(at_r))
        };
        let num = _mm512_mask_mov_epi16(
            _mm512_mask_mov_epi16(_mm512_sub_epi16(r, g), is_g, _mm512_sub_epi16(b, r)),
            is_r,
            _mm512_sub_epi16(g, b),
        );
        let t = _mm512_mullo_epi16(num, _mm512_set1_epi16(30));
        let d255 = _mm512_mullo_epi16(diff, _mm512_set1_epi16(255));
        let mut hue = 0u32;
        for k in 0..SLOTS {
            let [a, gs, bs] = [self.hue[0][k], self.hue[1][k], self.hue[2][k]];
            let lo = _mm512_mullo_epi16(pick(bs.lo, gs.lo, a.lo), diff);
            let hi = _mm512_mullo_epi16(pick(bs.hi, gs.hi, a.hi), diff);
            let s_lo = _mm512_mullo_epi16(pick(bs.s_lo, gs.s_lo, a.s_lo), v);
            let m = _mm512_mask_cmple_epi16_mask(_mm512_cmpge_epi16_mask(t, lo), t, hi);
            hue |= _mm512_mask_cmpge_epu16_mask(m, d255, s_lo);
        }
        let s_hi = _mm512_mullo_epi16(_mm512_set1_epi16(self.s_hi as i16), v);
        let in_s = _mm512_mask_cmple_epu16_mask(hue, d255, s_hi);
        let in_v = _mm512_mask_cmpge_epi16_mask(in_s, v, _mm512_set1_epi16(self.v[0] as i16));
        _mm512_mask_cmple_epi16_mask(in_v, v, _mm512_set1_epi16(self.v[1] as i16))
    }

    /// A looser [`Self::may_hold`] for CPUs with AVX2 only, per pixel: the
    /// coarse tables alone, 32 pixels per shuffle, bit k set where pixel k
    /// of the first `n` may be in a range. They clear three blocks in four
    /// of the authors' frames (the 16-bit test five in six), and deciding
    /// the pixels they pass exactly costs less than the 16-bit test.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx2")]
    pub fn passing_avx2(&self, p: &Planes, n: usize) -> u64 {
        self.coarse.passing_avx2(p, n)
    }

    /// Whether one pixel may be in a range.
    pub fn pixel(&self, r: u8, g: u8, b: u8) -> bool {
        self.lane(r as i16, g as i16, b as i16) != 0
    }

    /// −1 (all ones) when the pixel may be in a range, else 0.
    #[inline(always)]
    fn lane(&self, r: i16, g: i16, b: i16) -> i16 {
        let v = r.max(g).max(b);
        let diff = v - r.min(g).min(b);
        // All-ones masks of the sextant, with OpenCV's priority R, G, B.
        let is_r = -((v == r) as i16);
        let is_g = !is_r & -((v == g) as i16);
        let is_b = !is_r & !is_g;
        let t = 30 * ((is_r & (g - b)) | (is_g & (b - r)) | (is_b & (r - g)));
        // 255·diff and s·V reach 65 280: compared as unsigned 16-bit.
        let (d255, v16) = ((diff as u16).wrapping_mul(255), v as u16);
        let mut hue = 0i16;
        for k in 0..SLOTS {
            let [a, b, c] = [self.hue[0][k], self.hue[1][k], self.hue[2][k]];
            let lo = (is_r & a.lo) | (is_g & b.lo) | (is_b & c.lo);
            let hi = (is_r & a.hi) | (is_g & b.hi) | (is_b & c.hi);
            let s_lo = ((is_r & a.s_lo) | (is_g & b.s_lo) | (is_b & c.s_lo)) as u16;
            hue |= -(((t >= lo * diff) & (t <= hi * diff) & (d255 >= s_lo.wrapping_mul(v16))) as i16);
        }
        let s = d255 <= self.s_hi.wrapping_mul(v16);
        let in_v = (v >= self.v[0] as i16) & (v <= self.v[1] as i16);
        hue & -((s & in_v) as i16)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::color::rgb_to_hsv;
    use crate::vision::objects::{arbitrary_range, default_colors, Morph};
    use proptest::prelude::*;

    fn in_any(colors: &[ObjectColor], r: u8, g: u8, b: u8) -> bool {
        let hsv = rgb_to_hsv(r, g, b);
        colors.iter().flat_map(|c| &c.ranges).any(|x| x.contains(hsv.h, hsv.s, hsv.v))
    }

    #[test]
    fn passes_every_pixel_of_the_default_colours_and_rejects_most_others() {
        let colors = default_colors();
        let screen = Screen::new(&colors);
        let (mut kept, mut rejected) = (0u64, 0u64);
        for r in (0..=255u8).step_by(3) {
            for g in 0..=255u8 {
                for b in (0..=255u8).step_by(2) {
                    let pass = screen.pixel(r, g, b);
                    assert!(pass || !in_any(&colors, r, g, b), "({r}, {g}, {b}) is in a range but was screened out");
                    if !in_any(&colors, r, g, b) {
                        if pass {
                            kept += 1
                        } else {
                            rejected += 1
                        }
                    }
                }
            }
        }
        assert!(rejected > 2 * kept, "{rejected} rejected, {kept} kept needlessly");
        // The blue table, the white wall and the dark clothes of the authors'
        // frames, and the wall under the re-enactment's warm light (yellow's
        // hue, below yellow's S: each slot keeps its own S bound).
        assert!(!screen.pixel(60, 90, 200) && !screen.pixel(215, 220, 225) && !screen.pixel(25, 24, 30));
        assert!(!screen.pixel(223, 187, 131) && !screen.pixel(209, 175, 126));
    }

    /// Every pixel of the RGB cube, for ranges at the sextants' edges, at
    /// the wrap of red, and at the ends of S and V.
    #[test]
    fn never_rejects_a_pixel_in_edge_ranges() {
        type Hsv = ([u8; 2], [u8; 2], [u8; 2]);
        let sets: [&[Hsv]; 8] = [
            &[([0, 0], [0, 255], [0, 255])],
            &[([180, 180], [1, 255], [0, 255])],
            &[([29, 31], [200, 255], [0, 255]), ([89, 91], [0, 40], [0, 255])],
            &[([149, 151], [0, 255], [250, 255])],
            &[([0, 180], [255, 255], [0, 255])],
            &[([10, 160], [0, 0], [0, 255])],
            &[([59, 61], [100, 120], [0, 5]), ([119, 121], [1, 2], [0, 255])],
            &[([170, 5], [50, 255], [10, 255]), ([30, 30], [128, 128], [128, 128])],
        ];
        for set in sets {
            let ranges = set.iter().map(|&(h, s, v)| HsvRange::new(h, s, v)).collect();
            let colors = vec![ObjectColor { name: "x".into(), ranges, erode: Morph::NONE, dilate: Morph::NONE }];
            let screen = Screen::new(&colors);
            for rgb in 0..1u32 << 24 {
                let [r, g, b, _] = rgb.to_le_bytes();
                assert!(screen.pixel(r, g, b) || !in_any(&colors, r, g, b), "{set:?}: ({r}, {g}, {b}) screened out");
            }
        }
    }

    /// The AVX-512 lanes decide every pixel of the RGB cube as the scalar
    /// lane does, for the default colours and the edge ranges above.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn vector_lanes_equal_the_scalar_lane_on_the_whole_cube() {
        use std::arch::x86_64::_mm256_loadu_si256;
        if !(std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512bw")) {
            return;
        }
        let edge = [
            HsvRange::new([0, 0], [0, 255], [0, 255]),
            HsvRange::new([170, 5], [50, 255], [10, 255]),
            HsvRange::new([89, 91], [0, 40], [250, 255]),
        ];
        let edge = vec![ObjectColor { name: "x".into(), ranges: edge.to_vec(), erode: Morph::NONE, dilate: Morph::NONE }];
        for colors in [default_colors(), edge] {
            let screen = Screen::new(&colors);
            let mut p = Planes::default();
            for first in (0..1u32 << 24).step_by(32) {
                for k in 0..32 {
                    [p.r[k], p.g[k], p.b[k], _] = (first + k as u32).to_le_bytes();
                }
                // SAFETY: AVX-512 F and BW are present (checked above); 32-byte loads of 64-byte planes.
                let bits = unsafe {
                    screen.lanes_avx512(
                        _mm256_loadu_si256(p.r.as_ptr().cast()),
                        _mm256_loadu_si256(p.g.as_ptr().cast()),
                        _mm256_loadu_si256(p.b.as_ptr().cast()),
                    )
                };
                let want = (0..32).fold(0u32, |w, k| w | (screen.pixel(p.r[k], p.g[k], p.b[k]) as u32) << k);
                assert_eq!(bits, want, "pixels from {first:06x}");
            }
        }
        // The block test: the lanes of both halves, past `n` ignored (black is in no default colour).
        let (screen, mut q) = (Screen::new(&default_colors()), Planes::default());
        (q.r[40], q.g[40], q.b[40]) = (255, 0, 0);
        // SAFETY: AVX-512 F and BW are present, checked above.
        assert!(unsafe { screen.may_hold_avx512(&q, 41) } && !unsafe { screen.may_hold_avx512(&q, 40) });
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// Whatever the ranges, no pixel in one is screened out (every 7th
        /// pixel of the cube, offset by the case).
        #[test]
        fn never_rejects_a_pixel_in_a_range(ranges in proptest::collection::vec(arbitrary_range(), 1..5), offset in 0u32..7) {
            let colors = vec![ObjectColor { name: "x".into(), ranges, erode: Morph::NONE, dilate: Morph::NONE }];
            let screen = Screen::new(&colors);
            for rgb in (offset..1u32 << 24).step_by(7) {
                let [r, g, b, _] = rgb.to_le_bytes();
                prop_assert!(screen.pixel(r, g, b) || !in_any(&colors, r, g, b), "({}, {}, {}) screened out", r, g, b);
            }
        }
    }
}
