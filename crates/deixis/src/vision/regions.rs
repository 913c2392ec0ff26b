//! Connected regions of a [`BitMask`] (8-connectivity, as OpenCV's outer
//! contours), found on row runs so the cost follows the number of runs, not pixels.

use super::mask::BitMask;

/// A horizontal run of set pixels `[x1, x2)` in row `y`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Run {
    pub y: u32,
    pub x1: u32,
    pub x2: u32,
}

/// One connected region with its area and pixel bounding box.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Region {
    pub runs: Vec<Run>,
    pub area: u64,
    /// Inclusive pixel bounds: `min_x..=max_x`, `min_y..=max_y`.
    pub min_x: u32,
    pub min_y: u32,
    pub max_x: u32,
    pub max_y: u32,
}

impl Region {
    /// The region alone, as a mask of `(max - min + 1 + 2·pad)` pixels with
    /// the region offset by `pad`; returns it with the offset of its origin.
    pub fn to_cropped_mask(&self, pad: u32) -> (BitMask, (u32, u32)) {
        let w = self.max_x - self.min_x + 1 + 2 * pad;
        let h = self.max_y - self.min_y + 1 + 2 * pad;
        let mut m = BitMask::new(w, h);
        for r in &self.runs {
            m.set_span(r.y - self.min_y + pad, r.x1 - self.min_x + pad, r.x2 - self.min_x + pad);
        }
        (m, (self.min_x, self.min_y))
    }
}

/// The runs of one mask row, left to right: the set bits of
/// `w ^ (w << 1 | carry)` are where the row turns on or off, so each run
/// costs two bit scans and empty or full words none.
#[inline]
pub fn row_runs(mask: &BitMask, y: u32, out: &mut Vec<Run>) {
    let row = mask.row(y);
    // Most rows of a cube's or hand's mask are empty: one pass of ORs.
    if row.iter().fold(0, |a, &w| a | w) == 0 {
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU supports AVX-512 F, checked just above.
        return unsafe { row_runs_avx512(row, y, mask.width(), out) };
    }
    row_runs_scalar(row, y, mask.width(), out);
}

/// [`row_runs`] word by word.
fn row_runs_scalar(row: &[u64], y: u32, width: u32, out: &mut Vec<Run>) {
    let (mut edges, mut carry) = (Edges::new(y), 0u64);
    for (wi, &w) in row.iter().enumerate() {
        edges.word(wi, w ^ ((w << 1) | carry), out);
        carry = w >> 63;
    }
    edges.close(width, out);
}

/// A row's on/off edges, word by word, made into runs.
struct Edges {
    y: u32,
    start: u32,
    inside: bool,
}

impl Edges {
    fn new(y: u32) -> Self {
        Self { y, start: 0, inside: false }
    }

    /// The edges of word `wi` (bit k: pixel 64·wi + k differs from the one before it).
    #[inline]
    fn word(&mut self, wi: usize, mut edges: u64, out: &mut Vec<Run>) {
        while edges != 0 {
            let x = wi as u32 * 64 + edges.trailing_zeros();
            if self.inside {
                out.push(Run { y: self.y, x1: self.start, x2: x });
            } else {
                self.start = x;
            }
            self.inside = !self.inside;
            edges &= edges - 1;
        }
    }

    /// Bits past the row's width are clear, so a run still open reaches the width.
    fn close(self, width: u32, out: &mut Vec<Run>) {
        if self.inside {
            out.push(Run { y: self.y, x1: self.start, x2: width });
        }
    }
}

/// [`row_runs`] of a row with set pixels: the edges of 8 words per step,
/// and only words with an edge visited (most words of a mask row have none).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn row_runs_avx512(row: &[u64], y: u32, width: u32, out: &mut Vec<Run>) {
    use std::arch::x86_64::*;
    let (mut edges, mut before, mut buf) = (Edges::new(y), _mm512_setzero_si512(), [0u64; 8]);
    for (c, eight) in row.chunks(8).enumerate() {
        let lanes = super::simd::valid_bits(eight.len()) as u8;
        // SAFETY: a masked load of the chunk's words only.
        let w = unsafe { _mm512_maskz_loadu_epi64(lanes, eight.as_ptr().cast()) };
        // Each word's predecessor: the previous chunk's last word, then this chunk's.
        let prev = _mm512_alignr_epi64::<7>(w, before);
        let e = _mm512_xor_si512(w, _mm512_or_si512(_mm512_slli_epi64::<1>(w), _mm512_srli_epi64::<63>(prev)));
        let mut live = _mm512_test_epi64_mask(e, e);
        before = w;
        if live == 0 {
            continue;
        }
        // SAFETY: a 64-byte store into the 8 words of `buf`.
        unsafe { _mm512_storeu_si512(buf.as_mut_ptr().cast(), e) };
        while live != 0 {
            let k = live.trailing_zeros() as usize;
            edges.word(8 * c + k, buf[k], out);
            live &= live - 1;
        }
    }
    edges.close(width, out);
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        parent[i as usize] = parent[parent[i as usize] as usize];
        i = parent[i as usize];
    }
    i
}

/// All 8-connected regions, ordered by their first pixel in raster order.
pub fn regions(mask: &BitMask) -> Vec<Region> {
    // Rows outside the occupied band hold no runs.
    let Some((first, last)) = mask.occupied_rows() else {
        return Vec::new();
    };
    let mut runs = Vec::new();
    // Runs of row y (y in the band) start at row_start[y − first].
    let mut row_start = Vec::with_capacity((last - first + 2) as usize);
    for y in first..=last {
        row_start.push(runs.len());
        row_runs(mask, y, &mut runs);
    }
    row_start.push(runs.len());
    let mut parent = linked(&runs, &row_start);
    collect_regions(&runs, &mut parent)
}

/// Union-find parents of `runs` (row by row, row k's from `row_start[k]`,
/// consecutive rows) with 8-connected runs of neighbouring rows joined;
/// each root is its set's first run.
fn linked(runs: &[Run], row_start: &[usize]) -> Vec<u32> {
    let mut parent: Vec<u32> = (0..runs.len() as u32).collect();
    for y in 1..row_start.len().saturating_sub(1) {
        let (prev, cur) = (row_start[y - 1]..row_start[y], row_start[y]..row_start[y + 1]);
        let mut j = prev.start;
        for i in cur {
            let r = runs[i];
            // Skip previous-row runs that end left of r (8-connected: touch diagonally).
            while j < prev.end && runs[j].x2 < r.x1 {
                j += 1;
            }
            // Run i's root: itself until joined below (it joins nothing before).
            let (mut root, mut k) = (i as u32, j);
            while k < prev.end && runs[k].x1 <= r.x2 {
                let other = find(&mut parent, k as u32);
                if other != root {
                    parent[root.max(other) as usize] = root.min(other);
                    root = root.min(other);
                }
                k += 1;
            }
        }
    }
    parent
}

/// The runs of unset pixels inside `[x1, y1, x2, y2)` that no 8-connected
/// path of unset pixels joins to that box's edge (the mask's holes when the
/// box is its set pixels' box), row by row. The gaps between a row's runs
/// are labelled directly: no inverted copy, no regions built.
pub fn enclosed_gaps(mask: &BitMask, [x1, y1, x2, y2]: [u32; 4]) -> Vec<Run> {
    let (x2, y2) = (x2.min(mask.width()), y2.min(mask.height()));
    if x1 >= x2 || y1 >= y2 {
        return Vec::new();
    }
    let (mut gaps, mut set) = (Vec::new(), Vec::new());
    let mut row_start = Vec::with_capacity((y2 - y1 + 1) as usize);
    for y in y1..y2 {
        row_start.push(gaps.len());
        set.clear();
        row_runs(mask, y, &mut set);
        let mut x = x1;
        for r in set.iter().filter(|r| r.x2 > x1 && r.x1 < x2) {
            if r.x1 > x {
                gaps.push(Run { y, x1: x, x2: r.x1 });
            }
            x = r.x2.min(x2);
        }
        if x < x2 {
            gaps.push(Run { y, x1: x, x2 });
        }
    }
    row_start.push(gaps.len());
    let mut parent = linked(&gaps, &row_start);
    let mut open = vec![false; gaps.len()];
    for (i, g) in gaps.iter().enumerate() {
        if g.x1 == x1 || g.x2 == x2 || g.y == y1 || g.y + 1 == y2 {
            open[find(&mut parent, i as u32) as usize] = true;
        }
    }
    (0..gaps.len()).filter(|&i| !open[find(&mut parent, i as u32) as usize]).map(|i| gaps[i]).collect()
}

fn collect_regions(runs: &[Run], parent: &mut [u32]) -> Vec<Region> {
    // Regions numbered by first run; each run's region, and the run count
    // of each, so that every region's runs are allocated once.
    let mut index_of_root = vec![u32::MAX; runs.len()];
    let mut region_of = Vec::with_capacity(runs.len());
    let mut counts: Vec<usize> = Vec::new();
    for i in 0..runs.len() {
        let root = find(parent, i as u32) as usize;
        if index_of_root[root] == u32::MAX {
            index_of_root[root] = counts.len() as u32;
            counts.push(0);
        }
        let k = index_of_root[root];
        counts[k as usize] += 1;
        region_of.push(k);
    }
    let mut out: Vec<Region> = counts
        .iter()
        .map(|&n| Region { runs: Vec::with_capacity(n), area: 0, min_x: u32::MAX, min_y: u32::MAX, max_x: 0, max_y: 0 })
        .collect();
    for (r, &k) in runs.iter().zip(&region_of) {
        let reg = &mut out[k as usize];
        reg.runs.push(*r);
        reg.area += (r.x2 - r.x1) as u64;
        reg.min_x = reg.min_x.min(r.x1);
        reg.min_y = reg.min_y.min(r.y);
        reg.max_x = reg.max_x.max(r.x2 - 1);
        reg.max_y = reg.max_y.max(r.y);
    }
    out
}

/// The region with the largest area; ties go to the first in raster order.
pub fn largest_region(mask: &BitMask) -> Option<Region> {
    let mut best: Option<Region> = None;
    for r in regions(mask) {
        if best.as_ref().is_none_or(|b| r.area > b.area) {
            best = Some(r);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mask(rows: &[&str]) -> BitMask {
        let mut m = BitMask::new(rows[0].len() as u32, rows.len() as u32);
        for (y, r) in rows.iter().enumerate() {
            for (x, c) in r.chars().enumerate() {
                m.set(x as u32, y as u32, c == '#');
            }
        }
        m
    }

    #[test]
    fn diagonal_pixels_are_one_region() {
        let rs = regions(&mask(&["#...", ".#..", "..#.", "....", "##.#"]));
        assert_eq!(rs.len(), 3);
        assert_eq!(rs[0].area, 3);
        assert_eq!((rs[0].min_x, rs[0].max_x, rs[0].min_y, rs[0].max_y), (0, 2, 0, 2));
    }

    #[test]
    fn u_shape_merges_late() {
        let rs = regions(&mask(&["#.#", "#.#", "###"]));
        assert_eq!(rs.len(), 1);
        assert_eq!(rs[0].area, 7);
    }

    #[test]
    fn runs_cross_word_boundaries() {
        let mut m = BitMask::new(200, 1);
        for x in 60..140 {
            m.set(x, 0, true);
        }
        m.set(199, 0, true);
        let mut runs = Vec::new();
        row_runs(&m, 0, &mut runs);
        assert_eq!(runs, vec![Run { y: 0, x1: 60, x2: 140 }, Run { y: 0, x1: 199, x2: 200 }]);
    }

    mod props {
        use super::*;
        use proptest::prelude::*;

        /// The runs of a row read pixel by pixel.
        fn runs_by_pixel(m: &BitMask, y: u32) -> Vec<Run> {
            let mut out = Vec::new();
            let mut x = 0;
            while x < m.width() {
                if m.get(x, y) {
                    let x1 = x;
                    while x < m.width() && m.get(x, y) {
                        x += 1;
                    }
                    out.push(Run { y, x1, x2: x });
                }
                x += 1;
            }
            out
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(300))]
            /// Empty, full and mixed rows of any width (whole and ragged last
            /// words; past 512 pixels the vector rows carry across steps).
            #[test]
            fn row_runs_equal_the_runs_read_pixel_by_pixel(w in 1u32..1200, kind in 0u8..4, seed in any::<u64>()) {
                let mut rng = crate::rng::Rng::new(seed);
                let mut m = BitMask::new(w, 1);
                for x in 0..w {
                    let on = match kind { 0 => false, 1 => true, 2 => rng.below(2) == 0, _ => rng.below(20) != 0 };
                    m.set(x, 0, on);
                }
                let (mut runs, mut scalar) = (Vec::new(), Vec::new());
                row_runs(&m, 0, &mut runs);
                row_runs_scalar(m.row(0), 0, w, &mut scalar);
                prop_assert_eq!(&runs, &runs_by_pixel(&m, 0));
                prop_assert_eq!(scalar, runs);
            }
        }
    }

    #[test]
    fn enclosed_gaps_are_the_unset_pixels_cut_off_from_the_box_edge() {
        // A ring with a one-pixel hole, a diagonal leak (8-connected) and a bay.
        let m = mask(&["#####.", "#.#.#.", "#####.", "###.#.", "####.#", "#.###."]);
        assert_eq!(enclosed_gaps(&m, [0, 0, 6, 6]), vec![Run { y: 1, x1: 1, x2: 2 }, Run { y: 1, x1: 3, x2: 4 }]);
        // In a box one column narrower the gaps in column 5 touch its edge; the others stay.
        assert_eq!(enclosed_gaps(&m, [0, 0, 5, 6]), vec![Run { y: 1, x1: 1, x2: 2 }, Run { y: 1, x1: 3, x2: 4 }]);
        // Boxes past the mask are clipped; empty boxes have no gaps.
        assert_eq!(enclosed_gaps(&m, [0, 0, 60, 60]).len(), 2);
        assert!(enclosed_gaps(&m, [3, 3, 3, 9]).is_empty());
    }

    #[test]
    fn largest_region_picks_by_area() {
        let r = largest_region(&mask(&["#..##", "...##", "....."])).unwrap();
        assert_eq!(r.area, 4);
        assert!(largest_region(&mask(&["...", "..."])).is_none());
    }
}
