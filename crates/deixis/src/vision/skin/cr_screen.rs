//! A cheap superset test ahead of the skin lookup: whether a pixel's Cr
//! level can lie in the table's Cr rows, from two byte dot products per
//! pixel (`vpdpbusd`) instead of the 16-bit transform of both channels.
//! On the shared frames about one 64-pixel block in six holds a pixel in the
//! Cr rows of the frame's table, so most blocks are non-skin without the
//! transform; the rest take the exact path, so the mask is unchanged.

use super::ChromaTransform;

/// Pixels whose `P = Σ v·k` (v = R, G, B; k the transform's Cr weights)
/// lies in `[lo, hi]`; `P` is two byte dot products, `k = 256·q + r` with
/// q and r signed bytes.
///
/// The transform's Cr level is `⌊(s + 64) / 128⌋ + 128` (clamped to
/// 0…255) with `s = Σ mulhrs(v·2⁷, k)`, and `mulhrs(v·2⁷, k) = ⌊v·k/256 + ½⌋`,
/// so `s` is within 1.5 of `P / 256`: a level in `[cr1, cr2]` needs `P`
/// within 384 of 256 times the level's bounds on `s`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct CrScreen {
    /// q and r of R, G, B and 0 as the bytes of a dword, R first.
    high: i32,
    low: i32,
    lo: i32,
    hi: i32,
}

impl CrScreen {
    /// The screen of the Cr rows `[cr1, cr2]` (inclusive); `None` when a
    /// weight's high byte does not fit a signed byte.
    pub fn new(t: &ChromaTransform, [cr1, cr2]: [u8; 2]) -> Option<Self> {
        let k = t.cr.map(i32::from);
        let q = k.map(|k| (k + 128).div_euclid(256));
        if q.iter().any(|q| !(-128..=127).contains(q)) {
            return None;
        }
        let r: [i32; 3] = std::array::from_fn(|i| k[i] - 256 * q[i]);
        let bytes = |w: [i32; 3]| i32::from_le_bytes([w[0] as i8 as u8, w[1] as i8 as u8, w[2] as i8 as u8, 0]);
        // The sums of the rows' levels, with s within 1.5 of P / 256.
        let [first, last] = super::sum_bounds(cr1, cr2);
        let lo = first.map_or(i32::MIN, |s| 256 * s - 384);
        let hi = last.map_or(i32::MAX, |s| 256 * s + 383);
        Some(Self { high: bytes(q), low: bytes(r), lo, hi })
    }

    /// Whether the pixel may have a Cr level in the rows (the vector
    /// test's reference).
    #[cfg(test)]
    pub fn may(&self, r: u8, g: u8, b: u8) -> bool {
        let dot = |w: i32| {
            let [w0, w1, w2, _] = w.to_le_bytes().map(|q| q as i8 as i32);
            r as i32 * w0 + g as i32 * w1 + b as i32 * w2
        };
        let p = 256 * dot(self.high) + dot(self.low);
        self.lo <= p && p <= self.hi
    }

    /// [`Self::may`] of a block loaded by `simd::load_block_avx512`: bit k
    /// for pixel k (pixels past a short block are the loads' zeros).
    ///
    /// # Safety
    /// The CPU must support AVX-512 F, BW, VBMI and VNNI.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx512f,avx512bw,avx512vbmi,avx512vnni")]
    pub fn block_avx512(&self, block: [std::arch::x86_64::__m512i; 3]) -> u64 {
        use std::arch::x86_64::*;
        let (high, low, lo) = (_mm512_set1_epi32(self.high), _mm512_set1_epi32(self.low), _mm512_set1_epi32(self.lo));
        // lo ≤ P ≤ hi as one unsigned compare of P − lo (wrapping).
        let span = _mm512_set1_epi32(self.hi.wrapping_sub(self.lo));
        let groups = super::super::simd::pixel_dwords_avx512_vbmi(block);
        groups.iter().enumerate().fold(0u64, |bits, (g, &px)| {
            let p = _mm512_dpbusd_epi32(_mm512_slli_epi32::<8>(_mm512_dpbusd_epi32(_mm512_setzero_si512(), px, high)), px, low);
            bits | (_mm512_cmple_epu32_mask(_mm512_sub_epi32(p, lo), span) as u64) << (16 * g)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::skin::ChromaGains;

    fn level(t: &ChromaTransform, r: u8, g: u8, b: u8) -> u8 {
        t.chroma(r, g, b).1
    }

    /// Gains at the transform's limits and inside; windows at the edges of
    /// the levels and inside.
    fn cases() -> Vec<(ChromaGains, [u8; 2])> {
        let gains = [[1.0, 1.0, 1.0], [0.25, 1.95, 0.25], [1.95, 0.25, 1.95], [1.3, 0.8, 0.6], [0.7, 1.1, 1.9]];
        let windows = [[135, 184], [0, 140], [120, 255], [0, 255], [128, 128], [200, 201]];
        gains.iter().flat_map(|&g| windows.map(|w| (ChromaGains { rgb: g }, w))).collect()
    }

    #[test]
    fn never_rejects_a_pixel_whose_level_is_in_the_rows() {
        for (gains, [cr1, cr2]) in cases() {
            let t = ChromaTransform::new(gains);
            let s = CrScreen::new(&t, [cr1, cr2]).expect("high bytes fit in the transform's gain range");
            let (mut passed, mut inside_n) = (0u64, 0u64);
            for r in (0..=255u8).step_by(3) {
                for g in 0..=255u8 {
                    for b in 0..=255u8 {
                        let inside = (cr1..=cr2).contains(&level(&t, r, g, b));
                        let may = s.may(r, g, b);
                        assert!(!inside || may, "{gains:?} {cr1}–{cr2}: rgb {r} {g} {b} rejected");
                        passed += may as u64;
                        inside_n += inside as u64;
                    }
                }
            }
            // Tight: the slack of 1.5 in s passes colours within a level of the rows.
            assert!(passed <= inside_n + inside_n / 20 + 65536, "{gains:?} {cr1}–{cr2}: {passed} passed, {inside_n} inside");
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn vector_blocks_equal_the_scalar_test() {
        use crate::vision::simd::{has_avx512_vbmi_vnni, load_block_avx512};
        if !has_avx512_vbmi_vnni() {
            return;
        }
        let mut rng = crate::rng::Rng::new(7);
        for (gains, w) in cases() {
            let t = ChromaTransform::new(gains);
            let s = CrScreen::new(&t, w).expect("high bytes fit");
            for n in [64usize, 63, 17, 1, 0] {
                let px: Vec<u8> = (0..3 * n).map(|_| rng.below(256) as u8).collect();
                // SAFETY: the CPU has AVX-512 F, BW, VBMI and VNNI, checked above.
                let bits = unsafe { s.block_avx512(load_block_avx512(&px)) };
                for k in 0..64 {
                    let p = px.get(3 * k..3 * k + 3).map_or([0; 3], |p| [p[0], p[1], p[2]]);
                    assert_eq!(bits >> k & 1 == 1, s.may(p[0], p[1], p[2]), "{gains:?} {w:?} pixel {k} of {n}");
                }
            }
        }
    }
}
