//! The viewer's live mode (`deixis view --live SPEC`) on ffmpeg's lavfi
//! test sources: the newest frame shown, pause with tuning of the frozen
//! frame, recording that opens as a recording on stop, a source that goes
//! away and reconnecting; a snapshot of a paused session.
#![cfg(feature = "app")]

mod common;

use std::time::{Duration, Instant};

use common::app::{harness, snap};
use deixis_viewer::command::{DocumentCommand, JobCommand, LiveAction, PathPurpose, SettingsCommand, ViewCommand};
use deixis_viewer::state::settings::Settings;
use deixis_viewer::DeixisApp;
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;

fn live(spec: &str) -> Harness<'static, DeixisApp> {
    let app = DeixisApp::on_live(Settings::default(), spec, None).unwrap_or_else(|e| panic!("{spec}: {e}"));
    harness(app)
}

/// Steps the UI for `ms` milliseconds of wall time.
fn run_for(h: &mut Harness<'_, DeixisApp>, ms: u64) {
    let end = Instant::now() + Duration::from_millis(ms);
    while Instant::now() < end {
        h.step();
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Steps until `done` holds (at most 30 s).
fn run_until(h: &mut Harness<'_, DeixisApp>, what: &str, done: impl Fn(&DeixisApp) -> bool) {
    let end = Instant::now() + Duration::from_secs(30);
    while !done(h.state()) {
        assert!(Instant::now() < end, "not in time: {what}");
        h.step();
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn shown_frame(app: &DeixisApp) -> usize {
    app.doc.as_ref().and_then(|d| d.shown.as_ref()).map_or(0, |s| s.frame)
}

fn captured(app: &DeixisApp) -> usize {
    app.doc.as_ref().and_then(|d| d.live_feed()).map_or(0, |l| l.status.counts.captured)
}

fn messages(app: &DeixisApp) -> String {
    app.messages.items.iter().map(|m| m.text.clone()).collect::<Vec<_>>().join("\n")
}

#[test]
fn a_live_source_shows_its_newest_frame_and_pause_freezes_it_for_tuning() {
    let mut h = live("lavfi:testsrc2=size=320x240:rate=30");
    let first = shown_frame(h.state());
    run_until(&mut h, "frames arrive", |a| shown_frame(a) >= first + 8);
    h.get_by_label_contains("live · 320×240 at 30 frames/s");
    assert!(h.query_by_label("|◀").is_none(), "no transport buttons in live mode");
    assert!(h.state().doc.as_ref().is_some_and(|d| d.is_live() && d.scan.is_none()), "no timeline scan");

    h.get_by_label("❚❚ Pause").click();
    run_until(&mut h, "paused", |a| a.doc.as_ref().and_then(|d| d.live_feed()).is_some_and(|l| l.status.paused));
    // A frame analysed as the pause came in may still arrive.
    run_for(&mut h, 150);
    let (frozen, seen) = (shown_frame(h.state()), captured(h.state()));
    run_until(&mut h, "capture goes on while paused", |a| captured(a) >= seen + 8);
    assert_eq!(shown_frame(h.state()), frozen, "paused: the view stays");
    h.get_by_label_contains("paused (capture goes on)");

    // Tuning while paused analyses the frozen frame again.
    let generation = h.state().doc.as_ref().map_or(0, |d| d.generation);
    let mut p = h.state().settings.params.clone();
    p.skin.theta *= 2.0;
    h.state_mut().apply(SettingsCommand::SetParams(Box::new(p)));
    run_until(&mut h, "the frozen frame re-analysed", |a| a.doc.as_ref().is_some_and(|d| d.generation > generation && d.is_fresh()));
    assert_eq!(shown_frame(h.state()), frozen);

    // Annotating is for recordings; exporting the frame shown works.
    h.state_mut().apply(ViewCommand::ToggleAnnotate);
    assert!(!h.state().view.annotate.on && messages(h.state()).contains("record it"), "{}", messages(h.state()));
    let dir = common::temp_dir("app-live-export");
    let png = dir.join("live.png");
    h.state_mut().apply(JobCommand::UsePath(PathPurpose::ExportFrame, png.clone()));
    run_until(&mut h, "the frame exported", |a| a.export.is_none());
    assert_eq!(image::open(&png).map(|i| i.height()).ok(), Some(240), "{}", messages(h.state()));

    h.get_by_label("▶ Go live").click();
    run_until(&mut h, "live again", |a| shown_frame(a) > frozen + 5);
}

#[test]
fn a_recorded_session_opens_as_a_recording_when_recording_stops() {
    let dir = common::temp_dir("app-live-record");
    let mut h = live("lavfi:testsrc2=size=160x120:rate=30");
    let file = dir.join("session.mkv");
    h.state_mut().apply(JobCommand::UsePath(PathPurpose::RecordLive, file.clone()));
    let recording = |a: &DeixisApp| a.doc.as_ref().and_then(|d| d.live_feed()).is_some_and(|l| l.status.recording.is_some());
    run_until(&mut h, "recording", recording);
    let from = captured(h.state());
    run_until(&mut h, "30 frames recorded", |a| captured(a) >= from + 30);
    h.get_by_label_contains("● recording to");
    h.get_by_label("■ Stop recording").click();
    run_until(&mut h, "the recording opens", |a| a.doc.as_ref().is_some_and(|d| !d.is_live()));
    assert!(h.state_mut().settle(Duration::from_secs(60)));
    let d = h.state().doc.as_ref().unwrap();
    assert_eq!(d.path.as_deref(), Some(file.as_path()));
    assert!(d.frames() >= 20, "{} frames recorded", d.frames());
    assert!(messages(h.state()).contains("recorded to"), "{}", messages(h.state()));
    let partial: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().filter(|e| e.path() != file).collect();
    assert!(partial.is_empty(), "no temporary files left: {partial:?}");
}

#[test]
fn a_source_that_goes_away_keeps_its_last_frame_and_reconnects() {
    let mut h = live("lavfi:testsrc2=size=160x120:rate=30:duration=0.5");
    run_until(&mut h, "the source ends", |a| messages(a).contains("the source ended"));
    let last = shown_frame(h.state());
    assert!(last > 0 && h.state().doc.as_ref().is_some_and(|d| d.shown.is_some()), "the last frame stays");
    h.get_by_label_contains("source gone");
    h.get_by_label("⟳ Reconnect").click();
    run_until(&mut h, "frames again", |a| a.doc.as_ref().and_then(|d| d.live_feed()).is_some_and(|l| l.status.ended.is_none()));
    h.state_mut().apply(DocumentCommand::Live(LiveAction::Pause(false)));
    run_until(&mut h, "a frame of the new connection", |a| captured(a) > 3);
}

#[test]
fn snapshot_of_a_paused_live_session() {
    // SMPTE bars do not change from frame to frame, so the picture is fixed.
    let mut h = live("lavfi:smptebars=size=640x480:rate=30");
    h.get_by_label("❚❚ Pause").click();
    run_for(&mut h, 200);
    // Re-analysed untracked: the same result whatever frame froze.
    let p = h.state().settings.params.clone();
    h.state_mut().apply(SettingsCommand::SetParams(Box::new(p)));
    common::app::settle(&mut h);
    snap(&mut h, "live_paused_smptebars");
}
