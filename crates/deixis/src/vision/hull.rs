//! Convex hull as indices into a contour, and convexity defects.

use crate::geometry::Point;
use serde::{Deserialize, Serialize};

/// Indices of the contour points on the convex hull, ascending along the
/// contour (the order convexity defects need). Collinear points are left out;
/// of repeated points, the first is used. Fewer than 3 distinct points give
/// the distinct points themselves.
pub fn convex_hull_indices(contour: &[Point]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..contour.len()).collect();
    order.sort_by(|&a, &b| {
        let (p, q) = (contour[a], contour[b]);
        p.x.total_cmp(&q.x).then(p.y.total_cmp(&q.y)).then(a.cmp(&b))
    });
    order.dedup_by(|a, b| contour[*a] == contour[*b]);
    if order.len() < 3 {
        return order;
    }
    // Andrew's monotone chain: lower then upper chain, dropping non-left turns.
    let turn = |o: usize, a: usize, b: usize| contour[a].minus(contour[o]).cross(contour[b].minus(contour[o]));
    let mut hull: Vec<usize> = Vec::with_capacity(order.len() + 1);
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &usize>> = if pass == 0 { Box::new(order.iter()) } else { Box::new(order.iter().rev()) };
        for &i in iter {
            while hull.len() >= start + 2 && turn(hull[hull.len() - 2], hull[hull.len() - 1], i) <= 0.0 {
                hull.pop();
            }
            hull.push(i);
        }
        hull.pop();
    }
    hull.sort_unstable();
    hull
}

/// A convexity defect: the contour between two consecutive hull points
/// (`start`, `end`) and its point `far` deepest inside the hull.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Defect {
    pub start: usize,
    pub end: usize,
    pub far: usize,
    /// Distance of `far` from the line through the hull points, in pixels.
    pub depth_px: f64,
}

/// Convexity defects deeper than `min_depth_px` for hull indices ascending
/// along the contour, as OpenCV's `convexityDefects`.
pub fn convexity_defects(contour: &[Point], hull: &[usize], min_depth_px: f64) -> Vec<Defect> {
    let n = contour.len();
    if hull.len() < 3 {
        return Vec::new();
    }
    let mut out = Vec::new();
    for k in 0..hull.len() {
        let (start, end) = (hull[k], hull[(k + 1) % hull.len()]);
        let (a, b) = (contour[start], contour[end]);
        let ab = b.minus(a);
        let len = ab.norm();
        let mut best: Option<(usize, f64)> = None;
        let mut i = (start + 1) % n;
        while i != end {
            let p = contour[i];
            let d = if len > 0.0 { ab.cross(p.minus(a)).abs() / len } else { p.dist(a) };
            if best.is_none_or(|(_, bd)| d > bd) {
                best = Some((i, d));
            }
            i = (i + 1) % n;
        }
        if let Some((far, depth_px)) = best {
            if depth_px > min_depth_px {
                out.push(Defect { start, end, far, depth_px });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pts(v: &[(f64, f64)]) -> Vec<Point> {
        v.iter().map(|&(x, y)| Point::new(x, y)).collect()
    }

    #[test]
    fn hull_of_square_with_inner_and_edge_points() {
        let c = pts(&[(0.0, 0.0), (5.0, 0.0), (10.0, 0.0), (10.0, 10.0), (5.0, 4.0), (0.0, 10.0)]);
        assert_eq!(convex_hull_indices(&c), vec![0, 2, 3, 5]);
    }

    #[test]
    fn notch_gives_one_defect() {
        // A "V" notch at the top of a square.
        let c = pts(&[(0.0, 0.0), (5.0, 6.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]);
        let hull = convex_hull_indices(&c);
        let d = convexity_defects(&c, &hull, 4.0);
        assert_eq!(d.len(), 1);
        assert_eq!(d[0].far, 1);
        assert!((d[0].depth_px - 6.0).abs() < 1e-9);
        assert!(convexity_defects(&c, &hull, 6.5).is_empty());
    }
}
