//! Fingertip candidates from hull triangles, single-linkage clustering, and
//! the pointing-intention test (paper Section 4.3).

use super::hull::Defect;
use crate::geometry::{angle_deg, centroid, Point};
use serde::{Deserialize, Serialize};

/// The triangle at a hull point: P0 on the hull, P1/P2 a fixed number of
/// contour steps before/after, and the angle δ at P0.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HullTriangle {
    pub hull_index: usize,
    pub p0: Point,
    pub p1: Point,
    pub p2: Point,
    pub delta_deg: f64,
    /// δ below the angle threshold: a fingertip candidate.
    pub candidate: bool,
}

/// One cluster of candidates: ρ (fingertip), Ψ1, Ψ2 and their midpoint Ψ3.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FingertipCluster {
    /// Indices into the triangle list of the candidates in this cluster.
    pub members: Vec<usize>,
    pub rho: Point,
    pub psi1: Point,
    pub psi2: Point,
    pub psi3: Point,
}

/// The triangle at every hull point. The contour is closed, so steps wrap
/// around (the authors' code clamps at the ends instead, which degenerates
/// the triangle near the contour's start).
pub fn hull_triangles(contour: &[Point], hull: &[usize], step: usize, max_angle_deg: f64) -> Vec<HullTriangle> {
    let n = contour.len();
    if n == 0 {
        return Vec::new();
    }
    let step = step % n;
    hull.iter()
        .map(|&i| {
            let p0 = contour[i];
            let p1 = contour[(i + n - step) % n];
            let p2 = contour[(i + step) % n];
            let delta_deg = angle_deg(p0, p1, p2);
            HullTriangle { hull_index: i, p0, p1, p2, delta_deg, candidate: delta_deg < max_angle_deg }
        })
        .collect()
}

/// Single-linkage clustering of the candidate triangles' P0 with a distance
/// cut: two candidates share a cluster when a chain of candidates links them
/// with steps of at most `cut_px` (scipy's `fclusterdata(..., 'distance')`).
/// Clusters are ordered by their first member.
pub fn cluster_candidates(triangles: &[HullTriangle], cut_px: f64) -> Vec<FingertipCluster> {
    let cand: Vec<usize> = (0..triangles.len()).filter(|&i| triangles[i].candidate).collect();
    let mut label: Vec<usize> = (0..cand.len()).collect();
    // Few candidates per hand: quadratic linking is cheaper than a tree.
    for a in 0..cand.len() {
        for b in a + 1..cand.len() {
            if triangles[cand[a]].p0.dist(triangles[cand[b]].p0) <= cut_px {
                let (la, lb) = (label[a], label[b]);
                if la != lb {
                    let (keep, drop) = (la.min(lb), la.max(lb));
                    label.iter_mut().filter(|l| **l == drop).for_each(|l| *l = keep);
                }
            }
        }
    }
    let mut roots: Vec<usize> = label.clone();
    roots.sort_unstable();
    roots.dedup();
    roots
        .into_iter()
        .map(|root| {
            let members: Vec<usize> = (0..cand.len()).filter(|&k| label[k] == root).map(|k| cand[k]).collect();
            let mean = |f: fn(&HullTriangle) -> Point| centroid(members.iter().map(|&m| f(&triangles[m]))).unwrap_or_default();
            let (rho, psi1, psi2) = (mean(|t| t.p0), mean(|t| t.p1), mean(|t| t.p2));
            FingertipCluster { members, rho, psi1, psi2, psi3: psi1.midpoint(psi2) }
        })
        .collect()
}

/// The pointing-intention test: exactly one fingertip cluster, and at most
/// `max_defects` defect points inside the circle around ρ whose radius is
/// ρ's distance to the hand centroid.
pub fn is_pointing(clusters: &[FingertipCluster], defects: &[Defect], contour: &[Point], hand_centroid: Point, max_defects: usize) -> bool {
    let [only] = clusters else {
        return false;
    };
    let radius = only.rho.dist(hand_centroid);
    let inside = defects.iter().filter(|d| contour[d.far].dist(only.rho) < radius).count();
    inside <= max_defects
}

/// Whether `rho` is the hand's extremity in its own direction: no contour
/// point on its side of the centroid (within ±90° of it) lies more than
/// `slack_px` farther from the centroid. A thumb standing out beside fingers
/// held together is not: the fingers reach farther.
pub fn is_extremity(contour: &[Point], centroid: Point, rho: Point, slack_px: f64) -> bool {
    let u = rho.minus(centroid);
    let reach = u.norm();
    contour.iter().all(|&p| {
        let v = p.minus(centroid);
        v.dot(u) <= 0.0 || v.norm() <= reach + slack_px
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri(x: f64, y: f64, candidate: bool) -> HullTriangle {
        let p = Point::new(x, y);
        HullTriangle {
            hull_index: 0,
            p0: p,
            p1: p.plus(Point::new(-2.0, -4.0)),
            p2: p.plus(Point::new(2.0, -4.0)),
            delta_deg: 30.0,
            candidate,
        }
    }

    #[test]
    fn a_thumb_beside_longer_fingers_is_no_extremity() {
        let c = Point::new(0.0, 0.0);
        // Fingers reach 100 px down, a thumb 60 px down-left.
        let contour = vec![Point::new(0.0, -50.0), Point::new(-42.0, 42.0), Point::new(0.0, 100.0), Point::new(30.0, 20.0)];
        assert!(!is_extremity(&contour, c, Point::new(-42.0, 42.0), 8.0));
        assert!(is_extremity(&contour, c, Point::new(0.0, 100.0), 8.0));
        // The arm behind the centroid does not count, however long.
        let with_arm = [contour.clone(), vec![Point::new(0.0, -400.0)]].concat();
        assert!(is_extremity(&with_arm, c, Point::new(0.0, 100.0), 8.0));
    }

    #[test]
    fn chain_links_into_one_cluster() {
        let t = vec![tri(0.0, 0.0, true), tri(15.0, 0.0, true), tri(30.0, 0.0, true), tri(100.0, 0.0, true), tri(5.0, 0.0, false)];
        let c = cluster_candidates(&t, 20.0);
        assert_eq!(c.len(), 2);
        assert_eq!(c[0].members, vec![0, 1, 2]);
        assert_eq!(c[0].rho, Point::new(15.0, 0.0));
        assert_eq!(c[0].psi3, Point::new(15.0, -4.0));
        assert_eq!(c[1].members, vec![3]);
    }

    #[test]
    fn spike_is_the_only_acute_hull_point() {
        // A rectangle with a narrow downward spike (a pointing finger).
        let mut contour = Vec::new();
        for x in 0..=40 {
            contour.push(Point::new(x as f64, 0.0));
        }
        for y in 1..=40 {
            contour.push(Point::new(40.0, y as f64));
        }
        for x in (22..40).rev() {
            contour.push(Point::new(x as f64, 40.0));
        }
        for y in 41..=80 {
            contour.push(Point::new(22.0 - (y - 40) as f64 * 0.05, y as f64));
        }
        for y in (41..80).rev() {
            contour.push(Point::new(18.0 + (y - 40) as f64 * 0.05, y as f64));
        }
        for x in (1..=16).rev() {
            contour.push(Point::new(x as f64, 40.0));
        }
        for y in (1..=40).rev() {
            contour.push(Point::new(0.0, y as f64));
        }
        let hull = super::super::hull::convex_hull_indices(&contour);
        let t = hull_triangles(&contour, &hull, 12, 40.0);
        let clusters = cluster_candidates(&t, 20.0);
        assert_eq!(clusters.len(), 1, "{t:?}");
        assert!(clusters[0].rho.y > 70.0);
    }
}
