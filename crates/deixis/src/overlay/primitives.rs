//! Draw primitives in image coordinates, tagged by layer and in drawing
//! order: what the viewer paints and `deixis render` rasterises.

use super::layers::Layer;

/// A position in image pixels (x right, y down; pixel centres at +0.5).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImagePos {
    pub x: f32,
    pub y: f32,
}

impl ImagePos {
    pub const fn new(x: f32, y: f32) -> Self {
        ImagePos { x, y }
    }

    pub fn offset(self, dx: f32, dy: f32) -> Self {
        ImagePos::new(self.x + dx, self.y + dy)
    }

    pub fn distance(self, o: ImagePos) -> f32 {
        (self.x - o.x).hypot(self.y - o.y)
    }
}

impl From<crate::geometry::Point> for ImagePos {
    fn from(p: crate::geometry::Point) -> Self {
        ImagePos::new(p.x as f32, p.y as f32)
    }
}

/// An sRGB colour with premultiplied alpha (as egui's `Color32`, so the
/// viewer hands it over unchanged).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Rgba(pub [u8; 4]);

impl Rgba {
    pub const TRANSPARENT: Rgba = Rgba([0, 0, 0, 0]);
    pub const WHITE: Rgba = Rgba([255, 255, 255, 255]);

    pub const fn rgb(r: u8, g: u8, b: u8) -> Self {
        Rgba([r, g, b, 255])
    }

    pub const fn gray(l: u8) -> Self {
        Rgba([l, l, l, 255])
    }

    /// White at alpha `a` (premultiplied: every channel `a`).
    pub const fn white_alpha(a: u8) -> Self {
        Rgba([a, a, a, a])
    }

    /// Black at alpha `a`.
    pub const fn black_alpha(a: u8) -> Self {
        Rgba([0, 0, 0, a])
    }

    /// Every channel times `factor` (0–1): fades a premultiplied colour,
    /// rounding as egui's `Color32::gamma_multiply`.
    pub fn gamma_multiply(self, factor: f32) -> Self {
        Rgba(self.0.map(|c| (c as f32 * factor + 0.5) as u8))
    }

    pub fn r(self) -> u8 {
        self.0[0]
    }
    pub fn g(self) -> u8 {
        self.0[1]
    }
    pub fn b(self) -> u8 {
        self.0[2]
    }
    pub fn a(self) -> u8 {
        self.0[3]
    }
}

/// Line widths and radii are in output points (screen points in the viewer,
/// pixels at scale 1 in a render), so lines stay readable at any zoom.
#[derive(Clone, Debug, PartialEq)]
pub enum Primitive {
    Polyline {
        points_in_image: Vec<ImagePos>,
        closed: bool,
        width_pt: f32,
        color: Rgba,
    },
    Rect {
        min_in_image: ImagePos,
        max_in_image: ImagePos,
        width_pt: f32,
        color: Rgba,
        fill: Rgba,
    },
    Dot {
        centre_in_image: ImagePos,
        radius_pt: f32,
        color: Rgba,
    },
    /// Drawn after every shape of every layer, placed so labels do not
    /// overlap (see [`super::labels`]).
    Label {
        at_in_image: ImagePos,
        text: String,
        color: Rgba,
    },
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overlay {
    /// In drawing order: layer by layer as [`Layer::ALL`].
    pub items: Vec<(Layer, Primitive)>,
}

impl Overlay {
    pub fn push(&mut self, layer: Layer, p: Primitive) {
        self.items.push((layer, p));
    }

    /// The items of several overlays in drawing order (stable: each layer
    /// keeps the order its items were made in).
    pub fn merged<'a>(overlays: &[&'a Overlay]) -> Vec<&'a (Layer, Primitive)> {
        let mut items: Vec<&(Layer, Primitive)> = overlays.iter().flat_map(|o| o.items.iter()).collect();
        items.sort_by_key(|(l, _)| *l);
        items
    }
}

/// The colour a cube of `name` is drawn in.
pub fn color_for(name: &str) -> Rgba {
    match name {
        "red" => Rgba::rgb(235, 50, 50),
        "yellow" => Rgba::rgb(245, 215, 40),
        "green" => Rgba::rgb(50, 200, 80),
        "blue" => Rgba::rgb(60, 110, 240),
        _ => {
            // Other colours: a stable pick from the name.
            let h = name.bytes().fold(0u32, |h, b| h.wrapping_mul(31).wrapping_add(b as u32));
            let palette = [Rgba::rgb(200, 90, 220), Rgba::rgb(240, 140, 40), Rgba::rgb(40, 200, 220)];
            palette[h as usize % palette.len()]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fading_rounds_every_premultiplied_channel() {
        assert_eq!(Rgba::rgb(255, 140, 0).gamma_multiply(0.6), Rgba([153, 84, 0, 153]));
        assert_eq!(Rgba::gray(170).gamma_multiply(0.7), Rgba([119, 119, 119, 179]));
        assert_eq!(Rgba::WHITE.gamma_multiply(0.0), Rgba::TRANSPARENT);
    }
}
