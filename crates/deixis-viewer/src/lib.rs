//! The desktop viewer (feature `app`): eframe/egui on wgpu, on top of the
//! egui-free core. Analysis and draw data are made on background threads
//! (`present`, `scan`, `open`); the panels (one file each, functions ending
//! in `_ui`) only draw and return [`command::AppCommand`]s, which the root
//! (`deixis_app`) applies. Saved settings (`settings`) are kept apart from
//! view state (`view`).

pub mod annotate_view;
pub mod annotation_panel;
pub mod bench;
pub mod command;
pub mod deixis_app;
pub mod document;
pub mod evaluation;
pub mod evaluation_panel;
pub mod eyedropper;
pub mod frame_view;
pub mod inspector_panel;
pub mod layers;
pub mod layers_panel;
pub mod long_run;
pub mod masks;
pub mod menu_bar;
pub mod messages;
pub mod open;
pub mod overlay;
pub mod params_panel;
pub mod pixel;
pub mod playback;
pub mod present;
pub mod recordings_panel;
pub mod scan;
pub mod settings;
pub mod shortcuts;
pub mod skin_paint_view;
pub mod skin_teach;
pub mod textures;
pub mod timeline;
pub mod topology;
pub mod training;
pub mod training_panel;
pub mod view;

pub use deixis_app::{DeixisApp, Launch};

use command::AppCommand;

/// Lays out every panel of one frame; returns what they asked for.
pub fn panels_ui(ui: &mut egui::Ui, app: &mut DeixisApp) -> Vec<AppCommand> {
    let mut out = Vec::new();
    egui::Panel::top("menu").show(ui, |ui| out.extend(menu_bar::menu_bar_ui(ui, app)));
    egui::Panel::bottom("timeline").resizable(false).show(ui, |ui| out.extend(timeline::timeline_ui(ui, app)));
    egui::Panel::left("parameters").resizable(true).default_size(310.0).show(ui, |ui| {
        egui::ScrollArea::vertical().id_salt("parameters_scroll").show(ui, |ui| {
            if app.dataset.is_some() {
                out.extend(recordings_panel::recordings_panel_ui(ui, app));
                ui.separator();
            }
            egui::CollapsingHeader::new("Annotation")
                .default_open(false)
                .show(ui, |ui| out.extend(annotation_panel::annotation_panel_ui(ui, app)));
            ui.separator();
            out.extend(params_panel::params_panel_ui(ui, app));
        });
    });
    egui::Panel::right("inspect").resizable(true).default_size(290.0).show(ui, |ui| {
        egui::ScrollArea::vertical().id_salt("inspect_scroll").show(ui, |ui| {
            layers_panel::layers_panel_ui(ui, &mut app.settings.layers, &mut app.view.node_colour);
            ui.separator();
            inspector_panel::inspector_panel_ui(ui, app);
        });
    });
    let central = egui::CentralPanel::default().show(ui, |ui| out.extend(frame_view::frame_view_ui(ui, app))).response.rect;
    // Messages float over the top of the frame view: the frame never moves.
    if !app.messages.items.is_empty() {
        egui::Area::new(egui::Id::unique("messages"))
            .order(egui::Order::Foreground)
            .fixed_pos(central.left_top() + egui::vec2(8.0, 8.0))
            .show(ui.ctx(), |ui| {
                ui.set_max_width(central.width() - 16.0);
                out.extend(messages::messages_ui(ui, &app.messages));
            });
    }
    out
}

/// Adds DejaVu Sans (bundled, with its licence) after egui's fonts, for
/// the Greek letters, arrows and symbols the panels use.
pub fn install_fonts(ctx: &egui::Context) {
    use egui::epaint::text::{FontInsert, FontPriority, InsertFontFamily};
    let data = egui::FontData::from_static(include_bytes!("../../../assets/fonts/DejaVuSans.ttf"));
    let families = [egui::FontFamily::Proportional, egui::FontFamily::Monospace]
        .into_iter()
        .map(|family| InsertFontFamily { family, priority: FontPriority::Lowest })
        .collect();
    ctx.add_font(FontInsert::new("DejaVuSans", data, families));
}

/// The viewer window could not be opened (no display, no GPU adapter).
#[derive(Debug, thiserror::Error)]
#[error("cannot open the viewer window: {0}")]
pub struct WindowError(#[from] eframe::Error);

/// Opens the viewer window.
pub fn run(launch: Launch) -> Result<(), WindowError> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_title("deixis").with_inner_size([1400.0, 900.0]).with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    eframe::run_native("deixis", options, Box::new(move |_cc| Ok(Box::new(DeixisApp::new(launch))))).map_err(WindowError)
}
