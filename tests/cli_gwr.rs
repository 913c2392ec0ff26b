//! `deixis gwr …` end to end, and its errors.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn deixis(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_deixis")).args(args).output().expect("deixis runs")
}

fn assert_clean_error(o: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "exit code; stderr: {err}");
    assert!(!err.contains("panicked") && err.starts_with("deixis: error: "), "{err}");
    assert!(err.contains(needle), "error should name {needle:?}: {err}");
}

/// Three pointing positions with their boxes, jittered.
fn features_csv(path: &Path, n: usize) {
    let mut s = String::from("alpha_deg,centroid_x,centroid_y,fingertip_x,fingertip_y,box_x1,box_y1,box_x2,box_y2\n");
    for i in 0..n {
        let k = i % 3;
        let j = (i * 7 % 11) as f64 - 5.0;
        let (a, cx, tx, bx) = [(80.0, 140.0, 105.0, 80.0), (93.0, 320.0, 345.0, 300.0), (105.0, 500.0, 520.0, 480.0)][k];
        s += &format!("{},{},{},{},{},{},{},{},{}\n", a + j * 0.2, cx + j, 300.0 + j, tx + j, 500.0 + j, bx, 560.0, bx + 90.0, 660.0);
    }
    std::fs::write(path, s).unwrap();
}

#[test]
fn train_predict_info_export_import() {
    let dir = common::temp_dir("cli-gwr");
    let (feats, model) = (dir.join("f.csv"), dir.join("m.json"));
    features_csv(&feats, 90);
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let o = deixis(&["gwr", "train", &s(&feats), "-o", &s(&model), "--epochs", "5", "--seed", "4"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let vectors = dir.join("v.json");
    std::fs::write(&vectors, "[[0.0, 0.0, 0.5, 0.0, 0.5], [1.0, 1.0, 0.5, 1.0, 0.5]]").unwrap();
    let o = deixis(&["gwr", "predict", &s(&model), "--input", &s(&vectors), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&o.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 2);
    for l in &lines {
        assert!(l["bmu"].is_u64() && l["activation"].as_f64().unwrap() > 0.0);
        assert_eq!(l["bmu_box"].as_array().unwrap().len(), 4);
        assert_eq!(l["union_box"].as_array().unwrap().len(), 4);
    }
    // The leftmost vector predicts the leftmost box (pixels).
    assert!((lines[0]["bmu_box"][0].as_f64().unwrap() - 80.0).abs() < 15.0, "{}", lines[0]);
    assert!((lines[1]["bmu_box"][0].as_f64().unwrap() - 480.0).abs() < 15.0, "{}", lines[1]);
    let o = deixis(&["gwr", "info", &s(&model), "--json"]);
    let info: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(info["history"].as_array().unwrap().len(), 5);
    // The authors' loop trains the same file to a model that says so.
    let authors = dir.join("authors.json");
    let o = deixis(&["gwr", "train", &s(&feats), "-o", &s(&authors), "--epochs", "5", "--rule", "authors-code"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&authors).unwrap();
    assert!(text.contains("\"rule\": \"authors_code\"") || text.contains("\"rule\":\"authors_code\""), "{text:.300}");
    assert!(info["nodes"].as_u64().unwrap() >= 2);
    let npy = dir.join("npy");
    assert!(deixis(&["gwr", "export-npy", &s(&model), "-o", &s(&npy)]).status.success());
    let back = dir.join("back.json");
    let ranges = info["normalization"]["min"]
        .as_array()
        .unwrap()
        .iter()
        .zip(info["normalization"]["max"].as_array().unwrap())
        .map(|(a, b)| format!("{}:{}", a, b))
        .collect::<Vec<_>>()
        .join(",");
    let o = deixis(&["gwr", "import-npy", &s(&npy), "-o", &s(&back), "--feature-ranges", &ranges]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o2 = deixis(&["gwr", "predict", &s(&back), "--input", &s(&vectors), "--json"]);
    let again: Vec<serde_json::Value> = String::from_utf8_lossy(&o2.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(again, lines, "the npy round trip predicts the same");
}

#[test]
fn bad_feature_files_and_npys_are_named() {
    let dir = common::temp_dir("cli-gwr-bad");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let out = dir.join("m.json");
    let train = |f: &Path| deixis(&["gwr", "train", &s(f), "-o", &s(&out), "--epochs", "2"]);
    let f = dir.join("f.json");
    std::fs::write(&f, "[{\"features\": [1, 2, 3], \"box\": [0, 0, 1, 1]}, {\"features\": [1, 2, 3], \"box\": [0, 0, 1, 1]}]").unwrap();
    assert_clean_error(&train(&f), "3 features");
    std::fs::write(&f, "[{\"features\": [1, 2, 3, 4, 5], \"box\": [0, 0, 1, 1]}]").unwrap();
    assert_clean_error(&train(&f), "at least two samples");
    std::fs::write(&f, "{ not json").unwrap();
    assert_clean_error(&train(&f), "not a features file");
    let c = dir.join("f.csv");
    features_csv(&c, 4);
    let text = std::fs::read_to_string(&c).unwrap().replacen("80,", "inf,", 1);
    std::fs::write(&c, text).unwrap();
    assert_clean_error(&train(&c), "NaN or infinite");
    assert!(!out.exists(), "no model written on failure");
    // An npy of the wrong dtype or shape.
    let npy = dir.join("npy");
    std::fs::create_dir_all(&npy).unwrap();
    deixis::npy::write_f64(&npy.join("weights.npy"), &[3, 4], &[0.0; 12]).unwrap();
    assert_clean_error(&deixis(&["gwr", "import-npy", &s(&npy), "-o", &s(&out)]), "weights.npy");
    std::fs::write(npy.join("weights.npy"), b"\x93NUMPY\x01\x00v\x00{'descr': '<U4', 'fortran_order': False, 'shape': (3, 5), }").unwrap();
    assert_clean_error(&deixis(&["gwr", "import-npy", &s(&npy), "-o", &s(&out)]), "weights.npy");
    let bad_model = dir.join("bad.json");
    std::fs::write(&bad_model, r#"{"format":"deixis-gwr-model","version":3}"#).unwrap();
    assert_clean_error(&deixis(&["gwr", "info", &s(&bad_model)]), "version 3");
}

#[test]
fn bench_gwr_prints_its_fields() {
    let o = deixis(&["bench", "gwr", "--json"]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["samples"], 5000);
    assert_eq!(v["epochs"], 10);
    assert!(v["ms_per_epoch"].as_f64().unwrap() > 0.0 && v["nodes"].as_u64().unwrap() > 2);
}
