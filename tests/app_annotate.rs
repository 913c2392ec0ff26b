//! Annotation in the viewer: drawing, resizing and deleting boxes, undo and
//! redo, pointing intervals with `[` and `]` and by dragging band ends, and
//! durability (autosave, a failed write). egui_kittest on wgpu, off-screen.
#![cfg(feature = "app")]

mod common;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::app::snap;
use deixis::annotation::doc::AnnotationDoc;
use deixis::annotation::editor::AUTOSAVE_DELAY;
use deixis_viewer::command::DocumentCommand;
use deixis_viewer::state::settings::Settings;
use deixis_viewer::DeixisApp;
use egui::{Modifiers, Pos2};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;

/// A recording without annotation in a folder of its own.
fn fresh_recording(name: &str) -> PathBuf {
    // A fixed folder (no process id): its path is in the snapshots.
    let dir = std::env::temp_dir().join(format!("deixis-ui-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let src = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("datasets/reenactment/amb1_o2_r1_m.scenario.json");
    let dst = dir.join("rec.scenario.json");
    std::fs::copy(src, &dst).unwrap();
    dst
}

/// `autosave`: whether edits are written after the usual delay (snapshot
/// tests turn it off so the unsaved marker does not depend on timing).
fn harness(path: &Path, autosave: bool) -> Harness<'static, DeixisApp> {
    let mut app = DeixisApp::on_path(Settings::default(), path, 100).unwrap();
    if !autosave {
        app.doc.as_mut().unwrap().editor.autosave_delay = Duration::from_secs(3600);
    }
    let mut h = common::app::harness(app);
    // Open the annotation section and switch the mode on, as a user would.
    h.get_by_label("Annotation").click();
    h.run_steps(2);
    h.get_by_label("✎ annotate").click();
    h.run_steps(2);
    assert!(h.state().view.annotate.on);
    h
}

fn screen(h: &Harness<'_, DeixisApp>, x: f32, y: f32) -> Pos2 {
    let app = h.state();
    app.view.transform.screen_from_image(app.view.last_view_on_screen.unwrap(), Pos2::new(x, y))
}

fn drag(h: &mut Harness<'_, DeixisApp>, from: Pos2, to: Pos2) {
    h.hover_at(from);
    h.run_steps(1);
    h.drag_at(from);
    h.run_steps(1);
    h.hover_at(from + (to - from) * 0.5);
    h.run_steps(1);
    h.hover_at(to);
    h.run_steps(1);
    h.drop_at(to);
    h.run_steps(2);
}

fn boxes(h: &Harness<'_, DeixisApp>) -> Vec<[f64; 4]> {
    h.state().doc.as_ref().unwrap().annotation().objects.iter().map(|o| <[f64; 4]>::from(o.bbox)).collect()
}

#[test]
fn draw_resize_delete_undo_redo() {
    let path = fresh_recording("annotate-boxes");
    let mut h = harness(&path, false);
    assert!(boxes(&h).is_empty());
    let (a, b) = (screen(&h, 100.0, 600.0), screen(&h, 180.0, 690.0));
    drag(&mut h, a, b);
    let drawn = boxes(&h);
    assert_eq!(drawn.len(), 1, "one box drawn");
    let [x1, y1, x2, y2] = drawn[0];
    assert!((x1 - 100.0).abs() <= 2.0 && (y1 - 600.0).abs() <= 2.0 && (x2 - 180.0).abs() <= 2.0 && (y2 - 690.0).abs() <= 2.0, "{drawn:?}");
    assert_eq!(h.state().doc.as_ref().unwrap().annotation().objects[0].color, "red");
    assert_eq!(h.state().view.annotate.selected_box, Some(0));
    h.remove_cursor();
    h.run_steps(1);
    snap(&mut h, "annotate_box_drawn");
    // The south-east handle, 30 px right and 20 px down.
    let (se, to) = (screen(&h, x2 as f32, y2 as f32), screen(&h, x2 as f32 + 30.0, y2 as f32 + 20.0));
    drag(&mut h, se, to);
    let [rx1, ry1, rx2, ry2] = boxes(&h)[0];
    assert!((rx1, ry1) == (x1, y1) && (rx2 - x2 - 30.0).abs() <= 2.0 && (ry2 - y2 - 20.0).abs() <= 2.0, "{:?}", boxes(&h));
    // Moving from inside, then a shift-nudge of 10 px.
    let (inside, moved) = (screen(&h, 130.0, 650.0), screen(&h, 150.0, 650.0));
    drag(&mut h, inside, moved);
    assert!((boxes(&h)[0][0] - (x1 + 20.0)).abs() <= 2.0, "{:?}", boxes(&h));
    let before_nudge = boxes(&h)[0];
    h.key_press_modifiers(Modifiers::SHIFT, egui::Key::ArrowLeft);
    h.run_steps(1);
    assert_eq!(boxes(&h)[0][0], before_nudge[0] - 10.0);
    assert_eq!(h.state().doc.as_ref().unwrap().requested, 100, "arrows nudge the box, not the frame");
    h.key_press(egui::Key::Delete);
    h.run_steps(2);
    assert!(boxes(&h).is_empty(), "deleted");
    h.key_press_modifiers(Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(1);
    let nudged = [before_nudge[0] - 10.0, before_nudge[1], before_nudge[2] - 10.0, before_nudge[3]];
    assert_eq!(boxes(&h), vec![nudged], "undo brings it back");
    h.key_press_modifiers(Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(1);
    assert_eq!(boxes(&h)[0], before_nudge, "one more undo: before the nudge");
    h.key_press_modifiers(Modifiers::COMMAND | Modifiers::SHIFT, egui::Key::Z);
    h.key_press_modifiers(Modifiers::COMMAND | Modifiers::SHIFT, egui::Key::Z);
    h.run_steps(1);
    assert!(boxes(&h).is_empty(), "redo twice: deleted again");
}

#[test]
fn brackets_mark_a_pointing_interval_and_its_end_drags_on_the_timeline() {
    let path = fresh_recording("annotate-interval");
    let mut h = harness(&path, false);
    let (a, b) = (screen(&h, 300.0, 600.0), screen(&h, 380.0, 690.0));
    drag(&mut h, a, b);
    h.state_mut().apply(DocumentCommand::GoTo(30));
    h.run_steps(1);
    h.key_press(egui::Key::OpenBracket);
    h.run_steps(1);
    h.state_mut().apply(DocumentCommand::GoTo(80));
    h.run_steps(1);
    h.key_press(egui::Key::CloseBracket);
    h.run_steps(2);
    let ivs = h.state().doc.as_ref().unwrap().annotation().intervals.clone();
    assert_eq!(ivs.len(), 1);
    assert_eq!((ivs[0].object.as_str(), ivs[0].first, ivs[0].last), ("red", 30, 80));
    // Frame 80 on screen before the picture is taken.
    assert!(h.state_mut().settle(Duration::from_secs(60)));
    h.remove_cursor();
    h.run_steps(3);
    common::app::snap_timeline(&mut h, "annotate_interval_band");
    // Drag the interval's end from frame 80 to frame 120 on the band.
    let bar = h.get_by_label("timeline").rect();
    let frames = h.state().doc.as_ref().unwrap().frames() as f32;
    let x_of = |f: f32| bar.left() + 70.0 + (bar.width() - 70.0) * f / frames;
    let y = bar.top() + 12.0 + 5.0;
    drag(&mut h, Pos2::new(x_of(81.0), y), Pos2::new(x_of(120.5), y));
    let iv = &h.state().doc.as_ref().unwrap().annotation().intervals[0];
    assert_eq!((iv.first, iv.last), (30, 120), "the band's end followed the pointer");
}

fn wait_autosave(h: &mut Harness<'_, DeixisApp>) {
    let t = Instant::now();
    while t.elapsed() < AUTOSAVE_DELAY + Duration::from_millis(400) {
        h.run_steps(1);
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn edits_reach_the_disk_after_the_autosave_delay_and_a_failed_write_keeps_the_old_file() {
    let path = fresh_recording("annotate-durable");
    let sidecar = deixis::annotation::doc::sidecar_path(&path);
    let mut h = harness(&path, true);
    let (a, b) = (screen(&h, 100.0, 600.0), screen(&h, 180.0, 690.0));
    drag(&mut h, a, b);
    assert!(h.state().doc.as_ref().unwrap().editor.is_unsaved());
    assert!(h.query_by_label("● unsaved").is_some(), "the marker shows");
    wait_autosave(&mut h);
    let on_disk = AnnotationDoc::load(&sidecar).unwrap();
    assert_eq!(on_disk.objects.len(), 1, "the edit is on disk without an explicit save");
    assert!(!h.state().doc.as_ref().unwrap().editor.is_unsaved());
    // The next write fails: the temporary file's place is taken.
    let before = std::fs::read(&sidecar).unwrap();
    let blocker = sidecar.with_file_name(format!(".{}.tmp-{}", sidecar.file_name().unwrap().to_string_lossy(), std::process::id()));
    std::fs::create_dir_all(blocker.join("x")).unwrap();
    h.key_press(egui::Key::Delete);
    h.run_steps(1);
    wait_autosave(&mut h);
    assert_eq!(std::fs::read(&sidecar).unwrap(), before, "the previous file is intact");
    let app = h.state();
    assert!(app.doc.as_ref().unwrap().editor.is_unsaved(), "the edit is kept, still unsaved");
    assert!(app.messages.items.iter().any(|m| m.text.contains("previous file is unchanged")), "{:?}", app.messages.items);
    std::fs::remove_dir_all(&blocker).unwrap();
    h.key_press_modifiers(Modifiers::COMMAND, egui::Key::S);
    h.run_steps(2);
    assert!(AnnotationDoc::load(&sidecar).unwrap().objects.is_empty(), "Ctrl+S writes it");
}

#[test]
fn detector_proposals_are_accepted_with_one_click() {
    let path = fresh_recording("annotate-propose");
    let mut h = harness(&path, true);
    let found = h.state().doc.as_ref().unwrap().shown.as_ref().unwrap().analysis.objects.clone();
    assert!(!found.is_empty());
    let label = format!("accept {}", found[0].color);
    h.get_by_label(&label).click();
    h.run_steps(2);
    let a = h.state().doc.as_ref().unwrap().annotation();
    assert_eq!(a.objects.len(), 1);
    assert_eq!((a.objects[0].color.as_str(), a.objects[0].bbox), (found[0].color.as_str(), found[0].bbox));
}
