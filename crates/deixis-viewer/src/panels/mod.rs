//! The panels: each draws from the app and returns the commands it asks for.

pub mod annotate_view;
pub mod annotation_panel;
pub mod evaluation_panel;
pub mod eyedropper;
pub mod frame_view;
pub mod inspector_panel;
pub mod layers_panel;
pub mod live_bar;
pub mod menu_bar;
pub mod messages;
pub mod params_panel;
pub mod pixel;
pub mod recordings_panel;
pub mod shortcuts;
pub mod skin_paint_view;
pub mod timeline;
pub mod training_panel;

use crate::command::Commands;
use crate::context::ViewerContext;

/// Lays out every panel of one frame; returns what they asked for.
pub fn panels_ui(ui: &mut egui::Ui, cx: &ViewerContext) -> Commands {
    let mut out = Commands::default();
    egui::Panel::top("menu").show(ui, |ui| out.extend(menu_bar::menu_bar_ui(ui, cx)));
    egui::Panel::bottom("timeline").resizable(false).show(ui, |ui| out.extend(timeline::timeline_ui(ui, cx)));
    egui::Panel::left("parameters").resizable(true).default_size(310.0).show(ui, |ui| {
        egui::ScrollArea::vertical().id_salt("parameters_scroll").show(ui, |ui| {
            if cx.dataset.is_some() {
                out.extend(recordings_panel::recordings_panel_ui(ui, cx));
                ui.separator();
            }
            egui::CollapsingHeader::new("Annotation")
                .default_open(false)
                .show(ui, |ui| out.extend(annotation_panel::annotation_panel_ui(ui, cx)));
            ui.separator();
            out.extend(params_panel::params_panel_ui(ui, cx));
        });
    });
    egui::Panel::right("inspect").resizable(true).default_size(290.0).show(ui, |ui| {
        egui::ScrollArea::vertical().id_salt("inspect_scroll").show(ui, |ui| {
            out.extend(layers_panel::layers_panel_ui(ui, cx));
            ui.separator();
            inspector_panel::inspector_panel_ui(ui, cx);
        });
    });
    let central = egui::CentralPanel::default().show(ui, |ui| out.extend(frame_view::frame_view_ui(ui, cx))).response.rect;
    // Messages float over the top of the frame view: the frame never moves.
    if !cx.messages.items.is_empty() {
        egui::Area::new(egui::Id::unique("messages"))
            .order(egui::Order::Foreground)
            .fixed_pos(central.left_top() + egui::vec2(8.0, 8.0))
            .show(ui.ctx(), |ui| {
                ui.set_max_width(central.width() - 16.0);
                out.extend(messages::messages_ui(ui, cx.messages));
            });
    }
    out
}
