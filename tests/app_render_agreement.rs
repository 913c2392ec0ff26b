//! A render and the viewer agree: for each shape layer the viewer's frame
//! area (a kittest render) and the core rasteriser at the viewer's zoom put
//! the overlay on the same pixels, within a tolerance for anti-aliasing and
//! the viewer's fixed line widths.
#![cfg(feature = "app")]

mod common;

use common::app::harness;
use deixis::overlay::layers::{Layer, LayerSettings};
use deixis::render::FrameRenderer;
use deixis_viewer::state::settings::Settings;
use deixis_viewer::DeixisApp;
use image::RgbaImage;

/// Pixels drawn over the frame: far from the plain frame's colour.
fn overlay_pixels(shown: impl Fn(u32, u32) -> [u8; 3], plain: impl Fn(u32, u32) -> [u8; 3], (w, h): (u32, u32)) -> Vec<bool> {
    let mut out = vec![false; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let (a, b) = (shown(x, y), plain(x, y));
            out[(y * w + x) as usize] = (0..3).map(|c| a[c].abs_diff(b[c])).max().unwrap_or(0) > 60;
        }
    }
    out
}

/// The share of `a`'s pixels with a pixel of `b` within `r` pixels.
fn covered(a: &[bool], b: &[bool], w: u32, h: u32, r: i64) -> f64 {
    let (w, h) = (w as i64, h as i64);
    let mut hit = 0usize;
    let mut total = 0usize;
    for y in 0..h {
        for x in 0..w {
            if !a[(y * w + x) as usize] {
                continue;
            }
            total += 1;
            let near = (-r..=r).any(|dy| {
                (-r..=r).any(|dx| {
                    let (u, v) = (x + dx, y + dy);
                    u >= 0 && v >= 0 && u < w && v < h && b[(v * w + u) as usize]
                })
            });
            hit += near as usize;
        }
    }
    if total == 0 {
        1.0
    } else {
        hit as f64 / total as f64
    }
}

#[test]
fn render_and_viewer_draw_the_boxes_hull_contour_and_ray_on_the_same_pixels() {
    let a = deixis_viewer::jobs::open::sample().annotation.unwrap();
    let frame_n = a.intervals[0].first + 12;
    // The viewer's frame alone, to tell its overlay from its resampling.
    let window = |layers: LayerSettings| {
        let mut h = harness(DeixisApp::on_sample(Settings { layers, ..Settings::default() }, frame_n));
        h.remove_cursor();
        h.run_steps(2);
        let shot: RgbaImage = h.render().unwrap();
        (h, shot)
    };
    let (_, viewer_plain) = window(LayerSettings::only(Layer::Frame));
    for layer in [Layer::ObjectBoxes, Layer::Hull, Layer::HandContour, Layer::PointingArray] {
        let mut layers = LayerSettings::only(layer);
        layers.labels = false;
        let (h, shot) = window(layers.clone());
        let app = h.state();
        let view = app.view.last_view_on_screen.expect("the frame view is drawn");
        let shown = app.doc.as_ref().and_then(|d| d.shown.as_ref()).expect("a frame is shown");
        let (iw, ih) = shown.image.dimensions();
        let rect = app.view.transform.image_rect_on_screen(view, egui::vec2(iw as f32, ih as f32));
        let ppp = h.ctx.pixels_per_point();
        assert!(view.contains_rect(rect), "the whole frame is in view at the start");
        let scale = rect.width() * ppp / iw as f32;
        let analyzer = app.analyzer();
        let renderer = |layers: LayerSettings| FrameRenderer { layers, scale, annotation: None, gwr: None };
        let core = renderer(layers.clone()).render(frame_n, &shown.image, &shown.analysis, &analyzer);
        let plain = renderer(LayerSettings::only(Layer::Frame)).render(frame_n, &shown.image, &shown.analysis, &analyzer);
        let (w, hgt) = core.dimensions();
        let (x0, y0) = ((rect.min.x * ppp).round() as u32, (rect.min.y * ppp).round() as u32);
        let at = |img: &RgbaImage, x: u32, y: u32| {
            let p = img.get_pixel((x0 + x).min(img.width() - 1), (y0 + y).min(img.height() - 1)).0;
            [p[0], p[1], p[2]]
        };
        let in_viewer = overlay_pixels(|x, y| at(&shot, x, y), |x, y| at(&viewer_plain, x, y), (w, hgt));
        if std::env::var_os("DEIXIS_AGREEMENT_DUMP").is_some() {
            let crop = image::imageops::crop_imm(&shot, x0, y0, w, hgt).to_image();
            crop.save(format!("/tmp/agree-{layer:?}-viewer.png")).unwrap();
            core.save(format!("/tmp/agree-{layer:?}-render.png")).unwrap();
        }
        let in_render = overlay_pixels(|x, y| core.get_pixel(x, y).0, |x, y| plain.get_pixel(x, y).0, (w, hgt));
        let (nv, nr) = (in_viewer.iter().filter(|&&b| b).count(), in_render.iter().filter(|&&b| b).count());
        assert!(nr > 50, "{layer:?}: the render draws it ({nr} px)");
        let precision = covered(&in_viewer, &in_render, w, hgt, 2);
        let recall = covered(&in_render, &in_viewer, w, hgt, 2);
        eprintln!("{layer:?}: scale {scale:.3}, viewer {nv} px, render {nr} px, viewer near render {precision:.3}, render near viewer {recall:.3}");
        assert!(precision >= 0.9 && recall >= 0.9, "{layer:?}: {precision:.3} / {recall:.3}");
    }
}
