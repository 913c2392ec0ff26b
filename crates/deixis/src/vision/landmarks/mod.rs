//! A learned hand front end beside the paper's skin pipeline: MediaPipe
//! Hands (palm detector, rotated hand crop, 21 landmarks) reproduced in pure
//! Rust, its models run by tract. The geometry (anchors, decoding, weighted
//! NMS, crops, tracking rectangles, pose) is pure and tested on its own; the
//! inference needs the `landmarks` cargo feature.

pub mod anchors;
#[cfg(feature = "landmarks")]
pub mod model;
#[cfg(not(feature = "landmarks"))]
pub mod model {
    //! Built without the `landmarks` feature: loading says so.
    use super::ModelError;

    /// Never constructed in this build.
    #[derive(Debug)]
    pub enum HandModels {}

    impl HandModels {
        pub fn sources(&self) -> (&str, &str) {
            match *self {}
        }

        pub fn bundled_shared() -> Result<std::sync::Arc<Self>, ModelError> {
            Self::for_paths(None, None).map(std::sync::Arc::new)
        }

        pub fn for_paths(_: Option<&std::path::PathBuf>, _: Option<&std::path::PathBuf>) -> Result<Self, ModelError> {
            let reason = "this deixis was built without the `landmarks` feature (rebuild with default features)".to_string();
            Err(ModelError { file: "hand models".to_string(), reason })
        }
    }
}
pub mod palm;
pub mod rect;
pub mod skeleton;

use serde::{Deserialize, Serialize};

use crate::geometry::Point;
pub use palm::Palm;
pub use rect::RotatedRect;
pub use skeleton::Landmark;

/// A model file that cannot be used, with why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{file}: {reason}")]
pub struct ModelError {
    pub file: String,
    pub reason: String,
}

/// Which hand, in the person's view (MediaPipe's labels assume a mirrored
/// selfie image; deixis reports them as the model gives them).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Handedness {
    Left,
    Right,
}

/// One hand the landmark model found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HandLandmarks {
    /// MediaPipe's 21 landmarks in frame pixels (0 wrist, 4 thumb tip, 8 index tip, …).
    pub landmarks: [Landmark; 21],
    /// Hand presence in [0, 1].
    pub presence: f64,
    pub handedness: Handedness,
    pub handedness_score: f64,
    /// The rectangle the landmark model read.
    pub rect: RotatedRect,
    /// The palm detection this hand came from, when the detector ran for it;
    /// `None` when it was tracked from the previous frame's landmarks.
    pub palm: Option<Palm>,
}

impl HandLandmarks {
    pub fn points(&self) -> [Point; 21] {
        self.landmarks.map(|l| l.point())
    }

    /// Pixel bounds of the landmarks, `[x, y, w, h]` clipped to the frame.
    pub fn bbox(&self, width: u32, height: u32) -> [u32; 4] {
        let pts = self.points();
        let (x0, x1) = pts.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.x), b.max(p.x)));
        let (y0, y1) = pts.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.y), b.max(p.y)));
        let cx = |v: f64| v.clamp(0.0, width as f64) as u32;
        let cy = |v: f64| v.clamp(0.0, height as f64) as u32;
        let (x0, y0) = (cx(x0.floor()), cy(y0.floor()));
        let (x1, y1) = (cx(x1.ceil() + 1.0), cy(y1.ceil() + 1.0));
        [x0, y0, x1.saturating_sub(x0), y1.saturating_sub(y0)]
    }
}

/// Where the pipeline's hands come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HandSource {
    /// The paper: skin colour, hull and defects.
    #[default]
    Skin,
    /// MediaPipe's landmarks alone.
    Landmarks,
    /// Landmarks seed the skin model's refit; the contour comes from skin
    /// inside the landmarks' hull; intention and direction from the joints.
    Fused,
}

impl HandSource {
    pub const ALL: [HandSource; 3] = [HandSource::Skin, HandSource::Landmarks, HandSource::Fused];

    pub fn name(self) -> &'static str {
        match self {
            HandSource::Skin => "skin",
            HandSource::Landmarks => "landmarks",
            HandSource::Fused => "fused",
        }
    }

    pub fn parse(s: &str) -> Option<HandSource> {
        Self::ALL.into_iter().find(|h| h.name() == s)
    }

    pub fn uses_landmarks(self) -> bool {
        self != HandSource::Skin
    }
}

/// The landmark front end's settings (`landmarks` in the parameters).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LandmarkParams {
    /// Palm detections below this score are dropped (MediaPipe's
    /// `min_detection_confidence`, default 0.5).
    pub min_palm_score: f64,
    /// A hand whose presence is below this is lost (`min_tracking_confidence`).
    pub min_presence: f64,
    /// Up to this many hands.
    pub max_hands: usize,
    /// While fewer than `max_hands` are tracked, the palm detector looks for
    /// more every this many frames (it always runs when none is tracked).
    pub redetect_every_frames: usize,
    /// The index finger is extended when its bend is at most this.
    pub max_index_bend_deg: f64,
    /// Middle, ring and little fingers are curled when each bends at least this.
    pub min_curl_deg: f64,
    /// The fingertip is landmark 8 moved on along 7→8 by this many times
    /// that bone's length (landmark 8 sits on the finger pad).
    pub tip_extension: f64,
    /// A `.tflite` palm detector to use instead of the built-in lite one.
    pub palm_model: Option<std::path::PathBuf>,
    /// A `.tflite` hand-landmark model to use instead of the built-in lite one.
    pub hand_model: Option<std::path::PathBuf>,
}

impl Default for LandmarkParams {
    fn default() -> Self {
        Self {
            min_palm_score: 0.5,
            min_presence: 0.5,
            max_hands: 2,
            redetect_every_frames: 10,
            max_index_bend_deg: 50.0,
            min_curl_deg: 60.0,
            tip_extension: DEFAULT_TIP_EXTENSION,
            palm_model: None,
            hand_model: None,
        }
    }
}

/// Calibrated on the 12 shared real frames: the median of (distance from
/// landmark 8 to the mask's fingertip along 7→8) / |7→8| (see the README).
pub const DEFAULT_TIP_EXTENSION: f64 = 0.47;

impl LandmarkParams {
    /// Checks every value against the parameter schema (`landmarks.*`).
    pub fn validate(&self) -> Result<(), crate::params::InvalidParameter> {
        crate::params::Params { landmarks: self.clone(), ..Default::default() }.validate_section("landmarks.")
    }
}

/// Time the landmark front end took on a frame, in milliseconds.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LandmarkTimes {
    pub palm_ms: f64,
    pub hand_ms: f64,
    /// Whether the palm detector ran on this frame.
    pub detected: bool,
}

/// Two hands are the same when their rectangles' centres are closer than
/// this share of the larger side.
const SAME_HAND_SHARE: f64 = 0.3;

/// Whether two rectangles hold the same hand.
pub fn same_hand(a: &RotatedRect, b: &RotatedRect) -> bool {
    a.center.dist(b.center) < SAME_HAND_SHARE * a.width_px.max(b.width_px)
}

#[cfg(feature = "landmarks")]
pub use run::find_hands;

#[cfg(not(feature = "landmarks"))]
pub fn find_hands(
    models: &model::HandModels,
    _: &image::RgbImage,
    _: &[HandLandmarks],
    _: usize,
    _: &LandmarkParams,
) -> Result<(Vec<HandLandmarks>, LandmarkTimes), ModelError> {
    match *models {}
}

/// The convex hull of the landmarks, in hull order (counter-clockwise on screen).
pub fn hull_polygon(points: &[Point]) -> Vec<Point> {
    let mut idx = crate::vision::hull::convex_hull_indices(points);
    // Indices come ascending; order them around the centroid.
    let c = crate::geometry::centroid(idx.iter().map(|&i| points[i])).unwrap_or(Point::new(0.0, 0.0));
    idx.sort_by(|&a, &b| {
        let (pa, pb) = (points[a].minus(c), points[b].minus(c));
        pa.y.atan2(pa.x).total_cmp(&pb.y.atan2(pb.x))
    });
    idx.into_iter().map(|i| points[i]).collect()
}

#[cfg(feature = "landmarks")]
mod run {
    use std::time::Instant;

    use image::RgbImage;

    use super::model::HandModels;
    use super::palm::hand_rect_from_palm;
    use super::skeleton::track_rect;
    use super::*;

    fn to_hand(models: &HandModels, img: &RgbImage, rect: RotatedRect, palm: Option<Palm>) -> Result<Option<HandLandmarks>, ModelError> {
        let raw = models.hand_in(img, &rect)?;
        let (handedness, handedness_score) =
            if raw.left_score >= 0.5 { (Handedness::Left, raw.left_score) } else { (Handedness::Right, 1.0 - raw.left_score) };
        let ok = raw.landmarks.iter().all(|l| l.x_px.is_finite() && l.y_px.is_finite() && l.z_px.is_finite());
        Ok(ok.then_some(HandLandmarks { landmarks: raw.landmarks, presence: raw.presence, handedness, handedness_score, rect, palm }))
    }

    /// The hands in `img`: those of `previous` (the last frame's) tracked
    /// through the landmark model, and, when none is tracked or every
    /// `redetect_every_frames` frames while fewer than `max_hands` are,
    /// new ones from the palm detector. `frame_index` paces the re-detection;
    /// single images pass `previous = &[]`.
    pub fn find_hands(
        models: &HandModels,
        img: &RgbImage,
        previous: &[HandLandmarks],
        frame_index: usize,
        p: &LandmarkParams,
    ) -> Result<(Vec<HandLandmarks>, LandmarkTimes), ModelError> {
        let mut times = LandmarkTimes::default();
        let t = Instant::now();
        let mut hands = Vec::new();
        for prev in previous.iter().take(p.max_hands) {
            if let Some(h) = to_hand(models, img, track_rect(&prev.landmarks), None)? {
                if h.presence >= p.min_presence && !hands.iter().any(|o: &HandLandmarks| same_hand(&o.rect, &h.rect)) {
                    hands.push(h);
                }
            }
        }
        times.hand_ms = t.elapsed().as_secs_f64() * 1e3;
        let redetect = hands.is_empty() || (hands.len() < p.max_hands && frame_index.is_multiple_of(p.redetect_every_frames));
        if redetect {
            let t = Instant::now();
            let palms = models.detect_palms(img, p.min_palm_score, p.max_hands)?;
            times.palm_ms = t.elapsed().as_secs_f64() * 1e3;
            times.detected = true;
            let t = Instant::now();
            for palm in palms {
                let rect = hand_rect_from_palm(&palm);
                if hands.len() >= p.max_hands || hands.iter().any(|o| same_hand(&o.rect, &rect)) {
                    continue;
                }
                if let Some(h) = to_hand(models, img, rect, Some(palm))? {
                    if h.presence >= p.min_presence {
                        hands.push(h);
                    }
                }
            }
            times.hand_ms += t.elapsed().as_secs_f64() * 1e3;
        }
        Ok((hands, times))
    }
}
