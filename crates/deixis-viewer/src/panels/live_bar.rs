//! The live bar, in place of the timeline for a live session: pause,
//! record, reconnect, and the session's status (frames per second
//! analysed, frames dropped, capture-to-display latency).

use crate::command::{Commands, DocumentCommand, JobCommand, LiveAction, PathPurpose};
use crate::context::ViewerContext;
use crate::state::document::Document;
use crate::state::live::LiveFeed;

pub fn live_bar_ui(ui: &mut egui::Ui, cx: &ViewerContext, doc: &Document, live: &LiveFeed) -> Commands {
    let mut out = Commands::default();
    let s = &live.status;
    ui.horizontal(|ui| {
        let b = |ui: &mut egui::Ui, text: &str, tip: &str| ui.button(text).on_hover_text(tip).clicked();
        if s.ended.is_some() {
            if b(ui, "⟳ Reconnect", "Open the source again") {
                out.send(DocumentCommand::Live(LiveAction::Reconnect));
            }
        } else if s.paused {
            if b(ui, "▶ Go live", "Show the newest frames again (Space)") {
                out.send(DocumentCommand::Live(LiveAction::Pause(false)));
            }
        } else if b(ui, "❚❚ Pause", "Freeze the view on this frame; capture goes on (Space)") {
            out.send(DocumentCommand::Live(LiveAction::Pause(true)));
        }
        if s.recording.is_some() {
            if b(ui, "■ Stop recording", "Finish the recording and open it as a recording") {
                out.send(DocumentCommand::Live(LiveAction::StopRecording));
            }
        } else if s.ended.is_none() && b(ui, "● Record…", "Write the raw stream to a video file") {
            out.send(DocumentCommand::Live(LiveAction::Record));
        }
        if let Some(p) = &live.recorded {
            if b(ui, "Open the recording", &p.display().to_string()) {
                out.send(JobCommand::UsePath(PathPurpose::Open, p.clone()));
            }
        }
        ui.separator();
        ui.label(state_text(doc, live));
        if cx.show_timings {
            ui.separator();
            ui.weak(timings_text(doc, live));
        }
    });
    out
}

/// What the session is doing, in words (no figures that change by the frame).
pub fn state_text(doc: &Document, live: &LiveFeed) -> String {
    let s = &live.status;
    let size = s.info.as_ref().map_or(String::new(), |i| {
        let fps = i.fps.map_or("unknown rate".to_string(), |f| format!("{f:.0} frames/s"));
        format!(" · {}×{} at {fps}", i.width, i.height)
    });
    let what = match (&s.ended, s.paused) {
        (Some(why), _) => format!("source gone ({why}); the last frame stays"),
        (None, true) => "paused (capture goes on)".to_string(),
        (None, false) if doc.shown.is_none() => "waiting for the first frame".to_string(),
        (None, false) => "live".to_string(),
    };
    let rec = s.recording.as_ref().map_or(String::new(), |p| format!(" · ● recording to {}", p.display()));
    format!("{what}{size}{rec}")
}

/// The figures: frame, rate analysed, latency, frames dropped before
/// analysis and analysed but not shown (a display slower than the
/// analysis), analysis time.
pub fn timings_text(doc: &Document, live: &LiveFeed) -> String {
    let s = &live.status;
    let frame = doc.shown.as_ref().map_or("no frame yet".to_string(), |p| format!("frame {}", p.frame));
    let latency = live.display_latency_ms.map_or("–".to_string(), |l| format!("{l:.0} ms"));
    let analysis = doc.shown.as_ref().map_or(String::new(), |p| format!(" · analysis {:.1} ms", p.analysis_ms));
    format!(
        "{frame} · {:.1} frames/s analysed · capture → display {latency} · {} of {} dropped · {} not shown{analysis}",
        s.analysed_fps, s.counts.dropped, s.counts.captured, s.superseded
    )
}
