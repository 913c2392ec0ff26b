//! Wide strokes filled by exact-area coverage: tiny-skia makes the stroke's
//! outline, and ab_glyph's accumulation rasteriser (the font renderer's)
//! fills it. tiny-skia's own anti-aliased fill supersamples and took 0.5–0.7
//! ms for a hand contour, a tenth of that without anti-aliasing; the
//! accumulation fill is exact-area and about as fast as the aliased one.
//!
//! The accumulated signed area of a pixel fully inside is the outline's
//! winding number there, so its absolute value, clamped to 1, fills as
//! tiny-skia's non-zero rule does; only edge pixels' shading differs.

use ab_glyph_rasterizer::{point, Rasterizer};
use tiny_skia::{Path, PathSegment, Pixmap, Stroke};

use super::composite::over_at_coverage;
use super::primitives::Rgba;

/// Outlines whose bounds exceed the pixmap by more than this on a side are
/// left to tiny-skia (the accumulation buffer covers the whole outline).
const MAX_OVERHANG_PX: f32 = 512.0;

/// Strokes `path` (output pixels of `out`) in the premultiplied `color`;
/// false when it was not drawn here (no outline, or too far outside), so
/// the caller draws it with tiny-skia.
pub fn stroke_by_coverage(out: &mut Pixmap, path: &Path, stroke: &Stroke, color: Rgba) -> bool {
    let Some(outline) = path.stroke(stroke, 1.0) else { return false };
    let b = outline.bounds();
    let (w, h) = (out.width() as f32, out.height() as f32);
    let far =
        b.left() < -MAX_OVERHANG_PX || b.top() < -MAX_OVERHANG_PX || b.right() > w + MAX_OVERHANG_PX || b.bottom() > h + MAX_OVERHANG_PX;
    if far {
        return false;
    }
    // The buffer holds the whole outline with a pixel to spare on the right:
    // the accumulation runs on across rows, so nothing may fall outside it.
    let (x0, y0) = (b.left().floor(), b.top().floor());
    let (bw, bh) = ((b.right() - x0).ceil() as usize + 2, (b.bottom() - y0).ceil() as usize + 1);
    let mut r = Rasterizer::new(bw, bh);
    let at = |p: tiny_skia::Point| point(p.x - x0, p.y - y0);
    let (mut start, mut last) = (point(0.0, 0.0), point(0.0, 0.0));
    for seg in outline.segments() {
        match seg {
            PathSegment::MoveTo(p) => {
                r.draw_line(last, start);
                (start, last) = (at(p), at(p));
            }
            PathSegment::LineTo(p) => {
                r.draw_line(last, at(p));
                last = at(p);
            }
            PathSegment::QuadTo(c, p) => {
                r.draw_quad(last, at(c), at(p));
                last = at(p);
            }
            PathSegment::CubicTo(c1, c2, p) => {
                r.draw_cubic(last, at(c1), at(c2), at(p));
                last = at(p);
            }
            PathSegment::Close => {
                r.draw_line(last, start);
                last = start;
            }
        }
    }
    r.draw_line(last, start);
    blend_coverage(out, &r, [x0 as i64, y0 as i64], bw, color);
    true
}

/// The border of the box `[left, top, right, bottom]`, `width_px` wide and
/// centred on its edges, in the premultiplied `color`: the outer box less
/// the inner one, each pixel's coverage its exact area (box overlaps are
/// products of the row's and the column's), visiting only the border.
pub fn stroke_rect(out: &mut Pixmap, [l, t, r, b]: [f32; 4], width_px: f32, color: Rgba) {
    let h = width_px / 2.0;
    let (outer, inner) = ([l - h, t - h, r + h, b + h], [l + h, t + h, r - h, b - h]);
    let (w, ht) = (out.width() as i64, out.height() as i64);
    let clamp = |v: f32, lim: i64| (v as i64).clamp(0, lim);
    let span = |lo: f32, hi: f32, lim: i64| (clamp(lo.floor(), lim), clamp(hi.ceil(), lim));
    let overlap = |p: i64, lo: f32, hi: f32| (((p + 1) as f32).min(hi) - (p as f32).max(lo)).max(0.0);
    let ((x0, x1), (y0, y1)) = (span(outer[0], outer[2], w), span(outer[1], outer[3], ht));
    let data = out.data_mut();
    for y in y0..y1 {
        let (oy, iy) = (overlap(y, outer[1], outer[3]), overlap(y, inner[1], inner[3]));
        // Rows wholly inside the inner box have ink only in the side strips:
        // up to the column the inner box starts in, from the one it ends in.
        let (l_end, r_start) = if iy >= 1.0 { (clamp(inner[0].ceil(), w), clamp(inner[2].floor(), w)) } else { (x1, x1) };
        for x in (x0..l_end.min(x1)).chain(r_start.max(l_end).max(x0)..x1) {
            let k = overlap(x, outer[0], outer[2]) * oy - overlap(x, inner[0], inner[2]) * iy;
            if k < 1.0 / 512.0 {
                continue;
            }
            let at = (y * w + x) as usize * 4;
            over_at_coverage(&mut data[at..at + 4], color.0, k);
        }
    }
}

/// `color` times each pixel's coverage over `out` (premultiplied "over").
fn blend_coverage(out: &mut Pixmap, r: &Rasterizer, origin: [i64; 2], bw: usize, color: Rgba) {
    let (w, h) = (out.width() as i64, out.height() as i64);
    let data = out.data_mut();
    // Positions counted along (a division per pixel cost more than the fill).
    let (mut x, mut y) = (origin[0], origin[1]);
    let x_end = origin[0] + bw as i64;
    r.for_each_pixel(|_, coverage| {
        let (px, py) = (x, y);
        x += 1;
        if x == x_end {
            (x, y) = (origin[0], y + 1);
        }
        let k = coverage.min(1.0);
        if k < 1.0 / 512.0 || px < 0 || py < 0 || px >= w || py >= h {
            return;
        }
        let at = (py * w + px) as usize * 4;
        over_at_coverage(&mut data[at..at + 4], color.0, k);
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use tiny_skia::{Paint, PathBuilder, Transform};

    fn contour() -> Path {
        let mut pb = PathBuilder::new();
        for i in 0..66 {
            let a = i as f32 / 66.0 * std::f32::consts::TAU;
            let r = 30.0 + 8.0 * (a * 5.0).sin();
            let (x, y) = (50.0 + r * a.cos(), 45.0 + r * a.sin());
            if i == 0 {
                pb.move_to(x, y)
            } else {
                pb.line_to(x, y)
            }
        }
        pb.close();
        pb.finish().unwrap()
    }

    fn open_line() -> Path {
        let mut pb = PathBuilder::new();
        pb.move_to(-20.0, 10.0);
        pb.line_to(60.0, 70.0);
        pb.line_to(95.0, 20.0);
        pb.finish().unwrap()
    }

    /// Against tiny-skia's own stroke: the same pixels are inked, inside
    /// pixels equal, and edge shading within a few levels on average.
    #[test]
    fn strokes_match_tiny_skias_on_contours_rects_and_clipped_lines() {
        let rect = PathBuilder::from_rect(tiny_skia::Rect::from_ltrb(8.0, 10.5, 70.0, 66.0).unwrap());
        let color = Rgba::rgb(30, 220, 90).gamma_multiply(0.8);
        let mut paint = Paint { anti_alias: true, ..Default::default() };
        let straight = |v: u8| ((v as u32 * 255 + color.a() as u32 / 2) / color.a() as u32).min(255) as u8;
        paint.set_color_rgba8(straight(color.r()), straight(color.g()), straight(color.b()), color.a());
        for (path, width) in [(contour(), 1.5), (contour(), 4.0), (rect, 2.0), (open_line(), 3.0)] {
            let stroke = Stroke { width, ..Default::default() };
            let mut ours = Pixmap::new(100, 90).unwrap();
            assert!(stroke_by_coverage(&mut ours, &path, &stroke, color));
            let mut theirs = Pixmap::new(100, 90).unwrap();
            theirs.stroke_path(&path, &paint, &stroke, Transform::identity(), None);
            let alpha = |p: &Pixmap| p.data().chunks_exact(4).map(|c| c[3] as i32).collect::<Vec<_>>();
            let (a, b) = (alpha(&ours), alpha(&theirs));
            let inked = |v: &[i32]| v.iter().filter(|&&x| x > 32).count() as i32;
            let full = a.iter().zip(&b).filter(|(_, &y)| y == color.a() as i32).map(|(&x, _)| x).min().unwrap_or(255);
            let full = full >= 3 * color.a() as i32 / 4;
            let mean = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum::<i32>() as f64 / inked(&b) as f64;
            assert!(full, "width {width}: a pixel tiny-skia fills whole is whole here");
            assert!((inked(&a) - inked(&b)).abs() * 10 <= inked(&b), "width {width}: {} inked against {}", inked(&a), inked(&b));
            assert!(mean < 12.0, "width {width}: mean alpha difference {mean:.1} over inked pixels");
        }
    }

    /// The exact-area box border against tiny-skia's mitred stroke of it, on
    /// whole and fractional edges and boxes clipped by the pixmap.
    #[test]
    fn box_borders_match_tiny_skias_stroke() {
        let color = Rgba::rgb(235, 50, 50).gamma_multiply(0.9);
        let mut paint = Paint { anti_alias: true, ..Default::default() };
        let straight = |v: u8| ((v as u32 * 255 + color.a() as u32 / 2) / color.a() as u32).min(255) as u8;
        paint.set_color_rgba8(straight(color.r()), straight(color.g()), straight(color.b()), color.a());
        for (ltrb, width) in [
            ([8.0, 10.0, 70.0, 66.0], 2.0),
            ([8.3, 10.6, 70.2, 66.9], 1.5),
            ([-5.0, 40.5, 120.0, 80.25], 3.0),
            ([20.0, 20.0, 22.0, 60.0], 4.0),
        ] {
            let [l, t, r, b] = ltrb;
            let mut ours = Pixmap::new(100, 90).unwrap();
            stroke_rect(&mut ours, ltrb, width, color);
            let mut theirs = Pixmap::new(100, 90).unwrap();
            let path = PathBuilder::from_rect(tiny_skia::Rect::from_ltrb(l, t, r, b).unwrap());
            theirs.stroke_path(&path, &paint, &Stroke { width, ..Default::default() }, Transform::identity(), None);
            let worst = ours.data().iter().zip(theirs.data()).map(|(x, y)| x.abs_diff(*y)).max().unwrap();
            let inked = |p: &Pixmap| p.data().chunks_exact(4).filter(|c| c[3] > 24).count();
            assert!(worst <= 40, "{ltrb:?} width {width}: off by {worst}");
            assert!(inked(&ours).abs_diff(inked(&theirs)) * 20 <= inked(&theirs), "{ltrb:?}: {} against {}", inked(&ours), inked(&theirs));
        }
    }

    #[test]
    fn outlines_far_outside_are_left_to_tiny_skia() {
        let mut pb = PathBuilder::new();
        pb.move_to(10.0, 10.0);
        pb.line_to(5000.0, 10.0);
        let mut out = Pixmap::new(50, 50).unwrap();
        assert!(!stroke_by_coverage(&mut out, &pb.finish().unwrap(), &Stroke { width: 2.0, ..Default::default() }, Rgba::WHITE));
        assert!(out.data().iter().all(|&b| b == 0));
    }
}
