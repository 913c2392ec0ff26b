//! The recordings of an open dataset: configuration, class, and which one
//! is shown.

use crate::command::{Commands, DocumentCommand};
use crate::context::ViewerContext;

pub fn recordings_panel_ui(ui: &mut egui::Ui, cx: &ViewerContext) -> Commands {
    let mut out = Commands::default();
    let Some(ds) = cx.dataset else { return out };
    ui.heading("Dataset");
    ui.weak(ds.path.display().to_string());
    egui::ScrollArea::vertical().id_salt("recordings").max_height(220.0).show(ui, |ui| {
        for (i, e) in ds.entries.iter().enumerate() {
            let a = &e.annotation;
            let text = format!("{} · {} · {} objects", a.configuration, a.ambiguity_class.key(), a.objects.len());
            let missing = !e.recording.exists();
            let label = ui.add_enabled(!missing, egui::Button::selectable(ds.selected == Some(i), text));
            if label.clicked() {
                out.send(DocumentCommand::OpenDatasetEntry(i));
            }
        }
    });
    out
}
