//! The menu bar: File (open, recent, sample, parameters, models), View, and
//! the typed-path field used when no file dialog exists.

use std::path::PathBuf;

use crate::command::{AppCommand, Commands, DocumentCommand, JobCommand, PathPurpose, SettingsCommand, ViewCommand};
use crate::context::ViewerContext;
use crate::state::settings::PlayMode;

pub fn menu_bar_ui(ui: &mut egui::Ui, cx: &ViewerContext) -> Commands {
    let mut out = Commands::default();
    egui::MenuBar::new().ui(ui, |ui| {
        ui.menu_button("File", |ui| file_menu_ui(ui, cx, &mut out));
        ui.menu_button("View", |ui| {
            if ui.button("Fit to window (F)").clicked() {
                out.send(ViewCommand::FitView);
            }
            if ui.button("One image pixel per point (Z)").clicked() {
                out.send(ViewCommand::OneToOne);
            }
            ui.separator();
            if ui.button("Train a GWR…").clicked() {
                out.send(ViewCommand::ToggleTraining);
                ui.close();
            }
            if ui.button("Evaluation…").clicked() {
                out.send(ViewCommand::ToggleEvaluation);
                ui.close();
            }
            ui.separator();
            let mut mode = cx.settings.play_mode;
            ui.radio_value(&mut mode, PlayMode::EveryFrame, "Play every frame");
            ui.radio_value(&mut mode, PlayMode::RealTime, "Play in real time");
            if mode != cx.settings.play_mode {
                out.send(SettingsCommand::SetPlayMode(mode));
            }
        });
        ui.separator();
        let title = cx.doc.map_or("no recording".to_string(), |d| d.title.clone());
        ui.label(title);
        if let Some(g) = cx.gwr {
            ui.weak(format!("· GWR {} nodes", g.network.len()));
        }
        if let Some((what, (done, total))) = cx.export {
            ui.separator();
            ui.add(egui::ProgressBar::new(done as f32 / total.max(1) as f32).desired_width(120.0).text(format!("{done}/{total}")));
            ui.weak(format!("exporting {what}"));
            if ui.button("Cancel export").clicked() {
                out.send(JobCommand::CancelExport);
            }
        }
    });
    if let Some((purpose, typed)) = &cx.view.path_prompt {
        let mut text = typed.clone();
        egui::Frame::new().inner_margin(4.0).show(ui, |ui| {
            ui.horizontal(|ui| {
                let label = ui.label(format!("{}:", purpose.title()));
                let field =
                    ui.add(egui::TextEdit::singleline(&mut text).desired_width(420.0).hint_text("/path/to/file")).labelled_by(label.id);
                let enter = field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                if (ui.button("OK").clicked() || enter) && !text.trim().is_empty() {
                    out.send(JobCommand::UsePath(*purpose, PathBuf::from(text.trim())));
                }
                if ui.button("Cancel").clicked() {
                    out.send(ViewCommand::ClosePathPrompt);
                }
            });
        });
        if text != *typed {
            out.send(ViewCommand::SetPathText(text));
        }
    }
    out
}

fn file_menu_ui(ui: &mut egui::Ui, cx: &ViewerContext, out: &mut Commands) {
    let mut item = |ui: &mut egui::Ui, label: &str, c: AppCommand| {
        if ui.button(label).clicked() {
            out.send(c);
            ui.close();
        }
    };
    item(ui, "Open… (Ctrl+O)", JobCommand::ChoosePath(PathPurpose::Open).into());
    item(ui, "Open path…", ViewCommand::TypePath(PathPurpose::Open).into());
    item(ui, "Open the built-in sample", DocumentCommand::OpenSample.into());
    item(ui, "Open live source…", JobCommand::ChoosePath(PathPurpose::OpenLive).into());
    ui.menu_button("Recent", |ui| {
        if cx.settings.recent.is_empty() {
            ui.weak("nothing yet");
        }
        for p in &cx.settings.recent {
            item(ui, &p.display().to_string(), JobCommand::UsePath(PathPurpose::Open, p.clone()).into());
        }
    });
    ui.separator();
    item(ui, "Load parameters…", JobCommand::ChoosePath(PathPurpose::LoadParams).into());
    item(ui, "Save parameters as…", JobCommand::ChoosePath(PathPurpose::SaveParams).into());
    item(ui, "Reset parameters to the paper's", SettingsCommand::ResetParams.into());
    ui.separator();
    item(ui, "Load skin model…", JobCommand::ChoosePath(PathPurpose::LoadSkin).into());
    item(ui, "Use the built-in skin model", SettingsCommand::BuiltinSkin.into());
    item(ui, "Load GWR model…", JobCommand::ChoosePath(PathPurpose::LoadGwr).into());
    if cx.gwr.is_some() {
        item(ui, "Unload the GWR model", SettingsCommand::UnloadGwr.into());
    }
    ui.separator();
    if cx.doc.is_some() && cx.export.is_none() {
        item(ui, "Export frame…", JobCommand::ChoosePath(PathPurpose::ExportFrame).into());
        if !cx.doc.is_some_and(|d| d.is_live()) {
            item(ui, "Export clip…", JobCommand::ChoosePath(PathPurpose::ExportClip).into());
        }
    }
    ui.separator();
    ui.menu_button("Type a path instead", |ui| {
        for p in [
            PathPurpose::Open,
            PathPurpose::LoadParams,
            PathPurpose::SaveParams,
            PathPurpose::LoadSkin,
            PathPurpose::LoadGwr,
            PathPurpose::ExportFrame,
            PathPurpose::ExportClip,
        ] {
            item(ui, p.title(), ViewCommand::TypePath(p).into());
        }
    });
}
