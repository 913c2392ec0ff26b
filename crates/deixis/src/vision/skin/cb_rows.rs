//! Per Cr row of a 256×256 chroma table, the Cb bounds of its set bins,
//! and per Cb column their Cr bounds: a screen for lookups that is much
//! tighter than the table's bounding box (a frame's grey and white pixels
//! sit inside the box of a model's skin-like bins, but outside most of its
//! rows), the columns cutting what the rows leave where a row's bins are
//! several runs (on the 12 shared frames the refit's lookups fell from
//! 40–54 % of its 16-sample groups to 14–34 %).

use super::BINS;

/// Per Cr row, the inclusive Cb bounds of the set bins (`lo` 255 and `hi`
/// 0 in a row without any), per Cb column their Cr bounds (`cr_lo`,
/// `cr_hi`, likewise), whether every row's bins fill their bounds (then a
/// bin inside them is set, without a lookup), and their bounding box.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct CbRows {
    pub lo: [u8; BINS],
    pub hi: [u8; BINS],
    pub cr_lo: [u8; BINS],
    pub cr_hi: [u8; BINS],
    pub filled: bool,
    /// The bounding box `[cb1, cr1, cb2, cr2]` (inclusive) of the set bins.
    pub window: [u8; 4],
}

impl CbRows {
    /// The bounds of a table of 256 rows of 256 bins (bytes past them are
    /// ignored), set where not 0; `None` when no bin is set.
    pub fn of(table: &[u8]) -> Option<Self> {
        Self::of_rows(0, 0, table.chunks_exact(BINS), |&b| b != 0)
    }

    /// The bounds of the rows from Cr `cr0` whose bins start at Cb `cb0`,
    /// set where `set`; `None` when none is.
    pub fn of_rows<'a, T: 'a>(cb0: usize, cr0: usize, rows: impl Iterator<Item = &'a [T]>, set: impl Fn(&T) -> bool) -> Option<Self> {
        let mut out = CbRows {
            lo: [u8::MAX; BINS],
            hi: [0; BINS],
            cr_lo: [u8::MAX; BINS],
            cr_hi: [0; BINS],
            filled: true,
            window: [u8::MAX, u8::MAX, 0, 0],
        };
        let mut any = false;
        for (k, row) in rows.enumerate() {
            let cr = (cr0 + k) as u8;
            let columns = cb0..cb0 + row.len();
            let (cr_lo, cr_hi) = (&mut out.cr_lo[columns.clone()], &mut out.cr_hi[columns]);
            // One pass of selects over the whole row, no branch or early exit,
            // so that it vectorises (the bounds of a model's table took ~70 µs
            // this way, twice per change of Θ).
            let (mut first, mut last, mut count, mut cb) = (u8::MAX, 0u8, 0u16, cb0 as u8);
            for ((bin, l), h) in row.iter().zip(cr_lo).zip(cr_hi) {
                // All ones where the bin is set: masks, which the compiler
                // keeps as vector selects (`if` became branches).
                let on = 0u8.wrapping_sub(set(bin) as u8);
                // Rows come in order: a column's first row is its lowest.
                *l = (*l & !on) | ((*l).min(cr) & on);
                *h = (*h & !on) | (cr & on);
                first = first.min(cb | !on);
                last = last.max(cb & on);
                count += (on & 1) as u16;
                cb = cb.wrapping_add(1);
            }
            if count == 0 {
                continue;
            }
            out.filled &= count == u16::from(last - first) + 1;
            (out.lo[cr as usize], out.hi[cr as usize]) = (first, last);
            // Rows come in order: the last one seen is the box's last.
            let [cb1, cr1, cb2, _] = out.window;
            out.window = [cb1.min(first), cr1.min(cr), cb2.max(last), cr];
            any = true;
        }
        any.then_some(out)
    }

    /// Whether bin `i` (`cr · 256 + cb`) lies inside its row's bounds and
    /// its column's.
    #[cfg(test)]
    pub fn holds(&self, i: usize) -> bool {
        let (cb, cr) = (i % BINS, i / BINS);
        self.in_rows(i) && (self.cr_lo[cb]..=self.cr_hi[cb]).contains(&(cr as u8))
    }

    /// Whether bin `i` lies inside its row's bounds.
    #[cfg(test)]
    pub fn in_rows(&self, i: usize) -> bool {
        let (cb, cr) = (i % BINS, i / BINS);
        (self.lo[cr]..=self.hi[cr]).contains(&(cb as u8))
    }

    /// The lanes of 32 bins whose Cb `cb` (16-bit lanes, < 256) lies inside
    /// the bounds of their Cr `cr` (likewise), and `cr` inside those of `cb`.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx512f,avx512bw,avx512vbmi")]
    pub fn lanes_inside_avx512_vbmi(&self, cb: std::arch::x86_64::__m512i, cr: std::arch::x86_64::__m512i) -> u32 {
        use std::arch::x86_64::*;
        let column = _mm512_cmpge_epu16_mask(cr, bound(&self.cr_lo, cb)) & _mm512_cmple_epu16_mask(cr, bound(&self.cr_hi, cb));
        self.lanes_in_rows_avx512_vbmi(cb, cr) & column
    }

    /// [`Self::lanes_inside_avx512_vbmi`] by the rows' bounds alone: where
    /// the rows are `filled`, exactly the set bins (the columns add nothing).
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx512f,avx512bw,avx512vbmi")]
    pub fn lanes_in_rows_avx512_vbmi(&self, cb: std::arch::x86_64::__m512i, cr: std::arch::x86_64::__m512i) -> u32 {
        use std::arch::x86_64::*;
        // Unmasked compares ANDed after: they run side by side (see `hsv_thresholds::at_least`).
        _mm512_cmpge_epu16_mask(cb, bound(&self.lo, cr)) & _mm512_cmple_epu16_mask(cb, bound(&self.hi, cr))
    }
}

/// `table[by]` in each 16-bit lane of `by` (< 256): its low byte indexes
/// the table, its high byte, 0, reads entry 0 and is cleared.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512vbmi")]
fn bound(table: &[u8; BINS], by: std::arch::x86_64::__m512i) -> std::arch::x86_64::__m512i {
    use std::arch::x86_64::*;
    _mm512_and_si512(super::super::simd::lookup_bytes_avx512_vbmi(by, table), _mm512_set1_epi16(0xFF))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_bound_the_set_bins_and_say_whether_they_fill_them() {
        let mut t = vec![0u8; BINS * BINS + 3];
        assert_eq!(CbRows::of(&t), None);
        t[10 * BINS + 3..=10 * BINS + 7].fill(1);
        t[200 * BINS + 255] = 9;
        let rows = CbRows::of(&t).expect("set bins");
        assert_eq!((rows.lo[10], rows.hi[10], rows.lo[200], rows.hi[200], rows.lo[11], rows.hi[11]), (3, 7, 255, 255, 255, 0));
        assert_eq!(
            (rows.cr_lo[5], rows.cr_hi[5], rows.cr_lo[255], rows.cr_hi[255], rows.cr_lo[8], rows.cr_hi[8]),
            (10, 10, 200, 200, 255, 0)
        );
        assert!(rows.filled);
        // Row 12 with a bin in column 5 alone: the column reaches it, the
        // rows between stay outside.
        t[12 * BINS + 5] = 1;
        let two = CbRows::of(&t).expect("set bins");
        assert_eq!((two.cr_lo[5], two.cr_hi[5], two.cr_lo[4], two.cr_hi[4]), (10, 12, 10, 10));
        assert!(two.holds(12 * BINS + 5) && !two.holds(11 * BINS + 5) && !two.holds(12 * BINS + 4));
        t[12 * BINS + 5] = 0;
        assert_eq!(rows.window, [3, 10, 255, 200]);
        assert!(rows.holds(10 * BINS + 5) && rows.holds(200 * BINS + 255) && !rows.holds(10 * BINS + 8) && !rows.holds(11 * BINS + 255));
        t[10 * BINS + 5] = 0;
        assert!(!CbRows::of(&t).expect("set bins").filled, "a gap in row 10");
        // The rows of a window are the whole table's.
        let window: Vec<u8> = (0..20).flat_map(|cr| t[cr * BINS + 2..cr * BINS + 9].to_vec()).collect();
        assert_eq!(CbRows::of_rows(2, 0, window.chunks(7), |&b| b != 0), CbRows::of(&t[..20 * BINS]));
    }

    /// The bounds as the definitions say, bin by bin.
    fn reference(t: &[u8]) -> Option<CbRows> {
        let set: Vec<(usize, usize)> = (0..BINS * BINS).filter(|&i| t[i] != 0).map(|i| (i % BINS, i / BINS)).collect();
        let &(cb0, cr0) = set.first()?;
        let mut r = CbRows {
            lo: [255; BINS],
            hi: [0; BINS],
            cr_lo: [255; BINS],
            cr_hi: [0; BINS],
            filled: true,
            window: [cb0 as u8, cr0 as u8, 0, 0],
        };
        for &(cb, cr) in &set {
            (r.lo[cr], r.hi[cr]) = (r.lo[cr].min(cb as u8), r.hi[cr].max(cb as u8));
            (r.cr_lo[cb], r.cr_hi[cb]) = (r.cr_lo[cb].min(cr as u8), r.cr_hi[cb].max(cr as u8));
            r.window = [r.window[0].min(cb as u8), r.window[1].min(cr as u8), r.window[2].max(cb as u8), r.window[3].max(cr as u8)];
        }
        r.filled = (0..BINS).filter(|&cr| r.lo[cr] <= r.hi[cr]).all(|cr| (r.lo[cr]..=r.hi[cr]).all(|cb| t[cr * BINS + cb as usize] != 0));
        Some(r)
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        /// Tables of blobs and scattered bins, gapless or not, at the plane's edges too.
        #[test]
        fn bounds_equal_the_definitions(
            blobs in proptest::collection::vec((0usize..256, 0usize..256, 0usize..40, 0usize..40), 0..4),
            scattered in proptest::collection::vec(0usize..BINS * BINS, 0..30),
        ) {
            let mut t = vec![0u8; BINS * BINS];
            for (cb, cr, w, h) in blobs {
                for y in cr..(cr + h).min(BINS) {
                    t[y * BINS + cb..y * BINS + (cb + w).min(BINS)].fill(3);
                }
            }
            scattered.iter().for_each(|&i| t[i] = 1);
            proptest::prop_assert_eq!(CbRows::of(&t), reference(&t));
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn vector_lanes_inside_equal_holds() {
        if !super::super::super::simd::has_avx512_vbmi() {
            return;
        }
        use std::arch::x86_64::*;
        let mut rng = crate::rng::Rng::new(11);
        // A band with gaps, and a second blob: rows of several runs, columns too.
        let t: Vec<u8> = (0..BINS * BINS)
            .map(|i| {
                let (cb, cr) = (i % BINS, i / BINS);
                u8::from((cb.abs_diff(cr) < 30 && rng.below(4) > 0) || (cb.abs_diff(200) < 10 && cr.abs_diff(40) < 15))
            })
            .collect();
        let rows = CbRows::of(&t).expect("set bins");
        for _ in 0..500 {
            let bins: [u16; 32] = std::array::from_fn(|_| rng.below(BINS * BINS) as u16);
            let (cb, cr): (Vec<u16>, Vec<u16>) = bins.iter().map(|&i| (i % BINS as u16, i / BINS as u16)).unzip();
            // SAFETY: AVX-512 F, BW, VL and VBMI are present, checked above;
            // 64-byte loads of 32 u16.
            let got =
                unsafe { rows.lanes_inside_avx512_vbmi(_mm512_loadu_si512(cb.as_ptr().cast()), _mm512_loadu_si512(cr.as_ptr().cast())) };
            let want = bins.iter().enumerate().fold(0u32, |m, (k, &i)| m | (rows.holds(i as usize) as u32) << k);
            assert_eq!(got, want);
            // SAFETY: as above.
            let in_rows =
                unsafe { rows.lanes_in_rows_avx512_vbmi(_mm512_loadu_si512(cb.as_ptr().cast()), _mm512_loadu_si512(cr.as_ptr().cast())) };
            let want = bins.iter().enumerate().fold(0u32, |m, (k, &i)| m | (rows.in_rows(i as usize) as u32) << k);
            assert_eq!(in_rows, want);
        }
    }
}
