//! Mask layers and the frame as images ready to upload as textures, built
//! off the UI thread. Opacity is applied at draw time as a tint.

use std::sync::Arc;

use egui::{Color32, ColorImage};
use image::RgbImage;

use crate::overlays::color32;
use deixis::overlay::masks::{for_each_set, mask_layers, MaskLayer};
use deixis::pipeline::FrameAnalysis;
use deixis::vision::mask::BitMask;

/// Everything of one frame that becomes a texture.
#[derive(Clone)]
pub struct FrameImages {
    /// `None` when the frame is the one presented just before (only the
    /// parameters changed): its texture stays.
    pub frame: Option<ColorImage>,
    pub skin_raw: MaskPatch,
    pub skin_clean: MaskPatch,
    /// All object colours in one patch, each in its cube's colour; `None`
    /// when they are those presented just before (only the skin's or the
    /// hand's parameters changed): their texture stays.
    pub objects: Option<MaskPatch>,
}

/// The object masks a patch shows: an analysis's, in its colours' names.
#[derive(Clone)]
pub struct ObjectsShown {
    pub analysis: Arc<FrameAnalysis>,
    pub color_names: Vec<String>,
}

impl ObjectsShown {
    /// Whether both make the same patch (the same masks in the same colours).
    pub fn shows_the_same(&self, other: &ObjectsShown) -> bool {
        self.color_names == other.color_names
            && (Arc::ptr_eq(&self.analysis, &other.analysis) || self.analysis.object_masks == other.analysis.object_masks)
    }

    /// Whether both are the same analysis in the same names (no masks
    /// compared: a presented patch keeps the analysis that first showed it).
    pub fn is(&self, other: &ObjectsShown) -> bool {
        Arc::ptr_eq(&self.analysis, &other.analysis) && self.color_names == other.color_names
    }

    /// The patch of these masks.
    pub fn patch(&self) -> MaskPatch {
        let [.., objects] = mask_layers(&self.analysis, &self.color_names);
        layer_patch(&self.analysis, &objects)
    }
}

/// A mask layer painted over the box its set pixels span; everything
/// outside is transparent. Masks cover a small part of the frame, so this
/// is what is made, uploaded and sent to the GPU per frame instead of a
/// full-frame image (three of 2.7 MB at 700×950).
#[derive(Clone)]
pub struct MaskPatch {
    /// The frame's size in pixels.
    pub frame_size: [usize; 2],
    /// `[x1, y1, x2, y2)` in image pixels; `None` when nothing is set.
    pub box_px: Option<[usize; 4]>,
    /// The box's pixels (empty without a box).
    pub image: ColorImage,
}

impl MaskPatch {
    /// `masks` painted in their colours, the later over the earlier.
    pub fn of(frame_size: [usize; 2], masks: &[(&BitMask, Color32)]) -> Self {
        let box_px = masks.iter().filter_map(|(m, _)| m.bounding_box()).map(|b| b.map(|v| v as usize)).reduce(union);
        let Some(b) = box_px else {
            return Self { frame_size, box_px: None, image: ColorImage::filled([0, 0], Color32::TRANSPARENT) };
        };
        let w = b[2] - b[0];
        let mut image = ColorImage::filled([w, b[3] - b[1]], Color32::TRANSPARENT);
        for (mask, color) in masks {
            for_each_set(mask, |x, y| image.pixels[(y as usize - b[1]) * w + x as usize - b[0]] = *color);
        }
        Self { frame_size, box_px, image }
    }

    /// The whole frame as one image (tests, and a texture made anew).
    pub fn to_full_image(&self) -> ColorImage {
        let [fw, fh] = self.frame_size;
        let mut out = ColorImage::filled([fw, fh], Color32::TRANSPARENT);
        if let Some(b) = self.box_px {
            let w = b[2] - b[0];
            for (row, src) in self.image.pixels.chunks_exact(w).enumerate() {
                let start = (b[1] + row) * fw + b[0];
                out.pixels[start..start + w].copy_from_slice(src);
            }
        }
        out
    }
}

/// The smallest box holding both.
fn union(a: [usize; 4], b: [usize; 4]) -> [usize; 4] {
    [a[0].min(b[0]), a[1].min(b[1]), a[2].max(b[2]), a[3].max(b[3])]
}

pub fn frame_image(img: &RgbImage) -> ColorImage {
    ColorImage::from_rgb([img.width() as usize, img.height() as usize], img.as_raw())
}

/// The frame and the core's mask layers ([`mask_layers`]) as images, the
/// frame left out when `same_frame` and the objects when `same_objects`.
pub fn frame_images(img: &RgbImage, fa: &FrameAnalysis, color_names: &[String], same_frame: bool, same_objects: bool) -> FrameImages {
    let [raw, clean, objects] = mask_layers(fa, color_names);
    FrameImages {
        frame: (!same_frame).then(|| frame_image(img)),
        skin_raw: layer_patch(fa, &raw),
        skin_clean: layer_patch(fa, &clean),
        objects: (!same_objects).then(|| layer_patch(fa, &objects)),
    }
}

/// One mask layer of `fa` as a patch.
fn layer_patch(fa: &FrameAnalysis, layer: &MaskLayer) -> MaskPatch {
    let masks: Vec<(&BitMask, Color32)> = layer.masks.iter().map(|(m, c)| (*m, color32(*c))).collect();
    MaskPatch::of([fa.width as usize, fa.height as usize], &masks)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mask_pixels_take_the_colour_and_the_rest_stays_transparent() {
        let mut m = BitMask::new(70, 3);
        m.set(0, 0, true);
        m.set(65, 1, true);
        m.set(69, 2, true);
        let skin = color32(deixis::overlay::masks::SKIN_RAW);
        let patch = MaskPatch::of([70, 3], &[(&m, skin)]);
        assert_eq!(patch.box_px, Some([0, 0, 70, 3]));
        let img = patch.to_full_image();
        let on: Vec<usize> = img.pixels.iter().enumerate().filter(|(_, c)| **c == skin).map(|(i, _)| i).collect();
        assert_eq!(on, vec![0, 70 + 65, 140 + 69]);
        assert_eq!(img.pixels.iter().filter(|c| **c == Color32::TRANSPARENT).count(), 70 * 3 - 3);
    }
}
