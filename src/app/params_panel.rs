//! The parameter panel: every tunable of the pipeline with its paper
//! default (↺ resets one value), HSV ranges with swatches and an eyedropper,
//! GWR prediction constants, and named parameter sets.

use std::ops::RangeInclusive;

use egui::emath::Numeric;
use egui::{Color32, Slider};

use super::command::{AppCommand, PathPurpose};
use super::DeixisApp;
use crate::gwr::params::UnionRule;
use crate::params::Params;
use crate::vision::contour::ContourApprox;
use crate::vision::objects::{HsvRange, Morph};

/// One slider with its default; true when changed.
fn value_ui<T: Numeric + std::fmt::Display>(
    ui: &mut egui::Ui,
    label: &str,
    v: &mut T,
    range: RangeInclusive<T>,
    default: T,
    log: bool,
) -> bool {
    ui.horizontal(|ui| {
        let mut changed = ui.add(Slider::new(v, range).text(label).logarithmic(log)).on_hover_text(format!("default {default}")).changed();
        if v.to_f64() != default.to_f64() && ui.small_button("↺").on_hover_text(format!("back to {default}")).clicked() {
            *v = default;
            changed = true;
        }
        changed
    })
    .inner
}

/// How the skin stage corrects and adapts (the paper: none and none).
fn skin_stage_ui(ui: &mut egui::Ui, s: &mut crate::params::SkinParams) -> bool {
    use crate::vision::skin::ChromaNormalization as N;
    use crate::vision::skin_adapt::SkinAdaptation as A;
    let mut changed = false;
    ui.horizontal_wrapped(|ui| {
        ui.label("light");
        for (v, name) in
            [(None, "model's"), (Some(N::GreyEdge), "grey edge"), (Some(N::WhitePatch), "white patch"), (Some(N::None), "none")]
        {
            changed |= ui.radio_value(&mut s.normalization, v, name).changed();
        }
    });
    ui.horizontal_wrapped(|ui| {
        ui.label("adapt");
        changed |= ui.radio_value(&mut s.adaptation, A::Refit, "refit per frame").changed();
        changed |= ui.radio_value(&mut s.adaptation, A::None, "none (paper)").changed();
        changed |= ui.checkbox(&mut s.fill_holes, "fill holes").changed();
    });
    changed
}

/// Where hands come from, and the landmark front end's thresholds.
fn hand_source_ui(
    ui: &mut egui::Ui,
    source: &mut crate::vision::landmarks::HandSource,
    l: &mut crate::vision::landmarks::LandmarkParams,
    dl: &crate::vision::landmarks::LandmarkParams,
) -> bool {
    use crate::vision::landmarks::HandSource as S;
    let mut changed = false;
    ui.horizontal_wrapped(|ui| {
        for (v, name, tip) in [
            (S::Skin, "skin (paper)", "Skin colour, hull and defects"),
            (S::Landmarks, "landmarks", "MediaPipe's palm detector and 21 hand landmarks"),
            (S::Fused, "fused", "Landmarks seed the skin refit; contour from skin inside them"),
        ] {
            changed |= ui.radio_value(source, v, name).on_hover_text(tip).changed();
        }
    });
    if source.uses_landmarks() {
        changed |= value_ui(ui, "min palm score", &mut l.min_palm_score, 0.0..=1.0, dl.min_palm_score, false);
        changed |= value_ui(ui, "min presence", &mut l.min_presence, 0.0..=1.0, dl.min_presence, false);
        changed |= value_ui(ui, "index bend ≤ °", &mut l.max_index_bend_deg, 0.0..=180.0, dl.max_index_bend_deg, false);
        changed |= value_ui(ui, "others curled ≥ °", &mut l.min_curl_deg, 0.0..=360.0, dl.min_curl_deg, false);
        changed |= value_ui(ui, "tip extension ×|7→8|", &mut l.tip_extension, 0.0..=2.0, dl.tip_extension, false);
    }
    changed
}

pub fn params_panel_ui(ui: &mut egui::Ui, app: &mut DeixisApp) -> Vec<AppCommand> {
    let mut out = Vec::new();
    ui.heading("Parameters");
    ui.horizontal(|ui| {
        if ui.button("Reset all").on_hover_text("The paper's defaults").clicked() {
            out.push(AppCommand::ResetParams);
        }
        if ui.button("Load…").clicked() {
            out.push(AppCommand::ChoosePath(PathPurpose::LoadParams));
        }
        if ui.button("Save as…").clicked() {
            out.push(AppCommand::ChoosePath(PathPurpose::SaveParams));
        }
    });
    out.extend(parameter_sets_ui(ui, app));
    let d = Params::default();
    let p = &mut app.settings.params;
    let mut changed = false;
    egui::CollapsingHeader::new("Skin").default_open(true).show(ui, |ui| {
        changed |= value_ui(ui, "Θ", &mut p.skin.theta, 0.1..=1000.0, d.skin.theta, true);
        changed |= skin_stage_ui(ui, &mut p.skin);
    });
    egui::CollapsingHeader::new("Hand source").default_open(true).show(ui, |ui| {
        changed |= hand_source_ui(ui, &mut p.hand.source, &mut p.landmarks, &d.landmarks);
    });
    egui::CollapsingHeader::new("Hand: morphology, blur, contour").default_open(true).show(ui, |ui| {
        let (h, dh) = (&mut p.hand, &d.hand);
        changed |= value_ui(ui, "opening kernel px", &mut h.open_kernel_px, 0..=15, dh.open_kernel_px, false);
        changed |= value_ui(ui, "min contour points", &mut h.min_contour_points, 0..=2000, dh.min_contour_points, false);
        ui.horizontal(|ui| {
            ui.label("contour");
            for (a, name) in [(ContourApprox::Resampled, "resampled"), (ContourApprox::Simple, "simple"), (ContourApprox::None, "none")] {
                changed |= ui.radio_value(&mut h.contour_approx, a, name).changed();
            }
        });
        changed |= value_ui(ui, "contour spacing px", &mut h.contour_spacing_px, 1.0..=20.0, dh.contour_spacing_px, false);
        changed |= value_ui(ui, "track padding px", &mut h.track_padding_px, 0..=200, dh.track_padding_px, false);
        changed |= value_ui(ui, "track blur px", &mut h.track_blur_px, 0..=51, dh.track_blur_px, false);
        changed |= value_ui(ui, "track threshold", &mut h.track_threshold, 0..=255, dh.track_threshold, false);
    });
    egui::CollapsingHeader::new("Objects: HSV ranges").default_open(false).show(ui, |ui| {
        changed |= value_ui(ui, "min contour points", &mut p.objects.min_contour_points, 0..=500, d.objects.min_contour_points, false);
        for (i, c) in p.objects.colors.iter_mut().enumerate() {
            ui.separator();
            ui.horizontal(|ui| {
                ui.strong(&c.name);
                let picking = app.view.eyedropper == Some(i);
                let text = if picking { "drag over the object…" } else { "eyedropper" };
                if ui.selectable_label(picking, text).on_hover_text("Drag a rectangle over the object in the frame").clicked() {
                    out.push(AppCommand::StartEyedropper(i));
                }
            });
            for (k, r) in c.ranges.iter_mut().enumerate() {
                changed |= hsv_range_ui(ui, &format!("{} {}", c.name, k + 1), r);
            }
            changed |= morph_ui(ui, &format!("{} erode", c.name), &mut c.erode);
            changed |= morph_ui(ui, &format!("{} dilate", c.name), &mut c.dilate);
        }
    });
    egui::CollapsingHeader::new("Pointing intention").default_open(true).show(ui, |ui| {
        let (t, dt) = (&mut p.intention, &d.intention);
        changed |= value_ui(ui, "contour step", &mut t.contour_step, 1..=60, dt.contour_step, false);
        changed |= value_ui(ui, "fingertip angle δ°", &mut t.max_angle_deg, 1.0..=180.0, dt.max_angle_deg, false);
        changed |= value_ui(ui, "cluster distance px", &mut t.cluster_cut_px, 0.0..=200.0, dt.cluster_cut_px, false);
        changed |= value_ui(ui, "defect depth px", &mut t.defect_min_depth_px, 0.0..=100.0, dt.defect_min_depth_px, false);
        changed |= value_ui(ui, "defects near tip", &mut t.max_defects_near_tip, 0..=20, dt.max_defects_near_tip, false);
    });
    egui::CollapsingHeader::new("Pointing array, features").default_open(true).show(ui, |ui| {
        changed |= value_ui(ui, "φ cutoff", &mut p.array.min_phi, 0.0..=1.0, d.array.min_phi, false);
        changed |= value_ui(ui, "α window frames", &mut p.features.alpha_window_frames, 1..=60, d.features.alpha_window_frames, false);
    });
    egui::CollapsingHeader::new("GWR").default_open(true).show(ui, |ui| {
        ui.horizontal(|ui| {
            if ui.button("Load model…").clicked() {
                out.push(AppCommand::ChoosePath(PathPurpose::LoadGwr));
            }
            match &app.gwr {
                Some(g) => {
                    ui.weak(format!("{} nodes", g.network.len()));
                    if ui.small_button("unload").clicked() {
                        out.push(AppCommand::UnloadGwr);
                    }
                }
                None => {
                    ui.weak("no model");
                }
            }
        });
        let (g, dg) = (&mut p.gwr, &d.gwr);
        changed |= value_ui(ui, "noise threshold n_T", &mut g.noise_threshold, 0.0..=1.0, dg.noise_threshold, false);
        changed |= value_ui(ui, "F_A slope", &mut g.fa_slope, 0.0..=0.1, dg.fa_slope, false);
        changed |= value_ui(ui, "F_A offset", &mut g.fa_offset, 0.0..=50.0, dg.fa_offset, false);
        ui.horizontal(|ui| {
            ui.label("union");
            changed |= ui.radio_value(&mut g.union_rule, UnionRule::Paper, "paper F_A").changed();
            changed |= ui.radio_value(&mut g.union_rule, UnionRule::AuthorsCode, "authors' ranks 2..15").changed();
        });
        changed |= value_ui(ui, "inside share", &mut g.inside_share, 0.0..=1.0, dg.inside_share, false);
        changed |= value_ui(ui, "target IoU", &mut g.target_iou, 0.0..=1.0, dg.target_iou, false);
    });
    if changed {
        out.push(AppCommand::ParamsEdited);
    }
    out
}

/// The colour of an HSV range's centre, as a swatch.
pub fn swatch_color(r: &HsvRange) -> Color32 {
    let mid = |a: [u8; 2]| (a[0] as f32 + a[1] as f32) / 2.0;
    let hsva = egui::ecolor::Hsva::new(mid(r.h) / 180.0, mid(r.s) / 255.0, mid(r.v) / 255.0, 1.0);
    Color32::from(hsva)
}

/// Low and high sliders per channel; the low end never passes the high.
fn hsv_range_ui(ui: &mut egui::Ui, name: &str, r: &mut HsvRange) -> bool {
    let mut changed = false;
    ui.horizontal(|ui| {
        let (rect, _) = ui.allocate_exact_size(egui::vec2(14.0, 14.0), egui::Sense::hover());
        ui.painter().rect_filled(rect, 2.0, swatch_color(r));
        ui.label(name);
    });
    for (ch, v, max) in [("H", &mut r.h, 180u8), ("S", &mut r.s, 255), ("V", &mut r.v, 255)] {
        ui.horizontal(|ui| {
            // Two sliders share a row: keep the panel narrow.
            ui.spacing_mut().slider_width = 70.0;
            let lo = ui.add(Slider::new(&mut v[0], 0..=max).text(format!("{ch} low"))).on_hover_text(format!("{name} {ch} low")).changed();
            let hi = ui.add(Slider::new(&mut v[1], 0..=max).text(format!("{ch} high"))).changed();
            if lo && v[0] > v[1] {
                v[1] = v[0];
            }
            if hi && v[1] < v[0] {
                v[0] = v[1];
            }
            changed |= lo | hi;
        });
    }
    changed
}

fn morph_ui(ui: &mut egui::Ui, name: &str, m: &mut Morph) -> bool {
    ui.horizontal(|ui| {
        ui.spacing_mut().slider_width = 70.0;
        let a = ui.add(Slider::new(&mut m.kernel_px, 0..=31).text(format!("{name} kernel"))).changed();
        let b = ui.add(Slider::new(&mut m.iterations, 0..=20).text("times")).changed();
        a | b
    })
    .inner
}

fn parameter_sets_ui(ui: &mut egui::Ui, app: &mut DeixisApp) -> Vec<AppCommand> {
    let mut out = Vec::new();
    ui.horizontal(|ui| {
        ui.add(egui::TextEdit::singleline(&mut app.parameter_set_name).hint_text("set name").desired_width(110.0));
        if ui.button("Save set").clicked() {
            out.push(AppCommand::SaveParameterSet(app.parameter_set_name.clone()));
        }
        egui::ComboBox::from_label("saved sets").selected_text("load…").show_ui(ui, |ui| {
            // Listed only while the list is open.
            let sets = app.parameter_sets();
            if sets.is_empty() {
                ui.weak("no saved sets");
            }
            for s in &sets {
                if ui.selectable_label(false, s).clicked() {
                    out.push(AppCommand::LoadParameterSet(s.clone()));
                }
            }
        });
    });
    out
}
