//! The landmark front end against MediaPipe's own outputs on the 12 shared
//! frames (`reference-mediapipe.json`: mediapipe 0.10.21, static image mode,
//! lite and full models, min_detection_confidence 0.3).
#![cfg(feature = "landmarks")]

mod common;

use deixis::vision::landmarks::model::HandModels;
use deixis::vision::landmarks::{find_hands, Handedness, LandmarkParams};

struct Reference {
    name: String,
    /// (handedness, score, 21 landmarks) per hand, lite model.
    hands: Vec<(String, f64, Vec<[f64; 2]>)>,
}

fn reference(dir: &std::path::Path) -> Vec<Reference> {
    let text = std::fs::read_to_string(dir.join("reference-mediapipe.json")).expect("reference-mediapipe.json");
    let v: serde_json::Value = serde_json::from_str(&text).expect("reference parses");
    let frames = v["frames"].as_object().expect("frames");
    let mut out: Vec<Reference> = frames
        .iter()
        .map(|(name, f)| Reference {
            name: name.clone(),
            hands: f["lite"]
                .as_array()
                .expect("lite")
                .iter()
                .map(|h| {
                    let pts =
                        h["landmarks_px"].as_array().unwrap().iter().map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()]).collect();
                    (h["handedness"].as_str().unwrap().to_string(), h["score"].as_f64().unwrap(), pts)
                })
                .collect(),
        })
        .collect();
    out.sort_by_key(|r| r.name.trim_start_matches("frame").parse::<u32>().unwrap_or(0));
    out
}

#[test]
fn landmarks_match_mediapipe_on_the_shared_frames() {
    let Some(dir) = common::nico_dir() else { return };
    let models = HandModels::bundled().expect("bundled models load");
    let params = LandmarkParams { min_palm_score: 0.3, ..LandmarkParams::default() };
    let mut worst: f64 = 0.0;
    for r in reference(&dir) {
        let img = image::open(dir.join(format!("skin/images/{}.jpg", r.name))).expect("frame").to_rgb8();
        let (hands, times) = find_hands(&models, &img, &[], 0, &params).expect("inference runs");
        assert!(times.detected);
        assert_eq!(hands.len(), r.hands.len(), "{}: hands found", r.name);
        for (h, (side, score, pts)) in hands.iter().zip(&r.hands) {
            let err = h.points().iter().zip(pts).map(|(p, q)| ((p.x - q[0]).powi(2) + (p.y - q[1]).powi(2)).sqrt()).fold(0.0, f64::max);
            eprintln!(
                "{}: max landmark error {err:.2} px, presence {:.3}, {:?} {:.3} (reference {side} {score})",
                r.name, h.presence, h.handedness, h.handedness_score
            );
            worst = worst.max(err);
            assert!(err <= 3.0, "{}: landmarks {err:.2} px from MediaPipe's", r.name);
            let want = if side == "Left" { Handedness::Left } else { Handedness::Right };
            assert_eq!(h.handedness, want, "{}", r.name);
            assert!((h.handedness_score - score).abs() < 0.05, "{}: handedness score {} vs {score}", r.name, h.handedness_score);
        }
    }
    eprintln!("worst landmark error over the frames: {worst:.2} px");
}

fn lowest_point(mask: &image::GrayImage) -> (f64, f64) {
    let mask = deixis::vision::mask::BitMask::from_gray(mask, 127);
    let r = deixis::vision::regions::largest_region(&mask).expect("mask has a hand");
    let last = r.runs.iter().filter(|run| run.y == r.max_y).collect::<Vec<_>>();
    let (x1, x2) = (last.iter().map(|r| r.x1).min().unwrap(), last.iter().map(|r| r.x2).max().unwrap());
    ((x1 + x2 - 1) as f64 / 2.0, r.max_y as f64)
}

/// The fingertip of each hand source on the 12 frames against the mask's
/// lowest pixel (the finger points down in all of them); the skin model is
/// the authors' own data trained leave-one-out free (all 12 frames' masks
/// are what the truth is taken from, so the skin figures are optimistic).
#[test]
fn fingertip_error_per_hand_source() {
    use deixis::params::Params;
    use deixis::pipeline::Analyzer;
    use deixis::vision::landmarks::HandSource;
    use deixis::vision::skin_train::{load_masked_images, train_skin_model};
    let Some(dir) = common::nico_dir() else { return };
    let items = load_masked_images(&dir.join("skin/images"), &dir.join("skin/masks")).expect("frames load");
    let models = std::sync::Arc::new(HandModels::bundled().expect("models"));
    let mut summary = Vec::new();
    for source in HandSource::ALL {
        let mut errs = Vec::new();
        let mut pointing = 0;
        for (k, item) in items.iter().enumerate() {
            let others: Vec<_> = items.iter().enumerate().filter(|(j, _)| *j != k).map(|(_, i)| i).collect();
            let model = train_skin_model(&others, deixis::vision::skin::ChromaNormalization::GreyEdge, 1.0);
            let mut params = Params::default();
            params.hand.source = source;
            let analyzer = Analyzer::new(params, model).with_hand_models(Some(models.clone()));
            let fa = analyzer.analyze(&item.image, &[]);
            assert!(fa.landmark_error.is_none(), "{:?}", fa.landmark_error);
            let (tx, ty) = lowest_point(&item.mask);
            match fa.hand.as_ref().and_then(|h| h.fingertip().map(|t| (t, h.pointing))) {
                Some((t, p)) => {
                    let e = ((t.x - tx).powi(2) + (t.y - ty).powi(2)).sqrt();
                    eprintln!("{} {}: fingertip error {e:.1} px, pointing {p}", source.name(), item.name);
                    errs.push(e);
                    pointing += p as usize;
                }
                None => eprintln!("{} {}: no hand", source.name(), item.name),
            }
        }
        let mean = errs.iter().sum::<f64>() / errs.len().max(1) as f64;
        let max = errs.iter().copied().fold(0.0, f64::max);
        // MediaPipe misses frame5; fused falls back to skin there.
        let found = if source == HandSource::Landmarks { 11 } else { 12 };
        assert_eq!(errs.len(), found, "{}", source.name());
        assert_eq!(pointing, found, "{}: every found hand points", source.name());
        assert!(max <= 10.0, "{}: fingertip {max:.1} px off", source.name());
        summary.push(format!("{}: {} of 12 found, pointing {pointing}, mean {mean:.1} px, max {max:.1} px", source.name(), errs.len()));
    }
    for s in &summary {
        eprintln!("{s}");
    }
}

/// `landmarks.tip_extension`: how far past landmark 8 (the pad) the mask's
/// fingertip lies along 7→8, in bone lengths.
#[test]
fn tip_extension_calibration() {
    use deixis::vision::skin_train::load_masked_images;
    let Some(dir) = common::nico_dir() else { return };
    let items = load_masked_images(&dir.join("skin/images"), &dir.join("skin/masks")).expect("frames load");
    let models = HandModels::bundled().expect("models");
    let mut ratios = Vec::new();
    for item in &items {
        let (hands, _) = find_hands(&models, &item.image, &[], 0, &LandmarkParams::default()).expect("runs");
        let Some(h) = hands.first() else { continue };
        let (tx, ty) = lowest_point(&item.mask);
        let (d, t) = (h.landmarks[7].point(), h.landmarks[8].point());
        let bone = t.minus(d);
        let along = (tx - t.x) * bone.x / bone.norm() + (ty - t.y) * bone.y / bone.norm();
        eprintln!("{}: along {along:.1} px, bone {:.1} px, ratio {:.2}", item.name, bone.norm(), along / bone.norm());
        ratios.push(along / bone.norm());
    }
    ratios.sort_by(f64::total_cmp);
    let median = ratios[ratios.len() / 2];
    eprintln!("median ratio {median:.3}");
    // The default is this calibration's result.
    let d = deixis::vision::landmarks::DEFAULT_TIP_EXTENSION;
    assert!((d - median).abs() < 0.02, "DEFAULT_TIP_EXTENSION {d} but the frames give {median:.3}");
}

/// Missing, truncated and wrong model files are errors naming the file and
/// what was expected; the skin source does not need them.
#[test]
fn bad_model_files_get_clear_messages() {
    use deixis::params::Params;
    use deixis::pipeline::Analyzer;
    use deixis::vision::landmarks::HandSource;
    let dir = common::temp_dir("bad-models");
    let root = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("assets/models/mediapipe");
    let (palm, hand) = (root.join("palm_detection_lite.tflite"), root.join("hand_landmark_lite.tflite"));
    let missing = dir.join("nope.tflite");
    let e = HandModels::load(&missing, &hand).unwrap_err().to_string();
    assert!(e.contains("nope.tflite") && e.contains("cannot read"), "{e}");
    let truncated = dir.join("truncated.tflite");
    std::fs::write(&truncated, &std::fs::read(&hand).unwrap()[..4096]).unwrap();
    let e = HandModels::load(&palm, &truncated).unwrap_err().to_string();
    assert!(e.contains("truncated.tflite") && e.contains("TFLite"), "{e}");
    let e = HandModels::load(&hand, &palm).unwrap_err().to_string();
    assert!(e.contains("hand_landmark_lite.tflite") && e.contains("expected one input of shape [1, 192, 192, 3]"), "{e}");
    let text = dir.join("text.tflite");
    std::fs::write(&text, "not a model").unwrap();
    assert!(HandModels::load(&text, &hand).unwrap_err().to_string().contains("text.tflite"));

    let mut params = Params::default();
    params.landmarks.hand_model = Some(truncated.clone());
    let mut skin = Analyzer::new(params.clone(), deixis::vision::skin::builtin_model());
    skin.ensure_hand_models().expect("the skin source needs no models");
    params.hand.source = HandSource::Landmarks;
    let mut lm = Analyzer::new(params, deixis::vision::skin::builtin_model());
    assert!(lm.ensure_hand_models().unwrap_err().to_string().contains("truncated.tflite"));
    // Frames say why there are no hands.
    let fa = lm.analyze(&image::RgbImage::new(64, 48), &[]);
    assert!(fa.landmark_error.as_deref().is_some_and(|e| e.contains("truncated.tflite")), "{:?}", fa.landmark_error);

    // The CLI exits 1 with the message before any output.
    let p = dir.join("params.json");
    std::fs::write(&p, format!(r#"{{"hand":{{"source":"landmarks"}},"landmarks":{{"palm_model":{:?}}}}}"#, missing)).unwrap();
    let frame = dir.join("f.png");
    image::RgbImage::new(64, 48).save(&frame).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_deixis"))
        .args(["analyze", "--params"])
        .arg(&p)
        .arg(&frame)
        .output()
        .expect("deixis runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("nope.tflite") && out.stdout.is_empty(), "{err}");
}

/// In a recording the palm detector runs on the first frame and then only
/// when tracking is lost (or to look for a second hand).
#[test]
fn recordings_track_without_the_palm_detector() {
    use deixis::params::Params;
    use deixis::pipeline::{Analyzer, Tracker};
    use deixis::vision::landmarks::HandSource;
    let Some(dir) = common::nico_dir() else { return };
    let img = image::open(dir.join("skin/images/frame2.jpg")).expect("frame").to_rgb8();
    let mut params = Params::default();
    params.hand.source = HandSource::Landmarks;
    params.landmarks.max_hands = 1;
    let mut analyzer = Analyzer::new(params, deixis::vision::skin::builtin_model());
    analyzer.ensure_hand_models().expect("models");
    let mut tracker = Tracker::new();
    let detected: Vec<bool> = (0..4).map(|_| tracker.step(&analyzer, &img).landmark_times.expect("ran").detected).collect();
    assert_eq!(detected, [true, false, false, false]);
    let fa = tracker.step(&analyzer, &image::RgbImage::new(700, 950));
    assert!(fa.landmarks.is_empty());
    assert!(tracker.step(&analyzer, &img).landmark_times.unwrap().detected, "lost: the detector runs again");
}
