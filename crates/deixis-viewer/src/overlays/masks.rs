//! Mask layers and the frame as images ready to upload as textures, built
//! off the UI thread. Opacity is applied at draw time as a tint.

use egui::{Color32, ColorImage};
use image::RgbImage;

use crate::overlays::color32;
use deixis::overlay::masks::{for_each_set, mask_layers};
use deixis::pipeline::FrameAnalysis;
use deixis::vision::mask::BitMask;

/// Everything of one frame that becomes a texture.
#[derive(Clone)]
pub struct FrameImages {
    /// `None` when the frame is the one presented just before (only the
    /// parameters changed): its texture stays.
    pub frame: Option<ColorImage>,
    pub skin_raw: ColorImage,
    pub skin_clean: ColorImage,
    /// All object colours in one image, each in its cube's colour.
    pub objects: ColorImage,
}

pub fn frame_image(img: &RgbImage) -> ColorImage {
    ColorImage::from_rgb([img.width() as usize, img.height() as usize], img.as_raw())
}

/// `mask` painted in `color` (opaque where set, transparent elsewhere).
pub fn mask_image(mask: &BitMask, color: Color32) -> ColorImage {
    let mut out = ColorImage::filled([mask.width() as usize, mask.height() as usize], Color32::TRANSPARENT);
    paint_mask(&mut out, mask, color);
    out
}

fn paint_mask(out: &mut ColorImage, mask: &BitMask, color: Color32) {
    let w = mask.width() as usize;
    for_each_set(mask, |x, y| out.pixels[y as usize * w + x as usize] = color);
}

/// The frame and the core's mask layers ([`mask_layers`]) as images.
pub fn frame_images(img: &RgbImage, fa: &FrameAnalysis, color_names: &[String], same_frame: bool) -> FrameImages {
    let [raw, clean, objects] = mask_layers(fa, color_names).map(|layer| {
        let mut out = ColorImage::filled([fa.width as usize, fa.height as usize], Color32::TRANSPARENT);
        for (mask, color) in layer.masks {
            paint_mask(&mut out, mask, color32(color));
        }
        out
    });
    FrameImages { frame: (!same_frame).then(|| frame_image(img)), skin_raw: raw, skin_clean: clean, objects }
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
        let img = mask_image(&m, skin);
        let on: Vec<usize> = img.pixels.iter().enumerate().filter(|(_, c)| **c == skin).map(|(i, _)| i).collect();
        assert_eq!(on, vec![0, 70 + 65, 140 + 69]);
        assert_eq!(img.pixels.iter().filter(|c| **c == Color32::TRANSPARENT).count(), 70 * 3 - 3);
    }
}
