//! Training and scoring skin models on images with hand-drawn masks.

use std::path::{Path, PathBuf};

use image::{GrayImage, RgbImage};
use serde::Serialize;

use super::illuminant::{grey_edge_gains, median_luma};
use super::mask::BitMask;
use super::skin::{classify_skin, ChromaHistogram, ChromaNormalization, ChromaTransform, SkinModel, SkinTable};
use crate::imageio::{file_stem, list_images, load_max_channel, load_rgb, ImageIoError};
use crate::params::Params;
use crate::pipeline::Analyzer;
use crate::synth::light::{apply, LightCondition};

/// Masks are tri-state by their brightest channel: at least this is skin …
pub const MASK_SKIN_MIN: u8 = 192;
/// … at most this is not skin, and anything between is unlabelled (also
/// the JPEG ringing at a hand-drawn mask's edge): training and scoring skip it.
pub const MASK_NON_SKIN_MAX: u8 = 63;
/// The value of unlabelled pixels in the tri-state masks deixis writes.
pub const MASK_UNLABELLED: u8 = 128;

/// One training image with its mask (brightest channel per pixel).
#[derive(Clone, Debug)]
pub struct MaskedImage {
    pub name: String,
    pub image: RgbImage,
    pub mask: GrayImage,
}

impl MaskedImage {
    /// The labelled skin pixels.
    pub fn skin_mask(&self) -> BitMask {
        BitMask::from_gray(&self.mask, MASK_SKIN_MIN - 1)
    }

    /// The labelled pixels, skin or not.
    pub fn labelled_mask(&self) -> BitMask {
        let mut m = self.skin_mask();
        m.or_assign(&BitMask::from_gray(&self.mask, MASK_NON_SKIN_MAX).inverted());
        m
    }

    /// The same labels on the frame as it looks under `condition`.
    pub fn under(&self, condition: &LightCondition) -> MaskedImage {
        MaskedImage { name: self.name.clone(), image: apply(&self.image, condition), mask: self.mask.clone() }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SkinDataError {
    #[error(transparent)]
    Image(#[from] ImageIoError),
    #[error("{image}: no mask with the same name in {masks}")]
    NoMask { image: String, masks: String },
    #[error("{mask}: no image with the same name in {images} (are these the labels of another recording?)")]
    NoImage { mask: String, images: String },
    #[error("{mask}: mask is {mw}×{mh} but its image is {iw}×{ih} (a tri-state mask must have its frame's size)")]
    SizeMismatch { mask: String, mw: u32, mh: u32, iw: u32, ih: u32 },
}

/// Loads every image in `images` with the mask of the same file stem in `masks`.
pub fn load_masked_images(images: &Path, masks: &Path) -> Result<Vec<MaskedImage>, SkinDataError> {
    let mask_files = list_images(masks)?;
    list_images(images)?
        .into_iter()
        .map(|img_path| {
            let stem = file_stem(&img_path);
            let mask_path: &PathBuf = mask_files
                .iter()
                .find(|m| file_stem(m) == stem)
                .ok_or_else(|| SkinDataError::NoMask { image: img_path.display().to_string(), masks: masks.display().to_string() })?;
            load_pair(&img_path, mask_path, stem)
        })
        .collect()
}

/// The labelled chroma of `items` counted into skin and non-skin
/// histograms, each frame's chroma computed with `gains_of(frame)`.
pub fn count_labelled(
    items: &[&MaskedImage],
    gains_of: impl Fn(&RgbImage) -> super::skin::ChromaGains,
) -> (ChromaHistogram, ChromaHistogram) {
    let (mut skin, mut non_skin) = (ChromaHistogram::default(), ChromaHistogram::default());
    for item in items {
        let transform = ChromaTransform::new(gains_of(&item.image));
        for (p, m) in item.image.pixels().zip(item.mask.pixels()) {
            let m = m.0[0];
            if m >= MASK_SKIN_MIN {
                let (cb, cr) = transform.chroma(p.0[0], p.0[1], p.0[2]);
                skin.add(cb, cr);
            } else if m <= MASK_NON_SKIN_MAX {
                let (cb, cr) = transform.chroma(p.0[0], p.0[1], p.0[2]);
                non_skin.add(cb, cr);
            }
        }
    }
    (skin, non_skin)
}

/// The median over `items` of each frame's median luma after its grey-edge
/// gains: the exposure a grey-edge model brings frames to.
pub fn reference_luma(items: &[&MaskedImage]) -> f64 {
    let mut m: Vec<f64> = items.iter().map(|i| median_luma(&i.image, grey_edge_gains(&i.image))).collect();
    if m.is_empty() {
        return super::illuminant::DEFAULT_REFERENCE_LUMA;
    }
    m.sort_by(f64::total_cmp);
    m[m.len() / 2]
}

/// Counts skin and non-skin chroma of `items`, each normalised as `normalization` says.
pub fn train_skin_model(items: &[&MaskedImage], normalization: ChromaNormalization, smoothing_sigma_bins: f64) -> SkinModel {
    let probe = SkinModel::new(ChromaHistogram::default(), ChromaHistogram::default(), normalization, 0.0)
        .with_reference_luma(reference_luma(items));
    let (skin, non_skin) = count_labelled(items, |img| probe.gains_for(img));
    SkinModel::new(skin, non_skin, normalization, smoothing_sigma_bins).with_reference_luma(probe.reference_luma)
}

/// Loads every tri-state mask in `masks` with the image of the same stem in
/// `images` (images without a mask are skipped: they carry no labels).
pub fn load_labelled_images(images: &Path, masks: &Path) -> Result<Vec<MaskedImage>, SkinDataError> {
    let image_files = list_images(images)?;
    list_images(masks)?
        .into_iter()
        .map(|mask_path| {
            let stem = file_stem(&mask_path);
            let img_path = image_files
                .iter()
                .find(|p| file_stem(p) == stem)
                .ok_or_else(|| SkinDataError::NoImage { mask: mask_path.display().to_string(), images: images.display().to_string() })?;
            load_pair(img_path, &mask_path, stem)
        })
        .collect()
}

/// One image and its mask, which must have the image's size.
fn load_pair(img_path: &Path, mask_path: &Path, name: String) -> Result<MaskedImage, SkinDataError> {
    let image = load_rgb(img_path)?;
    let mask = load_max_channel(mask_path)?;
    if mask.dimensions() == image.dimensions() {
        return Ok(MaskedImage { name, image, mask });
    }
    Err(SkinDataError::SizeMismatch {
        mask: mask_path.display().to_string(),
        mw: mask.width(),
        mh: mask.height(),
        iw: image.width(),
        ih: image.height(),
    })
}

/// How much painted labels weigh when a model is adapted to them: each of
/// the painted skin and non-skin sets counts this many times as much as the
/// base model's whole set of the same kind, so a few strokes win over it
/// where they speak and leave it alone elsewhere.
pub const DEFAULT_TEACH_WEIGHT: f64 = 1.0;
/// Gaussian spread (bins) of painted counts before they are added.
pub const TAUGHT_SPREAD_BINS: f64 = 3.0;

/// `base` adapted to the labelled pixels of `items` (tri-state masks): their
/// counts, under the base model's own normalisation, are added to its
/// histograms scaled to `weight` times the base totals. With nothing
/// labelled the base model comes back unchanged.
pub fn adapt_skin_model(base: &SkinModel, items: &[&MaskedImage], weight: f64) -> SkinModel {
    let (skin, non_skin) = count_labelled(items, |img| base.gains_for(img));
    // A stroke samples a few hundred pixels of one patch: spread them over
    // the neighbouring chroma the rest of the hand shows.
    let (skin, non_skin) = (skin.smoothed(TAUGHT_SPREAD_BINS), non_skin.smoothed(TAUGHT_SPREAD_BINS));
    let add = |base_h: &ChromaHistogram, taught: &ChromaHistogram| {
        let mut h = base_h.clone();
        let t = taught.total();
        if t > 0.0 {
            let k = weight * base_h.total().max(t) / t;
            h.counts.iter_mut().zip(&taught.counts).for_each(|(a, b)| *a += k * b);
        }
        h
    };
    SkinModel::new(add(&base.skin, &skin), add(&base.non_skin, &non_skin), base.normalization, base.smoothing_sigma_bins)
        .with_reference_luma(base.reference_luma)
}

/// Labelled pixels `(skin, non-skin)` and how many of each `model` (with
/// Θ, no adaptation) classifies as labelled: the painted labels' agreement.
pub fn label_agreement(model: &SkinModel, theta: f64, item: &MaskedImage) -> LabelAgreement {
    let predicted = classify_skin(&item.image, &model.table(theta), model.gains_for(&item.image));
    let skin = item.skin_mask();
    let mut non_skin = item.labelled_mask();
    non_skin.and_not_assign(&skin);
    let (s, n) = (skin.count_ones(), non_skin.count_ones());
    let (s_ok, n_bad) = (predicted.and_count(&skin), predicted.and_count(&non_skin));
    LabelAgreement { skin_px: s, non_skin_px: n, agreeing_px: s_ok + (n - n_bad) }
}

/// See [`label_agreement`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LabelAgreement {
    pub skin_px: u64,
    pub non_skin_px: u64,
    pub agreeing_px: u64,
}

impl LabelAgreement {
    /// Share of labelled pixels classified as labelled (1 when none are).
    pub fn share(&self) -> f64 {
        let n = self.skin_px + self.non_skin_px;
        if n == 0 {
            1.0
        } else {
            self.agreeing_px as f64 / n as f64
        }
    }
}

/// Pixel scores of a predicted mask against the truth.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MaskScore {
    pub name: String,
    pub iou: f64,
    pub precision: f64,
    pub recall: f64,
}

/// IoU, precision and recall; empty sets score 1 where nothing was expected.
pub fn score_mask(name: &str, predicted: &BitMask, truth: &BitMask) -> MaskScore {
    let tp = predicted.and_count(truth) as f64;
    let (p, t) = (predicted.count_ones() as f64, truth.count_ones() as f64);
    score_counts(name, tp, p, t)
}

/// [`score_mask`] over the labelled pixels of `item` only.
pub fn score_labelled(item: &MaskedImage, predicted: &BitMask) -> MaskScore {
    let mut p = predicted.clone();
    p.and_assign(&item.labelled_mask());
    score_mask(&item.name, &p, &item.skin_mask())
}

fn score_counts(name: &str, tp: f64, p: f64, t: f64) -> MaskScore {
    let ratio = |num: f64, den: f64| if den == 0.0 { 1.0 } else { num / den };
    MaskScore { name: name.to_string(), iou: ratio(tp, p + t - tp), precision: ratio(tp, p), recall: ratio(tp, t) }
}

/// Scores the model alone (its gains and table, no adaptation) on each item.
pub fn evaluate_skin(model: &SkinModel, table: &SkinTable, items: &[&MaskedImage]) -> Vec<MaskScore> {
    items.iter().map(|item| score_labelled(item, &classify_skin(&item.image, table, model.gains_for(&item.image)))).collect()
}

/// Scores the skin stage as the pipeline runs it (normalisation, adaptation,
/// cubes separated: `FrameAnalysis::skin`) on each item.
pub fn evaluate_pipeline_skin(analyzer: &Analyzer, items: &[&MaskedImage]) -> Vec<MaskScore> {
    items.iter().map(|item| score_labelled(item, &analyzer.analyze_vision(&item.image, &[]).skin)).collect()
}

/// What a leave-one-out scores.
#[derive(Clone, Debug)]
pub enum Scoring {
    /// The model alone at Θ.
    Raw { theta: f64 },
    /// The pipeline's skin stage with these parameters.
    Pipeline(Box<Params>),
}

impl Scoring {
    fn score(&self, model: SkinModel, item: &MaskedImage) -> MaskScore {
        match self {
            Scoring::Raw { theta } => evaluate_skin(&model, &model.table(*theta), &[item]).remove(0),
            Scoring::Pipeline(p) => {
                let mut analyzer = Analyzer::new((**p).clone(), model);
                // A model that cannot load shows as `landmark_error` and the
                // skin's own hands; callers check loading first.
                let _ = analyzer.ensure_hand_models();
                evaluate_pipeline_skin(&analyzer, &[item]).remove(0)
            }
        }
    }
}

/// Leave-one-out: for each item, train on all others and score it, seen
/// under `condition` when one is given (training stays on the frames as recorded).
pub fn leave_one_out_under(
    items: &[MaskedImage],
    normalization: ChromaNormalization,
    sigma: f64,
    scoring: &Scoring,
    condition: Option<&LightCondition>,
) -> Vec<MaskScore> {
    use rayon::prelude::*;
    (0..items.len())
        .into_par_iter()
        .map(|i| {
            let rest: Vec<&MaskedImage> = items.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, m)| m).collect();
            let model = train_skin_model(&rest, normalization, sigma);
            match condition {
                Some(c) => scoring.score(model, &items[i].under(c)),
                None => scoring.score(model, &items[i]),
            }
        })
        .collect()
}

/// Leave-one-out of the model alone at Θ on the frames as recorded.
pub fn leave_one_out(items: &[MaskedImage], normalization: ChromaNormalization, sigma: f64, theta: f64) -> Vec<MaskScore> {
    leave_one_out_under(items, normalization, sigma, &Scoring::Raw { theta }, None)
}

/// Mean IoU of a score list; 0 for an empty one.
pub fn mean_iou(scores: &[MaskScore]) -> f64 {
    if scores.is_empty() {
        return 0.0;
    }
    scores.iter().map(|s| s.iou).sum::<f64>() / scores.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn score_of_half_overlap() {
        let mut a = BitMask::new(4, 1);
        let mut b = BitMask::new(4, 1);
        a.set(0, 0, true);
        a.set(1, 0, true);
        b.set(1, 0, true);
        b.set(2, 0, true);
        let s = score_mask("x", &a, &b);
        assert!((s.iou - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!((s.precision, s.recall), (0.5, 0.5));
        let empty = BitMask::new(4, 1);
        assert_eq!(score_mask("e", &empty, &empty).iou, 1.0);
    }

    #[test]
    fn trained_model_separates_two_colours() {
        let skin_rgb = image::Rgb([200, 140, 110]);
        let bg = image::Rgb([60, 90, 200]);
        let image = RgbImage::from_fn(20, 20, |x, _| if x < 8 { skin_rgb } else { bg });
        let mask = GrayImage::from_fn(20, 20, |x, _| image::Luma([if x < 8 { 255 } else { 0 }]));
        let item = MaskedImage { name: "t".into(), image, mask };
        let model = train_skin_model(&[&item], ChromaNormalization::None, 0.0);
        let scores = evaluate_skin(&model, &model.table(5.0), &[&item]);
        assert_eq!(scores[0].iou, 1.0);
    }
}
