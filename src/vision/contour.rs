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
}
