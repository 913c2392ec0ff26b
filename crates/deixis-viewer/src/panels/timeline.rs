//! The timeline: transport buttons, a jump-to-frame field, and a scrub bar
//! with bands for the annotated pointing intervals and the frames where the
//! pointing array and the GWR returned a target, coloured by target.

use egui::{Color32, Pos2, Rect, Sense, Stroke, Vec2};

use crate::command::{Commands, DocumentCommand, JobCommand, ViewCommand};
use crate::context::ViewerContext;
use crate::jobs::scan::FrameVerdict;
use crate::overlays::color_for;
use crate::state::document::Document;
use crate::state::view::AnnotateState;
use deixis::annotation::editor::Edit;

const BAND_H: f32 = 10.0;
const LEGEND_W: f32 = 70.0;

pub fn timeline_ui(ui: &mut egui::Ui, cx: &ViewerContext) -> Commands {
    let mut out = Commands::default();
    let Some(doc) = cx.doc else {
        ui.label("Open a recording (File › Open, or drop a file here).");
        return out;
    };
    if let Some(live) = doc.live_feed() {
        return crate::panels::live_bar::live_bar_ui(ui, cx, doc, live);
    }
    ui.horizontal(|ui| {
        let b = |ui: &mut egui::Ui, text: &str, tip: &str| ui.button(text).on_hover_text(tip).clicked();
        if b(ui, "|◀", "First frame (Home)") {
            out.send(DocumentCommand::GoTo(0));
        }
        if b(ui, "◀◀", "Back 10 frames (Shift+←)") {
            out.send(DocumentCommand::StepBy(-10));
        }
        if b(ui, "‹", "Previous frame (←)") {
            out.send(DocumentCommand::StepBy(-1));
        }
        let play = if cx.playback.playing { "❚❚" } else { "▶" };
        if b(ui, play, "Play / pause (Space)") {
            out.send(DocumentCommand::TogglePlay);
        }
        if b(ui, "›", "Next frame (→)") {
            out.send(DocumentCommand::StepBy(1));
        }
        if b(ui, "▶▶", "Forward 10 frames (Shift+→)") {
            out.send(DocumentCommand::StepBy(10));
        }
        if b(ui, "▶|", "Last frame (End)") {
            out.send(DocumentCommand::GoTo(usize::MAX));
        }
        ui.separator();
        let mut n = doc.requested;
        let last = doc.frames().saturating_sub(1);
        let field = ui.add(egui::DragValue::new(&mut n).range(0..=last).prefix("frame "));
        if field.changed() {
            out.send(DocumentCommand::GoTo(n));
        }
        ui.label(format!("of {} · {:.0} frames/s · {}", doc.frames(), doc.info.fps, doc.recording.frame_name(doc.requested)));
        ui.separator();
        if let Some(c) = scan_status_ui(ui, doc) {
            out.send(c);
        }
        if cx.show_timings {
            status_ui(ui, doc);
        }
    });
    out.extend(scrub_bar_ui(ui, doc, &cx.view.annotate));
    out
}

fn status_ui(ui: &mut egui::Ui, doc: &Document) {
    if let Some(s) = &doc.shown {
        let stale = if doc.is_fresh() { "" } else { " · updating…" };
        ui.weak(format!("analysis {:.1} ms · draw data {:.1} ms{stale}", s.analysis_ms, s.present_ms));
    }
}

/// The timeline scan's progress with a stop button, or where it was
/// stopped with a button to scan again; nothing once it is complete.
fn scan_status_ui(ui: &mut egui::Ui, doc: &Document) -> Option<JobCommand> {
    let scan = doc.scan.as_ref()?;
    if !scan.done {
        ui.weak(format!("timeline {}/{}", scan.scanned(), doc.frames()));
        return ui.small_button("✕").on_hover_text("Stop the timeline scan").clicked().then_some(JobCommand::CancelScan);
    }
    if scan.cancelled {
        ui.weak(format!("timeline stopped at {}/{}", scan.scanned(), doc.frames()));
        return ui
            .small_button("scan again")
            .on_hover_text("Scan the timeline from the start")
            .clicked()
            .then_some(JobCommand::RestartScan);
    }
    None
}

/// A run of frames `[start, end)` drawn in one colour.
type Run = (usize, usize, Color32);

/// Runs of equal colours in a per-frame sequence (no per-frame copies).
fn runs(colors: impl Iterator<Item = Option<Color32>>) -> Vec<Run> {
    let mut out: Vec<Run> = Vec::new();
    for (f, c) in colors.enumerate() {
        match (c, out.last_mut()) {
            (Some(c), Some(last)) if last.1 == f && last.2 == c => last.1 = f + 1,
            (Some(c), _) => out.push((f, f + 1, c)),
            (None, _) => {}
        }
    }
    out
}

/// Frames whose file cannot be read.
const UNREADABLE: egui::Color32 = egui::Color32::from_rgb(230, 30, 30);

/// Frames where the skin source and the landmark source disagree.
const DISAGREE: egui::Color32 = egui::Color32::from_rgb(255, 120, 60);

/// Bands in order: label and the runs drawn in it.
fn bands(doc: &Document) -> Vec<(&'static str, Vec<Run>)> {
    // Annotated intervals are runs already.
    let a = doc.annotation();
    let annotated = a
        .intervals
        .iter()
        .filter_map(|iv| a.objects.iter().find(|o| o.color == iv.object).map(|o| (iv.first, iv.last + 1, color_for(&o.color))))
        .collect();
    let of = |pick: fn(&FrameVerdict) -> Option<&String>| -> Vec<Run> {
        doc.scan.as_ref().map_or_else(Vec::new, |scan| runs(scan.verdicts.iter().map(|v| v.as_ref().and_then(pick).map(|t| color_for(t)))))
    };
    let mut out = vec![("annotated", annotated), ("array", of(|v| v.array_target.as_ref()))];
    let gwr = of(|v| v.gwr_target.as_ref());
    if doc.shown.as_ref().is_some_and(|s| s.analysis.gwr.is_some()) || !gwr.is_empty() {
        out.push(("GWR", gwr));
    }
    let Some(scan) = doc.scan.as_ref() else { return out };
    if scan.verdicts.iter().flatten().any(|v| v.sources_disagree.is_some()) {
        let differ = runs(scan.verdicts.iter().map(|v| v.as_ref().and_then(|v| v.sources_disagree).filter(|&d| d).map(|_| DISAGREE)));
        out.push(("skin ≠ landmarks", differ));
    }
    if !scan.unreadable.is_empty() {
        let mut bad = vec![None; scan.verdicts.len()];
        for &f in &scan.unreadable {
            if let Some(b) = bad.get_mut(f) {
                *b = Some(UNREADABLE);
            }
        }
        out.push(("unreadable", runs(bad.into_iter())));
    }
    out
}

fn scrub_bar_ui(ui: &mut egui::Ui, doc: &Document, annotate: &AnnotateState) -> Commands {
    let bands = bands(doc);
    let height = 14.0 + bands.len() as f32 * (BAND_H + 3.0);
    let (rect, response) = ui.allocate_exact_size(Vec2::new(ui.available_width(), height), Sense::click_and_drag());
    let response = response.on_hover_text("Click or drag to go to a frame");
    response.widget_info(|| egui::WidgetInfo::slider(true, doc.requested as f64, "timeline"));
    let painter = ui.painter_at(rect);
    let bar = Rect::from_min_max(Pos2::new(rect.left() + LEGEND_W, rect.top()), rect.max);
    let frames = doc.frames().max(1);
    let x_of = |f: usize| bar.left() + bar.width() * f as f32 / frames as f32;
    painter.rect_filled(bar, 2.0, ui.visuals().extreme_bg_color);
    let text = ui.visuals().text_color();
    for (row, (label, band)) in bands.iter().enumerate() {
        let y = rect.top() + 12.0 + row as f32 * (BAND_H + 3.0);
        painter.text(Pos2::new(rect.left(), y + BAND_H / 2.0), egui::Align2::LEFT_CENTER, label, egui::FontId::proportional(11.0), text);
        for &(start, end, c) in band {
            painter.rect_filled(
                Rect::from_min_max(Pos2::new(x_of(start), y), Pos2::new(x_of(end).max(x_of(start) + 1.0), y + BAND_H)),
                0.0,
                c,
            );
        }
    }
    let x = x_of(doc.requested) + bar.width() / frames as f32 / 2.0;
    painter.line_segment([Pos2::new(x, rect.top()), Pos2::new(x, rect.bottom())], Stroke::new(2.0, ui.visuals().strong_text_color()));
    let mut out = Commands::default();
    let frame_at = |x: f32| ((x - bar.left()) / bar.width() * frames as f32).floor().clamp(0.0, (frames - 1) as f32) as usize;
    let band_y = rect.top() + 12.0..=rect.top() + 12.0 + BAND_H;
    if annotate.on && response.drag_started() {
        // An interval end under the pointer on the annotated band: drag it.
        let p = ui.input(|i| i.pointer.press_origin()).filter(|p| band_y.contains(&p.y));
        let grabbed = p.and_then(|p| {
            doc.annotation().intervals.iter().enumerate().find_map(|(i, iv)| {
                let near = |f: usize, end: bool| (x_of(f + end as usize) - p.x).abs() <= 5.0;
                if near(iv.first, false) {
                    Some((i, true))
                } else {
                    near(iv.last, true).then_some((i, false))
                }
            })
        });
        if let Some((interval, first_end)) = grabbed {
            out.send(ViewCommand::BeginBandDrag { interval, first_end });
        }
    }
    if let (Some((index, first_end, group)), Some(p)) = (annotate.band_drag, response.interact_pointer_pos()) {
        if let Some(iv) = doc.annotation().intervals.get(index) {
            let f = frame_at(p.x);
            let (first, last) = if first_end { (f.min(iv.last), iv.last) } else { (iv.first, f.max(iv.first)) };
            if (first, last) != (iv.first, iv.last) {
                out.send(DocumentCommand::Annotate { edit: Edit::SetInterval { index, first, last }, group: Some(group) });
            }
        }
        if response.drag_stopped() {
            out.send(ViewCommand::EndBandDrag);
        }
        return out;
    }
    if response.clicked() || response.dragged() {
        if let Some(p) = response.interact_pointer_pos() {
            let f = frame_at(p.x);
            if f != doc.requested {
                out.send(DocumentCommand::GoTo(f));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_join_equal_neighbours_and_skip_gaps() {
        let (r, g) = (Color32::RED, Color32::GREEN);
        let seq = [None, Some(r), Some(r), Some(g), None, Some(g)];
        assert_eq!(runs(seq.into_iter()), vec![(1, 3, r), (3, 4, g), (5, 6, g)]);
    }
}
