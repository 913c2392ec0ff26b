//! The frame view in the annotation panel's Skin mode: dragging paints skin
//! labels with a round brush (one stroke per drag), and the brush outline
//! follows the cursor (Ctrl+wheel sizes it: see the frame view).

use egui::{Color32, Pos2, Rect, Stroke};

use crate::command::{Commands, DocumentCommand, StrokeStep};
use crate::context::ViewerContext;
use crate::state::view::ViewTransform;
use deixis::annotation::skin_labels::Brush;
use deixis::geometry::Point;

pub fn skin_paint_view_ui(
    ui: &egui::Ui,
    response: &egui::Response,
    painter: &egui::Painter,
    cx: &ViewerContext,
    view: Rect,
    t: ViewTransform,
) -> Commands {
    let mut out = Commands::default();
    let state = &cx.view.annotate;
    let to_image = |p: Pos2| t.image_from_screen(view, p);
    let in_frame = |p: Pos2| cx.view.hover_in_image.is_some() || response.rect.contains(p);
    let pointer = ui.input(|i| i.pointer.interact_pos());
    let image_point = |p: Pos2| {
        let q = to_image(p);
        Point::new(q.x as f64, q.y as f64)
    };
    if response.drag_started_by(egui::PointerButton::Primary) {
        out.send(DocumentCommand::SkinStroke(StrokeStep::Begin));
        if let Some(p) = ui.input(|i| i.pointer.press_origin()).filter(|&p| in_frame(p)) {
            out.send(DocumentCommand::SkinStroke(StrokeStep::Paint(image_point(p))));
        }
    }
    if state.painting && response.dragged_by(egui::PointerButton::Primary) {
        if let Some(p) = pointer {
            out.send(DocumentCommand::SkinStroke(StrokeStep::Paint(image_point(p))));
        }
    }
    if response.clicked() {
        if let Some(p) = response.interact_pointer_pos() {
            for step in [StrokeStep::Begin, StrokeStep::Paint(image_point(p)), StrokeStep::End] {
                out.send(DocumentCommand::SkinStroke(step));
            }
        }
    }
    if state.painting && response.drag_stopped() {
        out.send(DocumentCommand::SkinStroke(StrokeStep::End));
    }
    if let Some(p) = response.hover_pos() {
        let colour = match state.brush {
            Brush::Skin => Color32::from_rgb(80, 255, 120),
            Brush::NotSkin => Color32::from_rgb(255, 80, 80),
            Brush::Erase => Color32::WHITE,
        };
        painter.circle_stroke(p, state.brush_radius_px as f32 * t.screen_per_image_px, Stroke::new(1.5, colour));
    }
    out
}
