//! The menu bar: File (open, recent, sample, parameters, models), View, and
//! the typed-path field used when no file dialog exists.

use std::path::PathBuf;

use crate::command::{AppCommand, PathPurpose};
use crate::state::settings::PlayMode;
use crate::DeixisApp;

pub fn menu_bar_ui(ui: &mut egui::Ui, app: &mut DeixisApp) -> Vec<AppCommand> {
    let mut out = Vec::new();
    egui::MenuBar::new().ui(ui, |ui| {
        ui.menu_button("File", |ui| file_menu_ui(ui, app, &mut out));
        ui.menu_button("View", |ui| {
            if ui.button("Fit to window (F)").clicked() {
                out.push(AppCommand::FitView);
            }
            if ui.button("One image pixel per point (Z)").clicked() {
                out.push(AppCommand::OneToOne);
            }
            ui.separator();
            if ui.button("Train a GWR…").clicked() {
                out.push(AppCommand::ToggleTraining);
                ui.close();
            }
            if ui.button("Evaluation…").clicked() {
                out.push(AppCommand::ToggleEvaluation);
                ui.close();
            }
            ui.separator();
            ui.radio_value(&mut app.settings.play_mode, PlayMode::EveryFrame, "Play every frame");
            ui.radio_value(&mut app.settings.play_mode, PlayMode::RealTime, "Play in real time");
        });
        ui.separator();
        let title = app.doc.as_ref().map_or("no recording".to_string(), |d| d.title.clone());
        ui.label(title);
        if let Some(g) = &app.gwr {
            ui.weak(format!("· GWR {} nodes", g.network.len()));
        }
    });
    if let Some((purpose, text)) = &mut app.path_prompt {
        let mut keep = true;
        egui::Frame::new().inner_margin(4.0).show(ui, |ui| {
            ui.horizontal(|ui| {
                let label = ui.label(format!("{}:", purpose.title()));
                let field = ui.add(egui::TextEdit::singleline(text).desired_width(420.0).hint_text("/path/to/file")).labelled_by(label.id);
                let enter = field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                if (ui.button("OK").clicked() || enter) && !text.trim().is_empty() {
                    out.push(AppCommand::UsePath(*purpose, PathBuf::from(text.trim())));
                }
                if ui.button("Cancel").clicked() {
                    keep = false;
                }
            });
        });
        if !keep {
            app.path_prompt = None;
        }
    }
    out
}

fn file_menu_ui(ui: &mut egui::Ui, app: &DeixisApp, out: &mut Vec<AppCommand>) {
    let mut item = |ui: &mut egui::Ui, label: &str, c: AppCommand| {
        if ui.button(label).clicked() {
            out.push(c);
            ui.close();
        }
    };
    item(ui, "Open… (Ctrl+O)", AppCommand::ChoosePath(PathPurpose::Open));
    item(ui, "Open path…", AppCommand::TypePath(PathPurpose::Open));
    item(ui, "Open the built-in sample", AppCommand::OpenSample);
    ui.menu_button("Recent", |ui| {
        if app.settings.recent.is_empty() {
            ui.weak("nothing yet");
        }
        for p in &app.settings.recent {
            item(ui, &p.display().to_string(), AppCommand::UsePath(PathPurpose::Open, p.clone()));
        }
    });
    ui.separator();
    item(ui, "Load parameters…", AppCommand::ChoosePath(PathPurpose::LoadParams));
    item(ui, "Save parameters as…", AppCommand::ChoosePath(PathPurpose::SaveParams));
    item(ui, "Reset parameters to the paper's", AppCommand::ResetParams);
    ui.separator();
    item(ui, "Load skin model…", AppCommand::ChoosePath(PathPurpose::LoadSkin));
    item(ui, "Use the built-in skin model", AppCommand::BuiltinSkin);
    item(ui, "Load GWR model…", AppCommand::ChoosePath(PathPurpose::LoadGwr));
    if app.gwr.is_some() {
        item(ui, "Unload the GWR model", AppCommand::UnloadGwr);
    }
    ui.separator();
    ui.menu_button("Type a path instead", |ui| {
        for p in [PathPurpose::Open, PathPurpose::LoadParams, PathPurpose::SaveParams, PathPurpose::LoadSkin, PathPurpose::LoadGwr] {
            item(ui, p.title(), AppCommand::TypePath(p));
        }
    });
}
