//! The recordings of an open dataset: configuration, class, and which one
//! is shown.

use crate::command::AppCommand;
use crate::DeixisApp;

pub fn recordings_panel_ui(ui: &mut egui::Ui, app: &DeixisApp) -> Vec<AppCommand> {
    let mut out = Vec::new();
    let Some(ds) = &app.dataset else { return out };
    ui.heading("Dataset");
    ui.weak(ds.path.display().to_string());
    egui::ScrollArea::vertical().id_salt("recordings").max_height(220.0).show(ui, |ui| {
        for (i, e) in ds.entries.iter().enumerate() {
            let a = &e.annotation;
            let text = format!("{} · {} · {} objects", a.configuration, a.ambiguity_class.key(), a.objects.len());
            let missing = !e.recording.exists();
            let label = ui.add_enabled(!missing, egui::Button::selectable(ds.selected == Some(i), text));
            if label.clicked() {
                out.push(AppCommand::OpenDatasetEntry(i));
            }
        }
    });
    out
}
