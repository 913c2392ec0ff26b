//! The core rasteriser: a frame with its mask layers, shapes and placed
//! labels drawn as the viewer draws them (tiny-skia for shapes, ab_glyph
//! with the bundled DejaVu Sans for text), at a scale of the image's size.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use image::RgbImage;
use tiny_skia::{FillRule, Paint, PathBuilder, Pixmap, PixmapPaint, Stroke, Transform};

use super::labels::{place_labels, LabelBox, OutRect};
use super::layers::{Layer, LayerSettings};
use super::masks::{for_each_set, MaskLayer};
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
    // At scale 1 the frame and masks are blended pixel by pixel: tiny-skia's
    // general pixmap pipeline (gather, filter) costs ten times as much.
    let one_to_one = (ow, oh) == (w, h);
    let frame_alpha = scene.layers.effective_opacity(Layer::Frame);
    let opaque_frame = one_to_one && frame_alpha >= 1.0;
    let out = if opaque_frame { frame_pixmap(scene.frame) } else { Pixmap::new(ow, oh) };
    let Some(mut out) = out else { return RgbImage::new(ow, oh) };
    if !opaque_frame {
        out.fill(tiny_skia::Color::from_rgba8(24, 24, 24, 255));
    }
    let to_out = Transform::from_scale(ow as f32 / w as f32, oh as f32 / h as f32);
    if frame_alpha > 0.0 && !opaque_frame {
        if one_to_one {
            blend_frame(&mut out, scene.frame, frame_alpha);
        } else if let Some(p) = frame_pixmap(scene.frame) {
            let paint = PixmapPaint { opacity: frame_alpha, quality: tiny_skia::FilterQuality::Bilinear, ..Default::default() };
            out.draw_pixmap(0, 0, p.as_ref(), &paint, to_out, None);
        }
    }
    for m in scene.masks {
        let a = scene.layers.effective_opacity(m.layer);
        if a <= 0.0 {
            continue;
        }
        if one_to_one {
            blend_masks(&mut out, m, a);
        } else if let Some(p) = mask_pixmap(w, h, m) {
            let paint = PixmapPaint { opacity: a, quality: tiny_skia::FilterQuality::Nearest, ..Default::default() };
            out.draw_pixmap(0, 0, p.as_ref(), &paint, to_out, None);
        }
    }
    let at = |p: ImagePos| [p.x * ow as f32 / w as f32, p.y * oh as f32 / h as f32];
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
            _ => draw_shape(&mut out, p, a, scale, &at),
        }
    }
    if scene.layers.labels {
        draw_labels(&mut out, &labels, scale);
    }
    to_rgb(&out)
}

fn rgba_of(frame: &RgbImage) -> Vec<u8> {
    let mut data = vec![255u8; frame.as_raw().len() / 3 * 4];
    for (d, s) in data.chunks_exact_mut(4).zip(frame.as_raw().chunks_exact(3)) {
        d[..3].copy_from_slice(s);
    }
    data
}

fn frame_pixmap(frame: &RgbImage) -> Option<Pixmap> {
    Pixmap::from_vec(rgba_of(frame), tiny_skia::IntSize::from_wh(frame.width(), frame.height())?)
}

/// `frame` over the opaque background at `alpha`, one output pixel per pixel.
fn blend_frame(out: &mut Pixmap, frame: &RgbImage, alpha: f32) {
    let k = (alpha.clamp(0.0, 1.0) * 255.0).round() as u32;
    for (d, s) in out.data_mut().chunks_exact_mut(4).zip(frame.as_raw().chunks_exact(3)) {
        for c in 0..3 {
            d[c] = ((s[c] as u32 * k + d[c] as u32 * (255 - k) + 127) / 255) as u8;
        }
    }
}

/// The masks of one layer over `out` at opacity `a`; where a layer's masks
/// overlap the later one shows, as in the viewer's one texture per layer.
fn blend_masks(out: &mut Pixmap, m: &MaskLayer, a: f32) {
    let w = out.width();
    let data = out.data_mut();
    let mut painted = (m.masks.len() > 1).then(|| vec![0u64; (data.len() / 4).div_ceil(64)]);
    for (mask, color) in m.masks.iter().rev() {
        let c = color.gamma_multiply(a);
        let keep = 255 - c.a() as u32;
        for_each_set(mask, |x, y| {
            let i = (y * w + x) as usize;
            if let Some(p) = painted.as_mut() {
                if p[i / 64] & (1 << (i % 64)) != 0 {
                    return;
                }
                p[i / 64] |= 1 << (i % 64);
            }
            let d = &mut data[i * 4..i * 4 + 4];
            for (d, s) in d.iter_mut().zip(c.0) {
                *d = (s as u32 + (*d as u32 * keep + 127) / 255).min(255) as u8;
            }
        });
    }
}

fn mask_pixmap(w: u32, h: u32, m: &MaskLayer) -> Option<Pixmap> {
    let mut p = Pixmap::new(w, h)?;
    let data = p.data_mut();
    for (mask, color) in &m.masks {
        for_each_set(mask, |x, y| {
            let i = (y * w + x) as usize * 4;
            data[i..i + 4].copy_from_slice(&color.0);
        });
    }
    Some(p)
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
            let (Some(paint), Some(first)) = (paint_of(color.gamma_multiply(a)), points_in_image.first()) else { return };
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
                out.stroke_path(&path, &paint, &Stroke { width: width_pt * scale, ..Default::default() }, id, None);
            }
        }
        Primitive::Rect { min_in_image, max_in_image, width_pt, color, fill } => {
            let ([x1, y1], [x2, y2]) = (at(*min_in_image), at(*max_in_image));
            let Some(r) = tiny_skia::Rect::from_ltrb(x1.min(x2), y1.min(y2), x1.max(x2), y1.max(y2)) else { return };
            if let Some(paint) = paint_of(fill.gamma_multiply(a)) {
                out.fill_rect(r, &paint, id, None);
            }
            if let Some(paint) = paint_of(color.gamma_multiply(a)) {
                let path = PathBuilder::from_rect(r);
                out.stroke_path(&path, &paint, &Stroke { width: width_pt * scale, ..Default::default() }, id, None);
            }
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

fn draw_labels(out: &mut Pixmap, labels: &[(Layer, [f32; 2], &str, Rgba)], scale: f32) {
    let size_px = LABEL_SIZE_PT * scale;
    let pad = BACKING_PT * scale;
    let boxes: Vec<LabelBox> = labels
        .iter()
        .map(|(layer, anchor, text, _)| {
            let [w, h] = text_size(text, size_px);
            LabelBox { anchor: [anchor[0] - pad, anchor[1] - pad], size: [w + 2.0 * pad, h + 2.0 * pad], layer: *layer }
        })
        .collect();
    let bounds = OutRect { min: [0.0, 0.0], max: [out.width() as f32, out.height() as f32] };
    let id = Transform::identity();
    for placed in place_labels(&boxes, &[], bounds) {
        let (_, _, text, color) = labels[placed.index];
        if let (Some((from, to)), Some(paint)) = (placed.leader, paint_of(color)) {
            let mut pb = PathBuilder::new();
            pb.move_to(from[0] + pad, from[1] + pad);
            pb.line_to(to[0], to[1]);
            if let Some(path) = pb.finish() {
                out.stroke_path(&path, &paint, &Stroke { width: scale, ..Default::default() }, id, None);
            }
        }
        let r = placed.rect;
        if let (Some(rect), Some(paint)) =
            (tiny_skia::Rect::from_ltrb(r.min[0], r.min[1], r.max[0], r.max[1]), paint_of(Rgba::black_alpha(170)))
        {
            out.fill_rect(rect, &paint, id, None);
        }
        draw_text(out, text, [r.min[0] + pad, r.min[1] + pad], size_px, color);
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
            let k = coverage.clamp(0.0, 1.0);
            let inv = 1.0 - color.a() as f32 / 255.0 * k;
            for ch in 0..4 {
                data[i + ch] = (color.0[ch] as f32 * k + data[i + ch] as f32 * inv).round().min(255.0) as u8;
            }
        });
    }
}

/// `text` on a dark backing with its top-left at `at` (output pixels), for
/// names over side-by-side renders.
pub fn caption(img: &mut RgbImage, text: &str, at: [f32; 2]) {
    let data = rgba_of(img);
    let Some(size) = tiny_skia::IntSize::from_wh(img.width(), img.height()) else { return };
    let Some(mut p) = Pixmap::from_vec(data, size) else { return };
    let size_px = 16.0;
    let [w, h] = text_size(text, size_px);
    if let (Some(r), Some(paint)) =
        (tiny_skia::Rect::from_xywh(at[0] - 4.0, at[1] - 3.0, w + 8.0, h + 6.0), paint_of(Rgba::black_alpha(190)))
    {
        p.fill_rect(r, &paint, Transform::identity(), None);
    }
    draw_text(&mut p, text, at, size_px, Rgba::WHITE);
    *img = to_rgb(&p);
}

fn to_rgb(p: &Pixmap) -> RgbImage {
    // The background is opaque, so premultiplied equals straight colour.
    let mut rgb = vec![0u8; p.data().len() / 4 * 3];
    for (d, s) in rgb.chunks_exact_mut(3).zip(p.data().chunks_exact(4)) {
        d.copy_from_slice(&s[..3]);
    }
    RgbImage::from_raw(p.width(), p.height(), rgb).unwrap_or_else(|| RgbImage::new(p.width(), p.height()))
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

    #[test]
    fn direct_blending_at_scale_one_equals_tiny_skias_pixmap_path() {
        let mut rng = crate::rng::Rng::new(7);
        let img = RgbImage::from_fn(67, 41, |_, _| image::Rgb([rng.below(256) as u8, rng.below(256) as u8, rng.below(256) as u8]));
        let (mut a, mut b) = (BitMask::new(67, 41), BitMask::new(67, 41));
        for i in 0..900 {
            a.set(i % 67, (i * 7) % 41, true);
            b.set((i * 3) % 67, (i * 11) % 41, true);
        }
        let layer = MaskLayer { layer: Layer::ObjectMasks, masks: vec![(&a, Rgba::rgb(255, 0, 200)), (&b, Rgba::rgb(0, 200, 90))] };
        let identity = Transform::identity();
        for (frame_alpha, mask_alpha) in [(1.0, 0.5), (0.6, 1.0), (0.3, 0.25)] {
            let mut fast = Pixmap::new(67, 41).unwrap();
            fast.fill(tiny_skia::Color::from_rgba8(24, 24, 24, 255));
            let mut slow = fast.clone();
            blend_frame(&mut fast, &img, frame_alpha);
            blend_masks(&mut fast, &layer, mask_alpha);
            let paint = |opacity| PixmapPaint { opacity, quality: tiny_skia::FilterQuality::Nearest, ..Default::default() };
            slow.draw_pixmap(0, 0, frame_pixmap(&img).unwrap().as_ref(), &paint(frame_alpha), identity, None);
            slow.draw_pixmap(0, 0, mask_pixmap(67, 41, &layer).unwrap().as_ref(), &paint(mask_alpha), identity, None);
            let worst = fast.data().iter().zip(slow.data()).map(|(x, y)| x.abs_diff(*y)).max().unwrap();
            assert!(worst <= 2, "frame {frame_alpha}, masks {mask_alpha}: off by {worst}");
        }
    }
}
