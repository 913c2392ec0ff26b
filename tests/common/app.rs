//! Helpers of the viewer's tests: the one harness factory and the one set
//! of snapshot options every snapshot goes through, and small datasets.

use std::path::{Path, PathBuf};
use std::time::Duration;

use deixis::app::DeixisApp;
use egui_kittest::{Harness, SnapshotOptions};

/// The window size of whole-window tests.
pub const WINDOW: [f32; 2] = [1360.0, 860.0];

/// The one harness factory: `app` settled (frame and timeline computed,
/// timings hidden), drawn by `draw` (the whole window: `DeixisApp::ui_root`)
/// on the wgpu renderer.
pub fn harness_of(mut app: DeixisApp, size: [f32; 2], draw: fn(&mut egui::Ui, &mut DeixisApp)) -> Harness<'static, DeixisApp> {
    assert!(app.settle(Duration::from_secs(120)), "the frame and the timeline were not ready in time");
    app.show_timings = false;
    let mut h = Harness::builder().with_size(size).wgpu().with_context_setup(deixis::app::install_fonts).build_ui_state(draw, app);
    h.run_steps(3);
    h
}

/// The whole window.
pub fn harness(app: DeixisApp) -> Harness<'static, DeixisApp> {
    harness_sized(app, WINDOW)
}

pub fn harness_sized(app: DeixisApp, size: [f32; 2]) -> Harness<'static, DeixisApp> {
    harness_of(app, size, |ui, app| app.ui_root(ui))
}

/// The one set of snapshot options.
pub fn snap(h: &mut Harness<'_, DeixisApp>, name: &str) {
    if let Err(e) = h.try_snapshot_options(name, &SnapshotOptions::new().threshold(0.6)) {
        panic!("snapshot {name}: {e}");
    }
}

/// Steps the UI until the background threads delivered what it asked for.
pub fn settle(h: &mut Harness<'_, DeixisApp>) {
    h.run_steps(2);
    assert!(h.state_mut().settle(Duration::from_secs(120)), "not ready in time");
    h.run_steps(3);
}

/// Three annotated re-enacted a1 recordings in `$TMP/<folder>` (a fixed
/// path, no process id: it shows in snapshots).
pub fn tiny_dataset(folder: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(folder);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/reenactment");
    for name in ["amb1_o2_r1_li5", "amb1_o2_r1_m", "amb1_o2_r1_re5"] {
        for ext in [".scenario.json", ".scenario.json.deixis.json"] {
            std::fs::copy(src.join(format!("{name}{ext}")), dir.join(format!("{name}{ext}"))).unwrap();
        }
    }
    dir
}

/// Opens View › `item`.
pub fn view_menu(h: &mut Harness<'_, DeixisApp>, item: &str) {
    use egui_kittest::kittest::Queryable;
    h.get_by_label("View").click();
    h.run_steps(4);
    h.get_by_label(item).click();
    h.run_steps(4);
}
