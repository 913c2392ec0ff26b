//! The frame view: the frame and its layers, zoomed with the wheel about
//! the cursor, panned by dragging; the eyedropper's rectangle. Primitives
//! arrive in image coordinates and are mapped with `screen_from_image`.

use egui::{Color32, Pos2, Rect, Sense, Shape, Stroke, StrokeKind, Vec2};

use crate::command::{Commands, SettingsCommand, ViewCommand};
use crate::context::ViewerContext;
use crate::overlays::textures::FrameTextures;
use crate::overlays::{color32, image_pos, pos2};
use crate::state::view::ViewTransform;
use deixis::overlay::layers::{Layer, LayerSettings};
use deixis::overlay::topology::{topology_overlay, Topology};
use deixis::overlay::{ground_truth, ImagePos, Overlay, Primitive};

pub fn frame_view_ui(ui: &mut egui::Ui, cx: &ViewerContext) -> Commands {
    let mut out = Commands::default();
    let view = ui.available_rect_before_wrap();
    let response = ui.allocate_rect(view, Sense::click_and_drag());
    let (Some(doc), Some(textures)) = (cx.doc, cx.textures.frame) else {
        if cx.view.last_view_on_screen != Some(view) {
            out.send(ViewCommand::FrameViewShown { rect: view, hover_in_image: None, hovered_node: None });
        }
        ui.painter().text(
            view.center(),
            egui::Align2::CENTER_CENTER,
            "loading…",
            egui::FontId::proportional(18.0),
            ui.visuals().text_color(),
        );
        return out;
    };
    let Some(shown) = &doc.shown else { return out };
    let size_px = Vec2::new(shown.analysis.width as f32, shown.analysis.height as f32);
    // The view is moved on a copy and drawn with it; the root gets the copy.
    let mut t = cx.view.transform;
    if t.keep_fitted {
        t.fit(view, size_px);
    }
    let picking = cx.view.eyedropper;
    let annotating = cx.view.annotate.on && picking.is_none();
    // Zoom about the cursor (wheel or pinch), pan with a drag; in Skin mode
    // Ctrl+wheel sizes the brush instead.
    if let Some(cursor) = response.hover_pos() {
        let (scroll, zoom, ctrl) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta(), i.modifiers.ctrl));
        let factor = zoom * (scroll / 200.0).exp();
        if factor != 1.0 && annotating && cx.view.annotate.skin_mode && ctrl {
            out.send(ViewCommand::SetBrushRadius(cx.view.annotate.brush_radius_px * factor as f64));
        } else if factor != 1.0 {
            t.zoom_about(view, cursor, factor);
        }
    }
    // In annotation mode the primary button edits boxes; the middle one pans.
    let dragging = response.dragged_by(egui::PointerButton::Middle) || (!annotating && response.dragged_by(egui::PointerButton::Primary));
    if picking.is_none() && dragging && response.drag_delta() != Vec2::ZERO {
        t.pan(response.drag_delta());
    }
    if response.double_clicked() && !annotating {
        t.keep_fitted = true;
    }
    if t != cx.view.transform {
        out.send(ViewCommand::SetTransform(t));
    }
    let hover_in_image = response
        .hover_pos()
        .map(|p| t.image_from_screen(view, p))
        .filter(|p| p.x >= 0.0 && p.y >= 0.0 && p.x < size_px.x && p.y < size_px.y);
    let painter = ui.painter_at(view);
    painter.rect_filled(view, 0.0, Color32::from_gray(24));
    let layers = &cx.settings.layers;
    let image_rect = t.image_rect_on_screen(view, size_px);
    draw_textures(&painter, textures, layers, image_rect);
    let labels_alpha = layers.effective_opacity(Layer::SkinLabels);
    if let Some(tex) = cx.textures.labels.filter(|_| labels_alpha > 0.0 && doc.teach.labels.frame(shown.frame).is_some()) {
        let uv = Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0));
        painter.image(tex.id(), image_rect, uv, Color32::WHITE.gamma_multiply(labels_alpha));
    }
    let gt = ground_truth(doc.annotation(), shown.frame);
    let (topo, hovered_node) = topology_ui(cx, t, hover_in_image, layers.effective_opacity(Layer::GwrTopology) > 0.0);
    draw_overlay(&painter, &[&shown.overlay, &gt, &topo], layers, view, |p| t.screen_from_image(view, pos2(p)));
    let v = cx.view;
    if (v.last_view_on_screen, v.hover_in_image, v.hovered_node) != (Some(view), hover_in_image, hovered_node) {
        out.send(ViewCommand::FrameViewShown { rect: view, hover_in_image, hovered_node });
    }
    if let Some(color) = picking {
        out.extend(eyedropper_ui(ui, &response, &painter, cx, color, view, t));
    } else if annotating && cx.view.annotate.skin_mode {
        out.extend(crate::panels::skin_paint_view::skin_paint_view_ui(ui, &response, &painter, cx, view, t));
    } else if annotating {
        out.extend(crate::panels::annotate_view::annotate_view_ui(ui, &response, &painter, cx, view, t));
    }
    out
}

/// The GWR topology to draw: the network being trained, else the viewer's
/// model (then with this frame's BMU and union); the hovered node is kept.
fn topology_ui(cx: &ViewerContext, t: ViewTransform, hover_in_image: Option<Pos2>, visible: bool) -> (Overlay, Option<usize>) {
    let live = cx.training.live.as_ref().filter(|_| cx.training.running());
    let (network, normalization, frame_size, verdict) = match (live, cx.gwr) {
        (Some((n, f, s)), _) => (n, f, *s, None),
        (None, Some(m)) => {
            (&m.network, &m.normalization, m.frame_size, cx.doc.and_then(|d| d.shown.as_ref()).and_then(|s| s.analysis.gwr.as_ref()))
        }
        (None, None) => return (Overlay::default(), None),
    };
    if !visible {
        return (Overlay::default(), None);
    }
    let topo = Topology { network, normalization, frame_size };
    let hovered = hover_in_image.and_then(|p| topo.node_at(image_pos(p), 6.0 / t.screen_per_image_px));
    (topology_overlay(&topo, verdict, cx.view.node_colour, hovered), hovered)
}

fn draw_textures(painter: &egui::Painter, tex: &FrameTextures, layers: &LayerSettings, image_rect: Rect) {
    let uv = Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0));
    for (layer, handle) in [
        (Layer::Frame, &tex.frame),
        (Layer::SkinRaw, &tex.skin_raw.handle),
        (Layer::SkinClean, &tex.skin_clean.handle),
        (Layer::ObjectMasks, &tex.objects.handle),
    ] {
        let a = layers.effective_opacity(layer);
        if a > 0.0 {
            painter.image(handle.id(), image_rect, uv, Color32::WHITE.gamma_multiply(a));
        }
    }
}

/// Shapes layer by layer, then every visible label on a dark backing,
/// placed as the core places them (no overlaps, leaders, a drop order).
fn draw_overlay(painter: &egui::Painter, overlays: &[&Overlay], layers: &LayerSettings, view: Rect, to_screen: impl Fn(ImagePos) -> Pos2) {
    let mut labels = Vec::new();
    for (layer, p) in Overlay::merged(overlays) {
        let a = layers.effective_opacity(*layer);
        if a <= 0.0 {
            continue;
        }
        let faded = |c: &deixis::overlay::Rgba| color32(c.gamma_multiply(a));
        match p {
            Primitive::Polyline { points_in_image, closed, width_pt, color } => {
                let pts: Vec<Pos2> = points_in_image.iter().map(|&q| to_screen(q)).collect();
                let stroke = Stroke::new(*width_pt, faded(color));
                painter.add(if *closed { Shape::closed_line(pts, stroke) } else { Shape::line(pts, stroke) });
            }
            Primitive::Rect { min_in_image, max_in_image, width_pt, color, fill } => {
                let r = Rect::from_min_max(to_screen(*min_in_image), to_screen(*max_in_image));
                painter.rect_filled(r, 0.0, faded(fill));
                painter.rect_stroke(r, 0.0, Stroke::new(*width_pt, faded(color)), StrokeKind::Middle);
            }
            Primitive::Dot { centre_in_image, radius_pt, color } => {
                painter.circle_filled(to_screen(*centre_in_image), *radius_pt, faded(color));
            }
            Primitive::Label { at_in_image, text, color } => labels.push((*layer, to_screen(*at_in_image), text, faded(color))),
        }
    }
    if layers.labels {
        draw_labels(painter, &labels, view);
    }
}

fn draw_labels(painter: &egui::Painter, labels: &[(Layer, Pos2, &String, Color32)], view: Rect) {
    use deixis::overlay::labels::{place_labels, LabelBox, OutRect};
    const PAD: f32 = 2.0;
    let font = egui::FontId::proportional(12.0);
    let galleys: Vec<_> = labels.iter().map(|(_, _, text, color)| painter.layout_no_wrap((*text).clone(), font.clone(), *color)).collect();
    let boxes: Vec<LabelBox> = labels
        .iter()
        .zip(&galleys)
        .map(|((layer, at, ..), g)| LabelBox {
            anchor: [at.x - PAD, at.y - PAD],
            size: [g.size().x + 2.0 * PAD, g.size().y + 2.0 * PAD],
            layer: *layer,
        })
        .collect();
    let bounds = OutRect { min: [view.min.x, view.min.y], max: [view.max.x, view.max.y] };
    for placed in place_labels(&boxes, &[], bounds) {
        let (_, _, _, color) = labels[placed.index];
        if let Some((from, to)) = placed.leader {
            painter.line_segment([Pos2::new(from[0] + PAD, from[1] + PAD), Pos2::new(to[0], to[1])], Stroke::new(1.0, color));
        }
        let r = Rect::from_min_max(Pos2::new(placed.rect.min[0], placed.rect.min[1]), Pos2::new(placed.rect.max[0], placed.rect.max[1]));
        painter.rect_filled(r, 2.0, Color32::from_black_alpha(170));
        painter.galley(r.min + Vec2::splat(PAD), galleys[placed.index].clone(), color);
    }
}

/// Dragging a rectangle while the eyedropper is on sets the colour's ranges.
fn eyedropper_ui(
    ui: &egui::Ui,
    response: &egui::Response,
    painter: &egui::Painter,
    cx: &ViewerContext,
    color: usize,
    view: Rect,
    t: ViewTransform,
) -> Commands {
    let mut out = Commands::default();
    let mut start = cx.view.pick_start_in_image;
    if response.drag_started() {
        start = ui.input(|i| i.pointer.press_origin()).map(|p| t.image_from_screen(view, p));
        out.send(ViewCommand::SetPickStart(start));
    }
    let current = ui.input(|i| i.pointer.interact_pos()).map(|p| t.image_from_screen(view, p));
    if let (Some(a), Some(b)) = (start, current) {
        let r = Rect::from_two_pos(t.screen_from_image(view, a), t.screen_from_image(view, b));
        painter.rect_stroke(r, 0.0, Stroke::new(1.5, Color32::WHITE), StrokeKind::Outside);
        if response.drag_stopped() {
            out.send(ViewCommand::SetPickStart(None));
            let q = Rect::from_two_pos(a, b);
            let c = |v: f32| v.max(0.0).round() as u32;
            out.send(SettingsCommand::PickRanges {
                color,
                rect_in_image: [c(q.min.x), c(q.min.y), c(q.max.x).max(c(q.min.x) + 1), c(q.max.y).max(c(q.min.y) + 1)],
            });
        }
    }
    painter.text(
        view.left_top() + Vec2::new(8.0, 8.0),
        egui::Align2::LEFT_TOP,
        "eyedropper: drag over the object",
        egui::FontId::proportional(14.0),
        Color32::WHITE,
    );
    out
}
