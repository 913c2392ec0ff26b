//! MediaPipe's palm detector and hand-landmark model, run with tract on one
//! thread. The `.tflite` files are the wheel's own (fp16 weights); the
//! patched `tract-tflite` in `patches/` reads them.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use image::RgbImage;
use tract_tflite::prelude::*;

use super::anchors::{palm_anchors, Anchor, PALM_ANCHORS, PALM_INPUT_PX};
use super::palm::{decode_palms, weighted_nms, Palm, PALM_VALUES};
use super::rect::{letterbox_rect, sample_rect, Border, RotatedRect};
use super::skeleton::Landmark;
use super::ModelError;

/// Side of the landmark model's square input tensor.
pub const HAND_INPUT_PX: usize = 224;

const BUNDLED_PALM: &[u8] = include_bytes!("../../../../../assets/models/mediapipe/palm_detection_lite.tflite");
const BUNDLED_HAND: &[u8] = include_bytes!("../../../../../assets/models/mediapipe/hand_landmark_lite.tflite");
const BUNDLED_PALM_NAME: &str = "assets/models/mediapipe/palm_detection_lite.tflite (built in)";
const BUNDLED_HAND_NAME: &str = "assets/models/mediapipe/hand_landmark_lite.tflite (built in)";

type Plan = Arc<TypedRunnableModel>;

/// What the landmark model says about one rectangle of the frame.
#[derive(Clone, Debug, PartialEq)]
pub struct RawHand {
    pub landmarks: [Landmark; 21],
    /// Hand presence in [0, 1].
    pub presence: f64,
    /// The model's handedness output: the score of "left" in MediaPipe's
    /// mirrored (selfie) convention.
    pub left_score: f64,
}

/// A plan with a kept run state: its buffers are reused from frame to
/// frame; a second thread at the same time gets a fresh state.
struct Runner {
    plan: Plan,
    state: std::sync::Mutex<Option<TypedSimpleState>>,
}

impl Runner {
    fn new(plan: Plan) -> Self {
        Self { plan, state: std::sync::Mutex::new(None) }
    }

    fn run(&self, inputs: TVec<TValue>) -> TractResult<TVec<TValue>> {
        match self.state.try_lock() {
            Ok(mut kept) => {
                if kept.is_none() {
                    *kept = Some(self.plan.spawn()?);
                }
                match kept.as_mut() {
                    Some(state) => state.run(inputs),
                    None => self.plan.run(inputs),
                }
            }
            Err(_) => self.plan.run(inputs),
        }
    }
}

/// The two models, optimised once.
pub struct HandModels {
    palm: Runner,
    hand: Runner,
    /// Which output of the hand model is which: landmarks, presence, handedness.
    hand_outputs: [usize; 3],
    anchors: Vec<Anchor>,
    pub palm_source: String,
    pub hand_source: String,
}

impl std::fmt::Debug for HandModels {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HandModels").field("palm", &self.palm_source).field("hand", &self.hand_source).finish()
    }
}

fn shape_of(model: &TypedModel, outlet: OutletId) -> Option<Vec<usize>> {
    let fact = model.outlet_fact(outlet).ok()?;
    fact.shape.as_concrete().map(|s| s.to_vec())
}

fn load_plan(bytes: &[u8], name: &str, input: usize) -> Result<(Plan, Vec<Vec<usize>>), ModelError> {
    let err = |reason: String| ModelError { file: name.to_string(), reason };
    let model = tract_tflite::tflite()
        .model_for_read(&mut &bytes[..])
        .map_err(|e| err(format!("not a TFLite model this build can read: {e:#}")))?;
    let inputs = model.input_outlets().map_err(|e| err(e.to_string()))?.to_vec();
    let want = vec![1, input, input, 3];
    let got = inputs.first().and_then(|&o| shape_of(&model, o));
    if inputs.len() != 1 || got.as_ref() != Some(&want) {
        return Err(err(format!("expected one input of shape {want:?}, found {got:?}")));
    }
    let outputs: Vec<Vec<usize>> =
        model.output_outlets().map_err(|e| err(e.to_string()))?.iter().map(|&o| shape_of(&model, o).unwrap_or_default()).collect();
    let plan = model.into_optimized().and_then(|m| m.into_runnable()).map_err(|e| err(format!("cannot prepare the model: {e:#}")))?;
    Ok((plan, outputs))
}

fn elements(shape: &[usize]) -> usize {
    shape.iter().product()
}

impl HandModels {
    /// The lite models built into the binary.
    pub fn bundled() -> Result<Self, ModelError> {
        Self::for_paths(None, None)
    }

    /// Where the palm and the hand model came from.
    pub fn sources(&self) -> (&str, &str) {
        (&self.palm_source, &self.hand_source)
    }

    /// The built-in models, loaded once per process and shared.
    pub fn bundled_shared() -> Result<Arc<Self>, ModelError> {
        static SHARED: std::sync::OnceLock<Result<Arc<HandModels>, ModelError>> = std::sync::OnceLock::new();
        SHARED.get_or_init(|| Self::bundled().map(Arc::new)).clone()
    }

    /// Models from files (e.g. the `full` variants from the same wheel).
    pub fn load(palm: &Path, hand: &Path) -> Result<Self, ModelError> {
        Self::for_paths(Some(&palm.to_path_buf()), Some(&hand.to_path_buf()))
    }

    /// The files the parameters name, the built-in model where they name none.
    pub fn for_paths(palm: Option<&PathBuf>, hand: Option<&PathBuf>) -> Result<Self, ModelError> {
        use std::borrow::Cow;
        let read = |p: Option<&PathBuf>, bundled: &'static [u8], name: &str| match p {
            None => Ok((Cow::Borrowed(bundled), name.to_string())),
            Some(p) => std::fs::read(p)
                .map(|b| (Cow::Owned(b), p.display().to_string()))
                .map_err(|e| ModelError { file: p.display().to_string(), reason: format!("cannot read: {e}") }),
        };
        let (pb, pn) = read(palm, BUNDLED_PALM, BUNDLED_PALM_NAME)?;
        let (hb, hn) = read(hand, BUNDLED_HAND, BUNDLED_HAND_NAME)?;
        Self::from_bytes(&pb, &pn, &hb, &hn)
    }

    fn from_bytes(palm: &[u8], palm_name: &str, hand: &[u8], hand_name: &str) -> Result<Self, ModelError> {
        let (palm_plan, palm_out) = load_plan(palm, palm_name, PALM_INPUT_PX)?;
        let want = [vec![1, PALM_ANCHORS, PALM_VALUES], vec![1, PALM_ANCHORS, 1]];
        if palm_out != want {
            let reason = format!("expected a palm detector with outputs {want:?}, found {palm_out:?}");
            return Err(ModelError { file: palm_name.to_string(), reason });
        }
        let (hand_plan, hand_out) = load_plan(hand, hand_name, HAND_INPUT_PX)?;
        // Landmarks (63 values: the first of two such outputs, the other
        // being world coordinates), then presence and handedness (one each).
        let lm = hand_out.iter().position(|s| elements(s) == 63);
        let ones: Vec<usize> = (0..hand_out.len()).filter(|&i| elements(&hand_out[i]) == 1).collect();
        let (Some(lm), [presence, handedness]) = (lm, ones.as_slice()) else {
            let reason = format!("expected a hand-landmark model with outputs of 63, 1, 1 (and 63) values, found {hand_out:?}");
            return Err(ModelError { file: hand_name.to_string(), reason });
        };
        Ok(Self {
            palm: Runner::new(palm_plan),
            hand: Runner::new(hand_plan),
            hand_outputs: [lm, *presence, *handedness],
            anchors: palm_anchors(),
            palm_source: palm_name.to_string(),
            hand_source: hand_name.to_string(),
        })
    }

    fn run(plan: &Runner, input: Vec<f32>, side: usize, name: &str) -> Result<TVec<TValue>, ModelError> {
        let err = |e: TractError| ModelError { file: name.to_string(), reason: format!("inference failed: {e:#}") };
        // The crop becomes the input tensor without a copy.
        let t: Tensor = tract_ndarray::Array4::from_shape_vec((1, side, side, 3), input).map_err(|e| err(e.into()))?.into();
        plan.run(tvec!(t.into_tvalue())).map_err(err)
    }

    fn floats(v: &TValue, name: &str) -> Result<Vec<f32>, ModelError> {
        let view = v.to_plain_array_view::<f32>();
        view.map(|a| a.iter().copied().collect())
            .map_err(|e| ModelError { file: name.to_string(), reason: format!("output is not float32: {e:#}") })
    }

    /// Palms in the frame scoring at least `min_score`, at most `max`, best first.
    pub fn detect_palms(&self, img: &RgbImage, min_score: f64, max: usize) -> Result<Vec<Palm>, ModelError> {
        let rect = letterbox_rect(img.width(), img.height());
        let input = sample_rect(img, &rect, PALM_INPUT_PX, Border::Zero);
        let out = Self::run(&self.palm, input, PALM_INPUT_PX, &self.palm_source)?;
        let boxes = Self::floats(&out[0], &self.palm_source)?;
        let scores = Self::floats(&out[1], &self.palm_source)?;
        let palms = decode_palms(&boxes, &scores, &self.anchors, min_score, |u, v| rect.frame_from_unit(u, v));
        Ok(weighted_nms(palms, max))
    }

    /// The landmark model on one rectangle of the frame.
    pub fn hand_in(&self, img: &RgbImage, rect: &RotatedRect) -> Result<RawHand, ModelError> {
        let input = sample_rect(img, rect, HAND_INPUT_PX, Border::Replicate);
        let out = Self::run(&self.hand, input, HAND_INPUT_PX, &self.hand_source)?;
        let [lm, presence, handedness] = self.hand_outputs.map(|i| Self::floats(&out[i], &self.hand_source));
        let (lm, presence, handedness) = (lm?, presence?, handedness?);
        let side = HAND_INPUT_PX as f64;
        let landmarks = std::array::from_fn(|k| {
            let (u, v, z) = (lm[3 * k] as f64 / side, lm[3 * k + 1] as f64 / side, lm[3 * k + 2] as f64 / side);
            let p = rect.frame_from_unit(u, v);
            Landmark { x_px: p.x, y_px: p.y, z_px: z * rect.width_px }
        });
        Ok(RawHand { landmarks, presence: presence[0] as f64, left_score: handedness[0] as f64 })
    }
}
