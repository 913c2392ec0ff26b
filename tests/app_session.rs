//! The viewer's state without rendering: the remembered session, and bad
//! input turned into messages (never a panic, nothing lost).
#![cfg(feature = "app")]

mod common;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use deixis::overlay::layers::Layer;
use deixis::recording::{Recording, RecordingError, RecordingInfo};
use deixis_viewer::command::{DocumentCommand, JobCommand, PathPurpose, SettingsCommand, ViewCommand};
use deixis_viewer::jobs::open::{Opened, OpenedRecording};
use deixis_viewer::state::settings::Settings;
use deixis_viewer::{DeixisApp, Launch};

const WAIT: Duration = Duration::from_secs(120);

fn scenario() -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("datasets/reenactment/amb2_o3_r2_li5.scenario.json")
}

fn errors(app: &DeixisApp) -> String {
    app.messages.items.iter().map(|m| m.text.clone()).collect::<Vec<_>>().join("\n")
}

#[test]
fn the_last_session_comes_back() {
    let dir = common::temp_dir("session");
    let settings_path = dir.join("session.json");
    let launch = |path: Option<PathBuf>| Launch { path, settings_path: Some(settings_path.clone()), ..Launch::default() };
    let mut app = DeixisApp::new(launch(Some(scenario())));
    assert!(app.settle(WAIT));
    assert!(!app.doc.as_ref().unwrap().annotation().objects.is_empty(), "the sidecar annotation is loaded");
    app.apply(DocumentCommand::GoTo(40));
    let mut layers = app.settings.layers.clone();
    layers.style_mut(Layer::Hull).visible = false;
    layers.style_mut(Layer::SkinRaw).opacity = 0.25;
    app.apply(SettingsCommand::SetLayers(layers));
    let mut params = app.settings.params.clone();
    params.skin.theta = 7.0;
    app.apply(SettingsCommand::SetParams(Box::new(params)));
    assert!(app.settle(WAIT));
    app.save_settings();
    drop(app);
    let mut again = DeixisApp::new(launch(None));
    assert!(again.settle(WAIT));
    let doc = again.doc.as_ref().unwrap();
    assert_eq!(doc.path.as_deref(), Some(scenario().as_path()));
    assert_eq!(doc.requested, 40);
    assert_eq!(doc.shown.as_ref().unwrap().frame, 40);
    assert!(!again.settings.layers.style(Layer::Hull).visible);
    assert_eq!(again.settings.layers.style(Layer::SkinRaw).opacity, 0.25);
    assert_eq!(again.settings.params.skin.theta, 7.0);
    assert_eq!(again.settings.recent.first(), Some(&scenario()));
    assert!(errors(&again).is_empty(), "{}", errors(&again));
    // A broken session file: defaults and a message, the file left alone.
    std::fs::write(&settings_path, "{ broken").unwrap();
    let app = DeixisApp::new(launch(None));
    assert!(errors(&app).contains("session.json"), "{}", errors(&app));
    assert_eq!(std::fs::read_to_string(&settings_path).unwrap(), "{ broken");
}

#[test]
fn named_parameter_sets_save_and_load() {
    let dir = common::temp_dir("param-sets");
    let mut app = DeixisApp::on_sample(Settings { parameter_sets_dir: Some(dir.to_path_buf()), ..Settings::default() }, 0);
    app.settings.params.intention.max_angle_deg = 33.0;
    app.apply(SettingsCommand::SaveParameterSet("sharp tips".into()));
    assert!(dir.join("sharp tips.json").exists(), "{}", errors(&app));
    app.apply(SettingsCommand::ResetParams);
    assert_eq!(app.settings.params.intention.max_angle_deg, 40.0);
    assert_eq!(app.parameter_sets(), vec!["sharp tips".to_string()]);
    app.apply(SettingsCommand::LoadParameterSet("sharp tips".into()));
    assert_eq!(app.settings.params.intention.max_angle_deg, 33.0);
    app.apply(SettingsCommand::SaveParameterSet("../escape".into()));
    assert!(errors(&app).contains("not a usable name"), "{}", errors(&app));
    assert!(app.settle(WAIT));
}

#[test]
fn bad_files_become_messages() {
    let dir = common::temp_dir("bad-files");
    let mut app = DeixisApp::on_sample(Settings::default(), 0);
    let garbage = dir.join("model.json");
    std::fs::write(&garbage, "not a model").unwrap();
    app.apply(JobCommand::UsePath(PathPurpose::LoadGwr, garbage.clone()));
    assert!(errors(&app).contains("model.json"), "{}", errors(&app));
    assert!(app.gwr.is_none());
    let newer = dir.join("newer.json");
    std::fs::write(&newer, r#"{"format":"deixis-gwr-model","version":99}"#).unwrap();
    app.apply(JobCommand::UsePath(PathPurpose::LoadGwr, newer));
    assert!(errors(&app).contains("version"), "{}", errors(&app));
    let params = dir.join("params.json");
    std::fs::write(&params, r#"{"skin":{"theta":-3}}"#).unwrap();
    app.apply(JobCommand::UsePath(PathPurpose::LoadParams, params));
    assert!(errors(&app).contains("skin.theta"), "{}", errors(&app));
    assert_eq!(app.settings.params.skin.theta, 5.0, "bad parameters are not applied");
    app.apply(JobCommand::UsePath(PathPurpose::LoadSkin, dir.join("missing-skin.json")));
    assert!(errors(&app).contains("missing-skin.json"), "{}", errors(&app));
    let fake_video = dir.join("notes.mp4");
    std::fs::write(&fake_video, "just text").unwrap();
    app.apply(JobCommand::UsePath(PathPurpose::Open, fake_video));
    app.settle(WAIT);
    assert!(errors(&app).contains("notes.mp4"), "{}", errors(&app));
    assert!(app.doc.as_ref().unwrap().title.contains("sample"), "the open recording stays");
    let n = app.messages.items.len();
    app.apply(ViewCommand::Dismiss(0));
    assert_eq!(app.messages.items.len(), n - 1);
}

/// Claims 20 frames, delivers 8.
struct EndsEarly {
    info: RecordingInfo,
    inner: Arc<dyn Recording>,
}

impl Recording for EndsEarly {
    fn info(&self) -> &RecordingInfo {
        &self.info
    }
    fn source(&self) -> String {
        "short.avi".into()
    }
    fn frame(&self, n: usize) -> deixis::recording::FrameResult {
        if n >= 8 {
            return Err(RecordingError::EndsEarly { path: "short.avi".into(), frame: n, reason: "end of file".into() });
        }
        self.inner.frame(n)
    }
}

#[test]
fn a_recording_that_ends_early_is_reported_and_the_app_goes_on() {
    let s = deixis_viewer::jobs::open::sample();
    let mut info = s.recording.info().clone();
    info.frames = 20;
    let rec: Arc<dyn Recording> = Arc::new(EndsEarly { info, inner: s.recording });
    let mut app = DeixisApp::on_sample(Settings::default(), 0);
    let opened = OpenedRecording {
        path: None,
        title: "short.avi".into(),
        recording: rec,
        annotation: None,
        annotation_path: None,
        annotation_error: None,
    };
    app.opened(Opened::Recording(Box::new(opened)), 3);
    app.settle(WAIT);
    app.apply(DocumentCommand::GoTo(12));
    assert!(!app.settle(WAIT), "frame 12 cannot be shown");
    let e = errors(&app);
    assert!(e.contains("frame 12") && e.contains("short.avi"), "{e}");
    assert!(e.contains("timeline stopped at frame 8"), "{e}");
    app.apply(DocumentCommand::GoTo(5));
    assert!(app.settle(Duration::from_secs(5)) || app.doc.as_ref().unwrap().is_fresh());
    assert_eq!(app.doc.as_ref().unwrap().shown.as_ref().unwrap().frame, 5, "earlier frames still show");
}

#[test]
fn annotations_export_and_import_as_csv_and_json() {
    use deixis::annotation::editor::Edit;
    use deixis::geometry::BoxPx;
    let dir = common::temp_dir("annotation-io");
    let mut app = DeixisApp::on_path(Settings::default(), &scenario(), 0).unwrap();
    assert!(app.settle(WAIT));
    let original = app.doc.as_ref().unwrap().annotation().clone();
    app.apply(JobCommand::UsePath(PathPurpose::ExportAnnotationCsv, dir.join("table.csv")));
    app.apply(JobCommand::UsePath(PathPurpose::ExportAnnotationJson, dir.join("doc.json")));
    assert!(dir.join("table.csv").exists() && dir.join("doc.json").exists(), "{}", errors(&app));
    // Change it, then bring the exported versions back (each one undo step).
    app.apply(DocumentCommand::Annotate { edit: Edit::RemoveBox { index: 0 }, group: None });
    assert_ne!(app.doc.as_ref().unwrap().annotation(), &original);
    app.apply(JobCommand::UsePath(PathPurpose::ImportAnnotationJson, dir.join("doc.json")));
    assert_eq!(app.doc.as_ref().unwrap().annotation(), &original);
    app.apply(DocumentCommand::Annotate { edit: Edit::SetBox { index: 0, bbox: BoxPx::new(1.0, 1.0, 9.0, 9.0) }, group: None });
    app.apply(JobCommand::UsePath(PathPurpose::ImportAnnotationCsv, dir.join("table.csv")));
    let back = app.doc.as_ref().unwrap().annotation();
    assert_eq!((&back.objects, &back.intervals), (&original.objects, &original.intervals), "{}", errors(&app));
    app.apply(DocumentCommand::Undo);
    assert_eq!(app.doc.as_ref().unwrap().annotation().objects[0].bbox, BoxPx::new(1.0, 1.0, 9.0, 9.0), "an import is undoable");
    // A CSV without this configuration: a message, nothing changes.
    std::fs::write(dir.join("other.csv"), std::fs::read_to_string(dir.join("table.csv")).unwrap().replace("amb2_o3_r2_li5", "amb9_zz"))
        .unwrap();
    let before = app.doc.as_ref().unwrap().annotation().clone();
    app.apply(JobCommand::UsePath(PathPurpose::ImportAnnotationCsv, dir.join("other.csv")));
    assert_eq!(app.doc.as_ref().unwrap().annotation(), &before);
    assert!(errors(&app).contains("no row for configuration \"amb2_o3_r2_li5\""), "{}", errors(&app));
}

/// In an image folder, a truncated frame is an error naming its file when
/// shown, a mark on the timeline, and the scan goes on to the other frames.
/// Four frames of the sample scene as JPEGs, frame `broken` cut to a third.
fn folder_with_a_truncated_frame(name: &str, broken: usize) -> common::TempDir {
    let dir = common::temp_dir(name);
    let frame = deixis::synth::scene::render(&deixis::synth::scene::Scene::sample());
    for k in 0..4 {
        frame.save(dir.join(format!("f{k}.jpg"))).unwrap();
    }
    let path = dir.join(format!("f{broken}.jpg"));
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() / 3]).unwrap();
    dir
}

#[test]
fn an_unreadable_image_frame_is_marked_and_the_others_go_on() {
    let dir = folder_with_a_truncated_frame("unreadable-frame", 2);
    let mut app = DeixisApp::on_path(Settings::default(), &dir, 0).unwrap();
    app.settle(WAIT);
    let deadline = std::time::Instant::now() + WAIT;
    while !app.doc.as_ref().unwrap().scan.as_ref().unwrap().done && std::time::Instant::now() < deadline {
        app.settle(Duration::from_millis(50));
        std::thread::sleep(Duration::from_millis(20));
    }
    let scan = app.doc.as_ref().unwrap().scan.as_ref().unwrap();
    assert!(scan.done, "the scan finishes");
    assert_eq!(scan.unreadable, [2]);
    assert!(scan.verdicts[3].is_some(), "the frame after it was scanned");
    let e = errors(&app);
    assert!(e.contains("f2.jpg") && e.contains("ends early"), "{e}");
    app.apply(DocumentCommand::GoTo(2));
    assert!(!app.settle(Duration::from_secs(10)), "frame 2 cannot be shown");
    assert!(errors(&app).contains("f2.jpg"));
    app.apply(DocumentCommand::GoTo(3));
    app.settle(WAIT);
    assert_eq!(app.doc.as_ref().unwrap().shown.as_ref().unwrap().frame, 3);
}

/// The scan waits while the viewer waits for its frame, but not for a
/// frame that cannot be read: opened on one, the timeline still fills.
#[test]
fn an_unreadable_frame_on_screen_does_not_hold_the_scan() {
    let dir = folder_with_a_truncated_frame("unreadable-first", 1);
    let mut app = DeixisApp::on_path(Settings::default(), &dir, 1).unwrap();
    let deadline = std::time::Instant::now() + WAIT;
    while !app.doc.as_ref().unwrap().scan.as_ref().is_some_and(|s| s.done) && std::time::Instant::now() < deadline {
        app.settle(Duration::from_millis(50));
        std::thread::sleep(Duration::from_millis(20));
    }
    let scan = app.doc.as_ref().unwrap().scan.as_ref().expect("a scan started");
    assert!(scan.done, "the scan finishes while the unreadable frame is on screen");
    assert_eq!(scan.unreadable, [1]);
    assert!(scan.verdicts[3].is_some());
}

#[test]
fn the_timeline_scan_stops_on_request_and_scans_again() {
    let dir = common::temp_dir("scan-cancel");
    let r = deixis::synth::reenact::paper_dataset(1).remove(60);
    let path = dir.join("r.scenario.json");
    std::fs::write(&path, r.scenario.to_json_pretty()).unwrap();
    let mut app = DeixisApp::on_path(Settings::default(), &path, 0).unwrap();
    let scanned = |app: &DeixisApp| app.doc.as_ref().unwrap().scan.as_ref().map_or(0, |s| s.scanned());
    let deadline = std::time::Instant::now() + WAIT;
    while scanned(&app) < 3 && std::time::Instant::now() < deadline {
        app.settle(Duration::from_millis(20));
    }
    app.apply(JobCommand::CancelScan);
    let at = scanned(&app);
    let scan = app.doc.as_ref().unwrap().scan.as_ref().unwrap();
    assert!(scan.done && scan.cancelled && at >= 3 && at < r.scenario.frames, "{at}");
    app.settle(Duration::from_millis(300));
    assert!(scanned(&app) <= at + 1, "no scan after cancel");
    assert!(app.doc.as_ref().unwrap().scan.as_ref().unwrap().cancelled, "a cancelled scan does not restart by itself");
    app.apply(JobCommand::RestartScan);
    let deadline = std::time::Instant::now() + WAIT;
    while !app.doc.as_ref().unwrap().scan.as_ref().is_some_and(|s| s.done) && std::time::Instant::now() < deadline {
        app.settle(Duration::from_millis(50));
    }
    let scan = app.doc.as_ref().unwrap().scan.as_ref().unwrap();
    assert!(scan.done && !scan.cancelled && scan.scanned() == r.scenario.frames);
}
