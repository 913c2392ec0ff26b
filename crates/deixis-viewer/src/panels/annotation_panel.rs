//! The annotation panel: mode, label colour, boxes and intervals of the
//! recording, detector proposals, configuration and class, undo/redo, save
//! (with the unsaved marker) and CSV/JSON import and export.

use crate::command::{Commands, DocumentCommand, JobCommand, PathPurpose, ViewCommand};
use crate::context::ViewerContext;
use crate::overlays::color_for;
use deixis::annotation::doc::AmbiguityClass;
use deixis::annotation::editor::Edit;

pub fn annotation_panel_ui(ui: &mut egui::Ui, cx: &ViewerContext) -> Commands {
    let mut out = Commands::default();
    let Some(doc) = cx.doc else { return out };
    if doc.is_live() {
        ui.label("A live session is not annotated. Record it (● Record… below the frame): when you stop, the recording opens here to annotate, train on and evaluate.");
        return out;
    }
    let ed = &doc.editor;
    ui.horizontal(|ui| {
        ui.heading("Annotation");
        if ed.is_unsaved() {
            ui.colored_label(egui::Color32::from_rgb(255, 190, 60), "● unsaved")
                .on_hover_text(ed.save_error.clone().unwrap_or_else(|| "autosaves shortly after each edit".into()));
        }
    });
    ui.horizontal(|ui| {
        let mut on = cx.view.annotate.on;
        if ui.toggle_value(&mut on, "✎ annotate").on_hover_text("Draw and edit ground-truth boxes in the frame").changed() {
            out.send(ViewCommand::ToggleAnnotate);
        }
        if ui.add_enabled(ed.can_undo(), egui::Button::new("undo")).on_hover_text("Ctrl+Z").clicked() {
            out.send(DocumentCommand::Undo);
        }
        if ui.add_enabled(ed.can_redo(), egui::Button::new("redo")).on_hover_text("Ctrl+Shift+Z").clicked() {
            out.send(DocumentCommand::Redo);
        }
        if ui.button("save").on_hover_text("Ctrl+S").clicked() {
            out.send(DocumentCommand::SaveAnnotation);
        }
    });
    ui.weak(ed.path.as_ref().map_or("not saved anywhere yet".into(), |p| p.display().to_string()));
    ui.horizontal(|ui| {
        ui.label("mode");
        let mut skin_mode = cx.view.annotate.skin_mode;
        ui.selectable_value(&mut skin_mode, false, "boxes").on_hover_text("Ground-truth boxes and pointing intervals");
        ui.selectable_value(&mut skin_mode, true, "skin").on_hover_text("Paint skin / not-skin labels: the skin model learns them");
        if skin_mode != cx.view.annotate.skin_mode {
            out.send(ViewCommand::SetSkinMode(skin_mode));
        }
    });
    if cx.view.annotate.skin_mode {
        skin_mode_ui(ui, cx, &mut out);
        return out;
    }
    let Some(doc) = cx.doc else { return out };
    let ed = &doc.editor;
    let a = ed.doc();
    ui.horizontal(|ui| {
        ui.label("new boxes:");
        for c in &ed.colors {
            let on = cx.view.annotate.label == *c;
            if ui.selectable_label(on, egui::RichText::new(c).color(color_for(c))).clicked() {
                out.send(ViewCommand::SetNewBoxLabel(c.clone()));
            }
        }
    });
    let mut name = a.configuration.clone();
    ui.horizontal(|ui| {
        let l = ui.label("configuration");
        if ui.text_edit_singleline(&mut name).labelled_by(l.id).lost_focus() && name != a.configuration {
            out.send(DocumentCommand::Annotate { edit: Edit::SetConfiguration(name.clone()), group: None });
        }
    });
    ui.horizontal(|ui| {
        ui.label("class");
        for c in AmbiguityClass::ALL {
            if ui.selectable_label(a.ambiguity_class == c, c.key()).clicked() && a.ambiguity_class != c {
                out.send(DocumentCommand::Annotate { edit: Edit::SetClass(c), group: None });
            }
        }
    });
    ui.label("boxes");
    for (i, o) in a.objects.iter().enumerate() {
        ui.horizontal(|ui| {
            let sel = cx.view.annotate.selected_box == Some(i);
            let b = &o.bbox;
            let text = format!("{} [{:.0}, {:.0}, {:.0}, {:.0})", o.color, b.x1, b.y1, b.x2, b.y2);
            if ui.selectable_label(sel, egui::RichText::new(text).color(color_for(&o.color))).clicked() {
                out.send(ViewCommand::SelectBox(Some(i)));
            }
            egui::ComboBox::from_id_salt(("box_colour", i)).selected_text(&o.color).width(70.0).show_ui(ui, |ui| {
                for c in &ed.colors {
                    if ui.selectable_label(*c == o.color, c).clicked() && *c != o.color {
                        out.send(DocumentCommand::Annotate { edit: Edit::SetColor { index: i, color: c.clone() }, group: None });
                    }
                }
            });
            if ui.small_button("delete").clicked() {
                out.send(DocumentCommand::Annotate { edit: Edit::RemoveBox { index: i }, group: None });
            }
        });
    }
    proposals_ui(ui, cx, &mut out);
    intervals_ui(ui, cx, &mut out);
    ui.horizontal_wrapped(|ui| {
        for (label, p) in [
            ("save as…", PathPurpose::SaveAnnotationAs),
            ("import CSV…", PathPurpose::ImportAnnotationCsv),
            ("export CSV…", PathPurpose::ExportAnnotationCsv),
            ("import JSON…", PathPurpose::ImportAnnotationJson),
            ("export JSON…", PathPurpose::ExportAnnotationJson),
        ] {
            if ui.small_button(label).clicked() {
                out.send(JobCommand::ChoosePath(p));
            }
        }
    });
    out
}

/// The Skin mode: brush, size, what the labels taught, saving the model.
fn skin_mode_ui(ui: &mut egui::Ui, cx: &ViewerContext, out: &mut Commands) {
    use deixis::annotation::skin_labels::{Brush, BRUSH_RADIUS_PX};
    let a = &cx.view.annotate;
    let (mut brush, mut radius) = (a.brush, a.brush_radius_px);
    ui.horizontal(|ui| {
        ui.label("brush");
        ui.selectable_value(&mut brush, Brush::Skin, egui::RichText::new("skin").color(egui::Color32::from_rgb(80, 255, 120)));
        ui.selectable_value(&mut brush, Brush::NotSkin, egui::RichText::new("not skin").color(egui::Color32::from_rgb(255, 80, 80)));
        ui.selectable_value(&mut brush, Brush::Erase, "eraser");
    });
    ui.horizontal(|ui| {
        let s = ui.add(egui::Slider::new(&mut radius, BRUSH_RADIUS_PX.0..=BRUSH_RADIUS_PX.1).logarithmic(true).suffix(" px"));
        s.on_hover_text("brush radius (Ctrl+wheel over the frame)");
    });
    if brush != a.brush {
        out.send(ViewCommand::SetBrush(brush));
    }
    if radius != a.brush_radius_px {
        out.send(ViewCommand::SetBrushRadius(radius));
    }
    let Some(doc) = cx.doc else { return };
    let t = &doc.teach;
    let frames = t.labels.labelled_frames();
    ui.label(format!("labelled frames: {}", if frames.is_empty() { "none".into() } else { format!("{frames:?}") }));
    match (t.busy(), t.agreement) {
        (true, _) => ui.weak("teaching…"),
        (false, Some((before, after))) => ui.label(format!("labels agree: {:.1} % before → {:.1} % after", 100.0 * before, 100.0 * after)),
        (false, None) => ui.weak("drag over the frame to paint labels; the model learns them on release"),
    };
    if let Some(e) = &t.save_error {
        ui.colored_label(egui::Color32::from_rgb(255, 190, 60), e);
    }
    ui.horizontal(|ui| {
        if ui.add_enabled(t.labels.can_undo(), egui::Button::new("undo")).clicked() {
            out.send(DocumentCommand::Undo);
        }
        if ui.add_enabled(t.labels.can_redo(), egui::Button::new("redo")).clicked() {
            out.send(DocumentCommand::Redo);
        }
        let save = ui.add_enabled(t.taught.is_some(), egui::Button::new("save taught model"));
        if save.on_hover_text("writes <recording>.skin/model.json and names it in the annotation").clicked() {
            out.send(DocumentCommand::SaveTaughtModel);
        }
    });
    ui.weak(t.labels.dir.as_ref().map_or("labels are not saved for this recording".into(), |d| d.display().to_string()));
}

/// Objects the HSV detector found on this frame, to accept as boxes.
fn proposals_ui(ui: &mut egui::Ui, cx: &ViewerContext, out: &mut Commands) {
    let Some(doc) = cx.doc else { return };
    let Some(shown) = &doc.shown else { return };
    let a = doc.annotation();
    let found = &shown.analysis.objects;
    if found.is_empty() {
        return;
    }
    ui.horizontal_wrapped(|ui| {
        ui.label("detector:");
        for d in found {
            let existing = a.objects.iter().position(|o| o.color == d.color);
            let same = existing.is_some_and(|i| a.objects[i].bbox == d.bbox);
            let text = if existing.is_some() { format!("replace {}", d.color) } else { format!("accept {}", d.color) };
            if ui.add_enabled(!same, egui::Button::new(egui::RichText::new(text).color(color_for(&d.color)))).clicked() {
                let edit = match existing {
                    Some(index) => Edit::SetBox { index, bbox: d.bbox },
                    None => Edit::AddBox { color: d.color.clone(), bbox: d.bbox },
                };
                out.send(DocumentCommand::Annotate { edit, group: None });
            }
        }
    });
}

fn intervals_ui(ui: &mut egui::Ui, cx: &ViewerContext, out: &mut Commands) {
    let Some(doc) = cx.doc else { return };
    let a = doc.annotation();
    ui.label("pointing intervals ([ first, ] last: the selected box at this frame)");
    let last_frame = doc.frames().saturating_sub(1);
    for (i, iv) in a.intervals.iter().enumerate() {
        ui.horizontal(|ui| {
            ui.colored_label(color_for(&iv.object), &iv.object);
            let (mut first, mut last) = (iv.first, iv.last);
            let f = ui.add(egui::DragValue::new(&mut first).range(0..=last_frame)).changed();
            ui.label("–");
            let l = ui.add(egui::DragValue::new(&mut last).range(0..=last_frame)).changed();
            if f || l {
                out.send(DocumentCommand::Annotate { edit: Edit::SetInterval { index: i, first, last }, group: None });
            }
            if ui.small_button("go").clicked() {
                out.send(DocumentCommand::GoTo(iv.first));
            }
            if ui.small_button("delete").clicked() {
                out.send(DocumentCommand::Annotate { edit: Edit::RemoveInterval { index: i }, group: None });
            }
        });
    }
}
