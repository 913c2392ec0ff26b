//! The inspector: the pixel under the cursor (RGB, YCbCr, HSV, skin
//! likelihood ratio), the skin model's Cb/Cr plane with the Θ boundary and
//! that pixel marked, and what the pipeline found on this frame.

use egui::{Color32, Pos2, Rect, Stroke, Vec2};

use crate::context::ViewerContext;
use crate::panels::pixel::{readout, PixelReadout};
use deixis::pipeline::FrameAnalysis;

pub fn inspector_panel_ui(ui: &mut egui::Ui, cx: &ViewerContext) {
    ui.heading("Pixel");
    let theta = cx.settings.params.skin.theta;
    let (model, _, taught) = cx.skin_in_use();
    let shown = cx.doc.and_then(|d| d.shown.as_ref());
    let pixel = shown.zip(cx.view.hover_in_image).and_then(|(s, p)| {
        if p.x < 0.0 || p.y < 0.0 {
            return None;
        }
        readout(&s.image, p.x as u32, p.y as u32, s.analysis.chroma_gains, model, theta)
    });
    match &pixel {
        Some(r) => readout_ui(ui, r),
        None => {
            ui.weak("Hover over the frame.");
        }
    }
    let which = if taught { "Taught skin model" } else { "Skin model" };
    ui.label(format!("{which}, Cb → / Cr ↑, Θ = {theta:.2} (yellow boundary)"));
    let side = ui.available_width().min(256.0);
    let (rect, _) = ui.allocate_exact_size(Vec2::splat(side), egui::Sense::hover());
    if let Some(texture) = cx.textures.chroma_plane {
        ui.painter().image(texture.id(), rect, Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)), Color32::WHITE);
    }
    painted_points_ui(ui, cx, rect, side);
    if let Some(r) = &pixel {
        let at = rect.min + Vec2::new(r.corrected_cb as f32 + 0.5, 255.5 - r.corrected_cr as f32) * (side / 256.0);
        let s = Stroke::new(1.5, Color32::from_rgb(0, 255, 255));
        ui.painter().line_segment([at - Vec2::new(6.0, 0.0), at + Vec2::new(6.0, 0.0)], s);
        ui.painter().line_segment([at - Vec2::new(0.0, 6.0), at + Vec2::new(0.0, 6.0)], s);
    }
    ui.separator();
    ui.heading("Frame");
    if let Some(s) = shown {
        analysis_ui(ui, &s.analysis, cx.show_timings);
    }
}

/// Painted labels of the frame shown on the Cb/Cr plane: skin green, not
/// skin red (at most ~3000 points, evenly sampled; the root computes them
/// when the frame, its labels or its gains change).
fn painted_points_ui(ui: &egui::Ui, cx: &ViewerContext, rect: Rect, side: f32) {
    let shown = cx.doc.and_then(|d| d.shown.as_ref().map(|s| (d, s)));
    let Some((doc, shown)) = shown else { return };
    if doc.teach.labels.frame(shown.frame).is_none() {
        return;
    }
    let Some((key, points)) = cx.textures.painted_points else { return };
    if key.0 != shown.frame {
        return;
    }
    for &(cb, cr, skin) in points {
        let at = rect.min + Vec2::new(cb as f32 + 0.5, 255.5 - cr as f32) * (side / 256.0);
        let c = if skin { Color32::from_rgb(60, 255, 100) } else { Color32::from_rgb(255, 60, 60) };
        ui.painter().circle_filled(at, 1.2, c);
    }
}

fn readout_ui(ui: &mut egui::Ui, r: &PixelReadout) {
    egui::Grid::new("pixel_grid").num_columns(2).show(ui, |ui| {
        ui.label("x, y");
        ui.label(format!("{}, {} px", r.x_px, r.y_px));
        ui.end_row();
        ui.label("RGB");
        ui.label(format!("{} {} {}", r.rgb[0], r.rgb[1], r.rgb[2]));
        ui.end_row();
        ui.label("YCbCr");
        ui.label(format!("{} {} {}", r.ycbcr.y, r.ycbcr.cb, r.ycbcr.cr));
        ui.end_row();
        ui.label("HSV (OpenCV)");
        ui.label(format!("{} {} {}", r.hsv.h, r.hsv.s, r.hsv.v));
        ui.end_row();
        ui.label("Cb Cr corrected");
        ui.label(format!("{} {}", r.corrected_cb, r.corrected_cr));
        ui.end_row();
        ui.label("skin ratio");
        ui.label(format!("{:.3} → {}", r.skin_ratio, if r.is_skin { "skin" } else { "not skin" }));
        ui.end_row();
    });
}

fn analysis_ui(ui: &mut egui::Ui, fa: &FrameAnalysis, timings: bool) {
    let yes_no = |b: bool| if b { "yes" } else { "no" };
    egui::Grid::new("analysis_grid").num_columns(2).show(ui, |ui| {
        let mut row = |k: &str, v: String| {
            ui.label(k);
            ui.label(v);
            ui.end_row();
        };
        match &fa.hand {
            Some(h) => {
                row("hand", format!("{} px², {} contour points", h.hand.area_px, h.hand.contour.len()));
                row(
                    "candidates",
                    format!("{} triangles, {} clusters", h.triangles.iter().filter(|t| t.candidate).count(), h.clusters.len()),
                );
                row("defects", h.defects.len().to_string());
                row("pointing", yes_no(h.pointing).into());
                if let Some(f) = &h.features {
                    row("α", format!("{:.1}° (smoothed {:.1}°)", f.alpha_deg, h.alpha_smoothed_deg.unwrap_or(f.alpha_deg)));
                }
            }
            None => row("hand", "none".into()),
        }
        row("objects", fa.objects.iter().map(|o| o.color.as_str()).collect::<Vec<_>>().join(", "));
        if let Some(a) = &fa.array {
            row("array", format!("{} φ {}", a.target.as_deref().unwrap_or("no target"), a.phi.map_or("–".into(), |p| format!("{p:.2}"))));
        }
        if let Some(g) = &fa.gwr {
            let verdict = if g.noise { "noise".to_string() } else { g.target.clone().unwrap_or_else(|| "no target".into()) };
            row("GWR", format!("{verdict}, activation {:.3}{}", g.prediction.activation, if g.ambiguous { ", ambiguous" } else { "" }));
        }
        let t = &fa.times;
        if timings {
            row("stages ms", format!("skin {:.1} hand {:.1} obj {:.1} int {:.1}", t.skin_ms, t.hand_ms, t.objects_ms, t.intention_ms));
        }
    });
}
