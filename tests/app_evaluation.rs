//! The evaluation window on a tiny dataset: the tables per class for the
//! array and the GWR, a cell's frames, jumping to one, and export.
#![cfg(feature = "app")]

mod common;

use std::time::{Duration, Instant};

use common::app::{snap, view_menu};
use deixis_viewer::command::{DocumentCommand, JobCommand, PathPurpose};
use deixis_viewer::state::settings::Settings;
use deixis_viewer::DeixisApp;
use egui_kittest::kittest::Queryable;

#[test]
fn the_tables_appear_and_a_cell_lists_frames_to_jump_to() {
    let dir = common::app::tiny_dataset("deixis-ui-eval-dataset");
    let app = DeixisApp::on_path(Settings::default(), &dir, 0).unwrap();
    let mut h = common::app::harness_sized(app, [1360.0, 900.0]);
    view_menu(&mut h, "Evaluation…");
    assert!(h.state().evaluation.open);
    // A small grid: one threshold, 5 epochs.
    h.state_mut().evaluation.setup.thresholds = "0.9".into();
    h.state_mut().evaluation.setup.epochs = "5".into();
    h.get_by_label("run the evaluation").click();
    h.run_steps(1);
    let t = Instant::now();
    while h.state().evaluation.running() && t.elapsed() < Duration::from_secs(300) {
        h.run_steps(1);
        std::thread::sleep(Duration::from_millis(10));
    }
    let (report, _) = h.state().evaluation.result.as_ref().expect("a report");
    let tp = report.array.as_ref().unwrap().table.counts["a1"].tp;
    assert!(tp > 0 && report.gwr.as_ref().is_some_and(|g| g.len() == 1));
    h.run_steps(2);
    // The a1 row's array TP count: click it.
    h.get_all_by_label(&tp.to_string()).next().unwrap().click();
    h.run_steps(2);
    let e = &h.state().evaluation;
    assert_eq!(e.frames.len(), tp, "the cell lists its frames");
    let target = e.frames[3];
    h.remove_cursor();
    h.run_steps(1);
    snap(&mut h, "evaluation_tables");
    h.state_mut().apply(DocumentCommand::OpenEntryAt { entry: target.recording, frame: target.frame });
    assert!(h.state_mut().settle(Duration::from_secs(60)));
    let doc = h.state().doc.as_ref().unwrap();
    assert_eq!(doc.requested, target.frame);
    assert!(doc.path.as_ref().unwrap().to_string_lossy().contains(&h.state().evaluation.result.as_ref().unwrap().1[target.recording].name));
    let out = common::temp_dir("ui-eval-out");
    for (p, f) in
        [(PathPurpose::ExportEvalMarkdown, "r.md"), (PathPurpose::ExportEvalCsv, "r.csv"), (PathPurpose::ExportEvalJson, "r.json")]
    {
        h.state_mut().apply(JobCommand::UsePath(p, out.join(f)));
        assert!(std::fs::metadata(out.join(f)).unwrap().len() > 100, "{f}");
    }
    let csv = std::fs::read_to_string(out.join("r.csv")).unwrap();
    assert!(csv.contains("array,a1,") && csv.contains("gwr,a1,0.9,5"), "{csv}");
}
