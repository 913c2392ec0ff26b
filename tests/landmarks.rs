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
