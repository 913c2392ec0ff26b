//! What the frame view draws over the frame beyond the core's primitives
//! (`deixis::overlay`): mask and frame images and their textures, and the
//! conversion of the core's colours and positions to egui's.

pub mod masks;
pub mod textures;

use deixis::overlay::{ImagePos, Rgba};

/// A core colour as egui's (both premultiplied sRGB).
pub fn color32(c: Rgba) -> egui::Color32 {
    let [r, g, b, a] = c.0;
    egui::Color32::from_rgba_premultiplied(r, g, b, a)
}

/// The colour a cube of `name` is drawn in, for egui.
pub fn color_for(name: &str) -> egui::Color32 {
    color32(deixis::overlay::color_for(name))
}

pub fn pos2(p: ImagePos) -> egui::Pos2 {
    egui::pos2(p.x, p.y)
}

pub fn image_pos(p: egui::Pos2) -> ImagePos {
    ImagePos::new(p.x, p.y)
}
