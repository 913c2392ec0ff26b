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
    let (mut start, mut inside, mut carry) = (0u32, false, 0u64);
    for (wi, &w) in row.iter().enumerate() {
        // Bits past the row's width are clear, so a run reaching the last
        // word's end closes at the width or after the loop.
        let mut edges = w ^ ((w << 1) | carry);
        carry = w >> 63;
        while edges != 0 {
            let x = wi as u32 * 64 + edges.trailing_zeros();
            if inside {
                out.push(Run { y, x1: start, x2: x });
            } else {
                start = x;
            }
            inside = !inside;
            edges &= edges - 1;
        }
    }
    if inside {
        out.push(Run { y, x1: start, x2: mask.width() });
    }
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
    let mut parent: Vec<u32> = (0..runs.len() as u32).collect();
    for y in 1..row_start.len() - 1 {
        let (prev, cur) = (row_start[y - 1]..row_start[y], row_start[y]..row_start[y + 1]);
        let mut j = prev.start;
        for i in cur {
            let r = runs[i];
            // Skip previous-row runs that end left of r (8-connected: touch diagonally).
            while j < prev.end && runs[j].x2 < r.x1 {
                j += 1;
            }
            let mut k = j;
            while k < prev.end && runs[k].x1 <= r.x2 {
                let (a, b) = (find(&mut parent, i as u32), find(&mut parent, k as u32));
                if a != b {
                    parent[a.max(b) as usize] = a.min(b);
                }
                k += 1;
            }
        }
    }
    collect_regions(&runs, &mut parent)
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
            /// Empty, full and mixed rows of any width (whole and ragged last words).
            #[test]
            fn row_runs_equal_the_runs_read_pixel_by_pixel(w in 1u32..200, kind in 0u8..4, seed in any::<u64>()) {
                let mut rng = crate::rng::Rng::new(seed);
                let mut m = BitMask::new(w, 1);
                for x in 0..w {
                    let on = match kind { 0 => false, 1 => true, 2 => rng.below(2) == 0, _ => rng.below(20) != 0 };
                    m.set(x, 0, on);
                }
                let mut runs = Vec::new();
                row_runs(&m, 0, &mut runs);
                prop_assert_eq!(runs, runs_by_pixel(&m, 0));
            }
        }
    }

    #[test]
    fn largest_region_picks_by_area() {
        let r = largest_region(&mask(&["#..##", "...##", "....."])).unwrap();
        assert_eq!(r.area, 4);
        assert!(largest_region(&mask(&["...", "..."])).is_none());
    }
}
