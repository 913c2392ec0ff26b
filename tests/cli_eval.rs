//! `deixis eval` end to end on a small re-enactment, and its errors.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn deixis(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_deixis")).args(args).output().expect("deixis runs")
}

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

#[test]
fn eval_writes_json_markdown_and_plots_and_caches_features() {
    let dir = common::temp_dir("eval-small");
    let data = dir.join("data");
    assert!(deixis(&["synth", "-o", &s(&data), "--only", "amb1_o2"]).status.success());
    let (json, md, plots) = (dir.join("r.json"), dir.join("r.md"), dir.join("plots"));
    let args = [
        "eval",
        &s(&data),
        "--epochs",
        "2,4",
        "--insertion-thresholds",
        "0.9",
        "--json",
        &s(&json),
        "--markdown",
        &s(&md),
        "--plots",
        &s(&plots),
    ];
    let o = deixis(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("feature cache: 6 files") && err.contains(".deixis-cache"), "the cache's size is reported: {err}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["dataset"]["recordings"], 6);
    assert_eq!(v["deixis_version"], env!("CARGO_PKG_VERSION"));
    assert!(v["array"]["table"]["counts"]["a1"]["tp"].as_u64().unwrap() > 0);
    assert_eq!(v["gwr"].as_array().unwrap().len(), 2, "one cell per epoch count");
    assert_eq!(v["gwr"][0]["folds"].as_array().unwrap().len(), 3);
    assert!(v["grid"]["seed"].is_u64() && v["params"]["skin"]["theta"].is_f64());
    let text = std::fs::read_to_string(&md).unwrap();
    assert!(text.contains("## Pointing array (Tables 2–3)") && text.contains("## GWR network size (Table 4)"), "{text}");
    for f in ["f1_by_class.png", "network_size.png"] {
        let img = image::open(plots.join(f)).unwrap();
        assert!(img.width() > 500, "{f}");
    }
    // Features are cached: a second run with other GWR settings re-analyses nothing.
    let cache = data.join(".deixis-cache");
    let stamps: Vec<_> =
        std::fs::read_dir(&cache).unwrap().flatten().map(|e| (e.path(), e.metadata().unwrap().modified().unwrap())).collect();
    assert_eq!(stamps.len(), 6);
    let o = deixis(&["eval", &s(&data), "--method", "gwr", "--epochs", "3", "--insertion-thresholds", "0.85", "--json", &s(&json)]);
    assert!(o.status.success());
    for (p, t) in stamps {
        assert_eq!(std::fs::metadata(&p).unwrap().modified().unwrap(), t, "{} was rewritten", p.display());
    }
    // The authors' training loop, named in the report and recorded in the JSON.
    let args = ["eval", &s(&data), "--method", "gwr", "--epochs", "3", "--insertion-thresholds", "0.9", "--gwr-rule", "authors-code"];
    let o = deixis(&[&args[..], &["--json", &s(&json), "--markdown", &s(&md)]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["grid"]["base"]["rule"], "authors_code");
    assert!(v["gwr"][0]["nodes"]["mean"].as_f64().unwrap() >= 2.0);
    assert!(std::fs::read_to_string(&md).unwrap().contains("Training loop: the authors' code as it runs"));
}

#[test]
fn eval_errors_are_clear() {
    let dir = common::temp_dir("eval-bad");
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = deixis(&["eval", &s(&empty)]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no annotated recordings"));
    let data = dir.join("two");
    assert!(deixis(&["synth", "-o", &s(&data), "--only", "amb1_o2_r1_m"]).status.success());
    let o = deixis(&["eval", &s(&data), "--method", "magic"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown method \"magic\""));
    let o = deixis(&["eval", &s(&data), "--gwr-rule", "magic"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("unknown training rule \"magic\": use one of paper, authors-code") && !err.contains("panicked"), "{err}");
    let o = deixis(&["eval", &s(&data), "--method", "gwr", "--epochs", "2"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(err.contains("no test data") && !err.contains("panicked"), "{err}");
    // Annotations whose recording is missing.
    let orphan = dir.join("orphan");
    std::fs::create_dir_all(&orphan).unwrap();
    std::fs::copy(data.join("amb1_o2_r1_m.scenario.json.deixis.json"), orphan.join("gone.avi.deixis.json")).unwrap();
    let o = deixis(&["eval", &s(&orphan), "--method", "array"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("gone.avi") && o.status.code() == Some(1), "{err}");
}

/// `--hand-source skin,landmarks,fused` runs the protocol once per source,
/// writes one report per source and prints the F1 tables side by side.
#[cfg(feature = "landmarks")]
#[test]
fn eval_per_hand_source_side_by_side() {
    let dir = common::temp_dir("eval-sources");
    let data = dir.join("data");
    assert!(deixis(&["synth", "-o", &s(&data), "--only", "amb1_o2_r1"]).status.success());
    let json = dir.join("r.json");
    let args =
        ["eval", &s(&data), "--hand-source", "skin,landmarks,fused", "--epochs", "2", "--insertion-thresholds", "0.9", "--json", &s(&json)];
    let o = deixis(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("## Hand sources side by side"), "{out}");
    for name in ["skin", "landmarks", "fused"] {
        assert!(out.contains(&format!("{name}: array")), "{out}");
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join(format!("r.{name}.json"))).unwrap()).unwrap();
        assert_eq!(v["params"]["hand"]["source"], name);
        assert!(v["array"]["table"]["counts"]["a1"].is_object());
    }
    assert!(out.lines().any(|l| l.starts_with("| a1 |")) && out.lines().any(|l| l.starts_with("| overall |")), "{out}");
    let bad = deixis(&["eval", &s(&data), "--hand-source", "skin,paws"]);
    assert_eq!(bad.status.code(), Some(2), "a usage error");
    assert!(String::from_utf8_lossy(&bad.stderr).contains("paws"));
}
