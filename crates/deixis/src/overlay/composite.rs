//! Pixel compositing for the rasteriser: the frame and mask layers blended
//! straight into the RGB output at scale 1, and the shapes' layer (drawn by
//! tiny-skia on a transparent pixmap the size of their bounds) laid over
//! it. tiny-skia wants premultiplied RGBA; converting a whole 700×950 frame
//! to it and back cost 5 ms a frame, most of a render's drawing time.

use image::RgbImage;
use tiny_skia::Pixmap;

use super::masks::{for_each_set, MaskLayer};

/// The grey the frame fades to below opacity 1, and the canvas of a render
/// without its frame.
pub const BACKGROUND: [u8; 3] = [24, 24, 24];

/// `frame` over [`BACKGROUND`] at `alpha` (1 gives the frame itself).
pub fn faded_frame(frame: &RgbImage, alpha: f32) -> RgbImage {
    let k = (alpha.clamp(0.0, 1.0) * 255.0).round() as u32;
    if k == 255 {
        return frame.clone();
    }
    let mut out = frame.clone();
    for px in out.as_mut().chunks_exact_mut(3) {
        for (d, bg) in px.iter_mut().zip(BACKGROUND) {
            *d = ((*d as u32 * k + bg as u32 * (255 - k) + 127) / 255) as u8;
        }
    }
    out
}

/// The masks of one layer over the opaque RGB `out` (the frame's size) at
/// opacity `a`; where a layer's masks overlap the later one shows, as in
/// the viewer's one texture per layer.
pub fn blend_masks(out: &mut RgbImage, m: &MaskLayer, a: f32) {
    let w = out.width() as usize;
    let colours: Vec<([u32; 3], u32)> = m
        .masks
        .iter()
        .map(|(_, c)| {
            let c = c.gamma_multiply(a);
            ([c.r() as u32, c.g() as u32, c.b() as u32], 255 - c.a() as u32)
        })
        .collect();
    let rows = out.height().min(m.masks.iter().map(|(k, _)| k.height()).min().unwrap_or(0));
    let mut painted = Vec::new();
    for (y, row) in out.as_mut().chunks_exact_mut(w * 3).enumerate().take(rows as usize) {
        painted.clear();
        // Later masks first, each pixel painted once: by the last mask holding it.
        for ((mask, _), (c, keep)) in m.masks.iter().zip(&colours).rev() {
            let words = mask.row(y as u32);
            painted.resize(words.len().max(painted.len()), 0u64);
            for (wi, (&word, done)) in words.iter().zip(painted.iter_mut()).enumerate() {
                let mut bits = word & !*done;
                *done |= word;
                while bits != 0 {
                    let x = wi * 64 + bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    let Some(d) = row.get_mut(x * 3..x * 3 + 3) else { break };
                    over_opaque(d, *c, *keep);
                }
            }
        }
    }
}

/// The premultiplied `layer` laid over the opaque `out` with its top-left
/// at `origin`. Transparent runs of 8 pixels are skipped whole (premultiplied:
/// a transparent pixel is all zeros), so a sparse layer costs about a read.
pub fn over(out: &mut RgbImage, layer: &Pixmap, origin: [u32; 2]) {
    let (ow, oh) = (out.width() as usize, out.height() as usize);
    let (x0, y0) = (origin[0] as usize, origin[1] as usize);
    if x0 >= ow || y0 >= oh {
        return;
    }
    let lw = (layer.width() as usize).min(ow - x0);
    let dst = out.as_mut();
    for (ly, row) in layer.data().chunks_exact(layer.width() as usize * 4).enumerate().take(oh - y0) {
        let start = ((y0 + ly) * ow + x0) * 3;
        let drow = &mut dst[start..start + lw * 3];
        for (dg, sg) in drow.chunks_mut(24).zip(row[..lw * 4].chunks(32)) {
            if is_clear(sg) {
                continue;
            }
            for (d, s) in dg.chunks_exact_mut(3).zip(sg.chunks_exact(4)) {
                over_opaque(d, [s[0] as u32, s[1] as u32, s[2] as u32], 255 - s[3] as u32);
            }
        }
    }
}

/// Whether every byte is zero (an OR over the slice, which vectorises).
#[inline(always)]
fn is_clear(bytes: &[u8]) -> bool {
    bytes.iter().fold(0u8, |acc, &b| acc | b) == 0
}

/// The premultiplied `src` at coverage `k` (0..=1) over the premultiplied
/// pixel `dst` (RGBA), as the strokes' and the glyphs' coverage gives it.
#[inline(always)]
pub fn over_at_coverage(dst: &mut [u8], src: [u8; 4], k: f32) {
    let inv = 1.0 - src[3] as f32 / 255.0 * k;
    for (d, s) in dst.iter_mut().zip(src) {
        // +0.5 then truncation: `round` is a libm call on baseline x86-64.
        *d = (s as f32 * k + *d as f32 * inv + 0.5).min(255.0) as u8;
    }
}

/// The premultiplied colour `src` over the opaque RGB pixel `dst`, which
/// keeps `keep`/255 of itself (255 less the source's alpha).
#[inline(always)]
fn over_opaque(dst: &mut [u8], src: [u32; 3], keep: u32) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d = (s + (*d as u32 * keep + 127) / 255).min(255) as u8;
    }
}

/// `frame` as an opaque premultiplied pixmap.
pub fn frame_pixmap(frame: &RgbImage) -> Option<Pixmap> {
    let mut data = vec![255u8; frame.as_raw().len() / 3 * 4];
    for (d, s) in data.chunks_exact_mut(4).zip(frame.as_raw().chunks_exact(3)) {
        d[..3].copy_from_slice(s);
    }
    Pixmap::from_vec(data, tiny_skia::IntSize::from_wh(frame.width(), frame.height())?)
}

/// The masks of a layer as a pixmap in their colours (for scaled renders).
pub fn mask_pixmap(w: u32, h: u32, m: &MaskLayer) -> Option<Pixmap> {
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

/// An opaque pixmap as RGB (premultiplied equals straight colour there).
pub fn to_rgb(p: &Pixmap) -> RgbImage {
    let mut rgb = vec![0u8; p.data().len() / 4 * 3];
    for (d, s) in rgb.chunks_exact_mut(3).zip(p.data().chunks_exact(4)) {
        d.copy_from_slice(&s[..3]);
    }
    RgbImage::from_raw(p.width(), p.height(), rgb).unwrap_or_else(|| RgbImage::new(p.width(), p.height()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::overlay::{Layer, Rgba};
    use crate::vision::mask::BitMask;
    use image::GenericImageView;
    use tiny_skia::{PixmapPaint, Transform};

    fn noise(w: u32, h: u32, seed: u64) -> RgbImage {
        let mut rng = crate::rng::Rng::new(seed);
        RgbImage::from_fn(w, h, |_, _| image::Rgb([rng.below(256) as u8, rng.below(256) as u8, rng.below(256) as u8]))
    }

    fn worst(a: &RgbImage, b: &RgbImage) -> u8 {
        a.as_raw().iter().zip(b.as_raw()).map(|(x, y)| x.abs_diff(*y)).max().unwrap_or(0)
    }

    /// The direct blending agrees with tiny-skia's pixmap pipeline, which
    /// the scaled path uses.
    #[test]
    fn direct_blending_equals_tiny_skias_pixmap_path() {
        let img = noise(67, 41, 7);
        let (mut a, mut b) = (BitMask::new(67, 41), BitMask::new(67, 41));
        for i in 0..900 {
            a.set(i % 67, (i * 7) % 41, true);
            b.set((i * 3) % 67, (i * 11) % 41, true);
        }
        let layer = MaskLayer { layer: Layer::ObjectMasks, masks: vec![(&a, Rgba::rgb(255, 0, 200)), (&b, Rgba::rgb(0, 200, 90))] };
        let identity = Transform::identity();
        for (frame_alpha, mask_alpha) in [(1.0, 0.5), (0.6, 1.0), (0.3, 0.25)] {
            let mut fast = faded_frame(&img, frame_alpha);
            blend_masks(&mut fast, &layer, mask_alpha);
            let mut slow = Pixmap::new(67, 41).unwrap();
            slow.fill(tiny_skia::Color::from_rgba8(24, 24, 24, 255));
            let paint = |opacity| PixmapPaint { opacity, quality: tiny_skia::FilterQuality::Nearest, ..Default::default() };
            slow.draw_pixmap(0, 0, frame_pixmap(&img).unwrap().as_ref(), &paint(frame_alpha), identity, None);
            slow.draw_pixmap(0, 0, mask_pixmap(67, 41, &layer).unwrap().as_ref(), &paint(mask_alpha), identity, None);
            let e = worst(&fast, &to_rgb(&slow));
            assert!(e <= 2, "frame {frame_alpha}, masks {mask_alpha}: off by {e}");
        }
    }

    /// A layer laid over the frame equals tiny-skia drawing the same shapes
    /// onto the frame itself, at any origin, clipped at the frame's edges.
    #[test]
    fn a_layer_laid_over_equals_drawing_onto_the_frame() {
        let img = noise(90, 70, 3);
        let mut pb = tiny_skia::PathBuilder::new();
        pb.move_to(5.0, 5.0);
        pb.line_to(60.0, 33.0);
        pb.line_to(20.0, 48.0);
        pb.close();
        let path = pb.finish().unwrap();
        let mut paint = tiny_skia::Paint { anti_alias: true, ..Default::default() };
        paint.set_color_rgba8(30, 220, 90, 170);
        let stroke = tiny_skia::Stroke { width: 3.0, ..Default::default() };
        for origin in [[0u32, 0u32], [17, 9], [70, 50]] {
            let mut direct = frame_pixmap(&img).unwrap();
            let at = Transform::from_translate(origin[0] as f32, origin[1] as f32);
            direct.fill_path(&path, &paint, tiny_skia::FillRule::Winding, at, None);
            direct.stroke_path(&path, &paint, &stroke, at, None);
            let mut layer = Pixmap::new(64, 52).unwrap();
            layer.fill_path(&path, &paint, tiny_skia::FillRule::Winding, Transform::identity(), None);
            layer.stroke_path(&path, &paint, &stroke, Transform::identity(), None);
            let mut laid = img.clone();
            over(&mut laid, &layer, origin);
            // tiny-skia's own clipping at the frame's edge shades the last
            // two columns and rows a little differently.
            let e = worst(&laid.view(0, 0, 88, 68).to_image(), &to_rgb(&direct).view(0, 0, 88, 68).to_image());
            assert!(e <= 2, "origin {origin:?}: off by {e}");
        }
    }

    #[test]
    fn full_opacity_keeps_the_frame_and_zero_gives_the_background() {
        let img = noise(9, 5, 1);
        assert_eq!(faded_frame(&img, 1.0), img);
        assert!(faded_frame(&img, 0.0).pixels().all(|p| p.0 == BACKGROUND));
    }
}
