//! Outer contours of regions, traced by imageproc (Suzuki–Abe) on a crop.

use image::GrayImage;
use imageproc::contours::{find_contours, BorderType};

use super::regions::Region;
use crate::geometry::Point;

/// The outer border of `region` in image coordinates, every border pixel in
/// tracing order (OpenCV's `CHAIN_APPROX_NONE`). Only the region's bounding
/// box is scanned.
pub fn outer_contour(region: &Region) -> Vec<Point> {
    let (crop, (ox, oy)) = region.to_cropped_mask(1);
    let gray = GrayImage::from_fn(crop.width(), crop.height(), |x, y| image::Luma([crop.get(x, y) as u8]));
    find_contours::<i32>(&gray)
        .into_iter()
        .filter(|c| c.border_type == BorderType::Outer)
        .max_by_key(|c| c.points.len())
        .map(|c| c.points.iter().map(|p| Point::new((p.x + ox as i32 - 1) as f64, (p.y + oy as i32 - 1) as f64)).collect())
        .unwrap_or_default()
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
            out.push(a.add(b.sub(a).scale(t / len)));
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
}
