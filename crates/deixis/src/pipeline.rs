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
use crate::vision::fingertip::{cluster_candidates, hull_triangles, is_extremity, is_pointing, FingertipCluster, HullTriangle};
use crate::vision::hand::{
    clean_skin, fill_holes, find_hands, finger_width_px, search_window, window_mask, Hand, FINGER_WIDTH_BEHIND_TIP_PX,
};
use crate::vision::hsv_pass::ColorPass;
use crate::vision::hull::{convex_hull_indices, convexity_defects, Defect};
use crate::vision::landmarks::model::HandModels;
use crate::vision::landmarks::{HandLandmarks, HandSource, LandmarkTimes, ModelError};
use crate::vision::mask::BitMask;
use crate::vision::objects::{clean_color_mask, cube_candidates, pick_objects, separate_cubes_from_skin, CubeCandidate, DetectedObject};
use crate::vision::pointing_array::{pointing_array, PointingArray};
use crate::vision::regions::regions;
use crate::vision::skin::{classify_skin, classify_skin_region, ChromaGains, ChromaNormalization, SkinModel, SkinTable};
use crate::vision::skin_adapt::{refit_table_seeded, refit_table_with, RefitClasses, RefitReport, SkinAdaptation};

mod landmark_hands;
mod objects_memory;
mod one_read;
pub use landmark_hands::{fused_hand, landmark_hand, outline as landmark_outline, skin_near, FUSED_HULL_MARGIN_PX, FUSED_TIP_MAX_PX};
pub use objects_memory::ObjectsMemory;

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
    /// Exactly one fingertip, few defects near it, the hand's extremity in
    /// its direction (not a thumb beside longer fingers), and no wider than
    /// a finger (an open hand with its fingers together is wider).
    pub pointing: bool,
    /// Width across the primary fingertip's finger, behind the tip.
    pub finger_width_px: Option<f64>,
    /// Features of the primary fingertip.
    pub features: Option<HandFeatures>,
    /// α averaged over the last frames of a recording (= α on single frames).
    pub alpha_smoothed_deg: Option<f64>,
    /// The hand's landmarks, when `hand.source` is `landmarks` or `fused`.
    #[serde(default)]
    pub landmarks: Option<HandLandmarks>,
    /// Bends of the index, middle, ring and little fingers from the
    /// landmarks (what the landmark intention test reads).
    #[serde(default)]
    pub finger_bends_deg: Option<[f64; 4]>,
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
    /// The landmark models (palm detector and hand model), when they ran.
    #[serde(default)]
    pub landmarks_ms: f64,
}

impl StageTimes {
    /// Every stage together: the pipeline's time on the frame.
    pub fn total_ms(&self) -> f64 {
        self.skin_ms + self.hand_ms + self.objects_ms + self.intention_ms + self.array_ms + self.features_ms + self.landmarks_ms
    }
}

/// What the skin stage did on a frame: the correction and the model used.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SkinStageReport {
    pub normalization: ChromaNormalization,
    pub adaptation: SkinAdaptation,
    /// Present when adaptation is `refit`: whether the frame model was used.
    pub refit: Option<RefitReport>,
    pub theta: f64,
    /// 0 when the gains and the model were fitted on this frame; k when a
    /// recording took them from the frame k frames earlier.
    pub age_frames: usize,
}

/// The skin stage's correction and decision table for a frame, which the
/// next frames of a recording reuse for up to `skin.refit_every_frames`.
#[derive(Clone, Debug, PartialEq)]
pub struct AdaptedSkin {
    pub gains: ChromaGains,
    /// The frame model's table (`None`: the base model's).
    pub table: Option<Arc<SkinTable>>,
    pub report: SkinStageReport,
}

/// The objects stage's cube candidates on a frame, before the skin stage
/// picks from them, with what they were made from. They (and the frame's
/// `object_masks`) depend on the frame, the object parameters and the light
/// gains only, so a change of any other parameter (Θ, the hand's) analysing
/// the same frame again reuses them.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectCandidates {
    pub params: crate::params::ObjectParams,
    pub gains: ChromaGains,
    pub size_px: (u32, u32),
    pub candidates: Vec<CubeCandidate>,
}

/// Everything the pipeline found on one frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameAnalysis {
    pub width: u32,
    pub height: u32,
    /// Colour correction applied before the skin lookup.
    pub chroma_gains: ChromaGains,
    pub skin_stage: SkinStageReport,
    /// The same correction with its table, for the next frame of a recording.
    #[serde(skip)]
    pub adapted_skin: Option<Arc<AdaptedSkin>>,
    /// Skin classification before morphology (only inside the search window
    /// when one was used).
    pub skin_raw: BitMask,
    /// The skin stage's result: `skin_raw` without cubes' pixels, holes filled.
    pub skin: BitMask,
    /// Skin regions shaped like a cube (`[x1, y1, x2, y2)`), static ones
    /// included: a recording drops those that stay put (see [`Tracker`]).
    pub skin_squares: Vec<[u32; 4]>,
    /// The mask the hand was taken from (opened, or the tracking window).
    pub skin_clean: BitMask,
    /// `[x1, y1, x2, y2)` of the tracking window, when one was used.
    pub search_window: Option<[u32; 4]>,
    /// The pointing hand, else the larger one (a copy of one of `hands`).
    pub hand: Option<HandAnalysis>,
    /// Every hand found (at most `hand.max_hands`), largest first.
    pub hands: Vec<HandAnalysis>,
    /// Cleaned mask per object colour, in the order of the parameters.
    pub object_masks: Vec<BitMask>,
    /// The objects stage's candidates, for analysing this frame again.
    #[serde(skip)]
    pub object_candidates: Option<Arc<ObjectCandidates>>,
    pub objects: Vec<DetectedObject>,
    /// Present when the hand points.
    pub array: Option<PointingArray>,
    /// Present when a GWR model is loaded and the hand has a fingertip.
    pub gwr: Option<GwrVerdict>,
    pub times: StageTimes,
    /// Where `hands` came from.
    #[serde(default)]
    pub hand_source: HandSource,
    /// Every hand the landmark models found (`landmarks` and `fused`).
    #[serde(default)]
    pub landmarks: Vec<HandLandmarks>,
    #[serde(default)]
    pub landmark_times: Option<LandmarkTimes>,
    /// Why the landmark models did not run, when they should have.
    #[serde(default)]
    pub landmark_error: Option<String>,
}

/// What a recording tells the analysis of a frame from earlier frames.
#[derive(Clone, Copy, Debug, Default)]
pub struct FrameContext<'a> {
    /// The last frame's hands: the skin search is bounded to windows around them.
    pub last_hand_boxes: &'a [[u32; 4]],
    /// Cube-shaped skin regions that stayed put: skin-coloured objects, not hands.
    pub static_squares: &'a [[u32; 4]],
    /// The previous frame's skin correction, reused while hands are tracked.
    pub previous_skin: Option<&'a AdaptedSkin>,
    /// The previous frame's landmarks: tracked without the palm detector.
    pub previous_landmarks: &'a [HandLandmarks],
    /// The frame's index in its recording (paces the palm re-detection).
    pub frame_index: usize,
    /// An earlier analysis of this very frame (the parameters changed since):
    /// its objects stage is used when its object parameters and gains are
    /// the ones in force, else made anew.
    pub same_frame: Option<&'a FrameAnalysis>,
}

/// A cube-shaped skin region in this many consecutive frames at the same
/// place (box IoU ≥ [`STATIC_SQUARE_IOU`]) is a static skin-coloured object.
pub const STATIC_SQUARE_FRAMES: usize = 5;
pub const STATIC_SQUARE_IOU: f64 = 0.8;

struct SkinStep {
    skin: BitMask,
    kept: Vec<CubeCandidate>,
    squares: Vec<[u32; 4]>,
}

/// IoU of two `[x1, y1, x2, y2)` pixel boxes.
fn box_iou(a: &[u32; 4], b: &[u32; 4]) -> f64 {
    let (w, h) = (a[2].min(b[2]).saturating_sub(a[0].max(b[0])), a[3].min(b[3]).saturating_sub(a[1].max(b[1])));
    let inter = w as f64 * h as f64;
    let area = |c: &[u32; 4]| (c[2] - c[0]) as f64 * (c[3] - c[1]) as f64;
    let union = area(a) + area(b) - inter;
    if union > 0.0 {
        inter / union
    } else {
        0.0
    }
}

/// Runs the pipeline with fixed parameters and a skin model; the skin
/// decision table is cached for Θ.
#[derive(Clone, Debug)]
pub struct Analyzer {
    params: Params,
    skin: SkinModel,
    table: SkinTable,
    /// The refit's chroma classes for Θ (cached with `table`).
    refit_classes: Arc<RefitClasses>,
    /// The objects' HSV pass for `params.objects.colors` (its tables cost ~0.15 ms to make).
    color_pass: Arc<ColorPass>,
    gwr: Option<Arc<GwrModel>>,
    hand_models: Option<Arc<HandModels>>,
    /// Why the landmark models last failed to load.
    hand_models_error: Option<String>,
}

fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

impl Analyzer {
    pub fn new(params: Params, skin: SkinModel) -> Self {
        let table = skin.table(params.skin.theta);
        let refit_classes = Arc::new(RefitClasses::new(&skin, params.skin.theta, &params.skin.refit));
        let color_pass = Arc::new(ColorPass::new(&params.objects.colors));
        Self { params, skin, table, refit_classes, color_pass, gwr: None, hand_models: None, hand_models_error: None }
    }

    /// Loads the landmark models the parameters name (the built-in ones by
    /// default) when `hand.source` needs them and they are not loaded yet.
    pub fn ensure_hand_models(&mut self) -> Result<(), ModelError> {
        if self.params.hand.source.uses_landmarks() && self.hand_models.is_none() {
            let l = &self.params.landmarks;
            let loaded = match (&l.palm_model, &l.hand_model) {
                (None, None) => HandModels::bundled_shared(),
                (p, h) => HandModels::for_paths(p.as_ref(), h.as_ref()).map(Arc::new),
            };
            self.hand_models_error = loaded.as_ref().err().map(|e| e.to_string());
            self.hand_models = Some(loaded?);
        }
        Ok(())
    }

    /// Uses already loaded landmark models (they load once, in ~0.1 s each).
    pub fn with_hand_models(mut self, models: Option<Arc<HandModels>>) -> Self {
        self.hand_models = models;
        self
    }

    pub fn hand_models(&self) -> Option<&Arc<HandModels>> {
        self.hand_models.as_ref()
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

    /// The objects' HSV pass for the parameters' colours.
    pub fn color_pass(&self) -> &ColorPass {
        &self.color_pass
    }

    pub fn skin_model(&self) -> &SkinModel {
        &self.skin
    }

    /// Replaces the parameters; the skin table is rebuilt only when Θ changed.
    pub fn set_params(&mut self, params: Params) {
        if params.skin.theta != self.params.skin.theta {
            self.table = self.skin.table(params.skin.theta);
        }
        if !self.refit_classes.fits(params.skin.theta, &params.skin.refit) {
            self.refit_classes = Arc::new(RefitClasses::new(&self.skin, params.skin.theta, &params.skin.refit));
        }
        if !self.color_pass.fits(&params.objects.colors) {
            self.color_pass = Arc::new(ColorPass::new(&params.objects.colors));
        }
        let (a, b) = (&params.landmarks, &self.params.landmarks);
        if a.palm_model != b.palm_model || a.hand_model != b.hand_model {
            self.hand_models = None;
            self.hand_models_error = None;
        }
        self.params = params;
    }

    pub fn set_skin_model(&mut self, skin: SkinModel) {
        self.table = skin.table(self.params.skin.theta);
        self.refit_classes = Arc::new(RefitClasses::new(&skin, self.params.skin.theta, &self.params.skin.refit));
        self.skin = skin;
    }

    /// Analyses one frame; `last_hand_boxes` (from the previous frame of a
    /// recording) bound the hand search to windows around them.
    pub fn analyze(&self, img: &RgbImage, last_hand_boxes: &[[u32; 4]]) -> FrameAnalysis {
        self.analyze_in(img, &FrameContext { last_hand_boxes, ..Default::default() })
    }

    /// [`Self::analyze`] with what a recording knows from earlier frames.
    pub fn analyze_in(&self, img: &RgbImage, ctx: &FrameContext) -> FrameAnalysis {
        self.analyze_remembering(img, ctx, None)
    }

    /// [`Self::analyze_in`] with a recording's memory of its objects stage
    /// (see [`Self::analyze_vision_remembering`]).
    pub fn analyze_remembering(&self, img: &RgbImage, ctx: &FrameContext, objects: Option<&mut ObjectsMemory>) -> FrameAnalysis {
        let mut fa = self.analyze_vision_remembering(img, ctx, objects);
        self.attach_gwr(&mut fa);
        fa
    }

    /// The skin correction for `img`: the previous frame's while hands are
    /// tracked and it is younger than `skin.refit_every_frames`, else fitted anew.
    fn adapted_skin(&self, img: &RgbImage, ctx: &FrameContext, hulls: &[Vec<Point>]) -> AdaptedSkin {
        match self.carried_skin(ctx) {
            Some(s) => {
                let mut s = s.clone();
                s.report.age_frames += 1;
                s
            }
            None => {
                let (gains, table, report) = self.skin_table_seeded(img, hulls);
                AdaptedSkin { gains, table: table.map(Arc::new), report }
            }
        }
    }

    /// The previous frame's skin correction when it carries over to this one.
    fn carried_skin<'a>(&self, ctx: &FrameContext<'a>) -> Option<&'a AdaptedSkin> {
        let every = self.params.skin.refit_every_frames;
        ctx.previous_skin.filter(|s| !ctx.last_hand_boxes.is_empty() && s.report.age_frames + 1 < every)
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

    /// The chroma normalisation in force: the parameters' override, else the model's.
    pub fn normalization(&self) -> ChromaNormalization {
        self.params.skin.normalization.unwrap_or(self.skin.normalization)
    }

    /// The frame's gains and the decision table for it (the frame model when
    /// the adaptation found enough skin to learn from), with the report.
    pub fn skin_table_for(&self, img: &RgbImage) -> (ChromaGains, Option<SkinTable>, SkinStageReport) {
        self.skin_table_seeded(img, &[])
    }

    /// [`Self::skin_table_for`]; with `hulls` (the landmarks' outlines, in
    /// `fused`) the refit learns skin inside them instead of from the base model.
    pub fn skin_table_seeded(&self, img: &RgbImage, hulls: &[Vec<Point>]) -> (ChromaGains, Option<SkinTable>, SkinStageReport) {
        let sp = &self.params.skin;
        let normalization = self.normalization();
        let gains = self.skin.gains_with(normalization, img);
        let (table, refit) = match sp.adaptation {
            SkinAdaptation::None => (None, None),
            SkinAdaptation::Refit if !hulls.is_empty() => {
                let (t, r) = refit_table_seeded(img, &self.skin, gains, sp.theta, &sp.refit, hulls);
                (t, Some(r))
            }
            SkinAdaptation::Refit => {
                let (t, r) = refit_table_with(img, &self.skin, &self.refit_classes, gains, sp.theta, &sp.refit);
                (t, Some(r))
            }
        };
        (gains, table, self.fresh_skin_report(normalization, refit))
    }

    /// The report of a skin correction fitted on this frame.
    fn fresh_skin_report(&self, normalization: ChromaNormalization, refit: Option<RefitReport>) -> SkinStageReport {
        let sp = &self.params.skin;
        SkinStageReport { normalization, adaptation: sp.adaptation, refit, theta: sp.theta, age_frames: 0 }
    }

    /// The objects stage (cleaned colour masks and cube candidates): that of
    /// `earlier` when made from the same parameters and gains (the caller
    /// vouches it is of this frame), else anew; with `memory` (a
    /// recording's), remade only where the frame changed since its last one.
    fn objects_stage(
        &self,
        img: &RgbImage,
        gains: ChromaGains,
        earlier: Option<&FrameAnalysis>,
        memory: Option<&mut ObjectsMemory>,
    ) -> (Vec<BitMask>, Arc<ObjectCandidates>) {
        let params = &self.params.objects;
        let reusable = |o: &&Arc<ObjectCandidates>| o.params == *params && o.gains == gains && o.size_px == img.dimensions();
        if let Some((fa, o)) = earlier.and_then(|fa| fa.object_candidates.as_ref().filter(reusable).map(|o| (fa, o))) {
            return (fa.object_masks.clone(), Arc::clone(o));
        }
        let (masks, candidates) = match memory {
            Some(m) => m.stage(&self.color_pass, params, img, self.object_light(gains)),
            None => self.candidates(img, gains),
        };
        (masks, self.object_candidates(img, gains, candidates))
    }

    /// The candidates of `img` under `gains`, with what they were made from.
    fn object_candidates(&self, img: &RgbImage, gains: ChromaGains, candidates: Vec<CubeCandidate>) -> Arc<ObjectCandidates> {
        Arc::new(ObjectCandidates { params: self.params.objects.clone(), gains, size_px: img.dimensions(), candidates })
    }

    /// The gains the cubes' colours are corrected by, if any.
    fn object_light(&self, gains: ChromaGains) -> Option<ChromaGains> {
        (self.params.objects.correct_light && gains != ChromaGains::default()).then_some(gains)
    }

    /// The objects stage on the whole frame under the skin stage's `gains`:
    /// the cleaned mask of every colour and the cube candidates in them.
    pub fn candidates(&self, img: &RgbImage, gains: ChromaGains) -> (Vec<BitMask>, Vec<CubeCandidate>) {
        let raw = match self.object_light(gains) {
            Some(gains) => self.color_pass.masks_corrected(img, gains),
            None => self.color_pass.masks(img),
        };
        self.cleaned_candidates(&raw)
    }

    /// Each colour's raw mask cleaned, and the cube candidates in them.
    fn cleaned_candidates(&self, raw: &[BitMask]) -> (Vec<BitMask>, Vec<CubeCandidate>) {
        let o = &self.params.objects;
        let masks: Vec<BitMask> = o.colors.iter().zip(raw).map(|(c, m)| clean_color_mask(m, c, None)).collect();
        let cands = masks.iter().enumerate().flat_map(|(i, m)| cube_candidates(m, i, o.min_contour_points, &o.shape)).collect();
        (masks, cands)
    }

    /// The skin stage's result from a raw classification: cubes separated,
    /// holes filled, static skin squares (`ctx`) cleared. Returns it with the
    /// candidates that stay cubes and the cube-shaped skin regions seen.
    fn skin_from_raw(&self, raw: &BitMask, cands: Vec<CubeCandidate>, ctx: &FrameContext) -> SkinStep {
        let mut skin = raw.clone();
        let kept = separate_cubes_from_skin(cands, &mut skin, &self.params.objects.shape);
        if self.params.skin.fill_holes {
            fill_holes(&mut skin);
        }
        let mut squares = Vec::new();
        for r in regions(&skin).into_iter().filter(|r| self.params.objects.shape.fits(r)) {
            let b = [r.min_x, r.min_y, r.max_x + 1, r.max_y + 1];
            if ctx.static_squares.iter().any(|s| box_iou(s, &b) >= STATIC_SQUARE_IOU) {
                // The regions are disjoint: clearing one leaves the others as found.
                r.runs.iter().for_each(|run| skin.clear_span(run.y, run.x1, run.x2));
            }
            squares.push(b);
        }
        SkinStep { skin, kept, squares }
    }

    /// Every stage of Section 4 and the features, without the GWR.
    pub fn analyze_vision(&self, img: &RgbImage, last_hand_boxes: &[[u32; 4]]) -> FrameAnalysis {
        self.analyze_vision_in(img, &FrameContext { last_hand_boxes, ..Default::default() })
    }

    /// [`Self::analyze_vision`] with what a recording knows from earlier frames.
    pub fn analyze_vision_in(&self, img: &RgbImage, ctx: &FrameContext) -> FrameAnalysis {
        self.analyze_vision_remembering(img, ctx, None)
    }

    /// [`Self::analyze_vision_in`]; with `objects` (the recording's memory
    /// of its last frame) the objects stage is remade only where the frame
    /// changed (the same result).
    pub fn analyze_vision_remembering(&self, img: &RgbImage, ctx: &FrameContext, objects: Option<&mut ObjectsMemory>) -> FrameAnalysis {
        self.analyze_vision_with(img, ctx, objects, true)
    }

    /// [`Self::analyze_vision_remembering`]; `one_read` lets the skin and
    /// objects stages share one read of the frame where they can (tests
    /// compare against `false`, the stages apart).
    fn analyze_vision_with(
        &self,
        img: &RgbImage,
        ctx: &FrameContext,
        objects: Option<&mut ObjectsMemory>,
        one_read: bool,
    ) -> FrameAnalysis {
        let last_hand_boxes = ctx.last_hand_boxes;
        let p = &self.params;
        let (width, height) = img.dimensions();
        let mut times = StageTimes::default();

        let source = p.hand.source;
        let t = Instant::now();
        let (landmarks, landmark_times, landmark_error) = self.find_landmarks(img, ctx);
        times.landmarks_ms = ms_since(t);
        let hulls: Vec<Vec<Point>> =
            if source == HandSource::Fused { landmarks.iter().map(|l| landmark_outline(l, &p.landmarks)).collect() } else { Vec::new() };
        let (adapted_skin, object_masks, object_candidates) = if one_read && self.one_read_applies(ctx, &hulls, objects.is_some()) {
            self.skin_and_objects_in_one_read(img, &mut times)
        } else {
            let t = Instant::now();
            let adapted_skin = self.adapted_skin(img, ctx, &hulls);
            times.skin_ms = ms_since(t);
            let t = Instant::now();
            let (masks, candidates) = self.objects_stage(img, adapted_skin.gains, ctx.same_frame, objects);
            times.objects_ms = ms_since(t);
            (adapted_skin, masks, candidates)
        };
        let adapted_skin = Arc::new(adapted_skin);
        let (chroma_gains, skin_stage) = (adapted_skin.gains, adapted_skin.report.clone());
        let cands = object_candidates.candidates.clone();

        // In a recording, skin is classified in the search windows around
        // the last hands only (as the authors do); the whole frame when that fails.
        let t = Instant::now();
        let table = adapted_skin.table.as_deref().unwrap_or(&self.table);
        let windows: Vec<[u32; 4]> = last_hand_boxes.iter().map(|&b| search_window(b, p.hand.track_padding_px, width, height)).collect();
        let window_raw = (!windows.is_empty()).then(|| {
            let mut m = BitMask::new(width, height);
            windows.iter().for_each(|&w| m.or_assign(&classify_skin_region(img, table, chroma_gains, w)));
            m
        });
        times.skin_ms += ms_since(t);
        let t = Instant::now();
        let tracked = window_raw.map(|raw| {
            let step = self.skin_from_raw(&raw, cands.clone(), ctx);
            let mut m = BitMask::new(width, height);
            windows.iter().for_each(|&w| m.or_assign(&window_mask(&step.skin, w, &p.hand)));
            let hands = find_hands(&m, &p.hand);
            (raw, step, m, hands)
        });
        times.hand_ms = ms_since(t);
        let (skin_raw, step, skin_clean, hands, search_window) = match tracked {
            Some((raw, step, m, hands)) if !hands.is_empty() => (raw, step, m, hands, windows.first().copied()),
            _ => {
                let t = Instant::now();
                let raw = classify_skin(img, table, chroma_gains);
                times.skin_ms += ms_since(t);
                let t = Instant::now();
                let step = self.skin_from_raw(&raw, cands, ctx);
                let m = clean_skin(&step.skin, &p.hand);
                let hands = find_hands(&m, &p.hand);
                times.hand_ms += ms_since(t);
                (raw, step, m, hands, None)
            }
        };
        let SkinStep { skin, kept, squares: skin_squares } = step;

        let t = Instant::now();
        let objects = pick_objects(&kept, &p.objects.colors, &skin_clean, p.objects.max_hand_overlap);
        times.objects_ms += ms_since(t);

        // `fused` where the models ran and missed the hand uses the skin's
        // hands; a landmark source whose models could not run has none.
        let skin_hands = source == HandSource::Skin || (source == HandSource::Fused && landmarks.is_empty() && landmark_error.is_none());
        let hands: Vec<HandAnalysis> = match source {
            _ if skin_hands => hands.into_iter().map(|h| self.analyze_hand(h, &skin_clean, &mut times)).collect(),
            HandSource::Fused => landmarks.iter().map(|l| self.fused(l, &skin_clean, &mut times, width, height)).collect(),
            _ => landmarks.iter().map(|l| landmark_hand(l, &p.landmarks, width, height)).collect(),
        };
        let hand = hands.iter().find(|h| h.pointing).or(hands.first()).cloned();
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
            skin_stage,
            adapted_skin: Some(adapted_skin.clone()),
            skin_raw,
            skin,
            skin_squares,
            skin_clean,
            search_window,
            hand,
            hands,
            object_masks,
            object_candidates: Some(object_candidates),
            objects,
            array,
            gwr: None,
            times,
            hand_source: source,
            landmarks,
            landmark_times,
            landmark_error,
        }
    }

    /// The landmark front end on this frame, when `hand.source` uses it.
    fn find_landmarks(&self, img: &RgbImage, ctx: &FrameContext) -> (Vec<HandLandmarks>, Option<LandmarkTimes>, Option<String>) {
        if !self.params.hand.source.uses_landmarks() {
            return (Vec::new(), None, None);
        }
        let Some(models) = self.hand_models.as_deref() else {
            let why = self.hand_models_error.clone().unwrap_or_else(|| "the landmark models are not loaded".to_string());
            return (Vec::new(), None, Some(why));
        };
        let lp = &self.params.landmarks;
        match crate::vision::landmarks::find_hands(models, img, ctx.previous_landmarks, ctx.frame_index, lp) {
            Ok((hands, times)) => (hands, Some(times), None),
            Err(e) => (Vec::new(), None, Some(e.to_string())),
        }
    }

    /// `fused`: the skin hand inside this hand's landmarks, then the landmarks' intention.
    fn fused(&self, lm: &HandLandmarks, skin_clean: &BitMask, times: &mut StageTimes, width: u32, height: u32) -> HandAnalysis {
        let near = skin_near(lm, &self.params.landmarks, skin_clean);
        let one = crate::vision::hand::HandParams { max_hands: 1, ..self.params.hand.clone() };
        let skin = find_hands(&near, &one).into_iter().next().map(|h| self.analyze_hand(h, &near, times));
        fused_hand(lm, skin, &self.params.landmarks, width, height)
    }

    fn analyze_hand(&self, hand: Hand, mask: &BitMask, times: &mut StageTimes) -> HandAnalysis {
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
        let finger_width_px = primary_cluster.map(|i| finger_width_px(mask, clusters[i].rho, clusters[i].psi3, FINGER_WIDTH_BEHIND_TIP_PX));
        let narrow = finger_width_px.is_some_and(|w| w <= self.params.hand.max_finger_width_px);
        let extreme = primary_cluster.is_some_and(|i| is_extremity(&hand.contour, hand.centroid, clusters[i].rho, ip.extremity_slack_px));
        let pointing = narrow && extreme && is_pointing(&clusters, &defects, &hand.contour, hand.centroid, ip.max_defects_near_tip);
        times.intention_ms = ms_since(t);
        let t = Instant::now();
        let features = primary_cluster.and_then(|i| hand_features(&hand.contour, hand.centroid, clusters[i].rho));
        times.features_ms = ms_since(t);
        let alpha_smoothed_deg = features.map(|f| f.alpha_deg);
        HandAnalysis {
            hand,
            hull,
            defects,
            triangles,
            clusters,
            primary_cluster,
            pointing,
            finger_width_px,
            features,
            alpha_smoothed_deg,
            landmarks: None,
            finger_bends_deg: None,
        }
    }
}

/// Carries state from frame to frame of a recording: the last hand box for
/// the search window, and recent α values for smoothing.
#[derive(Clone, Debug, Default)]
pub struct Tracker {
    last_hand_boxes: Vec<[u32; 4]>,
    skin: Option<Arc<AdaptedSkin>>,
    /// Cube-shaped skin regions and for how many frames each stayed put.
    squares: Vec<([u32; 4], usize)>,
    recent_alpha_deg: VecDeque<f64>,
    landmarks: Vec<HandLandmarks>,
    frame_index: usize,
    objects: ObjectsMemory,
    /// The objects stage runs on every whole frame (for comparisons).
    no_objects_memory: bool,
}

impl Tracker {
    pub fn new() -> Self {
        Self::default()
    }

    /// A tracker whose objects stage runs on every whole frame instead of
    /// remaking only what changed (the results are the same).
    pub fn without_objects_memory() -> Self {
        Self { no_objects_memory: true, ..Self::default() }
    }

    /// What the objects stage's re-check did on the last frame.
    pub fn last_recheck(&self) -> Option<crate::vision::hsv_recheck::Recheck> {
        self.objects.last_recheck
    }

    /// Analyses the next frame of a recording.
    pub fn step(&mut self, analyzer: &Analyzer, img: &RgbImage) -> FrameAnalysis {
        let static_squares: Vec<[u32; 4]> = self.squares.iter().filter(|(_, n)| *n >= STATIC_SQUARE_FRAMES).map(|(b, _)| *b).collect();
        let ctx = FrameContext {
            last_hand_boxes: &self.last_hand_boxes,
            static_squares: &static_squares,
            previous_skin: self.skin.as_deref(),
            previous_landmarks: &self.landmarks,
            frame_index: self.frame_index,
            same_frame: None,
        };
        let objects = (!self.no_objects_memory).then_some(&mut self.objects);
        let mut fa = analyzer.analyze_vision_remembering(img, &ctx, objects);
        self.landmarks = fa.landmarks.clone();
        self.frame_index += 1;
        self.skin = fa.adapted_skin.clone();
        self.last_hand_boxes = fa.hands.iter().map(|h| h.hand.bbox).collect();
        let seen =
            |b: &[u32; 4]| self.squares.iter().filter(|(s, _)| box_iou(s, b) >= STATIC_SQUARE_IOU).map(|(_, n)| *n).max().unwrap_or(0);
        let mut squares: Vec<([u32; 4], usize)> = fa.skin_squares.iter().map(|b| (*b, seen(b) + 1)).collect();
        // A tracked frame classifies skin near the hands only: squares
        // elsewhere were not looked at, and keep their count.
        if fa.search_window.is_some() {
            let unseen = self.squares.iter().filter(|(s, _)| !fa.skin_squares.iter().any(|b| box_iou(s, b) >= STATIC_SQUARE_IOU));
            squares.extend(unseen.copied().collect::<Vec<_>>());
        }
        self.squares = squares;
        let window = analyzer.params().features.alpha_window_frames;
        match fa.hand.as_mut() {
            Some(h) => {
                if let Some(f) = h.features {
                    self.recent_alpha_deg.push_back(f.alpha_deg);
                    while self.recent_alpha_deg.len() > window {
                        self.recent_alpha_deg.pop_front();
                    }
                    let n = self.recent_alpha_deg.len() as f64;
                    let smoothed = self.recent_alpha_deg.iter().sum::<f64>() / n;
                    h.alpha_smoothed_deg = Some(smoothed);
                    let bbox = h.hand.bbox;
                    fa.hands.iter_mut().filter(|o| o.hand.bbox == bbox).for_each(|o| o.alpha_smoothed_deg = Some(smoothed));
                }
            }
            None => self.recent_alpha_deg.clear(),
        }
        analyzer.attach_gwr(&mut fa);
        fa
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn changed_colours_rebuild_the_hsv_pass() {
        let mut analyzer = Analyzer::new(Params::default(), crate::vision::skin::builtin_model());
        let mut p = Params::default();
        p.objects.colors[0].ranges[0].h = [100, 110];
        assert!(!analyzer.color_pass().fits(&p.objects.colors));
        analyzer.set_params(p.clone());
        assert!(analyzer.color_pass().fits(&p.objects.colors));
        let img = RgbImage::from_fn(90, 7, |x, y| image::Rgb([(x * 3) as u8, (y * 40) as u8, 255 - x as u8]));
        assert_eq!(analyzer.color_pass().masks(&img), crate::vision::hsv_pass::color_masks(&img, &p.objects.colors));
    }
}
