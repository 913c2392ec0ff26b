//! Teaching the skin model by painting in the viewer: strokes on a frame
//! with a strong warm cast fix its skin layer, the Cb/Cr plane shows the
//! painted pixels, undo removes a stroke, and the labels (and the taught
//! model) survive a restart. egui_kittest on wgpu, off-screen.
#![cfg(feature = "app")]

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use common::app::snap;
use deixis::annotation::skin_labels::{labels_dir, Brush};
use deixis::geometry::Point;
use deixis::overlay::layers::{Layer, LayerSettings};
use deixis::synth::light::standard_conditions;
use deixis::vision::skin::ChromaNormalization;
use deixis::vision::skin_train::{load_masked_images, score_labelled, train_skin_model, MaskedImage};
use deixis_viewer::command::{DocumentCommand, StrokeStep};
use deixis_viewer::state::settings::Settings;
use deixis_viewer::DeixisApp;
use egui::Pos2;
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;

/// A folder with frame 0 under a strong warm cast, the truth, and a base
/// model with the paper's raw Cb/Cr trained on frames 1–11.
fn setup(name: &str) -> Option<(PathBuf, PathBuf, MaskedImage)> {
    let nico = common::nico_dir()?;
    let items = load_masked_images(&nico.join("skin/images"), &nico.join("skin/masks")).expect("frames");
    let root = std::env::temp_dir().join(format!("deixis-ui-{name}"));
    let _ = std::fs::remove_dir_all(&root);
    let rec = root.join("cast");
    std::fs::create_dir_all(&rec).unwrap();
    let warm = standard_conditions().into_iter().find(|c| c.name == "warm_clipped").unwrap();
    let frame = items[0].under(&warm);
    frame.image.save(rec.join("frame0.png")).unwrap();
    let rest: Vec<&MaskedImage> = items[1..].iter().collect();
    let base = root.join("base.json");
    deixis::vision::skin_file::save(&train_skin_model(&rest, ChromaNormalization::None, 1.0), &base).unwrap();
    Some((rec, base, frame))
}

fn settings() -> Settings {
    let mut s = Settings { layers: LayerSettings::only(Layer::SkinRaw), ..Default::default() };
    s.layers.style_mut(Layer::SkinLabels).visible = true;
    s
}

fn harness(rec: &Path, base: &Path) -> Harness<'static, DeixisApp> {
    let mut app = DeixisApp::on_path(settings(), rec, 0).unwrap();
    app.show_timings = false;
    app.load_skin(base);
    let mut h = common::app::harness(app);
    common::app::settle(&mut h);
    h.get_by_label("Annotation").click();
    h.run_steps(2);
    h.get_by_label("✎ annotate").click();
    h.run_steps(2);
    h.get_by_label("skin").click();
    h.run_steps(2);
    assert!(h.state().view.annotate.skin_mode);
    h
}

fn stroke(h: &mut Harness<'_, DeixisApp>, brush: Brush, radius_px: f64, at: (f64, f64)) {
    let app = h.state_mut();
    app.view.annotate.brush = brush;
    app.view.annotate.brush_radius_px = radius_px;
    for step in [StrokeStep::Begin, StrokeStep::Paint(Point::new(at.0, at.1)), StrokeStep::End] {
        app.apply(DocumentCommand::SkinStroke(step));
    }
    common::app::settle(h);
}

/// The deepest pixel of the truth (last survivor of erosion).
fn deepest(frame: &MaskedImage) -> (f64, f64) {
    let mut m = frame.skin_mask();
    while m.erode(3, 3).count_ones() > 0 {
        m = m.erode(3, 3);
    }
    let (w, h) = (m.width(), m.height());
    let (x, y) = (0..h).flat_map(|y| (0..w).map(move |x| (x, y))).find(|&(x, y)| m.get(x, y)).unwrap();
    (x as f64, y as f64)
}

fn skin_iou(h: &Harness<'_, DeixisApp>, frame: &MaskedImage) -> f64 {
    let s = h.state().doc.as_ref().unwrap().shown.as_ref().unwrap();
    score_labelled(frame, &s.analysis.skin).iou
}

/// One skin stroke in the hand, four not-skin strokes where the base model is wrong.
const NOT_SKIN_AT: [(f64, f64); 4] = [(470.0, 250.0), (330.0, 250.0), (120.0, 620.0), (600.0, 820.0)];

#[test]
fn skin_teach_strokes_fix_a_cast_frame_and_undo_removes_one() {
    let Some((rec, base, frame)) = setup("teach") else { return };
    let mut h = harness(&rec, &base);
    let before = skin_iou(&h, &frame);
    common::app::snap_frame_view(&mut h, "skin_teach_before");
    stroke(&mut h, Brush::Skin, 10.0, deepest(&frame));
    for p in NOT_SKIN_AT {
        stroke(&mut h, Brush::NotSkin, 25.0, p);
    }
    let after = skin_iou(&h, &frame);
    let app = h.state();
    let teach = &app.doc.as_ref().unwrap().teach;
    let (agree_before, agree_after) = teach.agreement.expect("agreement readout");
    eprintln!("cast frame skin IoU {before:.3} → {after:.3}; labels agree {agree_before:.3} → {agree_after:.3}");
    assert!(teach.taught.is_some() && after > before + 0.3 && after >= 0.75, "IoU {before} → {after}");
    assert!(agree_after > agree_before);
    h.get_by_label("Pixel").scroll_to_me();
    snap(&mut h, "skin_teach_after");
    // Undo takes the last stroke back, and the model is taught again.
    let labelled = |h: &Harness<'_, DeixisApp>| {
        let m = h.state().doc.as_ref().unwrap().teach.labels.frame(0).unwrap().clone();
        m.as_raw().iter().filter(|&&v| v == 0).count()
    };
    let n = labelled(&h);
    h.state_mut().apply(DocumentCommand::Undo);
    common::app::settle(&mut h);
    assert!(labelled(&h) < n, "undo removed the stroke");
    h.state_mut().apply(DocumentCommand::Redo);
    common::app::settle(&mut h);
    assert_eq!(labelled(&h), n);
}

#[test]
fn skin_teach_cbcr_plane_shows_the_painted_pixels() {
    let Some((rec, base, frame)) = setup("teach-plane") else { return };
    let mut h = harness(&rec, &base);
    stroke(&mut h, Brush::Skin, 10.0, deepest(&frame));
    stroke(&mut h, Brush::NotSkin, 25.0, NOT_SKIN_AT[0]);
    let plane = h.get_by_label_contains("Taught skin model").rect();
    let r = egui::Rect::from_min_size(Pos2::new(plane.min.x, plane.max.y), egui::Vec2::splat(256.0));
    let image = h.render().expect("renders");
    let ppp = h.ctx.pixels_per_point();
    let crop =
        image::imageops::crop_imm(&image, (r.min.x * ppp) as u32, (r.min.y * ppp) as u32, (256.0 * ppp) as u32, (256.0 * ppp) as u32)
            .to_image();
    let green = crop.pixels().filter(|p| p.0[1] > 200 && p.0[0] < 120 && p.0[2] < 160).count();
    assert!(green > 20, "painted skin points on the plane: {green}");
    common::app::snap_region(&mut h, "skin_teach_cbcr", r);
}

#[test]
fn labels_and_the_taught_model_survive_a_restart() {
    let Some((rec, base, frame)) = setup("teach-restart") else { return };
    let mut h = harness(&rec, &base);
    stroke(&mut h, Brush::Skin, 10.0, deepest(&frame));
    for p in NOT_SKIN_AT {
        stroke(&mut h, Brush::NotSkin, 25.0, p);
    }
    let taught_iou = skin_iou(&h, &frame);
    h.state_mut().apply(DocumentCommand::SaveAnnotation);
    assert!(labels_dir(&rec).join("frame0.png").exists(), "labels written");
    h.state_mut().apply(DocumentCommand::SaveTaughtModel);
    h.state_mut().apply(DocumentCommand::SaveAnnotation);
    drop(h);
    assert!(labels_dir(&rec).join("model.json").exists());
    // A new viewer on the same recording with the same base model.
    let mut app = DeixisApp::on_path(settings(), &rec, 0).unwrap();
    app.load_skin(&base);
    let mut h = common::app::harness(app);
    common::app::settle(&mut h);
    std::thread::sleep(Duration::from_millis(50));
    common::app::settle(&mut h);
    let d = h.state().doc.as_ref().unwrap();
    assert_eq!(d.teach.labels.labelled_frames(), vec![0]);
    assert!(d.teach.taught.is_some());
    let again = skin_iou(&h, &frame);
    assert!((again - taught_iou).abs() < 0.02, "{again} vs {taught_iou}");
}
