//! Plane geometry in image pixel coordinates (x right, y down).

use serde::{Deserialize, Serialize};

/// A point in image pixel coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
}

impl Point {
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }
    pub fn minus(self, o: Point) -> Point {
        Point::new(self.x - o.x, self.y - o.y)
    }
    pub fn plus(self, o: Point) -> Point {
        Point::new(self.x + o.x, self.y + o.y)
    }
    pub fn scale(self, k: f64) -> Point {
        Point::new(self.x * k, self.y * k)
    }
    pub fn dot(self, o: Point) -> f64 {
        self.x * o.x + self.y * o.y
    }
    pub fn cross(self, o: Point) -> f64 {
        self.x * o.y - self.y * o.x
    }
    pub fn norm(self) -> f64 {
        self.dot(self).sqrt()
    }
    pub fn dist(self, o: Point) -> f64 {
        self.minus(o).norm()
    }
    pub fn midpoint(self, o: Point) -> Point {
        Point::new((self.x + o.x) / 2.0, (self.y + o.y) / 2.0)
    }
}

/// Mean of a non-empty set of points; `None` when empty.
pub fn centroid(points: impl IntoIterator<Item = Point>) -> Option<Point> {
    let (mut sum, mut n) = (Point::default(), 0usize);
    for p in points {
        sum = sum.plus(p);
        n += 1;
    }
    (n > 0).then(|| sum.scale(1.0 / n as f64))
}

/// Angle at `apex` between the rays to `a` and `b`, in degrees in [0, 180].
/// Degenerate rays (zero length) give 180°, i.e. "not acute".
pub fn angle_deg(apex: Point, a: Point, b: Point) -> f64 {
    let (u, v) = (a.minus(apex), b.minus(apex));
    let nn = u.norm() * v.norm();
    if nn == 0.0 {
        return 180.0;
    }
    (u.dot(v) / nn).clamp(-1.0, 1.0).acos().to_degrees()
}

/// An axis-aligned box in image pixels, `[x1, y1, x2, y2)`: x2/y2 exclusive,
/// so a box of one pixel at (3, 4) is `[3, 4, 4, 5]` with area 1.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(from = "[f64; 4]", into = "[f64; 4]")]
pub struct BoxPx {
    pub x1: f64,
    pub y1: f64,
    pub x2: f64,
    pub y2: f64,
}

impl From<[f64; 4]> for BoxPx {
    fn from(a: [f64; 4]) -> Self {
        BoxPx::new(a[0], a[1], a[2], a[3])
    }
}
impl From<BoxPx> for [f64; 4] {
    fn from(b: BoxPx) -> Self {
        [b.x1, b.y1, b.x2, b.y2]
    }
}

impl BoxPx {
    pub const fn new(x1: f64, y1: f64, x2: f64, y2: f64) -> Self {
        Self { x1, y1, x2, y2 }
    }
    pub fn width(&self) -> f64 {
        (self.x2 - self.x1).max(0.0)
    }
    pub fn height(&self) -> f64 {
        (self.y2 - self.y1).max(0.0)
    }
    pub fn area(&self) -> f64 {
        self.width() * self.height()
    }
    pub fn center(&self) -> Point {
        Point::new((self.x1 + self.x2) / 2.0, (self.y1 + self.y2) / 2.0)
    }
    pub fn is_finite(&self) -> bool {
        [self.x1, self.y1, self.x2, self.y2].iter().all(|v| v.is_finite())
    }
    /// Smallest box holding both.
    pub fn union(&self, o: &BoxPx) -> BoxPx {
        BoxPx::new(self.x1.min(o.x1), self.y1.min(o.y1), self.x2.max(o.x2), self.y2.max(o.y2))
    }
    pub fn intersection_area(&self, o: &BoxPx) -> f64 {
        let w = (self.x2.min(o.x2) - self.x1.max(o.x1)).max(0.0);
        let h = (self.y2.min(o.y2) - self.y1.max(o.y1)).max(0.0);
        w * h
    }
    /// Intersection over union in [0, 1]; 0 when both boxes are empty.
    pub fn iou(&self, o: &BoxPx) -> f64 {
        let inter = self.intersection_area(o);
        let uni = self.area() + o.area() - inter;
        if uni <= 0.0 {
            0.0
        } else {
            (inter / uni).clamp(0.0, 1.0)
        }
    }
    /// True when `o` lies inside this box (borders included).
    pub fn contains_box(&self, o: &BoxPx) -> bool {
        o.x1 >= self.x1 && o.y1 >= self.y1 && o.x2 <= self.x2 && o.y2 <= self.y2
    }
    pub fn contains(&self, p: Point) -> bool {
        p.x >= self.x1 && p.x <= self.x2 && p.y >= self.y1 && p.y <= self.y2
    }
    pub fn corners(&self) -> [Point; 4] {
        [Point::new(self.x1, self.y1), Point::new(self.x2, self.y1), Point::new(self.x2, self.y2), Point::new(self.x1, self.y2)]
    }
}

/// Clips the segment `a → b` to `bx` (Liang–Barsky). Returns the parameters
/// `(t0, t1)` with `0 ≤ t0 ≤ t1 ≤ 1` of the part inside, or `None`.
pub fn clip_segment(a: Point, b: Point, bx: &BoxPx) -> Option<(f64, f64)> {
    let d = b.minus(a);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    let checks = [(-d.x, a.x - bx.x1), (d.x, bx.x2 - a.x), (-d.y, a.y - bx.y1), (d.y, bx.y2 - a.y)];
    for (p, q) in checks {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 > t1 {
                return None;
            }
        }
    }
    Some((t0, t1))
}

/// Area of a simple polygon (shoelace), always ≥ 0.
pub fn polygon_area(poly: &[Point]) -> f64 {
    signed_area(poly).abs()
}

/// Signed shoelace area: positive for counter-clockwise in a y-up frame.
pub fn signed_area(poly: &[Point]) -> f64 {
    let n = poly.len();
    if n < 3 {
        return 0.0;
    }
    let twice: f64 = (0..n).map(|i| poly[i].cross(poly[(i + 1) % n])).sum();
    twice / 2.0
}

/// The part of a convex polygon on the left of the directed line `a → b`
/// (cross product ≥ 0), by Sutherland–Hodgman.
pub fn clip_polygon_left(poly: &[Point], a: Point, b: Point) -> Vec<Point> {
    let d = b.minus(a);
    let side = |p: Point| d.cross(p.minus(a));
    let mut out = Vec::with_capacity(poly.len() + 2);
    for i in 0..poly.len() {
        let (p, q) = (poly[i], poly[(i + 1) % poly.len()]);
        let (sp, sq) = (side(p), side(q));
        if sp >= 0.0 {
            out.push(p);
        }
        if (sp >= 0.0) != (sq >= 0.0) {
            let t = sp / (sp - sq);
            out.push(p.plus(q.minus(p).scale(t)));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iou_of_identical_and_disjoint_boxes() {
        let a = BoxPx::new(0.0, 0.0, 10.0, 10.0);
        assert_eq!(a.iou(&a), 1.0);
        assert_eq!(a.iou(&BoxPx::new(20.0, 20.0, 30.0, 30.0)), 0.0);
        let half = BoxPx::new(0.0, 0.0, 10.0, 5.0);
        assert!((a.iou(&half) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn angle_of_right_angle() {
        let o = Point::new(0.0, 0.0);
        assert!((angle_deg(o, Point::new(1.0, 0.0), Point::new(0.0, 3.0)) - 90.0).abs() < 1e-9);
        assert_eq!(angle_deg(o, o, Point::new(1.0, 1.0)), 180.0);
    }

    #[test]
    fn clip_segment_through_box() {
        let bx = BoxPx::new(2.0, 0.0, 4.0, 10.0);
        let (t0, t1) = clip_segment(Point::new(0.0, 5.0), Point::new(10.0, 5.0), &bx).unwrap();
        assert!((t0 - 0.2).abs() < 1e-12 && (t1 - 0.4).abs() < 1e-12);
        assert!(clip_segment(Point::new(0.0, 20.0), Point::new(10.0, 20.0), &bx).is_none());
    }

    #[test]
    fn half_plane_clip_halves_square() {
        let sq = BoxPx::new(0.0, 0.0, 2.0, 2.0).corners();
        let left = clip_polygon_left(&sq, Point::new(1.0, -1.0), Point::new(1.0, 3.0));
        assert!((polygon_area(&left) - 2.0).abs() < 1e-12);
    }
}
