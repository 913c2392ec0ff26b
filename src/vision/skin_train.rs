//! Training and scoring skin models on images with hand-drawn masks.

use std::path::{Path, PathBuf};

use image::{GrayImage, RgbImage};
use serde::Serialize;

use super::mask::BitMask;
use super::skin::{classify_skin, ChromaHistogram, ChromaNormalization, ChromaTransform, SkinModel, SkinTable};
use crate::imageio::{file_stem, list_images, load_max_channel, load_rgb, ImageIoError};

/// A mask pixel is skin where its brightest channel is over this value.
pub const MASK_SKIN_THRESHOLD: u8 = 127;
/// Mask values strictly between these are JPEG ringing at the mask's edge:
/// training skips them (scoring does not).
const MASK_UNSURE: (u8, u8) = (63, 192);

/// One training image with its mask (brightest channel per pixel).
#[derive(Clone, Debug)]
pub struct MaskedImage {
    pub name: String,
    pub image: RgbImage,
    pub mask: GrayImage,
}

impl MaskedImage {
    /// The ground-truth skin mask.
    pub fn skin_mask(&self) -> BitMask {
        BitMask::from_gray(&self.mask, MASK_SKIN_THRESHOLD)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SkinDataError {
    #[error(transparent)]
    Image(#[from] ImageIoError),
    #[error("{image}: no mask with the same name in {masks}")]
    NoMask { image: String, masks: String },
    #[error("{mask}: mask is {mw}×{mh} but its image is {iw}×{ih}")]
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
            let image = load_rgb(&img_path)?;
            let mask = load_max_channel(mask_path)?;
            if mask.dimensions() != image.dimensions() {
                return Err(SkinDataError::SizeMismatch {
                    mask: mask_path.display().to_string(),
                    mw: mask.width(),
                    mh: mask.height(),
                    iw: image.width(),
                    ih: image.height(),
                });
            }
            Ok(MaskedImage { name: stem, image, mask })
        })
        .collect()
}

/// Counts skin and non-skin chroma of `items`, each normalised as `normalization` says.
pub fn train_skin_model(items: &[&MaskedImage], normalization: ChromaNormalization, smoothing_sigma_bins: f64) -> SkinModel {
    let (mut skin, mut non_skin) = (ChromaHistogram::default(), ChromaHistogram::default());
    let probe = SkinModel::new(ChromaHistogram::default(), ChromaHistogram::default(), normalization, 0.0);
    for item in items {
        let transform = ChromaTransform::new(probe.gains_for(&item.image));
        for (p, m) in item.image.pixels().zip(item.mask.pixels()) {
            let m = m.0[0];
            if m > MASK_UNSURE.0 && m < MASK_UNSURE.1 {
                continue;
            }
            let (cb, cr) = transform.chroma(p.0[0], p.0[1], p.0[2]);
            if m > MASK_SKIN_THRESHOLD {
                skin.add(cb, cr);
            } else {
                non_skin.add(cb, cr);
            }
        }
    }
    SkinModel::new(skin, non_skin, normalization, smoothing_sigma_bins)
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
    let ratio = |num: f64, den: f64| if den == 0.0 { 1.0 } else { num / den };
    MaskScore { name: name.to_string(), iou: ratio(tp, p + t - tp), precision: ratio(tp, p), recall: ratio(tp, t) }
}

/// Scores the raw classification (before morphology) of each item.
pub fn evaluate_skin(model: &SkinModel, table: &SkinTable, items: &[&MaskedImage]) -> Vec<MaskScore> {
    items
        .iter()
        .map(|item| {
            let predicted = classify_skin(&item.image, table, model.gains_for(&item.image));
            score_mask(&item.name, &predicted, &item.skin_mask())
        })
        .collect()
}

/// Leave-one-out: for each item, train on all others and score it.
pub fn leave_one_out(items: &[MaskedImage], normalization: ChromaNormalization, sigma: f64, theta: f64) -> Vec<MaskScore> {
    (0..items.len())
        .map(|i| {
            let rest: Vec<&MaskedImage> = items.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, m)| m).collect();
            let model = train_skin_model(&rest, normalization, sigma);
            evaluate_skin(&model, &model.table(theta), &[&items[i]]).remove(0)
        })
        .collect()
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
