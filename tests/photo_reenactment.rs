//! The photographic re-enactment: assets built from the authors' frames,
//! frames pinned by golden crops, realism measured against the real frames,
//! and a strong warm cast the skin stage must still see through.
//! Regenerate the golden crops with `UPDATE_GOLDEN=1`.

mod common;

use std::path::PathBuf;

use deixis::imageio::{list_images, load_rgb};
use deixis::pipeline::Analyzer;
use deixis::synth::gesture::{Scenario, Style};
use deixis::synth::photo::build::{build, load_real_frames};
use deixis::synth::photo::PhotoAssets;
use deixis::synth::realism::{colour_realism, crcb_histogram};
use deixis::synth::reenact::{edge_cases, paper_dataset};
use deixis::synth::render::Renderer;
use deixis::vision::skin::{builtin_model, ChromaNormalization};
use deixis::vision::skin_train::{load_masked_images, train_skin_model, MaskedImage};
use image::RgbImage;

fn check_golden(name: &str, img: &RgbImage) {
    common::check_golden(name, &image::DynamicImage::ImageRgb8(img.clone()));
}

/// A 200×240 crop around the gesture's hold tip.
fn crop_at_tip(s: &Scenario, img: &RgbImage) -> RgbImage {
    let tip = s.gestures[0].tip;
    let x = (tip.x as i64 - 100).clamp(0, img.width() as i64 - 200) as u32;
    let y = (tip.y as i64 - 160).clamp(0, img.height() as i64 - 240) as u32;
    image::imageops::crop_imm(img, x, y, 200, 240).to_image()
}

#[test]
fn bundled_assets_decode_and_carry_the_authors_licence() {
    let a = PhotoAssets::bundled().unwrap();
    assert_eq!(a.plates.len(), 12);
    assert_eq!(a.hands.len(), 12);
    for color in ["red", "yellow", "green"] {
        assert!(a.meta.cubes.iter().filter(|c| c.color == color).count() >= 6, "{color} crops");
    }
    assert!(a.plates.iter().all(|p| p.dimensions() == (700, 950)));
    let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("assets/reenactment");
    assert!(std::fs::read_to_string(dir.join("LICENSE")).unwrap().contains("MIT License"));
    assert!(std::fs::read_to_string(dir.join("README.md")).unwrap().contains("Jirak"));
    let bytes: u64 = std::fs::read_dir(&dir).unwrap().flatten().map(|e| e.metadata().unwrap().len()).sum();
    assert!(bytes < 5_000_000, "the assets stay small: {bytes} bytes");
}

#[test]
fn the_builder_reproduces_the_bundled_assets() {
    let Some(nico) = common::nico_dir() else { return };
    let images = list_images(&nico.join("skin/images")).unwrap();
    let frames = load_real_frames(&images, &nico.join("skin/masks")).unwrap();
    let built = build(&frames, "x").unwrap();
    let bundled = &PhotoAssets::bundled().unwrap().meta;
    assert_eq!(built.meta.hands, bundled.hands, "hand sprites and their geometry");
    assert_eq!(built.meta.cubes, bundled.cubes, "cube crops");
    assert_eq!(built.meta.exposure_sd, bundled.exposure_sd);
    // The fingertips are the masks' lowest pixels, pointing down.
    assert!(built.meta.hands.iter().all(|h| h.finger_dir.y > 0.8 && h.tip_px.y > 350.0), "{:?}", built.meta.hands);
}

#[test]
fn photographic_frames_are_pinned_by_golden_crops() {
    let data = paper_dataset(1);
    let edges = edge_cases(1);
    for (name, r, stage) in [("photo_hold_o1.png", &data[0], 0), ("photo_hold_a4.png", &data[94], 0), ("photo_open_hand.png", &edges[9], 0)]
    {
        let s = &r.scenario;
        assert_eq!(s.style, Style::Photo);
        let g = &s.gestures[stage];
        let n = (g.hold[0] + g.hold[1]) / 2;
        let renderer = Renderer::new(s.clone());
        let img = renderer.frame(n).unwrap();
        assert_eq!(img, renderer.frame(n).unwrap(), "{name}: deterministic");
        check_golden(name, &crop_at_tip(s, &img));
    }
}

#[test]
fn rendered_colours_are_close_to_the_real_frames() {
    let Some(nico) = common::nico_dir() else { return };
    let real: Vec<Vec<f64>> =
        list_images(&nico.join("skin/images")).unwrap().iter().map(|p| crcb_histogram(&load_rgb(p).unwrap())).collect();
    let data = paper_dataset(1);
    let sample = |style: Style| -> Vec<Vec<f64>> {
        (0..12)
            .map(|k| {
                let mut s = data[k * 7].scenario.clone();
                s.style = style;
                crcb_histogram(&Renderer::new(s.clone()).frame(k * 23 % s.frames).unwrap())
            })
            .collect()
    };
    let photo = colour_realism(&sample(Style::Photo), &real).unwrap();
    let flat = colour_realism(&sample(Style::Flat), &real).unwrap();
    eprintln!("colour realism ratio: photo {:.2}, flat {:.2}", photo.ratio, flat.ratio);
    assert!(photo.ratio < 2.0, "photo {photo:?}");
    assert!(flat.ratio > 2.0 * photo.ratio.min(1.5), "flat {flat:?}");
}

/// The skin stage as the real-footage work tuned it (grey-edge model,
/// refit), trained on the real frames other than the plate's own: the
/// sprite's skin pixels are never training pixels.
#[test]
fn a_strong_warm_cast_is_still_segmented() {
    let Some(nico) = common::nico_dir() else { return };
    let items = load_masked_images(&nico.join("skin/images"), &nico.join("skin/masks")).unwrap();
    let data = paper_dataset(1);
    let mut found = 0;
    let plates: Vec<usize> = (0..12).collect();
    let frame_name = |plate: usize| PhotoAssets::bundled().unwrap().meta.plates[plate].frame.clone();
    for (k, &plate) in plates.iter().enumerate() {
        let others: Vec<&MaskedImage> =
            items.iter().filter(|m| frame_name(plate) != m.name && frame_name(plate) != format!("{}.jpg", m.name)).collect();
        assert_eq!(others.len(), 11);
        let analyzer = Analyzer::new(Default::default(), train_skin_model(&others, ChromaNormalization::GreyEdge, 1.0));
        let mut s = data[k * 7].scenario.clone();
        // The real-footage work's `warm_strong` condition (skin orange-yellow).
        s.camera.kelvin = 3400.0;
        s.camera.exposure = 1.25;
        s.camera.plate = plate;
        let g = &s.gestures[0];
        let n = (g.hold[0] + g.hold[1]) / 2;
        let img = Renderer::new(s.clone()).frame(n).unwrap();
        let tip = s.hand_at(n).unwrap().pose.tip;
        let fa = analyzer.analyze(&img, &[]);
        let got = fa.hand.as_ref().and_then(|h| h.fingertip());
        eprintln!("plate {plate}: fingertip {got:?}, true {tip:?}, pointing {:?}", fa.hand.as_ref().map(|h| h.pointing));
        found += got.is_some_and(|t| t.dist(tip) <= 12.0) as usize;
    }
    // Measured: 10 of 12. The hands of frame3 and frame9, turned to reach
    // their cubes, lose the fingertip under this cast: the kind of failure
    // the photographic re-enactment is there to show.
    assert!(found >= 10, "the fingertip is found under a 3400 K cast on {found} of {} plates", plates.len());
}

fn deixis(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_deixis")).args(args).output().unwrap()
}

#[test]
fn realism_and_asset_building_name_what_is_wrong() {
    let dir = common::temp_dir("realism-bad");
    let missing = dir.join("nowhere");
    let o = deixis(&["synth", "--realism", missing.to_str().unwrap(), "--only", "amb1_o2_r1_m"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nowhere"), "{}", String::from_utf8_lossy(&o.stderr));
    // One real frame is not a set to compare against.
    std::fs::create_dir_all(dir.join("one")).unwrap();
    image::RgbImage::new(8, 8).save(dir.join("one/a.png")).unwrap();
    let o = deixis(&["synth", "--realism", dir.join("one").to_str().unwrap(), "--only", "amb1_o2_r1_m", "--sample", "2"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("at least two real frames"), "{}", String::from_utf8_lossy(&o.stderr));
    // Frames without masks: the mask's path is named.
    std::fs::create_dir_all(dir.join("real/images")).unwrap();
    image::RgbImage::new(8, 8).save(dir.join("real/images/f.png")).unwrap();
    let o = deixis(&["synth", "--build-assets", dir.join("real").to_str().unwrap(), "-o", dir.join("out").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("masks/f.png"), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!dir.join("out").exists(), "nothing is written when the input is bad");
}

#[test]
fn realism_reports_json_for_a_small_sample() {
    let Some(nico) = common::nico_dir() else { return };
    let o = deixis(&["synth", "--realism", nico.join("skin/images").to_str().unwrap(), "--only", "amb2", "--sample", "6", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["colour"]["rendered_frames"], 6);
    assert!(v["colour"]["ratio"].as_f64().unwrap() < 2.5, "{v}");
    assert_eq!(v["features"]["real_frames"], 12, "the reference GWR next to the frames was found");
    // In the space the authors' model was trained in, the real frames sit
    // about as far from its nodes as the nodes from each other.
    let real = v["features"]["real_nearest_prototype_training_space"][0].as_f64().unwrap();
    let spacing_p90 = v["features"]["prototype_spacing"][1].as_f64().unwrap();
    assert!(real < spacing_p90, "real frames' median {real} against the nodes' spacing (p90) {spacing_p90}");
    assert!(real < v["features"]["real_nearest_prototype"][0].as_f64().unwrap(), "{v}");
}

#[test]
fn two_open_hands_are_drawn_and_both_found() {
    let edges = edge_cases(1);
    let r = edges.iter().find(|r| r.scenario.name == "edge_open_hand_2").unwrap();
    let g = &r.scenario.gestures[0];
    let other = g.other_tip.expect("every second open-hand recording holds up both hands");
    let n = (g.hold[0] + g.hold[1]) / 2;
    let both = Renderer::new(r.scenario.clone()).frame(n).unwrap();
    let mut one = r.scenario.clone();
    one.gestures[0].other_tip = None;
    let single = Renderer::new(one).frame(n).unwrap();
    let changed = (0..60u32)
        .flat_map(|dy| (0..60u32).map(move |dx| (dx, dy)))
        .filter(|&(dx, dy)| {
            let (x, y) = ((other.x as u32 + dx).saturating_sub(30), (other.y as u32 + dy).saturating_sub(50));
            both.get_pixel(x, y) != single.get_pixel(x, y)
        })
        .count();
    assert!(changed > 1000, "the second hand is drawn at {other:?}: {changed} pixels changed");
    let fa = Analyzer::new(Default::default(), builtin_model()).analyze(&both, &[]);
    eprintln!("hands {:?}", fa.hands.iter().map(|h| (h.hand.bbox, h.pointing)).collect::<Vec<_>>());
    assert_eq!(fa.hands.len(), 2, "both hands are found");
    assert!(fa.hands.iter().all(|h| !h.pointing), "open hands do not point");
}
