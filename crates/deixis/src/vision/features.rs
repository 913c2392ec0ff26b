//! Hand features for the GWR (paper Section 5.1): V = (α, c_x, c_y, ρ_x, ρ_y).

use nalgebra::{Matrix2, SymmetricEigen};
use serde::{Deserialize, Serialize};

use crate::geometry::Point;

/// A fitted line: a point on it and a unit direction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Line {
    pub point: Point,
    pub dir: Point,
}

/// The least-squares (L2) line through `points`, as OpenCV's
/// `fitLine(DIST_L2)`: through the centroid along the principal axis.
pub fn fit_line_l2(points: &[Point]) -> Option<Line> {
    let n = points.len();
    if n < 2 {
        return None;
    }
    let c = crate::geometry::centroid(points.iter().copied())?;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in points {
        let d = p.minus(c);
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
    }
    let eig = SymmetricEigen::new(Matrix2::new(sxx, sxy, sxy, syy));
    let k = if eig.eigenvalues[0] >= eig.eigenvalues[1] { 0 } else { 1 };
    let v = eig.eigenvectors.column(k);
    let dir = Point::new(v[0], v[1]);
    (dir.norm() > 0.0).then(|| Line { point: c, dir: dir.scale(1.0 / dir.norm()) })
}

/// The GWR's view of one hand.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HandFeatures {
    /// Angle between the horizontal through ρ (towards x = 0) and the
    /// pointing direction (towards the bottom border), in degrees (0, 180).
    pub alpha_deg: f64,
    pub pointing_direction: Line,
    /// Where the pointing direction crosses the horizontal through ρ.
    pub intersection: Option<Point>,
    pub centroid: Point,
    pub fingertip: Point,
}

impl HandFeatures {
    /// V = (α, c_x, c_y, ρ_x, ρ_y).
    pub fn vector(&self) -> [f64; 5] {
        [self.alpha_deg, self.centroid.x, self.centroid.y, self.fingertip.x, self.fingertip.y]
    }
}

/// α from a pointing direction: the direction is flipped to point down
/// (y grows downwards), then measured against (−1, 0).
pub fn alpha_deg(dir: Point) -> f64 {
    let down = if dir.y < 0.0 || (dir.y == 0.0 && dir.x > 0.0) { dir.scale(-1.0) } else { dir };
    down.y.atan2(-down.x).to_degrees()
}

/// The features of a hand contour with its centroid and fingertip.
pub fn hand_features(contour: &[Point], centroid: Point, fingertip: Point) -> Option<HandFeatures> {
    let pd = fit_line_l2(contour)?;
    let intersection = (pd.dir.y != 0.0).then(|| {
        let t = (fingertip.y - pd.point.y) / pd.dir.y;
        pd.point.plus(pd.dir.scale(t))
    });
    Some(HandFeatures { alpha_deg: alpha_deg(pd.dir), pointing_direction: pd, intersection, centroid, fingertip })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_fit_recovers_a_diagonal() {
        let pts: Vec<Point> = (0..20).map(|i| Point::new(i as f64, 2.0 * i as f64 + 1.0)).collect();
        let l = fit_line_l2(&pts).unwrap();
        assert!((l.dir.y / l.dir.x - 2.0).abs() < 1e-9);
    }

    #[test]
    fn alpha_conventions() {
        assert!((alpha_deg(Point::new(0.0, 1.0)) - 90.0).abs() < 1e-9);
        assert!((alpha_deg(Point::new(0.0, -1.0)) - 90.0).abs() < 1e-9);
        // Down and to the left (towards x = 0): acute.
        assert!((alpha_deg(Point::new(-1.0, 1.0)) - 45.0).abs() < 1e-9);
        assert!((alpha_deg(Point::new(1.0, 1.0)) - 135.0).abs() < 1e-9);
        assert!((alpha_deg(Point::new(-1.0, -1.0)) - 135.0).abs() < 1e-9);
    }

    #[test]
    fn features_vector_order() {
        let contour: Vec<Point> = (0..10).map(|i| Point::new(5.0, i as f64 * 3.0)).collect();
        let f = hand_features(&contour, Point::new(5.0, 10.0), Point::new(5.0, 27.0)).unwrap();
        assert_eq!(f.vector()[1..], [5.0, 10.0, 5.0, 27.0]);
        assert!((f.alpha_deg - 90.0).abs() < 1e-9);
        assert_eq!(f.intersection, Some(Point::new(5.0, 27.0)));
    }
}
