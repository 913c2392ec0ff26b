//! The screen coarsened to bit tables over 16-wide bins of bytes, read by
//! byte shuffles, 32 pixels per AVX2 vector: the AVX2 rows skip a block
//! none of whose pixels passes. The 16-bit screen had been two thirds of
//! the HSV pass on a CPU with AVX2 only (2×128-bit units halve its lanes'
//! throughput); these tables pass a few more blocks at a fraction of it.
//!
//! Per sextant, the hue test is a 16 × 16 bit table over the bins of diff
//! and of `h = 128 + ⌊num / 2⌋` (the byte average of the sextant's `plus`
//! and `255 − minus`): a bit is set when some diff and numerator of the two
//! bins lie in one of the sextant's slots. S is a table over the bins of V
//! and diff: set when some V and diff of the bins meet the least S bound.
//! So every pixel the screen passes passes here (tested on the whole cube).

use super::{Slot, SLOTS};

/// 16 × 16 bits as the shuffles read them: column bin c of row bin r is
/// bit `c & 7` of byte r of half `c >> 3` (low or high columns).
type Bits = [[u8; 16]; 2];

/// One sextant's tables.
#[derive(Clone, Copy, Debug, PartialEq)]
struct SextantBits {
    /// Rows: the bin of diff; bits: the bin of h.
    hue: Bits,
    /// Rows: the bin of V; bits: the bin of diff.
    s: Bits,
}

/// The coarse screen of a [`super::Screen`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct CoarseScreen {
    sextants: [SextantBits; 3],
}

fn set(bits: &mut Bits, row: usize, col: usize) {
    bits[col >> 3][row] |= 1 << (col & 7);
}

/// The bit of the bins of bytes `row` and `col`.
#[cfg(test)]
fn get(bits: &Bits, row: u8, col: u8) -> bool {
    bits[col as usize >> 7][row as usize >> 4] >> ((col >> 4) & 7) & 1 == 1
}

/// h of a numerator: `128 + ⌊num / 2⌋`.
fn h_of(num: i32) -> i32 {
    128 + num.div_euclid(2)
}

impl SextantBits {
    fn new(slots: &[Slot; SLOTS]) -> Self {
        let (mut hue, mut s) = ([[0u8; 16]; 2], [[0u8; 16]; 2]);
        for diff in 0..=255i32 {
            for slot in slots {
                // The numerators of the slot at this diff: 30·num within [lo·diff, hi·diff].
                let lo = (slot.lo as i32 * diff).div_euclid(30) - 1;
                let hi = (slot.hi as i32 * diff).div_euclid(30) + 1;
                let (lo, hi) = (lo.max(-diff), hi.min(diff));
                let ok = |num: i32| 30 * num >= slot.lo as i32 * diff && 30 * num <= slot.hi as i32 * diff;
                // They form an interval: its ends are the first and the last.
                let mut nums = (lo..=hi).filter(|&n| ok(n));
                if let Some(a) = nums.next() {
                    let b = nums.next_back().unwrap_or(a);
                    for hb in (h_of(a) >> 4)..=(h_of(b) >> 4) {
                        set(&mut hue, diff as usize >> 4, hb as usize);
                    }
                }
            }
        }
        // S ≥ the least bound of the slots: 255·diff ≥ s_lo·V, diff ≤ V.
        let s_lo = slots.iter().map(|sl| sl.s_lo as i32).min().unwrap_or(255);
        for v in 0..=255i32 {
            for diff in 0..=v {
                if 255 * diff >= s_lo * v {
                    set(&mut s, v as usize >> 4, diff as usize >> 4);
                }
            }
        }
        Self { hue, s }
    }
}

impl CoarseScreen {
    pub(super) fn new(hue: &[[Slot; SLOTS]; 3]) -> Self {
        Self { sextants: hue.map(|slots| SextantBits::new(&slots)) }
    }

    /// Whether one pixel passes (the vector lanes' reference).
    #[cfg(test)]
    pub(super) fn pixel(&self, r: u8, g: u8, b: u8) -> bool {
        let (v, diff, k, plus, minus) = crate::vision::color::sextant_of(r, g, b);
        let h = h_of(plus as i32 - minus as i32) as u8;
        let t = &self.sextants[k];
        get(&t.hue, diff, h) && get(&t.s, v, diff)
    }

    /// Bit k set where pixel k of the block passes, for the first `n`
    /// pixels (the bits past `n` are clear).
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(super) fn passing_avx2(&self, p: &super::Planes, n: usize) -> u64 {
        use std::arch::x86_64::*;
        let n = n.min(super::BLOCK);
        let tables = self.registers();
        let mut bits = 0u64;
        for half in 0..n.div_ceil(32) {
            // SAFETY: 32-byte loads at 32·half < 64 inside the 64-byte planes.
            let [r, g, b] = [&p.r, &p.g, &p.b].map(|c| unsafe { _mm256_loadu_si256(c.as_ptr().add(32 * half).cast()) });
            bits |= (_mm256_movemask_epi8(lanes_avx2(&tables, r, g, b)) as u32 as u64) << (32 * half);
        }
        // Lanes at or past `n` (left from an earlier block) do not count.
        bits & crate::vision::simd::valid_bits(n)
    }

    /// The tables as shuffle operands: per sextant, hue's and S's bytes of
    /// low and of high columns, each 16 rows broadcast to both lanes.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx2")]
    fn registers(&self) -> Registers {
        use std::arch::x86_64::*;
        // SAFETY: 16-byte loads of 16-byte arrays.
        let load = |b: &[u8; 16]| _mm256_broadcastsi128_si256(unsafe { _mm_loadu_si128(b.as_ptr().cast()) });
        Registers { hue: self.sextants.map(|t| t.hue.map(|b| load(&b))), s: self.sextants.map(|t| t.s.map(|b| load(&b))) }
    }
}

/// [`CoarseScreen`]'s tables in registers.
#[cfg(target_arch = "x86_64")]
struct Registers {
    hue: [[std::arch::x86_64::__m256i; 2]; 3],
    s: [[std::arch::x86_64::__m256i; 2]; 3],
}

/// [`CoarseScreen::pixel`] for 32 pixels: all ones in the lanes that pass.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx2")]
fn lanes_avx2(
    t: &Registers,
    r: std::arch::x86_64::__m256i,
    g: std::arch::x86_64::__m256i,
    b: std::arch::x86_64::__m256i,
) -> std::arch::x86_64::__m256i {
    use std::arch::x86_64::*;
    let v = _mm256_max_epu8(_mm256_max_epu8(r, g), b);
    let diff = _mm256_sub_epi8(v, _mm256_min_epu8(_mm256_min_epu8(r, g), b));
    let is_r = _mm256_cmpeq_epi8(v, r);
    let is_g = _mm256_andnot_si256(is_r, _mm256_cmpeq_epi8(v, g));
    // Per lane its sextant's value: B's, overwritten where G, then R.
    let pick = |at: [__m256i; 3]| _mm256_blendv_epi8(_mm256_blendv_epi8(at[2], at[1], is_g), at[0], is_r);
    let (plus, minus) = (pick([g, b, r]), pick([b, r, g]));
    let h = _mm256_avg_epu8(plus, _mm256_xor_si256(minus, _mm256_set1_epi8(-1)));
    let bin = |x: __m256i| _mm256_and_si256(_mm256_srli_epi16::<4>(x), _mm256_set1_epi8(0x0F));
    let pow2 = _mm256_setr_epi8(
        1, 2, 4, 8, 16, 32, 64, -128, 1, 2, 4, 8, 16, 32, 64, -128, 1, 2, 4, 8, 16, 32, 64, -128, 1, 2, 4, 8, 16, 32, 64, -128,
    );
    // Bit `col`'s bin of the row `row`'s bin in a sextant's table: the row's
    // byte of low or high columns by the column's top bit, then its bit.
    let bit = |table: &[[__m256i; 2]; 3], row: __m256i, col: __m256i| {
        let (rb, cb) = (bin(row), bin(col));
        let lo = pick(table.map(|t| _mm256_shuffle_epi8(t[0], rb)));
        let hi = pick(table.map(|t| _mm256_shuffle_epi8(t[1], rb)));
        let byte = _mm256_blendv_epi8(lo, hi, col);
        _mm256_andnot_si256(
            _mm256_cmpeq_epi8(_mm256_and_si256(byte, _mm256_shuffle_epi8(pow2, cb)), _mm256_setzero_si256()),
            _mm256_set1_epi8(-1),
        )
    };
    _mm256_and_si256(bit(&t.hue, diff, h), bit(&t.s, v, diff))
}

#[cfg(test)]
mod tests {
    use super::super::{Planes, Screen};
    use crate::vision::objects::{arbitrary_range, default_colors, HsvRange, Morph, ObjectColor};
    use proptest::prelude::*;

    fn one(ranges: Vec<HsvRange>) -> Vec<ObjectColor> {
        vec![ObjectColor { name: "x".into(), ranges, erode: Morph::NONE, dilate: Morph::NONE }]
    }

    /// The defaults, edge ranges (a point, everything, the wrap, sextant
    /// borders, S and V at their ends) and several colours.
    fn sets() -> Vec<Vec<ObjectColor>> {
        let mut many = default_colors();
        many.extend(one(vec![HsvRange::new([100, 110], [1, 255], [0, 255]), HsvRange::new([150, 160], [200, 255], [0, 200])]));
        vec![
            default_colors(),
            one(vec![HsvRange::new([0, 0], [0, 255], [0, 255]), HsvRange::new([170, 5], [50, 255], [10, 255])]),
            one(vec![HsvRange::new([29, 31], [200, 255], [0, 255]), HsvRange::new([89, 91], [0, 40], [250, 255])]),
            one(vec![HsvRange::new([59, 61], [100, 120], [0, 5]), HsvRange::new([119, 121], [1, 2], [0, 255])]),
            one(vec![HsvRange::new([0, 180], [255, 255], [0, 255]), HsvRange::new([30, 30], [128, 128], [128, 128])]),
            many,
        ]
    }

    #[test]
    fn passes_every_pixel_the_screen_passes_and_rejects_the_table_and_wall() {
        for colors in sets() {
            let screen = Screen::new(&colors);
            for rgb in 0..1u32 << 24 {
                let [r, g, b, _] = rgb.to_le_bytes();
                assert!(!screen.pixel(r, g, b) || screen.coarse.pixel(r, g, b), "{colors:?}: ({r}, {g}, {b})");
            }
        }
        // The default colours: the blue table and the white wall.
        let coarse = Screen::new(&default_colors()).coarse;
        assert!(!coarse.pixel(60, 90, 200) && !coarse.pixel(40, 60, 150) && !coarse.pixel(215, 220, 225));
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_lanes_equal_the_scalar_test_on_the_whole_cube() {
        use std::arch::x86_64::{_mm256_loadu_si256, _mm256_storeu_si256};
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        for colors in sets() {
            let coarse = Screen::new(&colors).coarse;
            let mut p = Planes::default();
            for first in (0..1u32 << 24).step_by(32) {
                for k in 0..32 {
                    [p.r[k], p.g[k], p.b[k], _] = (first + k as u32).to_le_bytes();
                }
                let mut got = [0u8; 32];
                // SAFETY: AVX2 is present (checked above); 32-byte loads of
                // the 64-byte planes and a 32-byte store into a 32-byte array.
                unsafe {
                    let load = |c: &[u8; 64]| _mm256_loadu_si256(c.as_ptr().cast());
                    _mm256_storeu_si256(
                        got.as_mut_ptr().cast(),
                        super::lanes_avx2(&coarse.registers(), load(&p.r), load(&p.g), load(&p.b)),
                    );
                }
                let want: [u8; 32] = std::array::from_fn(|k| if coarse.pixel(p.r[k], p.g[k], p.b[k]) { 0xFF } else { 0 });
                assert_eq!(got, want, "pixels from {first:06x}");
            }
        }
        // The block's bits: both halves' lanes, past `n` ignored, on the wall.
        let coarse = Screen::new(&default_colors()).coarse;
        let mut q = Planes { r: [215; 64], g: [220; 64], b: [225; 64] };
        for k in [0, 31, 32, 40, 63] {
            (q.g[k], q.b[k]) = (0, 0);
            // SAFETY: AVX2 is present, checked above.
            assert_eq!(unsafe { coarse.passing_avx2(&q, k + 1) }, 1 << k, "pixel {k}");
            // SAFETY: as above.
            assert_eq!(unsafe { coarse.passing_avx2(&q, k) }, 0, "pixel {k}");
            (q.g[k], q.b[k]) = (220, 225);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]
        /// Whatever the ranges, no pixel the screen passes is rejected
        /// (every 7th pixel of the cube, offset by the case).
        #[test]
        fn never_rejects_what_the_screen_passes(ranges in proptest::collection::vec(arbitrary_range(), 1..5), offset in 0u32..7) {
            let screen = Screen::new(&one(ranges));
            for rgb in (offset..1u32 << 24).step_by(7) {
                let [r, g, b, _] = rgb.to_le_bytes();
                prop_assert!(!screen.pixel(r, g, b) || screen.coarse.pixel(r, g, b), "({}, {}, {})", r, g, b);
            }
        }
    }
}
