//! Helpers of the viewer's tests: the one harness factory and the one set
//! of snapshot options every snapshot goes through, and small datasets.

use std::path::{Path, PathBuf};
use std::time::Duration;

use deixis_viewer::DeixisApp;
use egui_kittest::{Harness, SnapshotOptions};

/// The window size of whole-window tests.
pub const WINDOW: [f32; 2] = [1200.0, 760.0];

/// The one harness factory: `app` settled (frame and timeline computed,
/// timings hidden), drawn by `draw` (the whole window: `DeixisApp::ui_root`)
/// on the wgpu renderer.
pub fn harness_of(mut app: DeixisApp, size: [f32; 2], draw: fn(&mut egui::Ui, &mut DeixisApp)) -> Harness<'static, DeixisApp> {
    assert!(app.settle(Duration::from_secs(120)), "the frame and the timeline were not ready in time");
    app.show_timings = false;
    let mut h = Harness::builder().with_size(size).wgpu().with_context_setup(deixis_viewer::install_fonts).build_ui_state(draw, app);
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

/// Snapshots are kept at half the rendered size (each pixel the mean of a
/// 2×2 block, 8-bit palette-free PNG): a quarter of the pixels, and far less
/// sensor noise to store, so the history stays small.
pub const SNAPSHOT_SCALE_DOWN: u32 = 2;

/// `image` shrunk by [`SNAPSHOT_SCALE_DOWN`] with a box filter (integer,
/// deterministic).
pub fn shrink(image: &image::RgbaImage) -> image::RgbaImage {
    let k = SNAPSHOT_SCALE_DOWN;
    let (w, h) = (image.width() / k, image.height() / k);
    image::RgbaImage::from_fn(w, h, |x, y| {
        let mut sum = [0u32; 4];
        for dy in 0..k {
            for dx in 0..k {
                let p = image.get_pixel(x * k + dx, y * k + dy).0;
                (0..4).for_each(|c| sum[c] += p[c] as u32);
            }
        }
        image::Rgba(sum.map(|v| ((v + k * k / 2) / (k * k)) as u8))
    })
}

/// The one set of snapshot options, on the shrunk render.
pub fn snap(h: &mut Harness<'_, DeixisApp>, name: &str) {
    let image = h.render().unwrap_or_else(|e| panic!("snapshot {name}: cannot render: {e}"));
    compare(&image, name);
}

/// [`snap`] of the frame view only (layer tests: the panels are in the
/// whole-window snapshots already).
pub fn snap_frame_view(h: &mut Harness<'_, DeixisApp>, name: &str) {
    let view = h.state().view.last_view_on_screen.unwrap_or_else(|| panic!("snapshot {name}: no frame view drawn"));
    snap_region(h, name, view);
}

/// [`snap`] of the window below the frame view: the timeline and its bands.
pub fn snap_timeline(h: &mut Harness<'_, DeixisApp>, name: &str) {
    let view = h.state().view.last_view_on_screen.unwrap_or_else(|| panic!("snapshot {name}: no frame view drawn"));
    let screen = h.ctx.content_rect();
    snap_region(h, name, egui::Rect::from_min_max(egui::pos2(screen.min.x, view.max.y), screen.max));
}

/// [`snap`] of one region of the window, in points (the interaction's
/// panel, not the whole window: smaller files, and unrelated panels do not
/// break the snapshot).
pub fn snap_region(h: &mut Harness<'_, DeixisApp>, name: &str, region: egui::Rect) {
    let image = h.render().unwrap_or_else(|e| panic!("snapshot {name}: cannot render: {e}"));
    let ppp = h.ctx.pixels_per_point();
    let px = |v: f32| (v * ppp).round().max(0.0) as u32;
    let (x, y) = (px(region.min.x).min(image.width()), px(region.min.y).min(image.height()));
    let (w, hgt) = (px(region.width()).min(image.width() - x), px(region.height()).min(image.height() - y));
    compare(&image::imageops::crop_imm(&image, x, y, w, hgt).to_image(), name);
}

fn compare(image: &image::RgbaImage, name: &str) {
    if let Err(e) = egui_kittest::try_image_snapshot_options(
        &shrink(image),
        name,
        &SnapshotOptions::new().threshold(0.6).output_path(concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/snapshots")),
    ) {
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
    let src = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("datasets/reenactment");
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
