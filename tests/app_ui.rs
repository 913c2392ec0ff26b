//! Headless tests of the viewer: egui_kittest on the wgpu renderer,
//! off-screen (in CI on Mesa's software Vulkan driver). Every harness comes
//! from `harness()`, every snapshot through `snap()` with one set of options.
#![cfg(feature = "app")]

mod common;

use std::time::Duration;

use common::app::{harness, harness_of, harness_sized, settle, snap};
use deixis::overlay::layers::{Layer, LayerSettings};
use deixis_viewer::state::settings::Settings;
use deixis_viewer::DeixisApp;
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;

/// A frame of the built-in sample inside its first pointing interval.
fn pointing_frame() -> usize {
    let a = deixis_viewer::jobs::open::sample().annotation.unwrap();
    a.intervals[0].first + 12
}

fn sample_with(layers: LayerSettings) -> DeixisApp {
    DeixisApp::on_sample(Settings { layers, ..Settings::default() }, pointing_frame())
}

/// A small GWR trained on the sample's own pointing frames (5 epochs).
fn sample_gwr(dir: &std::path::Path) -> std::path::PathBuf {
    use deixis::gwr::features_file::{FeatureRow, FeatureSet};
    use deixis::gwr::model_file::GwrModel;
    use deixis::gwr::params::GwrParams;
    use deixis::gwr::train::{train, Control};
    let s = deixis_viewer::jobs::open::sample();
    let a = s.annotation.unwrap();
    let analyzer = deixis::pipeline::Analyzer::new(Default::default(), deixis::vision::skin::builtin_model());
    let mut tracker = deixis::pipeline::Tracker::new();
    let mut rows = Vec::new();
    for (n, img) in s.recording.frames(0..s.recording.info().frames) {
        let fa = tracker.step(&analyzer, &img.unwrap());
        let (Some(t), Some(h)) = (a.target_at(n), fa.hand.as_ref()) else { continue };
        if let (Some(f), Some(alpha)) = (&h.features, h.alpha_smoothed_deg) {
            let b = t.bbox;
            rows.push(FeatureRow {
                features: vec![alpha, f.centroid.x, f.centroid.y, f.fingertip.x, f.fingertip.y],
                bbox: [b.x1, b.y1, b.x2, b.y2],
            });
        }
    }
    let set = FeatureSet { rows, frame_size: Some([700, 950]) };
    let normalization = set.normalization();
    let data = set.to_train_data(&normalization, [700, 950]).unwrap();
    let params = GwrParams { epochs: 5, ..Default::default() };
    let trained = train(&data, &params, &mut |_, _| Control::Continue, None).unwrap();
    let model = GwrModel { params, normalization, frame_size: [700, 950], network: trained.network, history: trained.history };
    let path = dir.join("sample-gwr.json");
    model.save(&path).unwrap();
    path
}

#[test]
fn whole_window_on_the_synthetic_frame_with_every_layer() {
    let mut h = harness(sample_with(LayerSettings::all_on()));
    let d = h.state().doc.as_ref().unwrap();
    assert!(d.is_fresh() && d.shown.as_ref().unwrap().analysis.array.is_some(), "the sample frame points");
    snap(&mut h, "window_sample_all_layers");
}

#[test]
fn each_layer_alone() {
    let dir = common::temp_dir("layers");
    let gwr = sample_gwr(&dir);
    for layer in Layer::ALL {
        let mut app = sample_with(LayerSettings::only(layer));
        app.load_gwr(&gwr);
        let mut h = harness_sized(app, [1100.0, 760.0]);
        if layer == Layer::Gwr {
            assert!(h.state().doc.as_ref().unwrap().shown.as_ref().unwrap().analysis.gwr.is_some(), "the GWR layer has a verdict to draw");
        }
        let name = format!("layer_{}", serde_json::to_string(&layer).unwrap().trim_matches('"'));
        common::app::snap_frame_view(&mut h, &name);
    }
}

/// The draw primitives of every layer on the sample's pointing frame, in
/// image coordinates, as the analysis worker's present step makes them (the
/// ground truth and the GWR topology as the frame view adds them): one text
/// golden per layer in `tests/golden/overlays/`, renewed with `UPDATE_GOLDEN=1`.
#[test]
fn overlay_primitives_of_each_layer_match_their_golden_files() {
    use deixis::overlay::topology::{topology_overlay, NodeColour, Topology};
    use deixis::overlay::{ground_truth, Primitive};
    let dir = common::temp_dir("overlay-goldens");
    let gwr = sample_gwr(&dir);
    let mut app = sample_with(LayerSettings::all_on());
    app.load_gwr(&gwr);
    assert!(app.settle(Duration::from_secs(120)));
    let doc = app.doc.as_ref().unwrap();
    let shown = doc.shown.as_ref().unwrap();
    let model = app.gwr.as_ref().unwrap();
    let topo = Topology { network: &model.network, normalization: &model.normalization, frame_size: model.frame_size };
    let topology = topology_overlay(&topo, shown.analysis.gwr.as_ref(), NodeColour::Habituation, None);
    let gt = ground_truth(doc.annotation(), shown.frame);
    let all: Vec<_> = [&shown.overlay, &gt, &topology].into_iter().flat_map(|o| o.items.iter()).collect();
    let xy = |p: &deixis::overlay::ImagePos| format!("{:.2},{:.2}", p.x, p.y);
    let rgba = |c: &deixis::overlay::Rgba| format!("#{:02x}{:02x}{:02x}{:02x}", c.r(), c.g(), c.b(), c.a());
    let mut drawn = 0;
    for layer in Layer::ALL {
        let mut text = String::new();
        for (_, p) in all.iter().filter(|(l, _)| *l == layer) {
            let line = match p {
                Primitive::Polyline { points_in_image, closed, width_pt, color } => {
                    let pts: Vec<String> = points_in_image.iter().map(xy).collect();
                    format!("polyline closed={closed} width={width_pt:.2} color={} points={}", rgba(color), pts.join(" "))
                }
                Primitive::Rect { min_in_image, max_in_image, width_pt, color, fill } => format!(
                    "rect min={} max={} width={width_pt:.2} color={} fill={}",
                    xy(min_in_image),
                    xy(max_in_image),
                    rgba(color),
                    rgba(fill)
                ),
                Primitive::Dot { centre_in_image, radius_pt, color } => {
                    format!("dot centre={} radius={radius_pt:.2} color={}", xy(centre_in_image), rgba(color))
                }
                Primitive::Label { at_in_image, text, color } => {
                    format!("label at={} color={} text={text:?}", xy(at_in_image), rgba(color))
                }
            };
            text.push_str(&line);
            text.push('\n');
            drawn += 1;
        }
        let name = serde_json::to_string(&layer).unwrap();
        let path = format!("overlays/{}.txt", name.trim_matches('"'));
        // Texture layers (frame, masks, labels) and the landmarks (the sample
        // uses the skin source) draw no primitives here.
        let textures = [Layer::Frame, Layer::SkinRaw, Layer::SkinClean, Layer::ObjectMasks, Layer::SkinLabels, Layer::Landmarks];
        if textures.contains(&layer) {
            assert!(text.is_empty(), "{path}: {text}");
            continue;
        }
        assert!(!text.is_empty(), "{path}: the pointing frame draws this layer");
        common::check_golden_text(&path, &text);
    }
    assert!(drawn > 50, "the pointing frame draws every stage ({drawn} primitives)");
}

#[test]
fn whole_window_on_a_real_frame_with_every_layer() {
    let Some(nico) = common::nico_dir() else { return };
    let path = nico.join("skin/images/frame2.jpg");
    let mut app = DeixisApp::on_path(Settings { layers: LayerSettings::all_on(), ..Settings::default() }, &path, 0).unwrap();
    app.load_skin(&nico.join("reference-skin"));
    let mut h = harness(app);
    assert!(h.state().messages.items.is_empty(), "{:?}", h.state().messages.items);
    assert!(h.state().doc.as_ref().unwrap().shown.as_ref().unwrap().analysis.hand.is_some());
    snap(&mut h, "window_real_frame_all_layers");
}

#[test]
fn parameter_panel() {
    let mut h = harness_of(sample_with(LayerSettings::default()), [330.0, 1000.0], |ui, app| {
        deixis_viewer::panels::params_panel::params_panel_ui(ui, &app.context());
    });
    snap(&mut h, "parameter_panel");
}

#[test]
fn timeline_with_bands() {
    let mut h = harness_of(sample_with(LayerSettings::default()), [1200.0, 90.0], |ui, app| {
        deixis_viewer::panels::timeline::timeline_ui(ui, &app.context());
    });
    let scan = h.state().doc.as_ref().unwrap().scan.as_ref().unwrap();
    assert!(scan.done && scan.verdicts.iter().flatten().any(|v| v.array_target.is_some()), "the array band has targets");
    snap(&mut h, "timeline_bands");
}

fn skin_pixels(h: &Harness<'_, DeixisApp>) -> u64 {
    h.state().doc.as_ref().unwrap().shown.as_ref().unwrap().analysis.skin_raw.count_ones()
}

#[test]
fn moving_the_theta_slider_changes_the_skin_layer() {
    let mut h = harness(sample_with(LayerSettings::only(Layer::SkinRaw)));
    let before_px = skin_pixels(&h);
    let before = h.render().unwrap();
    h.get_all_by_label("Θ").next().unwrap().set_value_accesskit(400.0);
    settle(&mut h);
    assert_eq!(h.state().settings.params.skin.theta, 400.0);
    assert!(h.state().doc.as_ref().unwrap().is_fresh());
    let after_px = skin_pixels(&h);
    assert!(after_px < before_px, "a higher Θ keeps fewer skin pixels: {before_px} → {after_px}");
    assert!(h.render().unwrap() != before, "the skin layer is drawn anew");
    common::app::snap_frame_view(&mut h, "theta_400_skin_raw");
}

#[test]
fn toggling_a_layer_changes_the_picture() {
    let mut h = harness(sample_with(LayerSettings::default()));
    h.remove_cursor();
    h.run_steps(2);
    let before = h.render().unwrap();
    h.get_by_label("Convex hull").click();
    h.remove_cursor();
    h.run_steps(3);
    assert!(!h.state().settings.layers.style(Layer::Hull).visible);
    assert!(h.render().unwrap() != before, "the hull is gone from the picture");
    common::app::snap_frame_view(&mut h, "hull_hidden");
    h.get_by_label("Convex hull").click();
    h.remove_cursor();
    h.run_steps(3);
    assert!(h.state().settings.layers.style(Layer::Hull).visible);
}

#[test]
fn arrow_keys_step_and_shift_jumps_ten() {
    let mut h = harness(sample_with(LayerSettings::default()));
    let start = pointing_frame();
    h.key_press(egui::Key::ArrowRight);
    settle(&mut h);
    assert_eq!(h.state().doc.as_ref().unwrap().requested, start + 1);
    assert_eq!(h.state().doc.as_ref().unwrap().shown.as_ref().unwrap().frame, start + 1, "the new frame is on screen");
    h.key_press_modifiers(egui::Modifiers::SHIFT, egui::Key::ArrowRight);
    settle(&mut h);
    assert_eq!(h.state().doc.as_ref().unwrap().requested, start + 11);
    h.key_press(egui::Key::ArrowLeft);
    h.key_press(egui::Key::Home);
    settle(&mut h);
    assert_eq!(h.state().doc.as_ref().unwrap().requested, 0);
}

#[test]
fn the_eyedropper_sets_a_colour_range_from_the_dragged_pixels() {
    let mut h = harness(sample_with(LayerSettings::default()));
    // Open the objects section, then pick for green.
    h.get_by_label("Objects: HSV ranges").click();
    h.run_steps(2);
    let green = h.state().settings.params.objects.colors.iter().position(|c| c.name == "green").unwrap();
    let pick = h.get_all_by_label("eyedropper").nth(green).unwrap();
    pick.scroll_to_me();
    h.run();
    h.get_all_by_label("eyedropper").nth(green).unwrap().click();
    h.run_steps(2);
    assert_eq!(h.state().view.eyedropper, Some(green));
    // Drag over the middle of the green cube's ground-truth box.
    let app = h.state();
    let b = app.doc.as_ref().unwrap().annotation().objects.iter().find(|o| o.color == "green").unwrap().bbox;
    let view = app.view.last_view_on_screen.unwrap();
    let t = app.view.transform;
    let inset = |f: f64| (b.x1 + (b.x2 - b.x1) * f) as f32;
    let insety = |f: f64| (b.y1 + (b.y2 - b.y1) * f) as f32;
    let a = t.screen_from_image(view, egui::pos2(inset(0.3), insety(0.3)));
    let z = t.screen_from_image(view, egui::pos2(inset(0.7), insety(0.7)));
    h.hover_at(a);
    h.run_steps(1);
    h.drag_at(a);
    h.run_steps(1);
    h.hover_at(a + (z - a) * 0.5);
    h.run_steps(1);
    h.hover_at(z);
    h.run_steps(1);
    h.drop_at(z);
    settle(&mut h);
    let app = h.state();
    assert_eq!(app.view.eyedropper, None, "one pick, then off");
    let ranges = &app.settings.params.objects.colors[green].ranges;
    assert_ne!(ranges, &deixis::params::Params::default().objects.colors[green].ranges, "the range was set from the pixels");
    // The cube's own pixels are inside the new range, and it is still found.
    let shown = app.doc.as_ref().unwrap().shown.as_ref().unwrap();
    let px = shown.image.get_pixel(((b.x1 + b.x2) / 2.0) as u32, ((b.y1 + b.y2) / 2.0) as u32).0;
    let hsv = deixis::vision::color::rgb_to_hsv(px[0], px[1], px[2]);
    assert!(ranges.iter().any(|r| r.contains(hsv.h, hsv.s, hsv.v)), "{hsv:?} {ranges:?}");
    assert!(shown.analysis.objects.iter().any(|o| o.color == "green"));
}

#[test]
fn a_bad_file_shows_a_message_that_the_cross_dismisses() {
    // A fixed path: the message is in the snapshot.
    let bad = std::env::temp_dir().join("deixis-ui-test-broken-model.json");
    std::fs::write(&bad, "{").unwrap();
    let mut h = harness(sample_with(LayerSettings::default()));
    h.state_mut().load_gwr(&bad);
    h.run_steps(3);
    assert_eq!(h.state().messages.items.len(), 1);
    assert!(h.state().messages.items[0].text.contains("broken-model.json"));
    let frame_view = h.state().view.last_view_on_screen;
    common::app::snap_frame_view(&mut h, "message_strip");
    h.get_by_label("✕").click();
    h.run_steps(3);
    assert!(h.state().messages.items.is_empty(), "dismissed");
    assert_eq!(h.state().view.last_view_on_screen, frame_view, "messages float over the frame view");
}

#[test]
fn space_plays_and_pauses() {
    let mut h = harness(sample_with(LayerSettings::all_on()));
    let start = h.state().doc.as_ref().unwrap().requested;
    h.key_press(egui::Key::Space);
    h.run_steps(1);
    assert!(h.state().playback.playing);
    for _ in 0..5 {
        settle(&mut h);
    }
    let now = h.state().doc.as_ref().unwrap().requested;
    assert!(now > start, "playback advanced: {start} → {now}");
    h.key_press(egui::Key::Space);
    h.run_steps(1);
    assert!(!h.state().playback.playing);
}

#[test]
fn the_wheel_zooms_about_the_cursor_and_the_zoom_stays_across_frames() {
    let mut h = harness(sample_with(LayerSettings::default()));
    let view = h.state().view.last_view_on_screen.unwrap();
    let cursor = view.center() + egui::vec2(60.0, -40.0);
    let before = h.state().view.transform;
    let under = before.image_from_screen(view, cursor);
    h.hover_at(cursor);
    h.event(egui::Event::MouseWheel {
        unit: egui::MouseWheelUnit::Point,
        delta: egui::vec2(0.0, 120.0),
        phase: egui::TouchPhase::Move,
        source: egui::MouseWheelSource::Unknown,
        modifiers: egui::Modifiers::NONE,
    });
    h.run();
    let after = h.state().view.transform;
    assert!(after.screen_per_image_px > before.screen_per_image_px * 1.2, "{before:?} → {after:?}");
    assert!((after.image_from_screen(view, cursor) - under).length() < 1.0, "the pixel under the cursor stays");
    h.key_press(egui::Key::ArrowRight);
    settle(&mut h);
    assert_eq!(h.state().view.transform, after, "zoom and pan stay when the frame changes");
    h.key_press(egui::Key::F);
    h.run_steps(2);
    assert!(h.state().view.transform.keep_fitted);
}

#[derive(Debug)]
struct Dropped(std::path::PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &std::path::Path {
        &self.0
    }
    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

#[test]
fn a_dropped_file_is_opened() {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("datasets/reenactment/amb1_o2_r1_m.scenario.json");
    let mut h = harness(sample_with(LayerSettings::default()));
    h.input_mut().dropped_files.push(std::sync::Arc::new(Dropped(path.clone())));
    h.run_steps(2);
    settle(&mut h);
    assert_eq!(h.state().doc.as_ref().unwrap().path.as_deref(), Some(path.as_path()));
    assert!(!h.state().doc.as_ref().unwrap().annotation().objects.is_empty());
}

#[test]
fn without_a_file_dialog_the_app_offers_a_path_field() {
    use deixis_viewer::command::{JobCommand, PathPurpose};
    let mut h = harness(sample_with(LayerSettings::default()));
    h.state_mut().apply(JobCommand::ChoosePath(PathPurpose::Open));
    let t = std::time::Instant::now();
    // No desktop portal here: rfd answers "no file" at once.
    while h.state().view.path_prompt.is_none() && t.elapsed() < Duration::from_secs(20) {
        h.run_steps(1);
        std::thread::sleep(Duration::from_millis(20));
    }
    if h.state().view.path_prompt.is_none() {
        // A real dialog opened (a desktop session): nothing more to check here.
        return;
    }
    assert!(h.state().messages.items.iter().any(|m| m.text.contains("type the path")));
    let path =
        std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("datasets/reenactment/amb3_o2_r1_li1.scenario.json");
    let field = h.get_by_label("Open a recording or dataset:");
    field.focus();
    h.run_steps(1);
    h.get_by_label("Open a recording or dataset:").type_text(&path.display().to_string());
    h.run_steps(1);
    let typed = h.state().view.path_prompt.as_ref().map(|p| p.1.clone());
    assert_eq!(typed.as_deref(), Some(path.display().to_string().as_str()));
    h.get_by_label("OK").click();
    h.run_steps(2);
    settle(&mut h);
    assert_eq!(h.state().doc.as_ref().unwrap().path.as_deref(), Some(path.as_path()));
    assert!(h.state().view.path_prompt.is_none());
}

#[test]
fn a_solo_key_shows_one_layer_and_escape_ends_it() {
    let mut h = harness(sample_with(LayerSettings::default()));
    h.key_press(egui::Key::Num4);
    h.run_steps(2);
    assert_eq!(h.state().settings.layers.solo, Some(Layer::ObjectBoxes));
    common::app::snap_frame_view(&mut h, "solo_object_boxes");
    h.key_press(egui::Key::Escape);
    h.run_steps(2);
    assert_eq!(h.state().settings.layers.solo, None);
}

#[test]
fn dragging_on_the_timeline_scrubs() {
    let mut h = harness(sample_with(LayerSettings::default()));
    let bar = h.get_by_label("timeline").rect();
    let frames = h.state().doc.as_ref().unwrap().frames() as f32;
    // The bar starts after its 70-point legend.
    let x_of = |f: f32| bar.left() + 70.0 + (bar.width() - 70.0) * f / frames;
    let y = bar.center().y;
    h.hover_at(egui::pos2(x_of(20.5), y));
    h.drag_at(egui::pos2(x_of(20.5), y));
    h.run_steps(1);
    h.hover_at(egui::pos2(x_of(200.5), y));
    h.run_steps(1);
    assert_eq!(h.state().doc.as_ref().unwrap().requested, 200, "the frame follows the pointer while dragging");
    h.drop_at(egui::pos2(x_of(200.5), y));
    settle(&mut h);
    assert_eq!(h.state().doc.as_ref().unwrap().shown.as_ref().unwrap().frame, 200);
}

#[test]
fn the_inspector_reads_the_pixel_under_the_cursor() {
    let mut h = harness(sample_with(LayerSettings::default()));
    let app = h.state();
    let tip = app.doc.as_ref().unwrap().shown.as_ref().unwrap().analysis.hand.as_ref().unwrap().hand.centroid;
    let view = app.view.last_view_on_screen.unwrap();
    let at = app.view.transform.screen_from_image(view, egui::pos2(tip.x as f32, tip.y as f32));
    h.hover_at(at);
    h.run_steps(3);
    let app = h.state();
    let p = app.view.hover_in_image.expect("the cursor is over the frame");
    assert!((p.x - tip.x as f32).abs() < 1.5 && (p.y - tip.y as f32).abs() < 1.5);
    let shown = app.doc.as_ref().unwrap().shown.as_ref().unwrap();
    let r =
        deixis_viewer::panels::pixel::readout(&shown.image, p.x as u32, p.y as u32, shown.analysis.chroma_gains, &app.skin, 5.0).unwrap();
    assert!(r.is_skin, "the hand's centre is skin: {r:?}");
    assert!(h.query_by_label_contains("→ skin").is_some(), "the readout is on screen");
    let readout = h.get_by_label_contains("→ skin").rect();
    // The inspector's section of the right panel, around the readout.
    let screen = h.ctx.content_rect();
    let panel =
        egui::Rect::from_min_max(egui::pos2(readout.min.x - 220.0, readout.min.y - 140.0), egui::pos2(screen.max.x, readout.max.y + 40.0));
    let panel = panel.intersect(screen);
    common::app::snap_region(&mut h, "inspector_on_the_hand", panel);
}

/// The hand-source radio re-runs the frame with MediaPipe's landmarks; the
/// landmarks layer draws the skeleton, and the timeline gains the band of
/// frames where skin and landmarks disagree.
#[cfg(feature = "landmarks")]
#[test]
fn the_hand_source_switch_runs_the_landmarks_and_draws_them() {
    use deixis::vision::landmarks::HandSource;
    let Some(nico) = common::nico_dir() else { return };
    let path = nico.join("skin/images/frame2.jpg");
    let app = DeixisApp::on_path(Settings { layers: LayerSettings::only(Layer::Landmarks), ..Settings::default() }, &path, 0).unwrap();
    let mut h = harness(app);
    h.get_by_label("landmarks").click();
    settle(&mut h);
    let doc = h.state().doc.as_ref().unwrap();
    let fa = &doc.shown.as_ref().unwrap().analysis;
    assert_eq!(fa.hand_source, HandSource::Landmarks);
    assert!(fa.landmark_error.is_none(), "{:?}", fa.landmark_error);
    assert_eq!(fa.landmarks.len(), 1);
    assert!(fa.hand.as_ref().is_some_and(|h| h.pointing && h.landmarks.is_some()));
    let scan = doc.scan.as_ref().unwrap();
    assert!(scan.done && scan.verdicts.iter().flatten().all(|v| v.sources_disagree.is_some()));
    common::app::snap_frame_view(&mut h, "layer_landmarks_real_frame");
}
