//! The mask layers: which masks of a frame's analysis each layer shows, in
//! which colour. The viewer turns them into textures, the rasteriser
//! composites them; opacity is applied when drawing.

use super::layers::Layer;
use super::primitives::{color_for, Rgba};
use crate::pipeline::FrameAnalysis;
use crate::vision::mask::BitMask;

pub const SKIN_RAW: Rgba = Rgba::rgb(255, 0, 200);
pub const SKIN_CLEAN: Rgba = Rgba::rgb(0, 255, 255);

/// The masks one layer shows, each in its colour.
pub struct MaskLayer<'a> {
    pub layer: Layer,
    pub masks: Vec<(&'a BitMask, Rgba)>,
}

/// The skin and object mask layers of `fa`; `color_names` are the object
/// colours in the order of `fa.object_masks`.
pub fn mask_layers<'a>(fa: &'a FrameAnalysis, color_names: &[String]) -> [MaskLayer<'a>; 3] {
    [
        MaskLayer { layer: Layer::SkinRaw, masks: vec![(&fa.skin_raw, SKIN_RAW)] },
        MaskLayer { layer: Layer::SkinClean, masks: vec![(&fa.skin_clean, SKIN_CLEAN)] },
        MaskLayer { layer: Layer::ObjectMasks, masks: fa.object_masks.iter().zip(color_names).map(|(m, n)| (m, color_for(n))).collect() },
    ]
}

/// Calls `f(x, y)` for every set pixel of `mask`, row by row; empty 64-pixel
/// words are skipped (masks are mostly empty).
pub fn for_each_set(mask: &BitMask, mut f: impl FnMut(u32, u32)) {
    let w = mask.width();
    for y in 0..mask.height() {
        for (wi, &word) in mask.row(y).iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let x = wi as u32 * 64 + bits.trailing_zeros();
                if x < w {
                    f(x, y);
                }
                bits &= bits - 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_pixels_are_visited_in_row_order() {
        let mut m = BitMask::new(70, 3);
        m.set(0, 0, true);
        m.set(65, 1, true);
        m.set(69, 2, true);
        let mut seen = Vec::new();
        for_each_set(&m, |x, y| seen.push((x, y)));
        assert_eq!(seen, vec![(0, 0), (65, 1), (69, 2)]);
    }
}
