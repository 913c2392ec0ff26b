//! The bad-input list of the hostile-input issue, end to end through the
//! CLI: each gets a message naming the file (and field), exit 1, and
//! nothing written under the output's name.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn deixis(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_deixis")).args(args).output().expect("deixis runs")
}

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

/// Exit 1 with every `needle` in the one-line message.
fn fails_with(o: &Output, needles: &[&str]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    for n in needles {
        assert!(err.contains(n), "{n:?} not in: {err}");
    }
}

#[test]
fn broken_images_are_errors_naming_the_file() {
    let dir = common::temp_dir("bad-images");
    let frame = deixis::synth::scene::render(&deixis::synth::scene::Scene::sample());
    let (jpg, png) = (dir.join("ok.jpg"), dir.join("ok.png"));
    frame.save(&jpg).unwrap();
    frame.save(&png).unwrap();
    let cut = |src: &Path, name: &str| {
        let b = std::fs::read(src).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, &b[..b.len() / 3]).unwrap();
        p
    };
    let o = deixis(&["analyze", &s(&cut(&jpg, "frame3.jpg"))]);
    fails_with(&o, &["frame3.jpg", "JPEG data ends early"]);
    assert!(o.stdout.is_empty(), "nothing printed for a frame that cannot be read: {}", String::from_utf8_lossy(&o.stdout));
    let o = deixis(&["analyze", &s(&cut(&png, "half.png"))]);
    fails_with(&o, &["half.png"]);
    let zero = dir.join("zero.png");
    std::fs::write(&zero, b"").unwrap();
    fails_with(&deixis(&["analyze", &s(&zero)]), &["zero.png", "empty file"]);
    let text = dir.join("notes.png");
    std::fs::write(&text, "just some notes, not a picture").unwrap();
    fails_with(&deixis(&["analyze", &s(&text)]), &["notes.png"]);
    assert!(deixis(&["analyze", &s(&jpg)]).status.success(), "the whole file reads");
}

#[test]
fn hostile_scenarios_are_errors_naming_the_field() {
    let dir = common::temp_dir("bad-scenarios");
    let base = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("datasets/reenactment/amb1_o2_r1_m.scenario.json");
    let good: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&base).unwrap()).unwrap();
    let cases: [(&str, serde_json::Value, &str); 4] = [
        ("/look/light_gain", serde_json::json!([3e38, 3e38, 3e38]), "look.light_gain"),
        // Too large for f32: it reads as infinity.
        ("/look/light_gain", serde_json::json!([1e39, 1.0, 1.0]), "look.light_gain"),
        ("/look/hand_scale", serde_json::json!(-2.0), "look.hand_scale"),
        ("/frames", serde_json::json!(0), "frames"),
    ];
    for (k, (pointer, value, field)) in cases.into_iter().enumerate() {
        let mut v = good.clone();
        *v.pointer_mut(pointer).unwrap() = value;
        let p = dir.join(format!("s{k}.scenario.json"));
        std::fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
        fails_with(&deixis(&["analyze", &s(&p)]), &[&format!("s{k}.scenario.json"), field]);
    }
}

#[test]
fn out_of_range_parameters_inverted_boxes_and_broken_csv() {
    let dir = common::temp_dir("bad-files");
    let frame = dir.join("f.png");
    deixis::synth::scene::render(&deixis::synth::scene::Scene::sample()).save(&frame).unwrap();
    let params = dir.join("params.json");
    std::fs::write(&params, r#"{"gwr":{"noise_threshold":7}}"#).unwrap();
    fails_with(&deixis(&["analyze", "--params", &s(&params), &s(&frame)]), &["params.json", "gwr.noise_threshold"]);

    // An annotation whose box is inverted.
    let data = dir.join("data");
    std::fs::create_dir_all(&data).unwrap();
    let src = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("datasets/reenactment/amb1_o2_r1_m.scenario.json");
    std::fs::copy(&src, data.join("r.scenario.json")).unwrap();
    let mut a: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(src.with_file_name("amb1_o2_r1_m.scenario.json.deixis.json")).unwrap()).unwrap();
    let b = a["objects"][0]["box"].as_array().unwrap().clone();
    a["objects"][0]["box"] = serde_json::json!([b[2], b[3], b[0], b[1]]);
    std::fs::write(data.join("r.scenario.json.deixis.json"), serde_json::to_string(&a).unwrap()).unwrap();
    fails_with(&deixis(&["dataset", "info", &s(&data)]), &["r.scenario.json.deixis.json", "objects[0]", "inverted"]);

    // The authors' CSV with an unterminated quote: nothing is written.
    let csv = dir.join("bad.csv");
    std::fs::write(
        &csv,
        "Filename,\"red (bb, start, end)\",\"yellow (bb, start, end)\",\"green (bb, start, end)\"\n\
         o1_r1_li5,\"[(142, 493), (232, 598)], 57, 105,None,None\n",
    )
    .unwrap();
    let out = dir.join("imported");
    fails_with(&deixis(&["annotations", "import-csv", &s(&csv), "-o", &s(&out)]), &["bad.csv", "line 2"]);
    assert!(!out.exists(), "nothing written");
}
