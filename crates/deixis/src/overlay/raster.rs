//! The core rasteriser: a frame with its mask layers, shapes and placed
//! labels drawn as the viewer draws them (tiny-skia for shapes, ab_glyph
//! with the bundled DejaVu Sans for text), at a scale of the image's size.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use image::RgbImage;
use tiny_skia::{FillRule, Paint, PathBuilder, Pixmap, PixmapPaint, Stroke, Transform};

use super::composite;
use super::labels::{place_labels, LabelBox, OutRect, Placed};
use super::layers::{Layer, LayerSettings};
use super::masks::MaskLayer;
use super::primitives::{ImagePos, Overlay, Primitive, Rgba};

static FONT_TTF: &[u8] = include_bytes!("../../../../assets/fonts/DejaVuSans.ttf");
/// Label text height in output points, as the viewer's.
pub const LABEL_SIZE_PT: f32 = 12.0;
/// The dark backing of a label reaches this far around its text.
const BACKING_PT: f32 = 2.0;

/// The bundled font (compiled in; its parsing is tested).
fn font() -> FontRef<'static> {
    match FontRef::try_from_slice(FONT_TTF) {
        Ok(f) => f,
        Err(e) => unreachable!("the bundled DejaVu Sans parses (raster tests): {e}"),
    }
}

/// What to draw: a frame, its mask layers and overlays, with the layers'
/// visibility and opacity.
pub struct Scene<'a> {
    pub frame: &'a RgbImage,
    pub masks: &'a [MaskLayer<'a>],
    pub overlays: &'a [&'a Overlay],
    pub layers: &'a LayerSettings,
}

/// `scene` drawn at `scale` × the frame's size (lines, dots and text scale
/// with it, so a render at scale 1 looks as the viewer at 100 %).
pub fn rasterise(scene: &Scene, scale: f32) -> RgbImage {
    let scale = if scale.is_finite() && scale > 0.0 { scale } else { 1.0 };
    let (w, h) = scene.frame.dimensions();
    let (ow, oh) = (((w as f32 * scale).round() as u32).max(1), ((h as f32 * scale).round() as u32).max(1));
    let mut out = if (ow, oh) == (w, h) { base_one_to_one(scene) } else { base_scaled(scene, ow, oh) };
    let at = |p: ImagePos| [p.x * ow as f32 / w as f32, p.y * oh as f32 / h as f32];
    let mut shapes = Vec::new();
    let mut labels = Vec::new();
    for (layer, p) in Overlay::merged(scene.overlays) {
        let a = scene.layers.effective_opacity(*layer);
        if a <= 0.0 {
            continue;
        }
        match p {
            Primitive::Label { at_in_image, text, color } => {
                labels.push((*layer, at(*at_in_image), text.as_str(), color.gamma_multiply(a)))
            }
            _ => shapes.push((p, a)),
        }
    }
    let placed = if scene.layers.labels { place(&labels, scale, [ow, oh]) } else { Vec::new() };
    draw_over(&mut out, &shapes, &placed, scale, &at);
    out
}

/// The frame and masks at scale 1, blended pixel by pixel into RGB:
/// tiny-skia's general pixmap pipeline (gather, filter) costs ten times as
/// much.
fn base_one_to_one(scene: &Scene) -> RgbImage {
    let mut out = composite::faded_frame(scene.frame, scene.layers.effective_opacity(Layer::Frame));
    for m in scene.masks {
        let a = scene.layers.effective_opacity(m.layer);
        if a > 0.0 {
            composite::blend_masks(&mut out, m, a);
        }
    }
    out
}

/// The frame and masks resampled to `ow`×`oh` by tiny-skia.
fn base_scaled(scene: &Scene, ow: u32, oh: u32) -> RgbImage {
    let Some(mut out) = Pixmap::new(ow, oh) else { return RgbImage::new(ow, oh) };
    let [r, g, b] = composite::BACKGROUND;
    out.fill(tiny_skia::Color::from_rgba8(r, g, b, 255));
    let (w, h) = scene.frame.dimensions();
    let to_out = Transform::from_scale(ow as f32 / w as f32, oh as f32 / h as f32);
    let frame_alpha = scene.layers.effective_opacity(Layer::Frame);
    if let Some(p) = (frame_alpha > 0.0).then(|| composite::frame_pixmap(scene.frame)).flatten() {
        let paint = PixmapPaint { opacity: frame_alpha, quality: tiny_skia::FilterQuality::Bilinear, ..Default::default() };
        out.draw_pixmap(0, 0, p.as_ref(), &paint, to_out, None);
    }
    for m in scene.masks {
        let a = scene.layers.effective_opacity(m.layer);
        if let Some(p) = (a > 0.0).then(|| composite::mask_pixmap(w, h, m)).flatten() {
            let paint = PixmapPaint { opacity: a, quality: tiny_skia::FilterQuality::Nearest, ..Default::default() };
            out.draw_pixmap(0, 0, p.as_ref(), &paint, to_out, None);
        }
    }
    composite::to_rgb(&out)
}

/// Shapes and placed labels drawn by tiny-skia on a transparent pixmap the
/// size of their bounds, then laid over `out`: the frame need not pass
/// through tiny-skia's RGBA at all.
fn draw_over(out: &mut RgbImage, shapes: &[(&Primitive, f32)], placed: &[PlacedLabel], scale: f32, at: &impl Fn(ImagePos) -> [f32; 2]) {
    let mut bounds = Bounds::EMPTY;
    for (p, _) in shapes {
        bounds.add_shape(p, scale, at);
    }
    for l in placed {
        bounds.add_label(l);
    }
    let Some((origin, size)) = bounds.pixels(out.dimensions()) else { return };
    let Some(mut layer) = Pixmap::new(size[0], size[1]) else { return };
    let shift = [origin[0] as f32, origin[1] as f32];
    let local = |p: ImagePos| {
        let [x, y] = at(p);
        [x - shift[0], y - shift[1]]
    };
    for (p, a) in shapes {
        draw_shape(&mut layer, p, *a, scale, &local);
    }
    draw_labels(&mut layer, placed, scale, shift);
    composite::over(out, &layer, origin);
}

/// The output-pixel bounds of what is drawn, with room for strokes' joins
/// and anti-aliasing.
struct Bounds {
    min: [f32; 2],
    max: [f32; 2],
}

impl Bounds {
    const EMPTY: Bounds = Bounds { min: [f32::INFINITY; 2], max: [f32::NEG_INFINITY; 2] };

    fn add(&mut self, p: [f32; 2], reach: f32) {
        self.min = [self.min[0].min(p[0] - reach), self.min[1].min(p[1] - reach)];
        self.max = [self.max[0].max(p[0] + reach), self.max[1].max(p[1] + reach)];
    }

    fn add_shape(&mut self, p: &Primitive, scale: f32, at: &impl Fn(ImagePos) -> [f32; 2]) {
        // A miter join reaches up to 4 half-widths (tiny-skia's limit) from
        // its corner; 2 px more for anti-aliasing.
        let stroke = |width_pt: f32| 2.0 * width_pt * scale + 2.0;
        match p {
            Primitive::Polyline { points_in_image, width_pt, .. } => {
                points_in_image.iter().for_each(|q| self.add(at(*q), stroke(*width_pt)));
            }
            Primitive::Rect { min_in_image, max_in_image, width_pt, .. } => {
                self.add(at(*min_in_image), stroke(*width_pt));
                self.add(at(*max_in_image), stroke(*width_pt));
            }
            Primitive::Dot { centre_in_image, radius_pt, .. } => self.add(at(*centre_in_image), radius_pt * scale + 2.0),
            Primitive::Label { .. } => {}
        }
    }

    fn add_label(&mut self, l: &PlacedLabel) {
        self.add(l.placed.rect.min, 2.0);
        self.add(l.placed.rect.max, 2.0);
        if let Some((from, to)) = l.placed.leader {
            self.add(from, l.pad + 2.0);
            self.add(to, 2.0);
        }
    }

    /// The top-left and size in whole pixels, clipped to `size`; none when
    /// nothing is inside.
    fn pixels(&self, size: (u32, u32)) -> Option<([u32; 2], [u32; 2])> {
        let lim = [size.0 as f32, size.1 as f32];
        let lo = [0, 1].map(|i| self.min[i].floor().clamp(0.0, lim[i]));
        let hi = [0, 1].map(|i| self.max[i].ceil().clamp(0.0, lim[i]));
        let ok = (0..2).all(|i| hi[i] > lo[i]);
        ok.then(|| ([lo[0] as u32, lo[1] as u32], [(hi[0] - lo[0]) as u32, (hi[1] - lo[1]) as u32]))
    }
}

/// A premultiplied colour as tiny-skia's paint (which takes straight alpha).
fn paint_of(c: Rgba) -> Option<Paint<'static>> {
    if c.a() == 0 {
        return None;
    }
    let straight = |v: u8| ((v as u32 * 255 + c.a() as u32 / 2) / c.a() as u32).min(255) as u8;
    let mut paint = Paint { anti_alias: true, ..Default::default() };
    paint.set_color_rgba8(straight(c.r()), straight(c.g()), straight(c.b()), c.a());
    Some(paint)
}

fn draw_shape(out: &mut Pixmap, p: &Primitive, a: f32, scale: f32, at: &impl Fn(ImagePos) -> [f32; 2]) {
    let id = Transform::identity();
    match p {
        Primitive::Polyline { points_in_image, closed, width_pt, color } => {
            let Some(first) = points_in_image.first() else { return };
            let mut pb = PathBuilder::new();
            let [x, y] = at(*first);
            pb.move_to(x, y);
            for q in &points_in_image[1..] {
                let [x, y] = at(*q);
                pb.line_to(x, y);
            }
            if *closed {
                pb.close();
            }
            if let Some(path) = pb.finish() {
                stroke(out, &path, width_pt * scale, color.gamma_multiply(a));
            }
        }
        Primitive::Rect { min_in_image, max_in_image, width_pt, color, fill } => {
            let ([x1, y1], [x2, y2]) = (at(*min_in_image), at(*max_in_image));
            let Some(r) = tiny_skia::Rect::from_ltrb(x1.min(x2), y1.min(y2), x1.max(x2), y1.max(y2)) else { return };
            if let Some(paint) = paint_of(fill.gamma_multiply(a)) {
                out.fill_rect(r, &paint, id, None);
            }
            stroke_box(out, r, width_pt * scale, color.gamma_multiply(a));
        }
        Primitive::Dot { centre_in_image, radius_pt, color } => {
            let [x, y] = at(*centre_in_image);
            if let (Some(paint), Some(path)) = (paint_of(color.gamma_multiply(a)), PathBuilder::from_circle(x, y, radius_pt * scale)) {
                out.fill_path(&path, &paint, FillRule::Winding, id, None);
            }
        }
        Primitive::Label { .. } => {}
    }
}

/// `path` stroked `width_px` wide in the premultiplied `color`: wide strokes
/// by exact-area coverage ([`super::stroke`]), hairlines (up to 1 px) and
/// outlines far outside the output by tiny-skia.
fn stroke(out: &mut Pixmap, path: &tiny_skia::Path, width_px: f32, color: Rgba) {
    let Some(paint) = paint_of(color) else { return };
    let st = Stroke { width: width_px, ..Default::default() };
    if width_px > 1.0 && super::stroke::stroke_by_coverage(out, path, &st, color) {
        return;
    }
    out.stroke_path(path, &paint, &st, Transform::identity(), None);
}

/// The border of `r`, `width_px` wide and centred on it, by exact area
/// ([`super::stroke::stroke_rect`]), as tiny-skia's mitred stroke of it.
fn stroke_box(out: &mut Pixmap, r: tiny_skia::Rect, width_px: f32, color: Rgba) {
    if width_px <= 1.0 {
        return stroke(out, &PathBuilder::from_rect(r), width_px, color);
    }
    super::stroke::stroke_rect(out, [r.left(), r.top(), r.right(), r.bottom()], width_px, color);
}

/// The width and height of `text` at `size_px`, and its glyphs' advance.
pub fn text_size(text: &str, size_px: f32) -> [f32; 2] {
    let font = font();
    let f = font.as_scaled(PxScale::from(size_px));
    let mut width = 0.0;
    let mut last = None;
    for c in text.chars() {
        let g = f.glyph_id(c);
        if let Some(prev) = last {
            width += f.kern(prev, g);
        }
        width += f.h_advance(g);
        last = Some(g);
    }
    [width, f.height()]
}

/// A label with its place, text and colour, in output pixels.
struct PlacedLabel<'a> {
    placed: Placed,
    text: &'a str,
    color: Rgba,
    /// How far the backing reaches around the text.
    pad: f32,
}

/// The labels placed in an output of `size` so they do not overlap.
fn place<'a>(labels: &[(Layer, [f32; 2], &'a str, Rgba)], scale: f32, size: [u32; 2]) -> Vec<PlacedLabel<'a>> {
    let size_px = LABEL_SIZE_PT * scale;
    let pad = BACKING_PT * scale;
    let boxes: Vec<LabelBox> = labels
        .iter()
        .map(|(layer, anchor, text, _)| {
            let [w, h] = text_size(text, size_px);
            LabelBox { anchor: [anchor[0] - pad, anchor[1] - pad], size: [w + 2.0 * pad, h + 2.0 * pad], layer: *layer }
        })
        .collect();
    let bounds = OutRect { min: [0.0, 0.0], max: [size[0] as f32, size[1] as f32] };
    place_labels(&boxes, &[], bounds)
        .into_iter()
        .map(|placed| {
            let (_, _, text, color) = labels[placed.index];
            PlacedLabel { placed, text, color, pad }
        })
        .collect()
}

/// The placed labels (leader, backing, text) on `out`, whose top-left is at
/// `shift` in output pixels.
fn draw_labels(out: &mut Pixmap, labels: &[PlacedLabel], scale: f32, shift: [f32; 2]) {
    let size_px = LABEL_SIZE_PT * scale;
    let id = Transform::from_translate(-shift[0], -shift[1]);
    for l in labels {
        let pad = l.pad;
        if let (Some((from, to)), Some(paint)) = (l.placed.leader, paint_of(l.color)) {
            let mut pb = PathBuilder::new();
            pb.move_to(from[0] + pad, from[1] + pad);
            pb.line_to(to[0], to[1]);
            if let Some(path) = pb.finish() {
                out.stroke_path(&path, &paint, &Stroke { width: scale, ..Default::default() }, id, None);
            }
        }
        let r = l.placed.rect;
        if let (Some(rect), Some(paint)) =
            (tiny_skia::Rect::from_ltrb(r.min[0], r.min[1], r.max[0], r.max[1]), paint_of(Rgba::black_alpha(170)))
        {
            out.fill_rect(rect, &paint, id, None);
        }
        draw_text(out, l.text, [r.min[0] + pad - shift[0], r.min[1] + pad - shift[1]], size_px, l.color);
    }
}

/// `text` with its top-left at `at`, blended in `color` (premultiplied).
fn draw_text(out: &mut Pixmap, text: &str, at: [f32; 2], size_px: f32, color: Rgba) {
    let font = font();
    let f = font.as_scaled(PxScale::from(size_px));
    let (w, h) = (out.width() as i64, out.height() as i64);
    let data = out.data_mut();
    let mut x = at[0];
    let mut last = None;
    for c in text.chars() {
        let id = f.glyph_id(c);
        if let Some(prev) = last {
            x += f.kern(prev, id);
        }
        let glyph = id.with_scale_and_position(PxScale::from(size_px), ab_glyph::point(x, at[1] + f.ascent()));
        x += f.h_advance(id);
        last = Some(id);
        let Some(outlined) = font.outline_glyph(glyph) else { continue };
        let b = outlined.px_bounds();
        outlined.draw(|gx, gy, coverage| {
            let (px, py) = (b.min.x as i64 + gx as i64, b.min.y as i64 + gy as i64);
            if px < 0 || py < 0 || px >= w || py >= h {
                return;
            }
            let i = (py * w + px) as usize * 4;
            composite::over_at_coverage(&mut data[i..i + 4], color.0, coverage.clamp(0.0, 1.0));
        });
    }
}

/// `text` on a dark backing with its top-left at `at` (output pixels), for
/// names over side-by-side renders.
pub fn caption(img: &mut RgbImage, text: &str, at: [f32; 2]) {
    let size_px = 16.0;
    let [w, h] = text_size(text, size_px);
    let (x0, y0) = ((at[0] - 4.0).floor().max(0.0), (at[1] - 3.0).floor().max(0.0));
    let Some(mut layer) = Pixmap::new((w + 10.0).ceil() as u32, (h + 8.0).ceil() as u32) else { return };
    let shift = Transform::from_translate(-x0, -y0);
    if let (Some(r), Some(paint)) =
        (tiny_skia::Rect::from_xywh(at[0] - 4.0, at[1] - 3.0, w + 8.0, h + 6.0), paint_of(Rgba::black_alpha(190)))
    {
        layer.fill_rect(r, &paint, shift, None);
    }
    draw_text(&mut layer, text, [at[0] - x0, at[1] - y0], size_px, Rgba::WHITE);
    composite::over(img, &layer, [x0 as u32, y0 as u32]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::mask::BitMask;

    fn frame() -> RgbImage {
        RgbImage::from_pixel(80, 60, image::Rgb([100, 100, 100]))
    }

    fn box_overlay() -> Overlay {
        let mut o = Overlay::default();
        o.push(
            Layer::ObjectBoxes,
            Primitive::Rect {
                min_in_image: ImagePos::new(10.0, 10.0),
                max_in_image: ImagePos::new(30.0, 40.0),
                width_pt: 2.0,
                color: Rgba::rgb(255, 0, 0),
                fill: Rgba::TRANSPARENT,
            },
        );
        o.push(Layer::Hull, Primitive::Dot { centre_in_image: ImagePos::new(60.0, 30.0), radius_pt: 4.0, color: Rgba::rgb(0, 255, 0) });
        o
    }

    #[test]
    fn shapes_land_where_their_image_coordinates_say_at_any_scale() {
        let o = box_overlay();
        let layers = LayerSettings::default();
        for scale in [1.0, 2.0] {
            let img = rasterise(&Scene { frame: &frame(), masks: &[], overlays: &[&o], layers: &layers }, scale);
            assert_eq!(img.dimensions(), ((80.0 * scale) as u32, (60.0 * scale) as u32));
            let px = |x: f32, y: f32| img.get_pixel((x * scale) as u32, (y * scale) as u32).0;
            assert!(px(10.0, 25.0)[0] > 200 && px(10.0, 25.0)[1] < 80, "the box's left edge is red: {:?}", px(10.0, 25.0));
            assert_eq!(px(20.0, 25.0), [100, 100, 100], "inside the box the frame shows");
            assert!(px(60.0, 30.0)[1] > 200, "the dot is green");
            assert_eq!(px(75.0, 5.0), [100, 100, 100]);
        }
    }

    #[test]
    fn hidden_layers_are_not_drawn_and_opacity_blends() {
        let o = box_overlay();
        let mut layers = LayerSettings::default();
        layers.style_mut(Layer::ObjectBoxes).visible = false;
        layers.style_mut(Layer::Hull).opacity = 0.5;
        let img = rasterise(&Scene { frame: &frame(), masks: &[], overlays: &[&o], layers: &layers }, 1.0);
        assert_eq!(img.get_pixel(10, 25).0, [100, 100, 100], "hidden");
        let g = img.get_pixel(60, 30).0;
        assert!((170..=185).contains(&g[1]) && (45..=55).contains(&g[0]), "half green over grey: {g:?}");
    }

    #[test]
    fn masks_are_composited_in_their_colour_at_their_opacity() {
        let mut m = BitMask::new(80, 60);
        m.set(5, 5, true);
        let masks = [MaskLayer { layer: Layer::SkinRaw, masks: vec![(&m, Rgba::rgb(255, 0, 200))] }];
        let layers = LayerSettings::all_on();
        let img = rasterise(&Scene { frame: &frame(), masks: &masks, overlays: &[], layers: &layers }, 1.0);
        assert_eq!(img.get_pixel(5, 5).0, [178, 50, 150], "half magenta over grey");
        assert_eq!(img.get_pixel(6, 5).0, [100, 100, 100]);
    }

    #[test]
    fn labels_are_drawn_on_a_dark_backing_and_the_font_parses() {
        let mut o = Overlay::default();
        let text = "array → red".to_string();
        o.push(Layer::PointingArray, Primitive::Label { at_in_image: ImagePos::new(5.0, 5.0), text, color: Rgba::WHITE });
        let layers = LayerSettings::default();
        let big = RgbImage::from_pixel(200, 60, image::Rgb([100, 100, 100]));
        let img = rasterise(&Scene { frame: &big, masks: &[], overlays: &[&o], layers: &layers }, 1.0);
        let bright = img.pixels().filter(|p| p.0[0] > 200).count();
        let dark = img.pixels().filter(|p| p.0[0] < 40).count();
        assert!(bright > 20 && dark > 100, "text {bright} px on a backing of {dark} px");
        let [w, h] = text_size("array → red", LABEL_SIZE_PT);
        assert!((50.0..90.0).contains(&w) && (12.0..16.0).contains(&h), "{w}×{h}");
        let mut off = layers.clone();
        off.labels = false;
        let plain = rasterise(&Scene { frame: &big, masks: &[], overlays: &[&o], layers: &off }, 1.0);
        assert!(plain.pixels().all(|p| p.0 == [100, 100, 100]), "the labels toggle");
    }
}
