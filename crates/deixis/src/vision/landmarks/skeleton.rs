//! MediaPipe's 21 hand landmarks: their names, the skeleton, the rectangle a
//! tracked hand is read from in the next frame (`HandLandmarksToRectCalculator`),
//! and what the joints say about pointing.

use serde::{Deserialize, Serialize};

use super::palm::upright_rotation;
use super::rect::RotatedRect;
use crate::geometry::Point;

pub const WRIST: usize = 0;
pub const THUMB_TIP: usize = 4;
pub const INDEX_MCP: usize = 5;
pub const INDEX_DIP: usize = 7;
pub const INDEX_TIP: usize = 8;
pub const MIDDLE_MCP: usize = 9;
pub const RING_MCP: usize = 13;
/// The joints of the four fingers, base (MCP) to tip: index, middle, ring, little.
pub const FINGERS: [[usize; 4]; 4] = [[5, 6, 7, 8], [9, 10, 11, 12], [13, 14, 15, 16], [17, 18, 19, 20]];
/// The bones drawn between landmarks.
#[rustfmt::skip]
pub const BONES: [(usize, usize); 21] = [
    (0, 1), (1, 2), (2, 3), (3, 4),
    (0, 5), (5, 6), (6, 7), (7, 8),
    (5, 9), (9, 10), (10, 11), (11, 12),
    (9, 13), (13, 14), (14, 15), (15, 16),
    (13, 17), (17, 18), (18, 19), (19, 20), (0, 17),
];
/// Landmarks that bound the next frame's rectangle: the palm and the finger bases.
const ROI_LANDMARKS: [usize; 12] = [0, 1, 2, 3, 5, 6, 9, 10, 13, 14, 17, 18];
const TRACK_SCALE: f64 = 2.0;
const TRACK_SHIFT_Y: f64 = -0.1;

/// One landmark: frame pixels, and depth relative to the wrist in the same
/// pixel scale (smaller is nearer the camera).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Landmark {
    pub x_px: f64,
    pub y_px: f64,
    pub z_px: f64,
}

impl Landmark {
    pub fn point(&self) -> Point {
        Point::new(self.x_px, self.y_px)
    }
    fn minus(&self, o: &Landmark) -> [f64; 3] {
        [self.x_px - o.x_px, self.y_px - o.y_px, self.z_px - o.z_px]
    }
}

/// The rectangle the landmark model reads this hand from in the next frame.
pub fn track_rect(lm: &[Landmark; 21]) -> RotatedRect {
    let pts: Vec<Point> = ROI_LANDMARKS.iter().map(|&i| lm[i].point()).collect();
    let bases = lm[INDEX_MCP].point().midpoint(lm[RING_MCP].point()).midpoint(lm[MIDDLE_MCP].point());
    let rotation_rad = upright_rotation(lm[WRIST].point(), bases);
    let (lo_x, hi_x) = pts.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.x), b.max(p.x)));
    let (lo_y, hi_y) = pts.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.y), b.max(p.y)));
    let axis_center = Point::new((lo_x + hi_x) / 2.0, (lo_y + hi_y) / 2.0);
    // The landmarks' bounds in the hand's upright frame.
    let (s, c) = (-rotation_rad).sin_cos();
    let upright: Vec<Point> = pts.iter().map(|p| p.minus(axis_center)).map(|d| Point::new(d.x * c - d.y * s, d.x * s + d.y * c)).collect();
    let (ux0, ux1) = upright.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.x), b.max(p.x)));
    let (uy0, uy1) = upright.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.y), b.max(p.y)));
    let (pcx, pcy) = ((ux0 + ux1) / 2.0, (uy0 + uy1) / 2.0);
    let (s, c) = rotation_rad.sin_cos();
    let center = Point::new(pcx * c - pcy * s + axis_center.x, pcx * s + pcy * c + axis_center.y);
    let rect = RotatedRect { center, width_px: ux1 - ux0, height_px: uy1 - uy0, rotation_rad };
    rect.transformed(TRACK_SCALE, TRACK_SHIFT_Y)
}

fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let n = (a.iter().map(|v| v * v).sum::<f64>() * b.iter().map(|v| v * v).sum::<f64>()).sqrt();
    if n > 0.0 {
        (dot / n).clamp(-1.0, 1.0).acos().to_degrees()
    } else {
        0.0
    }
}

/// How much a finger bends, in degrees: the sum of the angles between
/// successive bones (MCP→PIP, PIP→DIP, DIP→tip), in 3-D. 0 is straight.
pub fn finger_bend_deg(lm: &[Landmark; 21], finger: [usize; 4]) -> f64 {
    let bone = |a: usize, b: usize| lm[b].minus(&lm[a]);
    let (b1, b2, b3) = (bone(finger[0], finger[1]), bone(finger[1], finger[2]), bone(finger[2], finger[3]));
    angle_deg(b1, b2) + angle_deg(b2, b3)
}

/// Bends of the index, middle, ring and little fingers.
pub fn finger_bends_deg(lm: &[Landmark; 21]) -> [f64; 4] {
    FINGERS.map(|f| finger_bend_deg(lm, f))
}

/// Pointing: the index finger straight (bend ≤ `max_index_bend_deg`) and
/// the other three curled (bend ≥ `min_curl_deg`).
pub fn is_pointing_pose(bends: &[f64; 4], max_index_bend_deg: f64, min_curl_deg: f64) -> bool {
    bends[0] <= max_index_bend_deg && bends[1..].iter().all(|&b| b >= min_curl_deg)
}

/// The fingertip at the finger's edge: landmark 8 (the finger pad) moved on
/// along 7→8 by `extension` times the length of that bone.
pub fn extended_tip(lm: &[Landmark; 21], extension: f64) -> Point {
    let (dip, tip) = (lm[INDEX_DIP].point(), lm[INDEX_TIP].point());
    tip.plus(tip.minus(dip).scale(extension))
}

/// The pointing direction, index base to tip (5→8), as a unit vector.
pub fn pointing_direction(lm: &[Landmark; 21]) -> Option<Point> {
    let d = lm[INDEX_TIP].point().minus(lm[INDEX_MCP].point());
    let n = d.norm();
    (n > 0.0 && n.is_finite()).then(|| d.scale(1.0 / n))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hand pointing down the frame: index straight, the others folded back.
    pub(crate) fn pointing_hand() -> [Landmark; 21] {
        let mut lm = [Landmark { x_px: 100.0, y_px: 100.0, z_px: 0.0 }; 21];
        let at = |x: f64, y: f64| Landmark { x_px: x, y_px: y, z_px: 0.0 };
        lm[0] = at(100.0, 40.0);
        for (k, f) in FINGERS.iter().enumerate() {
            let x = 80.0 + 12.0 * k as f64;
            lm[f[0]] = at(x, 100.0);
            if k == 0 {
                lm[f[1]] = at(x, 125.0);
                lm[f[2]] = at(x, 140.0);
                lm[f[3]] = at(x, 152.0);
            } else {
                lm[f[1]] = at(x, 118.0);
                lm[f[2]] = at(x, 108.0);
                lm[f[3]] = at(x, 100.0);
            }
        }
        lm
    }

    #[test]
    fn a_pointing_hand_points_and_an_open_one_does_not() {
        let lm = pointing_hand();
        let bends = finger_bends_deg(&lm);
        assert!(bends[0] < 1.0 && bends[1] > 150.0, "{bends:?}");
        assert!(is_pointing_pose(&bends, 40.0, 60.0));
        let mut open = lm;
        for f in &FINGERS[1..] {
            for (j, &i) in f.iter().enumerate() {
                open[i].y_px = 100.0 + 15.0 * j as f64;
            }
        }
        assert!(!is_pointing_pose(&finger_bends_deg(&open), 40.0, 60.0));
    }

    #[test]
    fn tip_extension_and_direction_follow_the_finger() {
        let lm = pointing_hand();
        assert_eq!(extended_tip(&lm, 0.5), Point::new(80.0, 158.0));
        assert_eq!(pointing_direction(&lm), Some(Point::new(0.0, 1.0)));
    }

    #[test]
    fn the_tracking_rect_is_upright_along_the_hand_and_holds_it() {
        let lm = pointing_hand();
        let r = track_rect(&lm);
        // Fingers point down the frame: half a turn.
        assert!((r.rotation_rad.abs() - std::f64::consts::PI).abs() < 0.2, "{r:?}");
        let (w, h) = (r.width_px, r.height_px);
        assert_eq!(w, h);
        assert!(w >= 2.0 * 60.0, "{w}");
        for p in lm.iter().map(|l| l.point()) {
            assert!(p.dist(r.center) < w, "{p:?} outside {r:?}");
        }
    }
}
