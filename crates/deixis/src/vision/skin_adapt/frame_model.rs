//! The refit's frame decision, worked out on the bins near the frame's skin.
//!
//! A frame's skin colours fill a few hundred of the 65 536 (Cb, Cr) bins,
//! and the smoothed skin count, hence the frame ratio, is 0 farther than the
//! smoothing radius from them. So both histograms are blurred, and the table
//! decided, inside that window only. Each blurred bin is the same sum in the
//! same order as [`ChromaHistogram::smoothed`](super::super::skin::ChromaHistogram::smoothed)
//! takes over the whole histogram (the terms it skips are zeros), so the
//! table is bit for bit the one of the whole-histogram computation.

use super::super::skin::{gaussian_kernel, SkinTable, BINS, NON_SKIN_PSEUDO_COUNT};

/// Bins `cb0..cb1` × `cr0..cr1`, stored row by row (Cr rows of Cb bins).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Window {
    cb0: usize,
    cb1: usize,
    cr0: usize,
    cr1: usize,
}

impl Window {
    fn width(&self) -> usize {
        self.cb1 - self.cb0
    }
}

/// The inclusive bounds `[cb1, cr1, cb2, cr2]` of the non-zero counts.
#[cfg(test)]
fn support(counts: &[u32]) -> Option<[usize; 4]> {
    super::super::skin::bin_bounds(|i| counts[i] != 0)
}

/// Counts of the bins `[cb1, cr1, cb2, cr2]` (inclusive), 0 elsewhere: a
/// frame's histograms are counted only where the table will read them, so
/// no 256×256 array is zeroed per frame.
///
/// Neighbouring pixels mostly share a bin (the refit's non-skin samples
/// near the skin repeat the one before 38–89 % of the time on the 12 shared
/// frames), and an increment waits for the store of the one before to the
/// same bin: so a run of equal bins is added at once, and the runs
/// alternate between two copies of the counts, summed when read.
#[derive(Clone, Debug, PartialEq)]
pub(in crate::vision) struct WindowCounts {
    cb0: usize,
    cr0: usize,
    width: usize,
    /// Bins of one copy.
    len: usize,
    /// Two copies of `len` bins.
    counts: Vec<u32>,
    /// Offset of the copy the next run goes to (0 or `len`).
    next: usize,
}

impl WindowCounts {
    pub fn new([cb1, cr1, cb2, cr2]: [usize; 4]) -> Self {
        let (width, height) = (cb2 + 1 - cb1, cr2 + 1 - cr1);
        Self { cb0: cb1, cr0: cr1, width, len: width * height, counts: vec![0; 2 * width * height], next: 0 }
    }

    /// Counts over every bin.
    #[cfg(test)]
    pub fn whole(counts: &[u32]) -> Self {
        let mut w = Self::new([0, 0, BINS - 1, BINS - 1]);
        w.counts[..counts.len()].copy_from_slice(counts);
        w
    }

    /// One more sample in each bin `i` (= cr·256 + cb) of `samples`, which
    /// must lie in the window.
    #[inline]
    pub fn add_all(&mut self, samples: impl IntoIterator<Item = u16>) {
        let mut samples = samples.into_iter();
        let Some(mut bin) = samples.next() else { return };
        // The bookkeeping in locals and the counts a slice (which cannot
        // alias them), so nothing is reloaded after an increment.
        let (cb0, cr0, width, len, mut next) = (self.cb0, self.cr0, self.width, self.len, self.next);
        let counts = &mut self.counts[..];
        let mut add = |i: u16, n: u32| {
            let (cb, cr) = (i as usize % BINS, i as usize / BINS);
            counts[next + (cr - cr0) * width + cb - cb0] += n;
            next = len - next;
        };
        let mut run = 1;
        for i in samples {
            if i == bin {
                run += 1;
            } else {
                add(bin, run);
                (bin, run) = (i, 1);
            }
        }
        add(bin, run);
        self.next = next;
    }

    /// Row `cr`'s counts of bins `cb0..cb0 + out.len()` (which may reach
    /// past either side of the histogram) into `out`, as f64.
    fn read_row(&self, cr: i64, cb0: i64, out: &mut [f64]) {
        out.fill(0.0);
        let height = self.len / self.width.max(1);
        let Some(row) = usize::try_from(cr - self.cr0 as i64).ok().filter(|&r| r < height) else { return };
        let at = row * self.width;
        let (a, b) = (&self.counts[at..at + self.width], &self.counts[self.len + at..self.len + at + self.width]);
        let (lo, hi) = ((self.cb0 as i64).max(cb0), ((self.cb0 + self.width) as i64).min(cb0 + out.len() as i64));
        for cb in lo..hi {
            let k = (cb - self.cb0 as i64) as usize;
            out[(cb - cb0) as usize] = (a[k] + b[k]) as f64;
        }
    }
}

crate::vision::simd::avx2_build! {
    /// `counts` blurred by `kernel` at every bin of `win`: along Cb, then
    /// along Cr, bins beyond the histogram counting 0. Each bin's sum runs in
    /// kernel order (the loops run across bins so they vectorise; built for
    /// AVX2, the sums are the same bit for bit). Not for AVX-512: the stages
    /// after the refit ran 0.05 ms slower for it, more than the blur gained.
    fn blur_in(counts: &WindowCounts, kernel: &[f64], win: Window) -> Vec<f64> = blur_body, features = "avx2"
}

#[inline(always)]
fn blur_body(counts: &WindowCounts, kernel: &[f64], win: Window) -> Vec<f64> {
    let (r, w, h) = (kernel.len() / 2, win.width(), win.cr1 - win.cr0);
    // The counts the blur reads: r more bins on every side of the window.
    let pw = w + 2 * r;
    let mut padded = vec![0.0; pw * (h + 2 * r)];
    for (ri, row) in padded.chunks_exact_mut(pw).enumerate() {
        counts.read_row(win.cr0 as i64 + ri as i64 - r as i64, win.cb0 as i64 - r as i64, row);
    }
    // Rows without counts blur to +0 and add +0 (sums of non-negative
    // terms, never −0), so skipping them changes no bit; the skin's
    // support leaves 2r rows of its padded window empty.
    let occupied: Vec<bool> = padded.chunks_exact(pw).map(|row| row.iter().any(|&x| x != 0.0)).collect();
    let mut along_cb = vec![0.0; w * (h + 2 * r)];
    for ((src, dst), _) in padded.chunks_exact(pw).zip(along_cb.chunks_exact_mut(w)).zip(&occupied).filter(|(_, &o)| o) {
        for (k, &wt) in kernel.iter().enumerate() {
            dst.iter_mut().zip(&src[k..k + w]).for_each(|(d, &x)| *d += wt * x);
        }
    }
    let mut out = vec![0.0; w * h];
    for (ri, dst) in out.chunks_exact_mut(w).enumerate() {
        for (k, &wt) in kernel.iter().enumerate().filter(|&(k, _)| occupied[ri + k]) {
            dst.iter_mut().zip(&along_cb[(ri + k) * w..(ri + k + 1) * w]).for_each(|(d, &x)| *d += wt * x);
        }
    }
    out
}

/// [`frame_table_counted`] of whole histograms (the tests' reference).
#[cfg(test)]
pub(super) fn frame_table(skin_n: &[u32], non_skin_n: &[u32], ratios: &[f32], sigma_bins: f64, prior_weight: f64, theta: f64) -> SkinTable {
    let total = |c: &[u32]| c.iter().map(|&x| x as u64).sum::<u64>();
    let counts = Counts {
        skin: &WindowCounts::whole(skin_n),
        non_skin: &WindowCounts::whole(non_skin_n),
        skin_total: total(skin_n),
        non_skin_total: total(non_skin_n),
        skin_support: support(skin_n),
    };
    frame_table_counted(&counts, ratios, sigma_bins, prior_weight, theta)
}

/// The two histograms with what their counting learnt on the way.
pub(super) struct Counts<'a> {
    /// Over the skin's support at least.
    pub skin: &'a WindowCounts,
    /// Over two blur radii around the skin's support at least.
    pub non_skin: &'a WindowCounts,
    pub skin_total: u64,
    pub non_skin_total: u64,
    /// [`support`] of `skin`.
    pub skin_support: Option<[usize; 4]>,
}

/// The frame-adapted table from the frame's skin and non-skin counts: a bin
/// is skin where `frame_ratio · base_ratio^w ≥ Θ^(1+w)`, the frame ratio
/// being `P(bin | skin) / P(bin | ¬skin)` of the counts smoothed by σ
/// (`sigma_bins`), the non-skin ones with a pseudo-count per bin, over the
/// raw totals (the blur keeps mass), and 0 where the smoothed skin count is.
/// The non-skin counts are read only within two blur radii of the skin's
/// support; the totals are the counting's.
pub(super) fn frame_table_counted(c: &Counts, ratios: &[f32], sigma_bins: f64, prior_weight: f64, theta: f64) -> SkinTable {
    let Some([cb1, cr1, cb2, cr2]) = c.skin_support else {
        return SkinTable::from_fn(|_| false);
    };
    let kernel = gaussian_kernel(sigma_bins);
    let r = kernel.len() / 2;
    let win = Window { cb0: cb1.saturating_sub(r), cb1: (cb2 + r + 1).min(BINS), cr0: cr1.saturating_sub(r), cr1: (cr2 + r + 1).min(BINS) };
    let (s, n) = (blur_in(c.skin, &kernel, win), blur_in(c.non_skin, &kernel, win));
    let ts = (c.skin_total as f64).max(1.0);
    let tn = c.non_skin_total as f64 + NON_SKIN_PSEUDO_COUNT * (BINS * BINS) as f64;
    let bar = theta.powf(1.0 + prior_weight);
    let skin: Vec<bool> = s
        .iter()
        .zip(&n)
        .enumerate()
        .map(|(k, (&sc, &nc))| {
            let i = (win.cr0 + k / win.width()) * BINS + win.cb0 + k % win.width();
            let frame = if sc > 0.0 { (sc / ts) / ((nc + NON_SKIN_PSEUDO_COUNT) / tn) } else { 0.0 };
            frame > 0.0 && decide(frame, ratios[i] as f64, prior_weight, bar)
        })
        .collect();
    SkinTable::from_window(win.cb0, win.cr0, win.width(), &skin)
}

/// `frame · base^w ≥ bar`, with the power taken only where it can change
/// the answer: for w ≥ 0 a base ratio ≥ 1 cannot lower the product, one ≤ 1
/// cannot raise it (`powf` of 1 is exactly 1 and rounding keeps the side).
/// For w = ½ (the default) the square root decides unless the product lies
/// within 10⁻¹² of the bar: `sqrt` is correctly rounded and `powf(·, ½)`
/// within an ulp of it, so their products differ by a few ulps (~10⁻¹⁶),
/// and only near a tie does `powf` decide. (It was ~60 % of the decisions'
/// time on frame1: 580 powers.)
#[inline]
fn decide(frame: f64, base: f64, w: f64, bar: f64) -> bool {
    match (w >= 0.0, frame >= bar) {
        (true, true) if base >= 1.0 => true,
        (true, false) if base <= 1.0 => false,
        _ if w == 0.5 => {
            let p = frame * base.sqrt();
            if (p - bar).abs() > bar * 1e-12 {
                p >= bar
            } else {
                frame * base.powf(w) >= bar
            }
        }
        _ => frame * base.powf(w) >= bar,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::skin::ChromaHistogram;

    /// The table as computed before the window: both histograms smoothed
    /// whole, the ratio and decision taken at every bin.
    fn whole_histogram_table(skin_n: &[u32], non_skin_n: &[u32], ratios: &[f32], sigma: f64, w: f64, theta: f64) -> SkinTable {
        let hist = |c: &[u32]| ChromaHistogram { counts: c.iter().map(|&x| x as f64).collect() };
        let (skin, non_skin) = (hist(skin_n), hist(non_skin_n));
        let (s, n) = (skin.smoothed(sigma), non_skin.smoothed(sigma));
        let ts = skin.total().max(1.0);
        let tn = non_skin.total() + NON_SKIN_PSEUDO_COUNT * (BINS * BINS) as f64;
        let bar = theta.powf(1.0 + w);
        SkinTable::from_fn(|i| {
            let frame = if s.counts[i] > 0.0 { (s.counts[i] / ts) / ((n.counts[i] + NON_SKIN_PSEUDO_COUNT) / tn) } else { 0.0 };
            frame > 0.0 && frame * (ratios[i] as f64).powf(w) >= bar
        })
    }

    fn counts(seed: u64, n: usize, around: (usize, usize), spread: usize) -> Vec<u32> {
        let mut rng = crate::rng::Rng::new(seed);
        let mut c = vec![0u32; BINS * BINS];
        for _ in 0..n {
            let cb = (around.0 + rng.below(2 * spread + 1)).saturating_sub(spread).min(BINS - 1);
            let cr = (around.1 + rng.below(2 * spread + 1)).saturating_sub(spread).min(BINS - 1);
            c[cr * BINS + cb] += 1 + rng.below(5) as u32;
        }
        c
    }

    #[test]
    fn the_window_gives_the_whole_histograms_table() {
        let mut rng = crate::rng::Rng::new(7);
        let ratios: Vec<f32> = (0..BINS * BINS).map(|_| rng.below(1000) as f32 / 50.0).collect();
        // Skin in the middle, at the histogram's edges and corners (the
        // window clipped), non-skin spread wide or overlapping it.
        let cases = [
            ((120, 150), 8, (100, 100), 90),
            ((2, 3), 5, (128, 128), 127),
            ((253, 250), 6, (250, 250), 10),
            ((128, 128), 0, (128, 128), 1),
        ];
        for (seed, (skin_at, skin_spread, bg_at, bg_spread)) in cases.into_iter().enumerate() {
            let skin = counts(seed as u64, 300, skin_at, skin_spread);
            let non_skin = counts(100 + seed as u64, 4000, bg_at, bg_spread);
            for (sigma, w, theta) in [(2.0, 0.5, 1.0), (1.0, 0.0, 3.0), (0.0, 0.5, 0.5), (3.5, 1.0, 8.0)] {
                let want = whole_histogram_table(&skin, &non_skin, &ratios, sigma, w, theta);
                assert_eq!(frame_table(&skin, &non_skin, &ratios, sigma, w, theta), want, "case {seed}, σ {sigma}");
            }
        }
    }

    #[test]
    fn the_shortcuts_decide_as_the_power_does() {
        let values = [0.0, 1e-9, 0.3, 0.999_999, 1.0, 1.000_001, 2.5, 40.0, 1e9];
        for frame in values {
            for base in values {
                for w in [0.0, 0.5, 1.0, 3.0] {
                    for bar in [1e-9, 0.5, 1.0, 2.0, 100.0] {
                        assert_eq!(decide(frame, base, w, bar), frame * base.powf(w) >= bar, "{frame} {base} {w} {bar}");
                    }
                }
            }
        }
    }

    /// w = ½: random products far from and at a hair's breadth of the bar,
    /// over bases and frames of every magnitude the table meets.
    #[test]
    fn the_square_root_decides_as_the_power_does() {
        let mut rng = crate::rng::Rng::new(9);
        for _ in 0..200_000 {
            let (frame, base) = (10f64.powf(rng.range(-6.0, 6.0)), 10f64.powf(rng.range(-9.0, 9.0)));
            let exact = frame * base.powf(0.5);
            let bar = match rng.below(3) {
                0 => 10f64.powf(rng.range(-6.0, 6.0)),
                1 => exact * (1.0 + rng.range(-1e-11, 1e-11)),
                _ => f64::from_bits((exact.to_bits() as i64 + rng.below(9) as i64 - 4) as u64),
            };
            assert_eq!(decide(frame, base, 0.5, bar), exact >= bar, "{frame} {base} {bar}");
        }
        for (frame, base) in [(0.0, 4.0), (2.0, 0.0), (2.0, f64::INFINITY), (1e-300, 1e-300)] {
            for bar in [1e-9, 0.5, 1.0, 2.0] {
                assert_eq!(decide(frame, base, 0.5, bar), frame * base.powf(0.5) >= bar, "{frame} {base} {bar}");
            }
        }
    }

    #[test]
    fn no_skin_counts_mark_nothing() {
        let none = vec![0u32; BINS * BINS];
        let ratios = vec![100.0f32; BINS * BINS];
        assert_eq!(frame_table(&none, &none, &ratios, 2.0, 0.5, 1.0), SkinTable::from_fn(|_| false));
    }

    #[test]
    fn support_bounds_every_count() {
        let mut c = vec![0u32; BINS * BINS];
        assert_eq!(support(&c), None);
        c[10 * BINS + 200] = 1;
        c[40 * BINS + 7] = 3;
        assert_eq!(support(&c), Some([7, 10, 200, 40]));
    }

    /// Runs of equal bins, alternating bins and single samples, over calls:
    /// each bin's count (both copies summed) is how often it came.
    #[test]
    fn counts_in_runs_are_the_samples_counted() {
        let mut w = WindowCounts::new([3, 5, 9, 8]);
        let bin = |cb: u16, cr: u16| cr * BINS as u16 + cb;
        let calls: [Vec<u16>; 4] = [
            vec![bin(3, 5); 7],
            vec![bin(4, 6), bin(9, 8), bin(4, 6), bin(9, 8), bin(9, 8)],
            vec![],
            vec![bin(4, 6), bin(4, 6), bin(3, 5), bin(9, 8), bin(9, 8), bin(9, 8)],
        ];
        calls.iter().for_each(|c| w.add_all(c.iter().copied()));
        let mut row = vec![0.0; 8];
        let at = |w: &WindowCounts, row: &mut Vec<f64>, cr: i64| {
            w.read_row(cr, 2, row);
            row.clone()
        };
        assert_eq!(at(&w, &mut row, 5), [0.0, 8.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(at(&w, &mut row, 6), [0.0, 0.0, 4.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(at(&w, &mut row, 8), [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 6.0]);
        assert_eq!(at(&w, &mut row, 7), [0.0; 8]);
    }
}
