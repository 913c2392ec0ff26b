//! The command line: output contracts and clear errors on bad input.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use image::{GrayImage, RgbImage};

fn deixis(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_deixis")).args(args).output().expect("deixis runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Fails with the command's output unless it failed cleanly: exit code 1
/// and one line of error naming `needle`, no panic.
fn assert_clean_error(o: &Output, needle: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(1), "exit code; stderr: {err}");
    assert!(!err.contains("panicked"), "panic: {err}");
    assert!(err.starts_with("deixis: error: ") && err.trim_end().lines().count() == 1, "one-line error: {err}");
    assert!(err.contains(needle), "error should name {needle:?}: {err}");
}

/// A tiny training set: skin-coloured left half, blue right half.
fn training_set(dir: &Path) -> (PathBuf, PathBuf) {
    let (images, masks) = (dir.join("images"), dir.join("masks"));
    std::fs::create_dir_all(&images).unwrap();
    std::fs::create_dir_all(&masks).unwrap();
    for i in 0..2 {
        let img = RgbImage::from_fn(64, 48, |x, _| if x < 30 { image::Rgb([200, 140, 110]) } else { image::Rgb([50, 90, 200]) });
        img.save(images.join(format!("f{i}.png"))).unwrap();
        let m = GrayImage::from_fn(64, 48, |x, _| image::Luma([if x < 30 { 255 } else { 0 }]));
        m.save(masks.join(format!("f{i}.png"))).unwrap();
    }
    (images, masks)
}

#[test]
fn skin_train_then_eval_prints_the_json_contract() {
    let dir = common::temp_dir("cli-train");
    let (images, masks) = training_set(&dir);
    let model = dir.join("skin.json");
    let o =
        deixis(&["skin", "train", "--images", images.to_str().unwrap(), "--masks", masks.to_str().unwrap(), "-o", model.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = deixis(&[
        "skin",
        "eval",
        "--model",
        model.to_str().unwrap(),
        "--images",
        images.to_str().unwrap(),
        "--masks",
        masks.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["images"].as_array().unwrap().len(), 2);
    assert_eq!(v["images"][0]["name"], "f0");
    for key in ["iou", "precision", "recall"] {
        assert!(v["images"][0][key].as_f64().unwrap() > 0.99, "{key}: {v}");
    }
    assert!(v["mean_iou"].as_f64().unwrap() > 0.99);
}

#[test]
fn bad_training_data_is_named() {
    let dir = common::temp_dir("cli-bad-train");
    let (images, masks) = training_set(&dir);
    let out = dir.join("m.json");
    let run = |images: &Path, masks: &Path| {
        deixis(&["skin", "train", "--images", images.to_str().unwrap(), "--masks", masks.to_str().unwrap(), "-o", out.to_str().unwrap()])
    };
    // An image without a mask.
    RgbImage::new(64, 48).save(images.join("lonely.png")).unwrap();
    assert_clean_error(&run(&images, &masks), "lonely.png");
    std::fs::remove_file(images.join("lonely.png")).unwrap();
    // A mask of another size.
    GrayImage::new(10, 10).save(masks.join("f1.png")).unwrap();
    assert_clean_error(&run(&images, &masks), "f1.png");
    // A truncated image.
    let bytes = std::fs::read(images.join("f0.png")).unwrap();
    std::fs::write(images.join("f1.png"), &bytes[..bytes.len() / 3]).unwrap();
    GrayImage::new(64, 48).save(masks.join("f1.png")).unwrap();
    assert_clean_error(&run(&images, &masks), "f1.png");
    // An empty folder.
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    assert_clean_error(&run(&empty, &masks), "no images");
    assert!(!out.exists(), "nothing written on failure");
}

#[test]
fn corrupt_or_foreign_models_and_params_are_named() {
    let dir = common::temp_dir("cli-bad-model");
    let img = dir.join("frame.png");
    RgbImage::from_pixel(32, 32, image::Rgb([50, 90, 200])).save(&img).unwrap();
    let img_s = img.to_str().unwrap();
    let bad = dir.join("bad.json");
    std::fs::write(&bad, "{\"format\":\"deixis-skin-model\",").unwrap();
    assert_clean_error(&deixis(&["analyze", img_s, "--skin", bad.to_str().unwrap()]), "bad.json");
    let v9 = dir.join("v9.json");
    std::fs::write(&v9, r#"{"format":"deixis-skin-model","version":9}"#).unwrap();
    assert_clean_error(&deixis(&["analyze", img_s, "--skin", v9.to_str().unwrap()]), "version 9");
    let p = dir.join("params.json");
    std::fs::write(&p, r#"{"skin":{"theta":5},"colour":{}}"#).unwrap();
    assert_clean_error(&deixis(&["analyze", img_s, "--params", p.to_str().unwrap()]), "colour");
    std::fs::write(&p, r#"{"intention":{"max_angle_deg":400}}"#).unwrap();
    assert_clean_error(&deixis(&["analyze", img_s, "--params", p.to_str().unwrap()]), "intention.max_angle_deg");
    assert_clean_error(&deixis(&["analyze", dir.join("missing.png").to_str().unwrap()]), "missing.png");
    std::fs::write(dir.join("notes.txt"), "hi").unwrap();
    assert_clean_error(&deixis(&["analyze", dir.join("notes.txt").to_str().unwrap()]), "notes.txt");
}

#[test]
fn analyze_json_contract_and_degenerate_frames() {
    let dir = common::temp_dir("cli-analyze");
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    let scene = deixis::synth::scene::render(&deixis::synth::scene::Scene::sample());
    scene.save(frames.join("frame10.png")).unwrap();
    // No skin at all, and skin everywhere.
    RgbImage::from_pixel(700, 950, image::Rgb([50, 90, 200])).save(frames.join("frame2.png")).unwrap();
    RgbImage::from_pixel(700, 950, image::Rgb([222, 160, 130])).save(frames.join("frame3.png")).unwrap();
    let o = deixis(&["analyze", frames.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&o.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let sources: Vec<&str> = lines.iter().map(|l| l["source"].as_str().unwrap()).collect();
    assert_eq!(sources, ["frame2.png", "frame3.png", "frame10.png"], "natural order");
    assert_eq!(lines[0]["hand"], serde_json::Value::Null);
    assert_eq!(lines[0]["array"], serde_json::Value::Null);
    assert_eq!(lines[1]["hand"]["pointing"], false, "a frame of skin is a hand that does not point");
    let pointing = &lines[2];
    assert_eq!(pointing["frame"], 2);
    let hand = &pointing["hand"];
    assert_eq!(hand["bbox"].as_array().unwrap().len(), 4);
    assert_eq!(hand["centroid"].as_array().unwrap().len(), 2);
    assert_eq!(hand["pointing"], true, "{pointing}");
    assert!(hand["alpha_deg"].as_f64().is_some());
    let tip = &hand["fingertips"][0];
    assert!((tip[0].as_f64().unwrap() - 300.0).abs() < 10.0 && (tip[1].as_f64().unwrap() - 470.0).abs() < 10.0, "{tip}");
    let colors: Vec<&str> = pointing["objects"].as_array().unwrap().iter().map(|o| o["color"].as_str().unwrap()).collect();
    assert_eq!(colors, ["red", "yellow", "green"]);
    assert_eq!(pointing["objects"][1]["box"].as_array().unwrap().len(), 4);
    assert_eq!(pointing["array"]["target"], "yellow", "{pointing}");
    assert!(pointing["array"]["phi"].as_f64().unwrap() > 0.2);
    // The table form runs too.
    let o = deixis(&["analyze", frames.join("frame10.png").to_str().unwrap()]);
    assert!(o.status.success() && String::from_utf8_lossy(&o.stdout).contains("yellow"));
}

#[test]
fn bench_all_reports_every_section_with_the_machine() {
    let o = deixis(&["bench", "all", "--quick", "--json", "--repeats", "3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["machine"]["cores"].as_u64().unwrap() >= 1, "{v}");
    assert!(v["grayscale_ms"].as_f64().unwrap() > 0.0, "{v}");
    for (section, field) in [
        ("pipeline", "frame_ms"),
        ("pipeline_one_core", "frame_ms"),
        ("video", "sequential_fps"),
        ("gwr", "ms_per_epoch"),
        ("render", "frames_per_s"),
        ("live", "analysed_fps"),
        ("objects_recording", "objects_ms_whole"),
        ("objects_recording", "objects_ms_rechecked"),
    ] {
        assert!(v[section][field].as_f64().is_some_and(|x| x > 0.0), "{section}.{field}: {v}");
    }
    assert_eq!(v["pipeline_one_core"]["threads"], 1, "{v}");
    let viewer = &v["viewer"];
    assert!(viewer["playback_fps"].as_f64().is_some() || viewer["skipped"].is_string(), "{v}");
    assert!(v["authors"]["over_deixis_one_core_in_yardsticks"][0].as_f64().is_some(), "{v}");
    // --quick skips the evaluation (minutes), and says so by a null.
    assert!(v["eval"].is_null() && v["quick"] == true, "{v}");
    // The pipeline's sections run as children with huge pages where the
    // kernel allows; the rest keeps to small pages, as their commands do.
    if cfg!(target_os = "linux") {
        for section in ["pipeline", "pipeline_one_core", "objects_recording"] {
            assert_eq!(v[section]["small_pages_only"], serde_json::json!(false), "{section}: {v}");
        }
        assert_eq!(v["pipeline_one_core"]["pinned_to_one_cpu"], true, "{v}");
        // (A build without the viewer reports its sections as skipped.)
        for section in ["video", "gwr", "render", "viewer", "live"].into_iter().filter(|s| !v[*s]["skipped"].is_string()) {
            assert_eq!(v[section]["small_pages_only"], serde_json::json!(true), "{section}: {v}");
        }
    }
    let o = deixis(&["bench", "all", "--repeats", "0"]);
    assert_clean_error(&o, "--repeats");
}

/// `bench objects` times the stage both ways on a video that repeats
/// blocks, and refuses a recording too short to compare.
#[test]
fn bench_objects_compares_whole_and_rechecked() {
    let o = deixis(&["bench", "objects", "--frames", "12", "--rounds", "1", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["objects_ms_whole"].as_f64().unwrap() > 0.0 && v["objects_ms_rechecked"].as_f64().unwrap() > 0.0, "{v}");
    assert!(v["frames_compared"].as_u64().unwrap() >= 8, "the video's frames repeat most blocks: {v}");
    assert!(v["blocks_decided_again"].as_f64().unwrap() < 0.5, "{v}");
    assert_eq!((v["threads"].as_u64(), v["frames"].as_u64()), (Some(1), Some(12)), "{v}");
    assert_clean_error(&deixis(&["bench", "objects", "--frames", "1"]), "--frames");
    assert_clean_error(&deixis(&["bench", "objects", "--rounds", "0"]), "--rounds");
    let frames = common::temp_dir("bench-objects-one");
    image::RgbImage::new(8, 8).save(frames.join("a.png")).unwrap();
    assert_clean_error(&deixis(&["bench", "objects", frames.to_str().unwrap()]), "at least 2");
}

#[test]
fn bench_prints_its_fields() {
    let o = deixis(&["bench", "--json", "--repeats", "3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["frame_ms"].as_f64().unwrap() > 0.0 && v["grayscale_ms"].as_f64().unwrap() > 0.0);
    // Three repeats are one block of frames and its yardstick block.
    let blocks = v["blocks"].as_array().expect("blocks");
    assert_eq!(blocks.len(), 1, "{v}");
    let ratio = blocks[0]["frame_ms"].as_f64().unwrap() / blocks[0]["grayscale_ms"].as_f64().unwrap();
    // serde_json parses floats to within an ulp (without its
    // `float_roundtrip` feature), so the ratio of the parsed figures may
    // differ from the printed one in its last bit.
    let printed = v["frame_over_grayscale"].as_f64().expect("frame_over_grayscale");
    assert!((printed - ratio).abs() <= 1e-12 * ratio, "{printed} against {ratio}: {v}");
    for s in ["skin_ms", "hand_ms", "objects_ms", "intention_ms", "array_ms", "features_ms"] {
        assert!(v["stages"][s].as_f64().is_some(), "{s}");
    }
    // The pipeline's benchmark runs as `deixis analyze` does, with huge
    // pages where the kernel allows (whatever its parent chose).
    if cfg!(target_os = "linux") {
        assert_eq!(v["small_pages_only"], false, "{v}");
    }
    // --one-core: a one-thread pool pinned to its CPU.
    let o = deixis(&["bench", "--json", "--repeats", "2", "--one-core"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["threads"], 1, "{v}");
    if cfg!(target_os = "linux") {
        assert_eq!(v["pinned_to_one_cpu"], true, "{v}");
    }
}
