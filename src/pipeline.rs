//! The per-frame analysis: every stage of Section 4 run on one frame, with
//! everything each stage found kept in one serialisable [`FrameAnalysis`].
//! Viewers draw from it; nothing is computed only for display.

use std::collections::VecDeque;
use std::sync::Arc;
use std::time::Instant;

use image::RgbImage;
use serde::{Deserialize, Serialize};

use crate::geometry::Point;
use crate::gwr::model_file::GwrModel;
use crate::gwr::predict::GwrVerdict;
use crate::params::Params;
use crate::vision::features::{hand_features, HandFeatures};
use crate::vision::fingertip::{cluster_candidates, hull_triangles, is_pointing, FingertipCluster, HullTriangle};
use crate::vision::hand::{clean_skin, find_hand, search_window, window_mask, Hand};
use crate::vision::hull::{convex_hull_indices, convexity_defects, Defect};
use crate::vision::mask::BitMask;
use crate::vision::objects::{clean_color_mask, color_masks, detect_object, DetectedObject};
use crate::vision::pointing_array::{pointing_array, PointingArray};
use crate::vision::skin::{classify_skin, classify_skin_region, ChromaGains, SkinModel, SkinTable};

/// What the pointing-intention stage found on the hand.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HandAnalysis {
    pub hand: Hand,
    /// Hull points as indices into `hand.contour`, ascending.
    pub hull: Vec<usize>,
    pub defects: Vec<Defect>,
    pub triangles: Vec<HullTriangle>,
    pub clusters: Vec<FingertipCluster>,
    /// The cluster farthest from the hand centroid: the most extended finger.
    pub primary_cluster: Option<usize>,
    /// Exactly one fingertip and few defects near it.
    pub pointing: bool,
    /// Features of the primary fingertip.
    pub features: Option<HandFeatures>,
    /// α averaged over the last frames of a recording (= α on single frames).
    pub alpha_smoothed_deg: Option<f64>,
}

impl HandAnalysis {
    pub fn fingertip(&self) -> Option<Point> {
        self.primary_cluster.map(|i| self.clusters[i].rho)
    }
}

/// Time spent per stage, in milliseconds.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimes {
    pub skin_ms: f64,
    pub hand_ms: f64,
    pub objects_ms: f64,
    pub intention_ms: f64,
    pub array_ms: f64,
    pub features_ms: f64,
}

/// Everything the pipeline found on one frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameAnalysis {
    pub width: u32,
    pub height: u32,
    /// Colour correction applied before the skin lookup.
    pub chroma_gains: ChromaGains,
    /// Skin classification before morphology (only inside the search window
    /// when one was used).
    pub skin_raw: BitMask,
    /// The mask the hand was taken from (opened, or the tracking window).
    pub skin_clean: BitMask,
    /// `[x1, y1, x2, y2)` of the tracking window, when one was used.
    pub search_window: Option<[u32; 4]>,
    pub hand: Option<HandAnalysis>,
    /// Cleaned mask per object colour, in the order of the parameters.
    pub object_masks: Vec<BitMask>,
    pub objects: Vec<DetectedObject>,
    /// Present when the hand points.
    pub array: Option<PointingArray>,
    /// Present when a GWR model is loaded and the hand has a fingertip.
    pub gwr: Option<GwrVerdict>,
    pub times: StageTimes,
}

/// Runs the pipeline with fixed parameters and a skin model; the skin
/// decision table is cached for Θ.
#[derive(Clone, Debug)]
pub struct Analyzer {
    params: Params,
    skin: SkinModel,
    table: SkinTable,
    gwr: Option<Arc<GwrModel>>,
}

fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

impl Analyzer {
    pub fn new(params: Params, skin: SkinModel) -> Self {
        let table = skin.table(params.skin.theta);
        Self { params, skin, table, gwr: None }
    }

    /// Adds (or removes) the GWR model whose verdict frames then carry.
    pub fn with_gwr(mut self, model: Option<Arc<GwrModel>>) -> Self {
        self.gwr = model;
        self
    }

    pub fn gwr(&self) -> Option<&Arc<GwrModel>> {
        self.gwr.as_ref()
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    pub fn skin_model(&self) -> &SkinModel {
        &self.skin
    }

    /// Replaces the parameters; the skin table is rebuilt only when Θ changed.
    pub fn set_params(&mut self, params: Params) {
        if params.skin.theta != self.params.skin.theta {
            self.table = self.skin.table(params.skin.theta);
        }
        self.params = params;
    }

    pub fn set_skin_model(&mut self, skin: SkinModel) {
        self.table = skin.table(self.params.skin.theta);
        self.skin = skin;
    }

    /// Analyses one frame; `last_hand_bbox` (from the previous frame of a
    /// recording) bounds the hand search to a window around it.
    pub fn analyze(&self, img: &RgbImage, last_hand_bbox: Option<[u32; 4]>) -> FrameAnalysis {
        let mut fa = self.analyze_vision(img, last_hand_bbox);
        self.attach_gwr(&mut fa);
        fa
    }

    /// The GWR verdict from the hand's features (α smoothed where a
    /// recording smoothed it) and the detected objects.
    pub fn attach_gwr(&self, fa: &mut FrameAnalysis) {
        let (Some(model), Some(hand)) = (self.gwr.as_ref(), fa.hand.as_ref()) else {
            fa.gwr = None;
            return;
        };
        fa.gwr = hand.features.and_then(|f| {
            let mut v = f.vector();
            v[0] = hand.alpha_smoothed_deg.unwrap_or(v[0]);
            model.verdict(&v, &fa.objects, &self.params.gwr).ok()
        });
    }

    /// Every stage of Section 4 and the features, without the GWR.
    pub fn analyze_vision(&self, img: &RgbImage, last_hand_bbox: Option<[u32; 4]>) -> FrameAnalysis {
        let p = &self.params;
        let (width, height) = img.dimensions();
        let mut times = StageTimes::default();

        // In a recording, skin is classified in the search window around the
        // last hand only (as the authors do); the whole frame when that fails.
        let t = Instant::now();
        let chroma_gains = self.skin.gains_for(img);
        let window = last_hand_bbox.map(|b| search_window(b, p.hand.track_padding_px, width, height));
        let window_skin = window.map(|w| classify_skin_region(img, &self.table, chroma_gains, w));
        times.skin_ms = ms_since(t);
        let t = Instant::now();
        let tracked = window.zip(window_skin.as_ref()).and_then(|(w, raw)| {
            let m = window_mask(raw, w, &p.hand);
            find_hand(&m, &p.hand).map(|h| (m, h))
        });
        times.hand_ms = ms_since(t);
        let (skin_raw, skin_clean, hand, search_window) = match (tracked, window_skin) {
            (Some((m, h)), Some(raw)) => (raw, m, Some(h), window),
            _ => {
                let t = Instant::now();
                let raw = classify_skin(img, &self.table, chroma_gains);
                times.skin_ms += ms_since(t);
                let t = Instant::now();
                let m = clean_skin(&raw, &p.hand);
                let h = find_hand(&m, &p.hand);
                times.hand_ms += ms_since(t);
                (raw, m, h, None)
            }
        };

        let t = Instant::now();
        let hand_box = hand.as_ref().map(|h| h.bbox);
        let raw_masks = color_masks(img, &p.objects.colors);
        let object_masks: Vec<BitMask> = p.objects.colors.iter().zip(&raw_masks).map(|(c, m)| clean_color_mask(m, c, hand_box)).collect();
        let objects: Vec<DetectedObject> =
            p.objects.colors.iter().zip(&object_masks).filter_map(|(c, m)| detect_object(m, c, p.objects.min_contour_points)).collect();
        times.objects_ms = ms_since(t);

        let hand = hand.map(|h| self.analyze_hand(h, &mut times));
        let t = Instant::now();
        let array = hand.as_ref().filter(|h| h.pointing).and_then(|h| {
            let c = &h.clusters[h.primary_cluster?];
            pointing_array(c.psi3, c.rho, &objects, width, height, p.array.min_phi)
        });
        times.array_ms = ms_since(t);
        FrameAnalysis {
            width,
            height,
            chroma_gains,
            skin_raw,
            skin_clean,
            search_window,
            hand,
            object_masks,
            objects,
            array,
            gwr: None,
            times,
        }
    }

    fn analyze_hand(&self, hand: Hand, times: &mut StageTimes) -> HandAnalysis {
        let ip = &self.params.intention;
        let t = Instant::now();
        let hull = convex_hull_indices(&hand.contour);
        let defects = convexity_defects(&hand.contour, &hull, ip.defect_min_depth_px);
        let triangles = hull_triangles(&hand.contour, &hull, ip.contour_step, ip.max_angle_deg);
        let clusters = cluster_candidates(&triangles, ip.cluster_cut_px);
        let primary_cluster = (0..clusters.len()).max_by(|&a, &b| {
            let (da, db) = (clusters[a].rho.dist(hand.centroid), clusters[b].rho.dist(hand.centroid));
            da.total_cmp(&db).then(b.cmp(&a))
        });
        let pointing = is_pointing(&clusters, &defects, &hand.contour, hand.centroid, ip.max_defects_near_tip);
        times.intention_ms = ms_since(t);
        let t = Instant::now();
        let features = primary_cluster.and_then(|i| hand_features(&hand.contour, hand.centroid, clusters[i].rho));
        times.features_ms = ms_since(t);
        let alpha_smoothed_deg = features.map(|f| f.alpha_deg);
        HandAnalysis { hand, hull, defects, triangles, clusters, primary_cluster, pointing, features, alpha_smoothed_deg }
    }
}

/// Carries state from frame to frame of a recording: the last hand box for
/// the search window, and recent α values for smoothing.
#[derive(Clone, Debug, Default)]
pub struct Tracker {
    last_hand_bbox: Option<[u32; 4]>,
    recent_alpha_deg: VecDeque<f64>,
}

impl Tracker {
    pub fn new() -> Self {
        Self::default()
    }

    /// Analyses the next frame of a recording.
    pub fn step(&mut self, analyzer: &Analyzer, img: &RgbImage) -> FrameAnalysis {
        let mut fa = analyzer.analyze_vision(img, self.last_hand_bbox);
        self.last_hand_bbox = fa.hand.as_ref().map(|h| h.hand.bbox);
        let window = analyzer.params().features.alpha_window_frames;
        match fa.hand.as_mut() {
            Some(h) => {
                if let Some(f) = h.features {
                    self.recent_alpha_deg.push_back(f.alpha_deg);
                    while self.recent_alpha_deg.len() > window {
                        self.recent_alpha_deg.pop_front();
                    }
                    let n = self.recent_alpha_deg.len() as f64;
                    h.alpha_smoothed_deg = Some(self.recent_alpha_deg.iter().sum::<f64>() / n);
                }
            }
            None => self.recent_alpha_deg.clear(),
        }
        analyzer.attach_gwr(&mut fa);
        fa
    }
}
