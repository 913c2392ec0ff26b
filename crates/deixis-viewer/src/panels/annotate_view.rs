//! The frame view in annotation mode: click selects a box, dragging a
//! handle resizes, dragging inside moves, dragging elsewhere draws a new box
//! in the current label's colour. The middle button still pans.

use egui::{Color32, Pos2, Rect, Stroke, StrokeKind, Vec2};

use crate::command::{Commands, DocumentCommand, ViewCommand};
use crate::context::ViewerContext;
use crate::state::view::{BoxDrag, BoxDragStart, ViewTransform};
use deixis::annotation::boxes::{box_from_corners, drag_box, handle_point, hit_handle, Handle, RESIZE_HANDLES};
use deixis::annotation::editor::Edit;
use deixis::geometry::{BoxPx, Point};

/// Handles are picked within this many screen points.
const HANDLE_PT: f32 = 7.0;

fn point(p: Pos2) -> Point {
    Point::new(p.x as f64, p.y as f64)
}

pub fn annotate_view_ui(
    ui: &egui::Ui,
    response: &egui::Response,
    painter: &egui::Painter,
    cx: &ViewerContext,
    view: Rect,
    t: ViewTransform,
) -> Commands {
    let mut out = Commands::default();
    let Some(doc) = cx.doc else { return out };
    let frame_size = [doc.info.width, doc.info.height];
    let boxes: Vec<BoxPx> = doc.annotation().objects.iter().map(|o| o.bbox).collect();
    let radius_px = (HANDLE_PT / t.screen_per_image_px) as f64;
    let state = &cx.view.annotate;
    let to_image = |p: Pos2| t.image_from_screen(view, p);
    // Which box and handle a point hits: the selected box first.
    let hit = |p: Point, selected: Option<usize>| -> Option<(usize, Handle)> {
        let order = selected.into_iter().chain((0..boxes.len()).rev());
        order.filter(|&i| i < boxes.len()).find_map(|i| hit_handle(&boxes[i], p, radius_px).map(|h| (i, h)))
    };
    if response.drag_started_by(egui::PointerButton::Primary) {
        // Where the button went down, not where the drag was recognised.
        if let Some(p) = ui.input(|i| i.pointer.press_origin()).map(to_image) {
            let start = match hit(point(p), state.selected_box) {
                Some((index, handle)) => {
                    out.send(ViewCommand::SelectBox(Some(index)));
                    BoxDragStart::Edit { index, handle, start_in_image: p, original: boxes[index] }
                }
                None => BoxDragStart::Draw { start_in_image: p },
            };
            out.send(ViewCommand::BeginBoxDrag(start));
        }
    } else if response.clicked() {
        let p = response.interact_pointer_pos().map(to_image);
        out.send(ViewCommand::SelectBox(p.and_then(|p| hit(point(p), None)).map(|(i, _)| i)));
    }
    let current = ui.input(|i| i.pointer.interact_pos()).map(to_image);
    match (&state.drag, current) {
        (Some(BoxDrag::Edit { index, handle, start_in_image, original, group }), Some(cur)) => {
            let bbox = drag_box(original, *handle, point(cur).minus(point(*start_in_image)), frame_size);
            if boxes.get(*index) != Some(&bbox) {
                out.send(DocumentCommand::Annotate { edit: Edit::SetBox { index: *index, bbox }, group: Some(*group) });
            }
        }
        (Some(BoxDrag::Draw { start_in_image }), Some(cur)) => {
            let b = box_from_corners(point(*start_in_image), point(cur), frame_size);
            let r = Rect::from_min_max(
                t.screen_from_image(view, Pos2::new(b.x1 as f32, b.y1 as f32)),
                t.screen_from_image(view, Pos2::new(b.x2 as f32, b.y2 as f32)),
            );
            painter.rect_stroke(r, 0.0, Stroke::new(1.5, crate::overlays::color_for(&state.label)), StrokeKind::Middle);
            if response.drag_stopped() && b.width() >= 3.0 && b.height() >= 3.0 {
                out.send(DocumentCommand::Annotate { edit: Edit::AddBox { color: state.label.clone(), bbox: b }, group: None });
                out.send(ViewCommand::SelectBox(Some(boxes.len())));
            }
        }
        _ => {}
    }
    if response.drag_stopped() && state.drag.is_some() {
        out.send(ViewCommand::EndBoxDrag);
    }
    if let Some(b) = state.selected_box.and_then(|i| boxes.get(i)) {
        for h in RESIZE_HANDLES {
            let c = handle_point(b, h);
            let at = t.screen_from_image(view, Pos2::new(c.x as f32, c.y as f32));
            let r = Rect::from_center_size(at, Vec2::splat(8.0));
            painter.rect_filled(r, 1.0, Color32::WHITE);
            painter.rect_stroke(r, 1.0, Stroke::new(1.0, Color32::BLACK), StrokeKind::Inside);
        }
    }
    let hint = format!("annotate: drag to draw a {} box · drag handles to resize · Del deletes · [ ] mark pointing", state.label);
    painter.text(
        view.left_bottom() + Vec2::new(8.0, -8.0),
        egui::Align2::LEFT_BOTTOM,
        hint,
        egui::FontId::proportional(13.0),
        Color32::WHITE,
    );
    out
}
