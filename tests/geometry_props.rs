//! Property tests for the geometry the pipeline rests on.

use deixis::geometry::{clip_segment, BoxPx, Point};
use deixis::vision::hull::convex_hull_indices;
use deixis::vision::pointing_array::split_quality;
use proptest::prelude::*;

fn point() -> impl Strategy<Value = Point> {
    (-200i32..200, -200i32..200).prop_map(|(x, y)| Point::new(x as f64, y as f64))
}

fn boxpx() -> impl Strategy<Value = BoxPx> {
    (-100.0..100.0f64, -100.0..100.0f64, 0.5..80.0f64, 0.5..80.0f64).prop_map(|(x, y, w, h)| BoxPx::new(x, y, x + w, y + h))
}

proptest! {
    #[test]
    fn hull_contains_every_point_and_is_convex(pts in prop::collection::vec(point(), 3..60)) {
        let hull = convex_hull_indices(&pts);
        prop_assert!(hull.windows(2).all(|w| w[0] < w[1]), "indices ascend");
        // Order the hull vertices around their centroid to test convexity.
        let mut v: Vec<Point> = hull.iter().map(|&i| pts[i]).collect();
        if v.len() >= 3 {
            let c = deixis::geometry::centroid(v.iter().copied()).unwrap();
            v.sort_by(|a, b| (a.y - c.y).atan2(a.x - c.x).total_cmp(&(b.y - c.y).atan2(b.x - c.x)));
            for i in 0..v.len() {
                let (a, b, n) = (v[i], v[(i + 1) % v.len()], v[(i + 2) % v.len()]);
                prop_assert!(b.minus(a).cross(n.minus(b)) > 0.0, "strictly convex turn at {b:?}");
            }
            for p in &pts {
                for i in 0..v.len() {
                    let (a, b) = (v[i], v[(i + 1) % v.len()]);
                    prop_assert!(b.minus(a).cross(p.minus(a)) >= -1e-9, "{p:?} outside edge {a:?}-{b:?}");
                }
            }
        }
    }

    #[test]
    fn phi_in_unit_range_and_mirror_symmetric(bx in boxpx(), a in point(), b in point()) {
        prop_assume!(a != b);
        let (_, _, phi) = split_quality(&bx, a, b);
        prop_assert!((0.0..=1.0).contains(&phi));
        // Mirror everything about x = 0.
        let m = |p: Point| Point::new(-p.x, p.y);
        let mb = BoxPx::new(-bx.x2, bx.y1, -bx.x1, bx.y2);
        let (_, _, mphi) = split_quality(&mb, m(a), m(b));
        prop_assert!((phi - mphi).abs() < 1e-9, "{phi} vs mirrored {mphi}");
        // The line's direction does not matter either.
        let (_, _, rphi) = split_quality(&bx, b, a);
        prop_assert!((phi - rphi).abs() < 1e-9);
    }

    #[test]
    fn clipping_agrees_with_brute_force(bx in boxpx(), a in point(), b in point()) {
        let inside = |t: f64| bx.contains(a.plus(b.minus(a).scale(t)));
        let samples: Vec<f64> = (0..=2000).map(|i| i as f64 / 2000.0).collect();
        match clip_segment(a, b, &bx) {
            Some((t0, t1)) => {
                prop_assert!(0.0 <= t0 && t0 <= t1 && t1 <= 1.0);
                prop_assert!(inside((t0 + t1) / 2.0), "the clipped part lies inside");
                for &t in samples.iter().filter(|&&t| t < t0 - 1e-6 || t > t1 + 1e-6) {
                    prop_assert!(!inside(t), "t={t} inside the box but outside [{t0}, {t1}]");
                }
            }
            None => {
                for &t in &samples {
                    prop_assert!(!inside(t), "t={t} inside but clip says miss");
                }
            }
        }
    }

    #[test]
    fn iou_in_unit_range_and_symmetric(a in boxpx(), b in boxpx()) {
        let (ab, ba) = (a.iou(&b), b.iou(&a));
        prop_assert!((0.0..=1.0).contains(&ab));
        prop_assert!((ab - ba).abs() < 1e-12);
        prop_assert!((a.iou(&a) - 1.0).abs() < 1e-12);
    }
}
