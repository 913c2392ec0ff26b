//! Decoding MediaPipe's palm detector: boxes and seven keypoints per anchor
//! (`TensorsToDetectionsCalculator`), weighted non-maximum suppression
//! (`NonMaxSuppressionCalculator`, `WEIGHTED`), and the hand rectangle from a
//! palm (`DetectionsToRectsCalculator` + `RectTransformationCalculator`).

use serde::{Deserialize, Serialize};

use super::anchors::{Anchor, PALM_INPUT_PX};
use super::rect::{normalize_radians, RotatedRect};
use crate::geometry::{BoxPx, Point};

/// Values per anchor: box (x, y, w, h) and seven (x, y) keypoints.
pub const PALM_VALUES: usize = 18;
/// Raw scores are clipped to ±this before the sigmoid.
const SCORE_CLIP: f32 = 100.0;
/// Boxes overlapping the best by more than this IoU are merged into it.
pub const NMS_MIN_IOU: f64 = 0.3;
/// The hand rectangle is the palm box rotated wrist→middle-finger to
/// upright, shifted up by half its height and scaled by this.
const PALM_TO_HAND_SCALE: f64 = 2.6;
const PALM_TO_HAND_SHIFT_Y: f64 = -0.5;
/// Keypoints that give the palm's rotation: the wrist centre and the
/// middle finger's base.
const WRIST: usize = 0;
const MIDDLE_BASE: usize = 2;

/// A palm found by the detector, in frame pixels.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Palm {
    pub score: f64,
    pub bbox: BoxPx,
    pub keypoints: [Point; 7],
}

fn sigmoid(x: f32) -> f64 {
    1.0 / (1.0 + (-(x.clamp(-SCORE_CLIP, SCORE_CLIP) as f64)).exp())
}

/// Palms scoring at least `min_score`, from the detector's raw outputs
/// (`boxes`: anchors × 18, `scores`: one logit per anchor). `frame_from_input`
/// maps normalised input coordinates to frame pixels.
pub fn decode_palms(
    boxes: &[f32],
    scores: &[f32],
    anchors: &[Anchor],
    min_score: f64,
    frame_from_input: impl Fn(f64, f64) -> Point,
) -> Vec<Palm> {
    let side = PALM_INPUT_PX as f32;
    let mut palms = Vec::new();
    for (i, a) in anchors.iter().enumerate() {
        let (Some(raw), Some(&logit)) = (boxes.get(i * PALM_VALUES..(i + 1) * PALM_VALUES), scores.get(i)) else { break };
        let score = sigmoid(logit);
        // NaN scores fail this too.
        if score.partial_cmp(&min_score).is_none_or(|o| o.is_lt()) {
            continue;
        }
        let (cx, cy) = (raw[0] / side + a.x, raw[1] / side + a.y);
        let (w, h) = (raw[2] / side, raw[3] / side);
        let p0 = frame_from_input((cx - w / 2.0) as f64, (cy - h / 2.0) as f64);
        let p1 = frame_from_input((cx + w / 2.0) as f64, (cy + h / 2.0) as f64);
        let keypoints =
            std::array::from_fn(|k| frame_from_input((raw[4 + 2 * k] / side + a.x) as f64, (raw[5 + 2 * k] / side + a.y) as f64));
        let palm = Palm { score, bbox: BoxPx::new(p0.x, p0.y, p1.x, p1.y), keypoints };
        if palm.bbox.is_finite() && palm.keypoints.iter().all(|p| p.x.is_finite() && p.y.is_finite()) {
            palms.push(palm);
        }
    }
    palms
}

/// MediaPipe's weighted non-maximum suppression: the best palm absorbs every
/// palm overlapping it by more than [`NMS_MIN_IOU`], its box and keypoints
/// becoming their score-weighted mean (its score stays its own). At most
/// `max` palms, best first; ties keep the detector's order.
pub fn weighted_nms(mut palms: Vec<Palm>, max: usize) -> Vec<Palm> {
    palms.sort_by(|a, b| b.score.total_cmp(&a.score));
    let mut out = Vec::new();
    while !palms.is_empty() && out.len() < max {
        let best = palms[0].clone();
        // The best is always in its own group, even with an empty box.
        let mut group = Vec::new();
        for (i, p) in std::mem::take(&mut palms).into_iter().enumerate() {
            if i == 0 || best.bbox.iou(&p.bbox) > NMS_MIN_IOU {
                group.push(p);
            } else {
                palms.push(p);
            }
        }
        let total: f64 = group.iter().map(|p| p.score).sum();
        let mean = |f: &dyn Fn(&Palm) -> f64| group.iter().map(|p| p.score * f(p)).sum::<f64>() / total;
        let mut merged = best.clone();
        if total > 0.0 && !group.is_empty() {
            merged.bbox = BoxPx::new(mean(&|p| p.bbox.x1), mean(&|p| p.bbox.y1), mean(&|p| p.bbox.x2), mean(&|p| p.bbox.y2));
            for k in 0..7 {
                merged.keypoints[k] = Point::new(mean(&|p| p.keypoints[k].x), mean(&|p| p.keypoints[k].y));
            }
        }
        out.push(merged);
    }
    out
}

/// The rotation that turns the direction `from → to` upright (pointing up
/// the frame), as MediaPipe computes it with a target angle of 90°.
pub fn upright_rotation(from: Point, to: Point) -> f64 {
    normalize_radians(std::f64::consts::FRAC_PI_2 - (-(to.y - from.y)).atan2(to.x - from.x))
}

/// The rectangle the landmark model reads for a palm.
pub fn hand_rect_from_palm(palm: &Palm) -> RotatedRect {
    let rotation_rad = upright_rotation(palm.keypoints[WRIST], palm.keypoints[MIDDLE_BASE]);
    let b = &palm.bbox;
    let rect = RotatedRect { center: b.center(), width_px: b.width(), height_px: b.height(), rotation_rad };
    rect.transformed(PALM_TO_HAND_SCALE, PALM_TO_HAND_SHIFT_Y)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn palm(score: f64, x: f64) -> Palm {
        Palm { score, bbox: BoxPx::new(x, 0.0, x + 10.0, 10.0), keypoints: [Point::new(x, 0.0); 7] }
    }

    #[test]
    fn nms_merges_overlaps_by_score_weight_and_keeps_separate_palms() {
        let out = weighted_nms(vec![palm(0.5, 100.0), palm(0.9, 0.0), palm(0.3, 2.0)], 4);
        assert_eq!(out.len(), 2);
        assert_eq!(out[0].score, 0.9);
        let x = (0.9 * 0.0 + 0.3 * 2.0) / 1.2;
        assert!((out[0].bbox.x1 - x).abs() < 1e-12 && (out[0].keypoints[3].x - x).abs() < 1e-12);
        assert_eq!(out[1].bbox.x1, 100.0);
        assert_eq!(weighted_nms(vec![palm(0.5, 100.0), palm(0.9, 0.0)], 1).len(), 1);
        // Empty boxes overlap nothing, themselves included: still one palm each.
        let flat = Palm { bbox: BoxPx::new(5.0, 5.0, 5.0, 5.0), ..palm(0.8, 0.0) };
        assert_eq!(weighted_nms(vec![flat.clone(), flat], 4).len(), 2);
    }

    #[test]
    fn decoding_applies_anchor_offsets_and_the_score_threshold() {
        let anchors = [Anchor { x: 0.5, y: 0.5 }, Anchor { x: 0.25, y: 0.25 }];
        let mut boxes = vec![0f32; 36];
        boxes[2] = 19.2; // w = 0.1
        boxes[3] = 19.2;
        boxes[4] = 9.6; // keypoint 0 x = 0.55
        let out = decode_palms(&boxes, &[2.0, -5.0], &anchors, 0.5, |x, y| Point::new(x * 100.0, y * 100.0));
        assert_eq!(out.len(), 1);
        let p = &out[0];
        assert!((p.score - 1.0 / (1.0 + (-2f64).exp())).abs() < 1e-9);
        assert!((p.bbox.x1 - 45.0).abs() < 1e-4 && (p.bbox.x2 - 55.0).abs() < 1e-4);
        assert!((p.keypoints[0].x - 55.0).abs() < 1e-4 && (p.keypoints[1].x - 50.0).abs() < 1e-4);
        // Too few values: no panic, nothing past the data.
        assert!(decode_palms(&boxes[..10], &[2.0], &anchors, 0.5, Point::new).is_empty());
    }

    #[test]
    fn upright_palms_need_no_rotation() {
        assert!(upright_rotation(Point::new(0.0, 10.0), Point::new(0.0, 0.0)).abs() < 1e-12);
        // Fingers pointing right (+x): a quarter turn.
        assert!((upright_rotation(Point::new(0.0, 0.0), Point::new(10.0, 0.0)) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // Fingers pointing down the frame: half a turn.
        assert!((upright_rotation(Point::new(0.0, 0.0), Point::new(0.0, 10.0)).abs() - std::f64::consts::PI).abs() < 1e-12);
    }
}
