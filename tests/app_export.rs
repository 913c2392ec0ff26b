//! File › Export frame… and Export clip… in the viewer: a background job
//! with progress in the menu bar and a cancel button; the UI keeps running.
#![cfg(feature = "app")]

mod common;

use std::time::{Duration, Instant};

use common::app::harness;
use deixis_viewer::command::{JobCommand, PathPurpose};
use deixis_viewer::state::settings::Settings;
use deixis_viewer::DeixisApp;
use egui_kittest::kittest::Queryable;

fn at_pointing_frame() -> (DeixisApp, std::ops::RangeInclusive<usize>) {
    let a = deixis_viewer::jobs::open::sample().annotation.unwrap();
    let i = &a.intervals[0];
    (DeixisApp::on_sample(Settings::default(), i.first + 12), i.first..=i.last)
}

fn last_message(app: &DeixisApp) -> String {
    app.messages.items.last().map(|m| m.text.clone()).unwrap_or_default()
}

#[test]
fn the_clip_under_the_cursor_is_exported_in_the_background_and_the_frame_as_png() {
    let dir = common::temp_dir("app-export");
    let (app, interval) = at_pointing_frame();
    let mut h = harness(app);
    let clip = dir.join("clip.mp4");
    h.state_mut().apply(JobCommand::UsePath(PathPurpose::ExportClip, clip.clone()));
    h.run_steps(2);
    assert!(h.state().export.is_some(), "the export runs");
    h.get_by_label("Cancel export");
    // The UI keeps running while the job writes: count passes until done.
    let start = Instant::now();
    let mut passes = 0;
    while h.state().export.is_some() {
        assert!(start.elapsed() < Duration::from_secs(120), "the export ends");
        h.step();
        passes += 1;
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(passes > 5, "the UI ran {passes} passes during the export");
    let msg = last_message(h.state());
    let frames = interval.end() - interval.start() + 1;
    assert!(msg.contains(&format!("exported {frames} frames")) && msg.contains("clip.mp4"), "{msg}");
    let rec = deixis::recording::open(&clip).unwrap();
    assert_eq!((rec.info().frames, rec.info().width), (frames, 700));

    let png = dir.join("frame.png");
    h.state_mut().apply(JobCommand::UsePath(PathPurpose::ExportFrame, png.clone()));
    let start = Instant::now();
    while h.state().export.is_some() && start.elapsed() < Duration::from_secs(60) {
        h.step();
    }
    assert!(last_message(h.state()).contains("exported 1 frame to"), "{}", last_message(h.state()));
    assert_eq!(image::open(&png).unwrap().height(), 950);
}

#[test]
fn a_cancelled_export_leaves_no_video_and_bad_paths_are_messages() {
    let dir = common::temp_dir("app-export-cancel");
    let (app, _) = at_pointing_frame();
    let mut h = harness(app);
    h.state_mut().apply(JobCommand::UsePath(PathPurpose::ExportClip, dir.join("notes.txt")));
    let start = Instant::now();
    while h.state().export.is_some() && start.elapsed() < Duration::from_secs(30) {
        h.step();
    }
    let msg = last_message(h.state());
    assert!(msg.contains("export failed") && msg.contains("notes.txt") && msg.contains("not a render output"), "{msg}");

    let clip = dir.join("clip.mp4");
    h.state_mut().apply(JobCommand::UsePath(PathPurpose::ExportClip, clip.clone()));
    h.run_steps(2);
    h.get_by_label("Cancel export").click();
    let start = Instant::now();
    while h.state().export.is_some() && start.elapsed() < Duration::from_secs(60) {
        h.step();
    }
    assert!(last_message(h.state()).contains("export cancelled"), "{}", last_message(h.state()));
    assert!(!clip.exists() && deixis::render::video::partial_files(&clip).is_empty(), "no half-written video");
}
