//! Hands from MediaPipe's landmarks (`hand.source: landmarks`), and hands
//! whose contour comes from skin inside the landmarks (`fused`). Either
//! becomes a [`HandAnalysis`] like the skin path's, so the pointing array and
//! the GWR work unchanged.

use super::HandAnalysis;
use crate::geometry::{polygon_area, Point};
use crate::vision::contour::contour_centroid;
use crate::vision::features::{alpha_deg, HandFeatures, Line};
use crate::vision::fingertip::FingertipCluster;
use crate::vision::hand::Hand;
use crate::vision::landmarks::skeleton::{extended_tip, finger_bends_deg, is_pointing_pose, pointing_direction, INDEX_MCP, INDEX_TIP};
use crate::vision::landmarks::{hull_polygon, HandLandmarks, LandmarkParams};
use crate::vision::mask::BitMask;

/// A skin fingertip closer than this to the landmarks' tip is the fingertip
/// in `fused`; farther, the landmarks' tip is used.
pub const FUSED_TIP_MAX_PX: f64 = 20.0;
/// In `fused`, skin belongs to a hand within this distance of its landmarks' hull
/// (fingers are wider than the landmark line; the tip lies beyond landmark 8).
pub const FUSED_HULL_MARGIN_PX: u32 = 24;

/// The landmarks' outline: their hull with the extended fingertip.
pub fn outline(lm: &HandLandmarks, p: &LandmarkParams) -> Vec<Point> {
    let mut pts = lm.points().to_vec();
    pts.push(extended_tip(&lm.landmarks, p.tip_extension));
    hull_polygon(&pts)
}

/// Features V = (α, c, ρ) with the direction from landmarks 5→8.
fn features(lm: &HandLandmarks, centroid: Point, tip: Point) -> Option<HandFeatures> {
    let dir = pointing_direction(&lm.landmarks)?;
    let pointing_direction = Line { point: lm.landmarks[INDEX_MCP].point(), dir };
    let intersection = (dir.y != 0.0).then(|| {
        let t = (tip.y - pointing_direction.point.y) / dir.y;
        pointing_direction.point.plus(dir.scale(t))
    });
    Some(HandFeatures { alpha_deg: alpha_deg(dir), pointing_direction, intersection, centroid, fingertip: tip })
}

/// A single fingertip cluster at `tip`, with Ψ3 behind it along 8→5 so the
/// pointing array's ray runs along the index finger.
fn tip_cluster(lm: &HandLandmarks, tip: Point) -> FingertipCluster {
    let back = lm.landmarks[INDEX_TIP].point().minus(lm.landmarks[INDEX_MCP].point());
    let psi3 = tip.minus(back);
    FingertipCluster { members: Vec::new(), rho: tip, psi1: psi3, psi2: psi3, psi3 }
}

/// The hand as the landmarks alone describe it.
pub fn landmark_hand(lm: &HandLandmarks, p: &LandmarkParams, width: u32, height: u32) -> HandAnalysis {
    let contour = outline(lm, p);
    let centroid = contour_centroid(&contour).map_or(lm.landmarks[0].point(), |(_, c)| c);
    let tip = extended_tip(&lm.landmarks, p.tip_extension);
    let bends = finger_bends_deg(&lm.landmarks);
    let hull = (0..contour.len()).collect();
    let hand = Hand { bbox: lm.bbox(width, height), area_px: polygon_area(&contour).round() as u64, centroid, contour };
    let features = features(lm, centroid, tip);
    HandAnalysis {
        hand,
        hull,
        defects: Vec::new(),
        triangles: Vec::new(),
        clusters: vec![tip_cluster(lm, tip)],
        primary_cluster: Some(0),
        pointing: is_pointing_pose(&bends, p.max_index_bend_deg, p.min_curl_deg),
        finger_width_px: None,
        alpha_smoothed_deg: features.map(|f| f.alpha_deg),
        features,
        landmarks: Some(lm.clone()),
        finger_bends_deg: Some(bends),
    }
}

/// The skin pixels that belong to this hand: within [`FUSED_HULL_MARGIN_PX`]
/// of its landmarks' outline.
pub fn skin_near(lm: &HandLandmarks, p: &LandmarkParams, skin: &BitMask) -> BitMask {
    let mut near = BitMask::new(skin.width(), skin.height());
    near.fill_convex_polygon(&outline(lm, p));
    let k = 2 * FUSED_HULL_MARGIN_PX + 1;
    let mut m = near.dilate(k, k);
    m.and_assign(skin);
    m
}

/// `fused`: the skin path's hand (contour, hull, defects) inside the
/// landmarks, with the landmarks' intention and direction. The fingertip is
/// the skin cluster nearest the landmarks' tip when within
/// [`FUSED_TIP_MAX_PX`], else the landmarks' tip. Without a skin region the
/// landmark hand is used.
pub fn fused_hand(lm: &HandLandmarks, skin: Option<HandAnalysis>, p: &LandmarkParams, width: u32, height: u32) -> HandAnalysis {
    let Some(mut h) = skin else { return landmark_hand(lm, p, width, height) };
    let lm_tip = extended_tip(&lm.landmarks, p.tip_extension);
    let nearest = (0..h.clusters.len()).min_by(|&a, &b| h.clusters[a].rho.dist(lm_tip).total_cmp(&h.clusters[b].rho.dist(lm_tip)));
    let near = nearest.filter(|&i| h.clusters[i].rho.dist(lm_tip) <= FUSED_TIP_MAX_PX);
    let tip = near.map_or(lm_tip, |i| h.clusters[i].rho);
    // The skin's cluster keeps its members; its Ψ3 follows the landmarks' direction.
    let cluster = FingertipCluster { members: near.map(|i| h.clusters[i].members.clone()).unwrap_or_default(), ..tip_cluster(lm, tip) };
    match near {
        Some(i) => h.clusters[i] = cluster,
        None => h.clusters.push(cluster),
    }
    h.primary_cluster = Some(near.unwrap_or(h.clusters.len() - 1));
    let bends = finger_bends_deg(&lm.landmarks);
    h.pointing = is_pointing_pose(&bends, p.max_index_bend_deg, p.min_curl_deg);
    h.features = features(lm, h.hand.centroid, tip);
    h.alpha_smoothed_deg = h.features.map(|f| f.alpha_deg);
    h.landmarks = Some(lm.clone());
    h.finger_bends_deg = Some(bends);
    h
}
