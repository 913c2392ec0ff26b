//! The authors' trained GWR (`datasets/nico/reference-gwr`) through deixis.

mod common;

use deixis::gwr::npy_io::{export_npy, import_npy, AUTHORS_FEATURE_RANGES, AUTHORS_TRAINING_RANGES};
use deixis::gwr::params::{PredictParams, UnionRule};
use serde_json::Value;

#[test]
fn imported_model_reproduces_the_authors_predictions() {
    let Some(dir) = common::nico_dir() else { return };
    let gwr_dir = dir.join("reference-gwr");
    let (model, notes) = import_npy(&gwr_dir, &AUTHORS_FEATURE_RANGES, [700, 950]).expect("imports");
    eprintln!("import notes: {notes:?}");
    assert_eq!(model.network.len(), 104);
    let cases: Value = serde_json::from_str(&std::fs::read_to_string(gwr_dir.join("predictions.json")).unwrap()).unwrap();
    let authors = PredictParams { union_rule: UnionRule::AuthorsCode, ..Default::default() };
    let mut checked_boxes = 0;
    for (k, case) in cases["cases"].as_array().unwrap().iter().enumerate() {
        let input: Vec<f64> = serde_json::from_value(case["input"].clone()).unwrap();
        let normalized = match case["input_kind"].as_str().unwrap() {
            "raw" => model.normalization.apply(&input).unwrap(),
            _ => input.clone(),
        };
        let p = model.predict_normalized(&normalized, &authors).unwrap();
        assert_eq!(p.bmu as u64, case["bmu"].as_u64().unwrap(), "case {k}: BMU");
        let want = case["activation"].as_f64().unwrap();
        assert!((p.activation - want).abs() < 1e-9, "case {k}: activation {} vs {want}", p.activation);
        let ranked: Vec<u64> = model.network.ranked(&normalized, 15).iter().map(|r| r.0 as u64).collect();
        assert_eq!(Value::from(ranked), case["nearest_15"], "case {k}: ranking");
        for (field, got) in [("bmu_box_px", p.bmu_box), ("union_box_px", p.union_box)] {
            if let Some(b) = case.get(field).and_then(|v| v.as_array()) {
                let got: [f64; 4] = got.into();
                for (g, w) in got.iter().zip(b) {
                    // The authors truncate to integers.
                    assert!((g - w.as_f64().unwrap()).abs() < 1.0, "case {k}: {field} {got:?} vs {b:?}");
                }
                checked_boxes += 1;
            }
        }
    }
    assert!(checked_boxes >= 60, "{checked_boxes} boxes checked");
}

/// The demo model's weights live in α / 180°, x / 700, y / 950: there the
/// real frames' features (the authors' own, `reference_outputs.json`) sit
/// at node spacing from a node, and the BMU's box lies under the fingertip.
#[test]
fn the_demo_model_was_trained_in_the_fixed_space() {
    let Some(dir) = common::nico_dir() else { return };
    let (model, _) = import_npy(&dir.join("reference-gwr"), &AUTHORS_TRAINING_RANGES, [700, 950]).unwrap();
    let outputs: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("reference_outputs.json")).unwrap()).unwrap();
    let (mut near, mut under) = (0, 0);
    for k in 0..12 {
        let o: Vec<f64> = serde_json::from_value(outputs["frames"][format!("frame{k}")]["gwr_observation"].clone()).unwrap();
        let fixed = model.normalization.apply(&o).unwrap();
        let p = model.predict_normalized(&fixed, &Default::default()).unwrap();
        let minmax: Vec<f64> = o.iter().zip(AUTHORS_FEATURE_RANGES).map(|(v, (lo, hi))| (v - lo) / (hi - lo)).collect();
        let far = model.network.ranked(&minmax, 1)[0].1;
        let d = (-p.activation.ln()).max(0.0);
        eprintln!("frame{k}: {d:.3} from a node in the fixed space, {far:.3} under the live code's min–max");
        near += (d < 0.045) as usize;
        let tip_x = o[3];
        under += (p.bmu_box.x1 < tip_x && tip_x < p.bmu_box.x2) as usize;
    }
    assert!(near >= 11, "{near} of 12 frames within 0.045 of a node");
    assert!(under >= 11, "{under} of 12 BMU boxes under the fingertip");
}

#[test]
fn export_then_import_gives_identical_arrays() {
    let Some(dir) = common::nico_dir() else { return };
    let (model, _) = import_npy(&dir.join("reference-gwr"), &AUTHORS_FEATURE_RANGES, [700, 950]).unwrap();
    let out = common::temp_dir("gwr-export");
    export_npy(&model, &out).unwrap();
    let (again, notes) = import_npy(&out, &AUTHORS_FEATURE_RANGES, [700, 950]).unwrap();
    assert!(notes.is_empty(), "deixis writes symmetric edges: {notes:?}");
    assert_eq!(again, model);
    let out2 = common::temp_dir("gwr-export2");
    export_npy(&again, &out2).unwrap();
    for f in ["weights.npy", "labels.npy", "edges.npy", "error_count.npy"] {
        assert_eq!(std::fs::read(out.join(f)).unwrap(), std::fs::read(out2.join(f)).unwrap(), "{f}");
    }
}

#[test]
fn analyze_with_gwr_adds_the_verdict() {
    let Some(dir) = common::nico_dir() else { return };
    let out = common::temp_dir("analyze-gwr");
    let model = out.join("ref.json");
    let bin = env!("CARGO_BIN_EXE_deixis");
    let run = |args: &[&str]| std::process::Command::new(bin).args(args).output().unwrap();
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    assert!(run(&["gwr", "import-npy", &s(&dir.join("reference-gwr")), "-o", &s(&model)]).status.success());
    let o = run(&[
        "analyze",
        &s(&dir.join("skin/images/frame2.jpg")),
        "--skin",
        &s(&dir.join("reference-skin")),
        "--gwr",
        &s(&model),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let g = &v["gwr"];
    for key in ["activation", "bmu_box", "union_box", "target", "ambiguous"] {
        assert!(g.get(key).is_some(), "gwr.{key} missing: {v}");
    }
    // The authors' code finds BMU box [363, 504, 446, 609] on this frame.
    for (got, want) in g["bmu_box"].as_array().unwrap().iter().zip([363.0, 504.0, 446.0, 609.0]) {
        assert!((got.as_f64().unwrap() - want).abs() < 1.0, "{g}");
    }
    // Without --gwr the field is absent.
    let o = run(&["analyze", &s(&dir.join("skin/images/frame2.jpg")), "--json"]);
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v.get("gwr").is_none());
}
