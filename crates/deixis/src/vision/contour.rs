//! Outer contours of regions, traced by imageproc (Suzuki–Abe) on a crop.

use super::regions::Region;
use crate::geometry::Point;

/// The 8 neighbour steps clockwise on screen (y down), starting west.
const STEPS: [(i32, i32); 8] = [(-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0), (1, 1), (0, 1), (-1, 1)];

fn step_index(d: (i32, i32)) -> usize {
    STEPS.iter().position(|&s| s == d).unwrap_or(0)
}

/// The outer border of `region` in image coordinates, every border pixel in
/// tracing order (OpenCV's `CHAIN_APPROX_NONE`): Suzuki–Abe border following
/// from the region's first pixel in raster order, the same sequence as
/// `imageproc::contours::find_contours`, but walking only the border instead
/// of scanning the region's bounding box.
pub fn outer_contour(region: &Region) -> Vec<Point> {
    traced(region, usize::MAX)
}

/// Whether [`outer_contour`] of `region` has more than `n` points; the
/// tracing stops as soon as it does (a cube's border is hundreds of
/// points, the noise test asks for more than ten).
pub fn contour_longer_than(region: &Region, n: usize) -> bool {
    traced(region, n.saturating_add(1)).len() > n
}

/// [`outer_contour`], ended after `limit` points.
fn traced(region: &Region, limit: usize) -> Vec<Point> {
    let (crop, (ox, oy)) = region.to_cropped_mask(1);
    let on = |x: i32, y: i32| x >= 0 && y >= 0 && crop.get(x as u32, y as u32);
    let Some(first) = region.runs.first() else {
        return Vec::new();
    };
    let start = ((first.x1 - region.min_x + 1) as i32, 1i32);
    let to_image = |p: (i32, i32)| Point::new((p.0 + ox as i32 - 1) as f64, (p.1 + oy as i32 - 1) as f64);
    // Clockwise from the west neighbour (background) for the first step.
    let Some(pos1) = (0..8).map(|k| STEPS[k]).map(|d| (start.0 + d.0, start.1 + d.1)).find(|&p| on(p.0, p.1)) else {
        return vec![to_image(start)];
    };
    let (mut prev, mut cur) = (pos1, start);
    let mut out = Vec::new();
    while out.len() < limit {
        out.push(to_image(cur));
        // Counter-clockwise from just before the direction back to `prev`.
        let back = step_index((prev.0 - cur.0, prev.1 - cur.1));
        let next = (1..=8).map(|k| STEPS[(back + 8 - k) % 8]).map(|d| (cur.0 + d.0, cur.1 + d.1)).find(|&p| on(p.0, p.1)).unwrap_or(prev);
        if next == start && cur == pos1 {
            break;
        }
        (prev, cur) = (cur, next);
    }
    out
}

/// How a traced contour is stored, as OpenCV's `ContourApproximationModes`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContourApprox {
    /// Every border pixel (`CHAIN_APPROX_NONE`).
    None,
    /// Only the end points of horizontal, vertical and diagonal runs
    /// (`CHAIN_APPROX_SIMPLE`, the authors' setting). Contour steps then span
    /// whole straight runs, which is what makes δ acute at a fingertip.
    Simple,
    /// Points at equal arc-length spacing along the border (deixis's
    /// default): a contour step then has a fixed length, however jagged the
    /// mask's edge, so δ measures the finger's shape and not pixel noise.
    #[default]
    Resampled,
}

/// Drops the points where the chain goes on in the same direction
/// (OpenCV's `CHAIN_APPROX_SIMPLE` on a closed chain).
pub fn compress_chain(points: &[Point]) -> Vec<Point> {
    let n = points.len();
    if n < 3 {
        return points.to_vec();
    }
    // f64::signum(0.0) is 1.0, so compare signs as integers.
    let sign = |v: f64| (v > 0.0) as i8 - (v < 0.0) as i8;
    let step = |a: Point, b: Point| (sign(b.x - a.x), sign(b.y - a.y));
    (0..n)
        .filter(|&i| {
            let (prev, cur, next) = (points[(i + n - 1) % n], points[i], points[(i + 1) % n]);
            step(prev, cur) != step(cur, next)
        })
        .map(|i| points[i])
        .collect()
}

/// Points every `spacing_px` of arc length along a closed polyline,
/// starting at its first point.
pub fn resample_closed(points: &[Point], spacing_px: f64) -> Vec<Point> {
    let n = points.len();
    if n < 2 || spacing_px <= 0.0 {
        return points.to_vec();
    }
    let mut out = vec![points[0]];
    let mut carry = 0.0; // arc length since the last emitted point
    for i in 0..n {
        let (a, b) = (points[i], points[(i + 1) % n]);
        let len = a.dist(b);
        let mut t = spacing_px - carry;
        while t < len {
            out.push(a.plus(b.minus(a).scale(t / len)));
            t += spacing_px;
        }
        carry = len - (t - spacing_px);
    }
    // The loop closes at the start point; drop a duplicate of it.
    if out.len() > 1 && out[out.len() - 1].dist(out[0]) < spacing_px * 0.5 {
        out.pop();
    }
    out
}

/// The outer contour in the given representation.
pub fn outer_contour_approx(region: &Region, approx: ContourApprox, spacing_px: f64) -> Vec<Point> {
    let full = outer_contour(region);
    match approx {
        ContourApprox::None => full,
        ContourApprox::Simple => compress_chain(&full),
        ContourApprox::Resampled => resample_closed(&full, spacing_px),
    }
}

/// Area and centroid from the contour polygon's moments, as OpenCV's
/// `moments(contour)`; `None` for a degenerate (zero-area) contour.
pub fn contour_centroid(contour: &[Point]) -> Option<(f64, Point)> {
    let n = contour.len();
    let (mut m00, mut m10, mut m01) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (p, q) = (contour[i], contour[(i + 1) % n]);
        let c = p.cross(q);
        m00 += c;
        m10 += (p.x + q.x) * c;
        m01 += (p.y + q.y) * c;
    }
    if m00.abs() < 1e-9 {
        return None;
    }
    Some((m00.abs() / 2.0, Point::new(m10 / (3.0 * m00), m01 / (3.0 * m00))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::mask::BitMask;
    use crate::vision::regions::largest_region;

    #[test]
    fn tracing_matches_imageproc_on_odd_shapes() {
        use imageproc::contours::{find_contours, BorderType};
        let mut x = 7u64;
        for _ in 0..40 {
            let mut m = BitMask::new(23, 19);
            for y in 0..19 {
                for xx in 0..23 {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    let d = ((xx as f64 - 11.0).powi(2) + (y as f64 - 9.0).powi(2)).sqrt();
                    m.set(xx, y, d < 4.0 || (d < 8.0 && !x.is_multiple_of(3)));
                }
            }
            let region = largest_region(&m).unwrap();
            let (crop, (ox, oy)) = region.to_cropped_mask(1);
            let gray = image::GrayImage::from_fn(crop.width(), crop.height(), |a, b| image::Luma([crop.get(a, b) as u8]));
            let theirs: Vec<Point> = find_contours::<i32>(&gray)
                .into_iter()
                .find(|c| c.border_type == BorderType::Outer)
                .unwrap()
                .points
                .iter()
                .map(|p| Point::new((p.x + ox as i32 - 1) as f64, (p.y + oy as i32 - 1) as f64))
                .collect();
            assert_eq!(outer_contour(&region), theirs);
        }
    }

    #[test]
    fn contour_of_a_rectangle() {
        let mut m = BitMask::new(20, 20);
        for y in 5..10 {
            for x in 3..13 {
                m.set(x, y, true);
            }
        }
        let c = outer_contour(&largest_region(&m).unwrap());
        // Perimeter pixels of a 10×5 block.
        assert_eq!(c.len(), 2 * (10 + 5) - 4);
        assert!(c.iter().all(|p| (3.0..=12.0).contains(&p.x) && (5.0..=9.0).contains(&p.y)));
        let (area, cen) = contour_centroid(&c).unwrap();
        assert_eq!(area, 9.0 * 4.0);
        assert_eq!(cen, Point::new(7.5, 7.0));
    }

    #[test]
    fn chain_compression_keeps_corners_and_resampling_walks_arc_length() {
        let mut chain = Vec::new();
        for x in 3..12 {
            chain.push(Point::new(x as f64, 5.0));
        }
        for y in 5..9 {
            chain.push(Point::new(12.0, y as f64));
        }
        for x in (4..=12).rev() {
            chain.push(Point::new(x as f64, 9.0));
        }
        for y in (6..=9).rev() {
            chain.push(Point::new(3.0, y as f64));
        }
        let corners = compress_chain(&chain);
        assert_eq!(corners, [Point::new(3.0, 5.0), Point::new(12.0, 5.0), Point::new(12.0, 9.0), Point::new(3.0, 9.0)]);
        assert_eq!(contour_centroid(&corners), contour_centroid(&chain));
        // Perimeter 2·(9 + 4) = 26 px at 2 px spacing: 13 points.
        let r = resample_closed(&corners, 2.0);
        assert_eq!(r.len(), 13);
        assert_eq!(r[1], Point::new(5.0, 5.0));
        assert_eq!(r[5], Point::new(12.0, 6.0), "steps go round corners by arc length");
        assert!(r.iter().all(|p| p.x == 3.0 || p.x == 12.0 || p.y == 5.0 || p.y == 9.0));
    }

    mod props {
        use super::*;
        use crate::vision::regions::regions;
        use imageproc::contours::{find_contours, BorderType};
        use proptest::prelude::*;

        fn arbitrary_mask() -> impl Strategy<Value = BitMask> {
            (1u32..48, 1u32..48, 20u32..=90, any::<u64>()).prop_map(|(w, h, density, seed)| {
                let mut rng = crate::rng::Rng::new(seed);
                let mut m = BitMask::new(w, h);
                for y in 0..h {
                    for x in 0..w {
                        m.set(x, y, rng.below(100) < density as usize);
                    }
                }
                m
            })
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(300))]
            /// Every region's outer border, traced on its crop, equals the
            /// outer border imageproc (Suzuki–Abe) finds on the region alone.
            #[test]
            fn outer_contours_equal_imageproc(m in arbitrary_mask()) {
                for region in regions(&m) {
                    let (crop, (ox, oy)) = region.to_cropped_mask(1);
                    let gray = image::GrayImage::from_fn(crop.width(), crop.height(), |a, b| image::Luma([crop.get(a, b) as u8]));
                    let outer = find_contours::<i32>(&gray).into_iter().find(|c| c.border_type == BorderType::Outer);
                    prop_assert!(outer.is_some(), "imageproc finds the region's border");
                    let theirs: Vec<Point> = outer.map(|c| c.points).unwrap_or_default()
                        .iter()
                        .map(|p| Point::new((p.x + ox as i32 - 1) as f64, (p.y + oy as i32 - 1) as f64))
                        .collect();
                    prop_assert_eq!(outer_contour(&region), theirs);
                }
            }

            /// The early-ending test answers as the whole contour's length does.
            #[test]
            fn the_length_test_agrees_with_the_whole_contour(m in arbitrary_mask(), n in 0usize..200) {
                for region in regions(&m) {
                    prop_assert_eq!(contour_longer_than(&region, n), outer_contour(&region).len() > n);
                }
            }
        }
    }
}
