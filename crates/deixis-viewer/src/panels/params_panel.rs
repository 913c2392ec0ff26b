//! The parameter panel: every tunable of the pipeline with its paper
//! default (↺ resets one value), HSV ranges with swatches and an eyedropper,
//! GWR prediction constants, and named parameter sets.

use egui::{Color32, Slider};

use crate::command::{Commands, JobCommand, PathPurpose, SettingsCommand, ViewCommand};
use crate::context::ViewerContext;
use deixis::gwr::params::UnionRule;
use deixis::params::schema::{number, Kind, Tunable, TUNABLES};
use deixis::params::Params;
use deixis::vision::contour::ContourApprox;
use deixis::vision::objects::{HsvRange, Morph};

/// The slider of one tunable, its range, scale, label and tooltip from the
/// schema; true when changed.
pub fn tunable_ui<P: Default>(ui: &mut egui::Ui, p: &mut P, t: &Tunable<P>) -> bool {
    let mut v = (t.get)(p);
    let d = t.default_value();
    let tip = format!("{}\n`{}` · {} · default {}", t.doc, t.path, t.range_text(), number(d));
    let changed = ui
        .horizontal(|ui| {
            let mut slider = Slider::new(&mut v, t.min..=t.max).text(t.label).logarithmic(t.log);
            if t.kind == Kind::Int {
                slider = slider.integer();
            }
            let mut changed = ui.add(slider).on_hover_text(tip).changed();
            if v != d && ui.small_button("↺").on_hover_text(format!("back to {}", number(d))).clicked() {
                v = d;
                changed = true;
            }
            changed
        })
        .inner;
    if changed {
        (t.set)(p, v);
    }
    changed
}

/// The sliders of every tunable in `group`, in the schema's order.
fn group_ui(ui: &mut egui::Ui, p: &mut Params, group: &str) -> bool {
    let mut changed = false;
    for t in TUNABLES.iter().filter(|t| t.group == group) {
        changed |= tunable_ui(ui, p, t);
    }
    changed
}

/// How the skin stage corrects and adapts (the paper: none and none).
fn skin_stage_ui(ui: &mut egui::Ui, s: &mut deixis::params::SkinParams) -> bool {
    use deixis::vision::skin::ChromaNormalization as N;
    use deixis::vision::skin_adapt::SkinAdaptation as A;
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
fn hand_source_ui(ui: &mut egui::Ui, p: &mut Params) -> bool {
    use deixis::vision::landmarks::HandSource as S;
    let mut changed = false;
    ui.horizontal_wrapped(|ui| {
        for (v, name, tip) in [
            (S::Skin, "skin (paper)", "Skin colour, hull and defects"),
            (S::Landmarks, "landmarks", "MediaPipe's palm detector and 21 hand landmarks"),
            (S::Fused, "fused", "Landmarks seed the skin refit; contour from skin inside them"),
        ] {
            changed |= ui.radio_value(&mut p.hand.source, v, name).on_hover_text(tip).changed();
        }
    });
    if p.hand.source.uses_landmarks() {
        changed |= group_ui(ui, p, "Landmarks");
    }
    changed
}

pub fn params_panel_ui(ui: &mut egui::Ui, cx: &ViewerContext) -> Commands {
    let mut out = Commands::default();
    ui.heading("Parameters");
    ui.horizontal(|ui| {
        if ui.button("Reset all").on_hover_text("The paper's defaults").clicked() {
            out.send(SettingsCommand::ResetParams);
        }
        if ui.button("Load…").clicked() {
            out.send(JobCommand::ChoosePath(PathPurpose::LoadParams));
        }
        if ui.button("Save as…").clicked() {
            out.send(JobCommand::ChoosePath(PathPurpose::SaveParams));
        }
    });
    out.extend(parameter_sets_ui(ui, cx));
    // Edited on a copy; the root gets it when anything changed.
    let mut params = cx.settings.params.clone();
    let p = &mut params;
    let mut changed = false;
    egui::CollapsingHeader::new("Skin").default_open(true).show(ui, |ui| {
        changed |= group_ui(ui, p, "Skin");
        changed |= skin_stage_ui(ui, &mut p.skin);
        egui::CollapsingHeader::new("refit").default_open(false).show(ui, |ui| changed |= group_ui(ui, p, "Skin refit"));
    });
    egui::CollapsingHeader::new("Hand source").default_open(true).show(ui, |ui| {
        changed |= hand_source_ui(ui, p);
    });
    egui::CollapsingHeader::new("Hand: morphology, blur, contour").default_open(true).show(ui, |ui| {
        ui.horizontal(|ui| {
            ui.label("contour");
            for (a, name) in [(ContourApprox::Resampled, "resampled"), (ContourApprox::Simple, "simple"), (ContourApprox::None, "none")] {
                changed |= ui.radio_value(&mut p.hand.contour_approx, a, name).changed();
            }
        });
        changed |= group_ui(ui, p, "Hand");
    });
    egui::CollapsingHeader::new("Objects: HSV ranges").default_open(false).show(ui, |ui| {
        changed |= group_ui(ui, p, "Objects");
        for (i, c) in p.objects.colors.iter_mut().enumerate() {
            ui.separator();
            ui.horizontal(|ui| {
                ui.strong(&c.name);
                let picking = cx.view.eyedropper == Some(i);
                let text = if picking { "drag over the object…" } else { "eyedropper" };
                if ui.selectable_label(picking, text).on_hover_text("Drag a rectangle over the object in the frame").clicked() {
                    out.send(ViewCommand::StartEyedropper(i));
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
        changed |= group_ui(ui, p, "Pointing intention");
    });
    egui::CollapsingHeader::new("Pointing array, features").default_open(true).show(ui, |ui| {
        changed |= group_ui(ui, p, "Pointing array, features");
    });
    egui::CollapsingHeader::new("GWR").default_open(true).show(ui, |ui| {
        ui.horizontal(|ui| {
            if ui.button("Load model…").clicked() {
                out.send(JobCommand::ChoosePath(PathPurpose::LoadGwr));
            }
            match cx.gwr {
                Some(g) => {
                    ui.weak(format!("{} nodes", g.network.len()));
                    if ui.small_button("unload").clicked() {
                        out.send(SettingsCommand::UnloadGwr);
                    }
                }
                None => {
                    ui.weak("no model");
                }
            }
        });
        changed |= group_ui(ui, p, "GWR");
        ui.horizontal(|ui| {
            ui.label("union");
            changed |= ui.radio_value(&mut p.gwr.union_rule, UnionRule::Paper, "paper F_A").changed();
            changed |= ui.radio_value(&mut p.gwr.union_rule, UnionRule::AuthorsCode, "authors' ranks 2..15").changed();
        });
    });
    if changed {
        out.send(SettingsCommand::SetParams(Box::new(params)));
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

fn parameter_sets_ui(ui: &mut egui::Ui, cx: &ViewerContext) -> Commands {
    let mut out = Commands::default();
    ui.horizontal(|ui| {
        let mut name = cx.view.parameter_set_name.clone();
        ui.add(egui::TextEdit::singleline(&mut name).hint_text("set name").desired_width(110.0));
        if ui.button("Save set").clicked() {
            out.send(SettingsCommand::SaveParameterSet(name.clone()));
        }
        if name != cx.view.parameter_set_name {
            out.send(ViewCommand::SetParameterSetName(name));
        }
        egui::ComboBox::from_label("saved sets").selected_text("load…").show_ui(ui, |ui| {
            // Listed only while the list is open.
            let sets = cx.parameter_sets();
            if sets.is_empty() {
                ui.weak("no saved sets");
            }
            for s in &sets {
                if ui.selectable_label(false, s).clicked() {
                    out.send(SettingsCommand::LoadParameterSet(s.clone()));
                }
            }
        });
    });
    out
}
