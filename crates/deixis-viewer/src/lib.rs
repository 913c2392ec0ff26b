//! The deixis desktop viewer: eframe/egui on wgpu, on top of the egui-free
//! core (`deixis`).
//!
//! - `state`: saved settings apart from view state (zoom, pan, hover), the
//!   open document, playback, and the training and evaluation windows.
//! - `jobs`: work off the UI thread: opening, the analysis worker's
//!   `present` step (overlay primitives and mask images in image
//!   coordinates), the timeline scan and skin teaching. The training and
//!   evaluation jobs themselves are core (`deixis::jobs`).
//! - `overlays`: the draw primitives, the layers and their fixed order, mask
//!   images, textures and the GWR topology.
//! - `panels`: one file per panel (functions ending in `_ui`). Each reads a
//!   [`ViewerContext`] (settings, view state, document, models, jobs,
//!   textures; nothing it can change) and returns [`command::Commands`].
//!   Only the root (`deixis_app`) applies them, by area: document, view,
//!   jobs, settings. The root also prepares the textures before the panels
//!   draw.
//! - `bench`: the viewer timed end to end without a window.

pub mod bench;
pub mod command;
pub mod context;
pub mod deixis_app;
pub mod jobs;
pub mod overlays;
pub mod panels;
pub mod state;

pub use context::ViewerContext;
pub use deixis_app::{DeixisApp, Launch};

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
