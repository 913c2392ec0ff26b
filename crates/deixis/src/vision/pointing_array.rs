//! The pointing array (paper Section 4.4): a ray from Ψ3 through the
//! fingertip ρ to the image border, and the quality φ of each box it hits.

use serde::{Deserialize, Serialize};

use super::objects::DetectedObject;
use crate::geometry::{clip_polygon_left, clip_segment, polygon_area, BoxPx, Point};

/// One object box crossed by the ray.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoxHit {
    pub color: String,
    /// Areas of the two parts the ray's line cuts the box into.
    pub area_a_px: f64,
    pub area_b_px: f64,
    /// min/max of the two areas, in [0, 1].
    pub phi: f64,
    /// φ is at least the cutoff.
    pub kept: bool,
}

/// The ray and its verdict.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointingArray {
    /// The fingertip ρ, where the ray starts.
    pub start: Point,
    /// Where the ray leaves the image.
    pub end: Point,
    /// Hits in the order of the objects given.
    pub hits: Vec<BoxHit>,
    /// The colour with the highest kept φ (ties: the first object).
    pub target: Option<String>,
    pub phi: Option<f64>,
}

/// Where the ray from `from` in direction `dir` leaves `[0, w] × [0, h]`;
/// `None` when `dir` is zero or `from` lies outside.
pub fn ray_to_border(from: Point, dir: Point, width: f64, height: f64) -> Option<Point> {
    if dir.norm() == 0.0 || !BoxPx::new(0.0, 0.0, width, height).contains(from) {
        return None;
    }
    let mut t = f64::INFINITY;
    if dir.x > 0.0 {
        t = t.min((width - from.x) / dir.x);
    } else if dir.x < 0.0 {
        t = t.min(-from.x / dir.x);
    }
    if dir.y > 0.0 {
        t = t.min((height - from.y) / dir.y);
    } else if dir.y < 0.0 {
        t = t.min(-from.y / dir.y);
    }
    Some(from.plus(dir.scale(t)))
}

/// φ of a box for the line through `a` and `b`: the smaller over the larger
/// of the two parts; 0 when the line misses the box.
pub fn split_quality(bx: &BoxPx, a: Point, b: Point) -> (f64, f64, f64) {
    let area = bx.area();
    let left = polygon_area(&clip_polygon_left(&bx.corners(), a, b)).clamp(0.0, area);
    let right = area - left;
    let (lo, hi) = (left.min(right), left.max(right));
    (left, right, if hi > 0.0 { lo / hi } else { 0.0 })
}

/// The pointing array from Ψ3 through ρ against the detected objects.
pub fn pointing_array(psi3: Point, rho: Point, objects: &[DetectedObject], width: u32, height: u32, min_phi: f64) -> Option<PointingArray> {
    let end = ray_to_border(rho, rho.minus(psi3), width as f64, height as f64)?;
    let hits: Vec<BoxHit> = objects
        .iter()
        .filter(|o| clip_segment(rho, end, &o.bbox).is_some_and(|(t0, t1)| t1 > t0))
        .map(|o| {
            let (area_a_px, area_b_px, phi) = split_quality(&o.bbox, psi3, rho);
            BoxHit { color: o.color.clone(), area_a_px, area_b_px, phi, kept: phi >= min_phi }
        })
        .collect();
    let best = hits.iter().filter(|h| h.kept).fold(None::<&BoxHit>, |best, h| match best {
        Some(b) if b.phi >= h.phi => Some(b),
        _ => Some(h),
    });
    Some(PointingArray { start: rho, end, target: best.map(|h| h.color.clone()), phi: best.map(|h| h.phi), hits })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obj(color: &str, x1: f64, y1: f64, x2: f64, y2: f64) -> DetectedObject {
        DetectedObject { color: color.into(), bbox: BoxPx::new(x1, y1, x2, y2), area_px: 0 }
    }

    #[test]
    fn central_hit_beats_lateral_hit() {
        let objects = [obj("red", 40.0, 100.0, 60.0, 120.0), obj("green", 45.0, 150.0, 70.0, 170.0)];
        let pa = pointing_array(Point::new(50.0, 10.0), Point::new(50.0, 50.0), &objects, 200, 200, 0.2).unwrap();
        assert_eq!(pa.end, Point::new(50.0, 200.0));
        assert_eq!(pa.hits.len(), 2);
        assert!((pa.hits[0].phi - 1.0).abs() < 1e-12);
        assert!((pa.hits[1].phi - 5.0 / 20.0).abs() < 1e-12);
        assert_eq!(pa.target.as_deref(), Some("red"));
    }

    #[test]
    fn boxes_behind_the_fingertip_or_barely_cut_are_not_targets() {
        let objects = [obj("red", 40.0, 0.0, 60.0, 5.0), obj("yellow", 49.0, 100.0, 100.0, 120.0)];
        let pa = pointing_array(Point::new(50.0, 10.0), Point::new(50.0, 50.0), &objects, 200, 200, 0.2).unwrap();
        assert_eq!(pa.hits.len(), 1);
        assert!(!pa.hits[0].kept);
        assert_eq!(pa.target, None);
    }

    #[test]
    fn no_ray_without_direction() {
        assert!(pointing_array(Point::new(5.0, 5.0), Point::new(5.0, 5.0), &[], 10, 10, 0.2).is_none());
    }
}
