//! HSV range tests as byte thresholds: exactly OpenCV's 8-bit conversion
//! followed by [`HsvRange::contains`], without computing H or S.
//!
//! A pixel's V is its largest channel and diff its spread; its sextant k is
//! 0, 1, 2 where V is R, G, B (in that priority) and its hue numerator
//! n = G − B, B − R, R − G lies in −diff..=diff. OpenCV's H is
//! `((n + 2k·diff)·hdiv[diff] + 2¹¹) >> 12`, plus 180 when negative, and S
//! is `(diff·sdiv[V] + 2¹¹) >> 12`. For a fixed diff H rises with n, so the
//! n whose H lies in a range form at most two intervals (one each side of
//! the wrap); for a fixed V S rises with diff, so the diffs whose S lies in
//! a range form one. Tabulated over the 256 diffs (or Vs), an interval's
//! ends are bytes compared with bytes of the pixel: n ∈ [lo, hi] is
//! `max(n, 0) ∈ [max(lo, 0), max(hi, 0)]` and `max(−n, 0) ∈ [max(−hi, 0), max(−lo, 0)]`,
//! the two saturating differences of the sextant's channels. So 64 pixels
//! are tested per instruction and no division is done.

use super::color::{HSV_SHIFT, TABLES};
use super::objects::{HsvRange, ObjectColor};

/// A bound on a byte `x` that depends on a byte `i` of the same pixel
/// (its diff or its V).
#[derive(Clone, Debug, PartialEq)]
enum Bound {
    /// No `x` that can occur with any `i` fails it.
    Any,
    /// The same for every `i`.
    Const(u8),
    Table(Box<[u8; 256]>),
}

impl Bound {
    /// The simplest bound equal to `t`; `holds(i, t_i)` says no `x` that
    /// can occur with `i` fails `t_i`.
    fn of(t: [u8; 256], holds: impl Fn(usize, u8) -> bool) -> Self {
        if t.iter().enumerate().all(|(i, &x)| holds(i, x)) {
            Bound::Any
        } else if t.iter().all(|&x| x == t[0]) {
            Bound::Const(t[0])
        } else {
            Bound::Table(Box::new(t))
        }
    }

    /// A lower bound: 0 never fails.
    fn lower(t: [u8; 256]) -> Self {
        Self::of(t, |_, x| x == 0)
    }

    /// An upper bound on a byte that never exceeds `i` (|n| and diff ≤
    /// diff, diff ≤ V): `t_i ≥ i` never fails.
    fn upper(t: [u8; 256]) -> Self {
        Self::of(t, |i, x| x as usize >= i)
    }

    fn at(&self, i: u8) -> Option<u8> {
        match self {
            Bound::Any => None,
            Bound::Const(c) => Some(*c),
            Bound::Table(t) => Some(t[i as usize]),
        }
    }
}

/// n ∈ [lo, hi] per diff, as bounds on `max(n, 0)` and `max(−n, 0)`.
#[derive(Clone, Debug, PartialEq)]
struct NumInterval {
    pos: [Bound; 2],
    neg: [Bound; 2],
}

/// One range's test.
#[derive(Clone, Debug, PartialEq)]
struct RangeTest {
    color: usize,
    v: [u8; 2],
    /// `s[0][V] ≤ diff ≤ s[1][V]`.
    s: [Bound; 2],
    /// Per sextant, the intervals of n (none: no pixel of it is in the range).
    hue: [Vec<NumInterval>; 3],
}

/// The tests of every range of a set of colours, with a prefilter (V in
/// any range, diff at least the least S bound) that decides most blocks.
#[derive(Clone, Debug, PartialEq)]
pub struct RangeTests {
    /// Each range less the bounds the prefilter already tests.
    ranges: Vec<RangeTest>,
    v: [u8; 2],
    diff_floor: Bound,
}

const ROUND: i32 = 1 << (HSV_SHIFT - 1);

/// OpenCV's H of sextant `k` before the wrap, for spread `d` and numerator `n`.
fn raw_hue(k: usize, d: i32, n: i32) -> i32 {
    ((n + 2 * k as i32 * d) * TABLES.hdiv[d as usize] + ROUND) >> HSV_SHIFT
}

/// The least `x` in `lo..=hi` with `f(x) ≥ a` for a non-decreasing `f`
/// (`hi + 1` when none).
fn first_at_least(lo: i32, hi: i32, a: i32, f: impl Fn(i32) -> i32) -> i32 {
    let (mut l, mut h) = (lo, hi + 1);
    while l < h {
        let m = l + (h - l) / 2;
        if f(m) >= a {
            h = m;
        } else {
            l = m + 1;
        }
    }
    l
}

/// The `x` in `lo..=hi` with `f(x)` in `[a, b]`, for a non-decreasing `f`:
/// an interval, `None` when empty.
fn preimage(lo: i32, hi: i32, [a, b]: [i32; 2], f: impl Fn(i32) -> i32) -> Option<[i32; 2]> {
    let first = first_at_least(lo, hi, a, &f);
    let last = first_at_least(lo, hi, b + 1, &f) - 1;
    (a <= b && first <= last).then_some([first, last])
}

/// The intervals of n, per diff, whose hue in sextant `k` lies in `h`:
/// those of raw hues in `h` and, for negative raw hues, in `h − 180`.
fn hue_intervals(k: usize, [h0, h1]: [u8; 2]) -> Vec<NumInterval> {
    let (h0, h1) = (h0 as i32, h1 as i32);
    let sides = [[h0, h1], [h0 - 180, (h1 - 180).min(-1)]];
    // Diff 0 occurs in sextant 0 only (R = G = B): the others take diff 1's
    // bounds there, so that constant bounds stay constant.
    let d_of = |i: usize| if k > 0 && i == 0 { 1 } else { i as i32 };
    let mut out = Vec::new();
    for side in sides {
        let per_d: Vec<Option<[i32; 2]>> = (0..256).map(|i| preimage(-d_of(i), d_of(i), side, |n| raw_hue(k, d_of(i), n))).collect();
        if per_d.iter().all(Option::is_none) {
            continue;
        }
        // An empty interval at some diff: max(n, 0) ≥ 255 and ≤ 0 never holds.
        let ends = |f: fn([i32; 2]) -> i32, empty: u8| std::array::from_fn(|i| per_d[i].map_or(empty, |iv| f(iv).clamp(0, 255) as u8));
        out.push(NumInterval {
            pos: [Bound::lower(ends(|[lo, _]| lo, 255)), Bound::upper(ends(|[_, hi]| hi, 0))],
            neg: [Bound::lower(ends(|[_, hi]| -hi, 255)), Bound::upper(ends(|[lo, _]| -lo, 0))],
        });
    }
    out
}

/// Per V, the diffs whose S lies in `s`, as bounds `[lo, hi]` on diff.
fn saturation_bounds([s0, s1]: [u8; 2]) -> [Bound; 2] {
    let per_v: Vec<Option<[i32; 2]>> =
        (0..256).map(|v| preimage(0, v as i32, [s0 as i32, s1 as i32], |d| (d * TABLES.sdiv[v] + ROUND) >> HSV_SHIFT)).collect();
    let ends = |k: usize, empty: u8| std::array::from_fn(|v| per_v[v].map_or(empty, |iv| iv[k] as u8));
    [Bound::lower(ends(0, 255)), Bound::upper(ends(1, 0))]
}

impl RangeTests {
    pub fn new(colors: &[ObjectColor]) -> Self {
        let full: Vec<RangeTest> = colors
            .iter()
            .enumerate()
            .flat_map(|(c, col)| col.ranges.iter().map(move |r| (c, r)))
            .filter(|(_, r)| r.h[0] <= r.h[1] && r.s[0] <= r.s[1] && r.v[0] <= r.v[1])
            .map(|(color, r): (usize, &HsvRange)| RangeTest {
                color,
                v: r.v,
                s: saturation_bounds(r.s),
                hue: [0, 1, 2].map(|k| hue_intervals(k, r.h)),
            })
            .collect();
        let v = [full.iter().map(|r| r.v[0]).min().unwrap_or(255), full.iter().map(|r| r.v[1]).max().unwrap_or(0)];
        let floor = std::array::from_fn(|v| full.iter().map(|r| r.s[0].at(v as u8).unwrap_or(0)).min().unwrap_or(255));
        let diff_floor = Bound::lower(floor);
        // What the prefilter has tested need not be tested again.
        let ranges = full
            .into_iter()
            .map(|r| RangeTest {
                v: [if r.v[0] > v[0] { r.v[0] } else { 0 }, if r.v[1] < v[1] { r.v[1] } else { 255 }],
                s: [if r.s[0] == diff_floor { Bound::Any } else { r.s[0].clone() }, r.s[1].clone()],
                ..r
            })
            .collect();
        Self { ranges, v, diff_floor }
    }

    /// Bit c set where the pixel is in a range of colour c (colours < 64):
    /// the vector blocks' reference.
    #[cfg(test)]
    pub fn pixel(&self, r: u8, g: u8, b: u8) -> u64 {
        let (v, diff, k, plus, minus) = super::color::sextant_of(r, g, b);
        let (pos, neg) = (plus.saturating_sub(minus), minus.saturating_sub(plus));
        let within = |x: u8, [lo, hi]: &[Bound; 2], i: u8| lo.at(i).is_none_or(|t| x >= t) && hi.at(i).is_none_or(|t| x <= t);
        // The prefilter, then each range's remaining bounds, as the vector blocks.
        if !(self.v[0]..=self.v[1]).contains(&v) || self.diff_floor.at(v).is_some_and(|t| diff < t) {
            return 0;
        }
        self.ranges
            .iter()
            .filter(|t| (t.v[0]..=t.v[1]).contains(&v) && within(diff, &t.s, v))
            .filter(|t| t.hue[k].iter().any(|iv| within(pos, &iv.pos, diff) && within(neg, &iv.neg, diff)))
            .fold(0, |bits, t| bits | 1 << t.color)
    }

    /// The first `n` pixels of a block split into R, G, B: `emit(c, bits)`
    /// for each range of colour c holding a pixel, bit k for pixel k (bit
    /// for bit the scalar reference of the tests).
    ///
    /// # Safety
    /// The CPU must support AVX-512 F, BW and VBMI.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx512f,avx512bw,avx512vbmi")]
    pub fn block_avx512_vbmi(&self, [r, g, b]: [std::arch::x86_64::__m512i; 3], n: usize, mut emit: impl FnMut(usize, u64)) {
        use std::arch::x86_64::*;
        let v = _mm512_max_epu8(_mm512_max_epu8(r, g), b);
        let diff = _mm512_sub_epi8(v, _mm512_min_epu8(_mm512_min_epu8(r, g), b));
        let cand = in_v(self.v, v, super::simd::valid_bits(n));
        // Tables are read by V (S bounds) and by diff (hue bounds).
        let (by_v, by_diff) = (TableIndex::new(v), TableIndex::new(diff));
        let cand = at_least(&self.diff_floor, cand, diff, by_v);
        if cand == 0 {
            return;
        }
        let is_r = cand & _mm512_cmpeq_epi8_mask(v, r);
        let is_g = cand & !is_r & _mm512_cmpeq_epi8_mask(v, g);
        let sextant = [is_r, is_g, cand & !is_r & !is_g];
        let num = [(g, b), (b, r), (r, g)].map(|(p, m)| (_mm512_subs_epu8(p, m), _mm512_subs_epu8(m, p)));
        // Hue first: it rejects the most (the blue table, skin, the wall).
        for t in &self.ranges {
            let mut bits = 0;
            for ((ivs, &lanes), &(pos, neg)) in t.hue.iter().zip(&sextant).zip(&num) {
                for iv in ivs.iter().filter(|_| lanes != 0) {
                    let x = at_most(&iv.pos[1], at_least(&iv.pos[0], lanes, pos, by_diff), pos, by_diff);
                    bits |= at_most(&iv.neg[1], at_least(&iv.neg[0], x, neg, by_diff), neg, by_diff);
                }
            }
            if bits == 0 {
                continue;
            }
            let bits = at_most(&t.s[1], at_least(&t.s[0], in_v(t.v, v, bits), diff, by_v), diff, by_v);
            if bits != 0 {
                emit(t.color, bits);
            }
        }
    }
}

/// Lanes of `k` with V in `[lo, hi]`.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f,avx512bw")]
fn in_v([lo, hi]: [u8; 2], v: std::arch::x86_64::__m512i, k: u64) -> u64 {
    use std::arch::x86_64::*;
    let k = if lo > 0 { k & _mm512_cmpge_epu8_mask(v, _mm512_set1_epi8(lo as i8)) } else { k };
    if hi < 255 {
        k & _mm512_cmple_epu8_mask(v, _mm512_set1_epi8(hi as i8))
    } else {
        k
    }
}

/// The bound of each lane, indexed by the lane's byte of `i`.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512vbmi")]
fn bound_lanes(c: &Bound, i: TableIndex) -> Option<std::arch::x86_64::__m512i> {
    use std::arch::x86_64::_mm512_set1_epi8;
    match c {
        Bound::Any => None,
        Bound::Const(c) => Some(_mm512_set1_epi8(*c as i8)),
        Bound::Table(t) if i.low => Some(super::simd::lookup_low_bytes_avx512_vbmi(i.x, t)),
        Bound::Table(t) => Some(super::simd::lookup_bytes_avx512_vbmi(i.x, t)),
    }
}

/// A block's lane bytes that index a table, and whether all are below 128
/// (then the table's lower half is one two-register permute).
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
struct TableIndex {
    x: std::arch::x86_64::__m512i,
    low: bool,
}

#[cfg(target_arch = "x86_64")]
impl TableIndex {
    #[inline]
    #[target_feature(enable = "avx512f,avx512bw")]
    fn new(x: std::arch::x86_64::__m512i) -> Self {
        Self { x, low: std::arch::x86_64::_mm512_movepi8_mask(x) == 0 }
    }
}

/// Lanes of `k` whose `x` is at least the bound. The compares here and in
/// [`at_most`] and [`in_v`] are unmasked, their masks ANDed after: a compare
/// masked by `k` waits for the test before it, chaining every test of a
/// block through the mask registers, while these run side by side (the
/// objects' pass took a fifth less on frame 1, interleaved in one process).
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512vbmi")]
fn at_least(c: &Bound, k: u64, x: std::arch::x86_64::__m512i, i: TableIndex) -> u64 {
    bound_lanes(c, i).map_or(k, |t| k & std::arch::x86_64::_mm512_cmpge_epu8_mask(x, t))
}

/// Lanes of `k` whose `x` is at most the bound.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512vbmi")]
fn at_most(c: &Bound, k: u64, x: std::arch::x86_64::__m512i, i: TableIndex) -> u64 {
    bound_lanes(c, i).map_or(k, |t| k & std::arch::x86_64::_mm512_cmple_epu8_mask(x, t))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::color::rgb_to_hsv;
    use crate::vision::objects::{arbitrary_range, default_colors, Morph};
    use proptest::prelude::*;

    fn colours_of(colors: &[ObjectColor], r: u8, g: u8, b: u8) -> u64 {
        let hsv = rgb_to_hsv(r, g, b);
        colors.iter().enumerate().filter(|(_, c)| c.ranges.iter().any(|x| x.contains(hsv.h, hsv.s, hsv.v))).fold(0, |w, (i, _)| w | 1 << i)
    }

    fn one(ranges: Vec<HsvRange>) -> Vec<ObjectColor> {
        vec![ObjectColor { name: "x".into(), ranges, erode: Morph::NONE, dilate: Morph::NONE }]
    }

    /// The default colours, ranges at the edges of H, S and V (the wrap,
    /// one hue, sextant borders, everything, a point) and several colours.
    fn sets() -> Vec<Vec<ObjectColor>> {
        let edge = vec![
            HsvRange::new([0, 0], [0, 255], [0, 255]),
            HsvRange::new([0, 180], [0, 255], [0, 255]),
            HsvRange::new([89, 91], [0, 40], [250, 255]),
            HsvRange::new([30, 30], [128, 128], [128, 128]),
            HsvRange::new([5, 170], [1, 254], [1, 254]),
        ];
        let mut many = default_colors();
        many.extend(one(vec![HsvRange::new([100, 110], [1, 255], [0, 255])]));
        vec![default_colors(), one(edge), many, one(vec![HsvRange::new([150, 180], [255, 255], [0, 0])])]
    }

    #[test]
    fn thresholds_equal_opencv_hsv_on_the_whole_cube() {
        for colors in sets() {
            let tests = RangeTests::new(&colors);
            for rgb in 0..1u32 << 24 {
                let [r, g, b, _] = rgb.to_le_bytes();
                assert_eq!(tests.pixel(r, g, b), colours_of(&colors, r, g, b), "({r}, {g}, {b})");
            }
        }
    }

    #[test]
    fn the_default_colours_need_few_tables() {
        let tests = RangeTests::new(&default_colors());
        let tables = |b: &Bound| matches!(b, Bound::Table(_)) as usize;
        let per_range: Vec<usize> = tests
            .ranges
            .iter()
            .map(|t| {
                t.s.iter().map(tables).sum::<usize>()
                    + t.hue.iter().flatten().flat_map(|iv| iv.pos.iter().chain(&iv.neg)).map(tables).sum::<usize>()
            })
            .collect();
        assert!(per_range.iter().all(|&n| n <= 6), "{per_range:?}");
        assert!(tests.ranges.iter().all(|t| t.hue.iter().all(|ivs| ivs.len() <= 2)));
    }

    /// The vector blocks equal the scalar test on the whole RGB cube, in
    /// blocks of one sextant and of cube order (mixed), full and short.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn vector_blocks_equal_the_scalar_test_on_the_whole_cube() {
        use crate::vision::simd::{has_avx512_vbmi, load_block_avx512, split_block_avx512_vbmi};
        if !has_avx512_vbmi() {
            return;
        }
        for colors in sets() {
            let tests = RangeTests::new(&colors);
            let check = |px: &[u8]| {
                let mut got = vec![0u64; colors.len()];
                // SAFETY: the CPU has AVX-512 F, BW and VBMI, checked above.
                unsafe { tests.block_avx512_vbmi(split_block_avx512_vbmi(load_block_avx512(px)), px.len() / 3, |c, bits| got[c] |= bits) };
                let mut want = vec![0u64; colors.len()];
                for (k, p) in px.chunks(3).enumerate() {
                    let of = tests.pixel(p[0], p[1], p[2]);
                    want.iter_mut().enumerate().for_each(|(c, w)| *w |= (of >> c & 1) << k);
                }
                assert_eq!(got, want, "block {px:?}");
            };
            let mut by_sextant: [Vec<u8>; 3] = Default::default();
            let mut mixed = Vec::with_capacity(192);
            for rgb in 0..1u32 << 24 {
                let [r, g, b, _] = rgb.to_le_bytes();
                let s = if r >= g && r >= b {
                    0
                } else if g >= b {
                    1
                } else {
                    2
                };
                for buf in [&mut by_sextant[s], &mut mixed] {
                    buf.extend([r, g, b]);
                    if buf.len() == 192 {
                        check(buf);
                        buf.clear();
                    }
                }
            }
            by_sextant.iter().chain([&mixed]).for_each(|b| check(b));
            check(&[255, 0, 0, 0, 0, 0, 200, 150, 100]);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// Whatever the ranges, the thresholds decide as OpenCV's HSV does
        /// (every 5th pixel of the cube, offset by the case).
        #[test]
        fn any_ranges_decide_as_opencv_hsv(ranges in proptest::collection::vec(arbitrary_range(), 1..4), offset in 0u32..5) {
            let colors = one(ranges);
            let tests = RangeTests::new(&colors);
            for rgb in (offset..1u32 << 24).step_by(5) {
                let [r, g, b, _] = rgb.to_le_bytes();
                prop_assert_eq!(tests.pixel(r, g, b), colours_of(&colors, r, g, b), "({}, {}, {})", r, g, b);
            }
        }
    }
}
