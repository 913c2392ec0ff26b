//! The re-enactment: the paper's Table 1, the authors' table, pinned frames,
//! and the pipeline on its pointing frames.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use deixis::pipeline::Analyzer;
use deixis::synth::reenact::{edge_cases, paper_dataset};
use deixis::synth::scene::render;

fn deixis(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_deixis")).args(args).output().expect("deixis runs")
}

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

fn info(dir: &Path) -> serde_json::Value {
    let o = deixis(&["dataset", "info", &s(dir), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn default_reenactment_reproduces_table_1() {
    let dir = common::temp_dir("synth-default");
    let o = deixis(&["synth", "-o", &s(&dir)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v = info(&dir);
    assert_eq!(v["by_class"], serde_json::json!({"none": 16, "a1": 10, "a2": 22, "a3": 20, "a4": 27}));
    assert_eq!(v["by_objects"], serde_json::json!({"1": 16, "2": 33, "3": 46}));
    assert_eq!(v["edge_cases"], 23);
    assert_eq!(v["recordings"], 118);
    // Scenario files are small enough to commit.
    let biggest = std::fs::read_dir(&dir).unwrap().flatten().map(|e| e.metadata().unwrap().len()).max().unwrap();
    assert!(biggest < 4096, "{biggest} bytes");
}

#[test]
fn authors_table_round_trips_and_drives_the_reenactment() {
    let Some(nico) = common::nico_dir() else { return };
    let csv = nico.join("labeled_video_data.csv");
    let ann = common::temp_dir("csv-import");
    assert!(deixis(&["annotations", "import-csv", &s(&csv), "-o", &s(&ann)]).status.success());
    let back = ann.join("back.csv");
    assert!(deixis(&["annotations", "export-csv", &s(&ann), "-o", &s(&back)]).status.success());
    assert_eq!(std::fs::read(&back).unwrap(), std::fs::read(&csv).unwrap(), "byte-exact round trip");
    let dir = common::temp_dir("synth-csv");
    assert!(deixis(&["synth", "-o", &s(&dir), "--layouts", &s(&csv), "--no-edge-cases"]).status.success());
    let v = info(&dir);
    assert_eq!(v["recordings"], 95);
    assert_eq!(v["by_class"], serde_json::json!({"none": 16, "a1": 10, "a2": 22, "a3": 20, "a4": 27}));
    let again = dir.join("again.csv");
    assert!(deixis(&["annotations", "export-csv", &s(&dir), "-o", &s(&again)]).status.success());
    assert_eq!(std::fs::read(&again).unwrap(), std::fs::read(&csv).unwrap(), "the CSV-driven re-enactment keeps the authors' rows");
}

#[test]
fn bad_annotations_are_named_and_nothing_is_written_half() {
    let dir = common::temp_dir("bad-ann");
    let csv = dir.join("t.csv");
    let header = "Filename,\"red (bb, start, end)\",\"yellow (bb, start, end)\",\"green (bb, start, end)\"\n,,,\n";
    std::fs::write(&csv, format!("{header}o1_r1_m,None,None,\"[(96, 504), (182, 604)], 62, 100\"\no1_r1_li1,None,\"[(96, 504)]\",None"))
        .unwrap();
    let out = dir.join("docs");
    let o = deixis(&["annotations", "import-csv", &s(&csv), "-o", &s(&out)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(err.contains("line 4, column \"yellow\""), "{err}");
    assert!(!out.exists() || std::fs::read_dir(&out).unwrap().count() == 0, "nothing written");
    // Sidecars with a box outside the frame, an interval past the end, an unknown colour.
    let ds = dir.join("ds");
    std::fs::create_dir_all(&ds).unwrap();
    let r = &paper_dataset(1)[20];
    let doc = serde_json::to_value(&r.annotation).unwrap();
    for (field, value, needle) in [
        ("/objects/0/box", serde_json::json!([600.0, 500.0, 720.0, 600.0]), "not inside the 700×950 frame"),
        ("/intervals/0/last", serde_json::json!(100_000), "past the recording's last frame"),
        ("/objects/0/color", serde_json::json!("purple"), "unknown colour"),
    ] {
        let mut d = doc.clone();
        *d.pointer_mut(field).unwrap() = value;
        let path = ds.join("x.scenario.json.deixis.json");
        std::fs::write(&path, d.to_string()).unwrap();
        let o = deixis(&["dataset", "info", &s(&ds)]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{field}");
        assert!(err.contains("x.scenario.json.deixis.json") && err.contains(needle), "{field}: {err}");
    }
}

/// FNV-1a over the pixels.
fn hash(img: &image::RgbImage) -> u64 {
    img.as_raw().iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

#[test]
fn first_frames_of_gestures_are_pinned() {
    let data = paper_dataset(1);
    let edges = edge_cases(1);
    let picks = [(&data[0], "o1"), (&data[50], "a3"), (&data[94], "a4"), (&edges[12], "edge")];
    let got: Vec<u64> = picks
        .iter()
        .map(|(r, _)| {
            let g = &r.scenario.gestures[0];
            hash(&render(&r.scenario.scene_at(g.hold[0].saturating_sub(g.approach_frames))))
        })
        .collect();
    eprintln!("pinned hashes: {got:#x?}");
    // edges[12] (edge_open_hand_4) holds up both hands since the photographic work.
    let want = [0x4228945100c7e9b5, 0xaff905be5c827019, 0xa361b91ec4df9244, 0x602cc76052e8c592];
    assert_eq!(got, want, "the first frame of a gesture changed for the same seed");
}

#[test]
fn pipeline_finds_hand_fingertip_and_targets_on_the_reenactment() {
    let Some(nico) = common::nico_dir() else { return };
    let items = deixis::vision::skin_train::load_masked_images(&nico.join("skin/images"), &nico.join("skin/masks")).unwrap();
    let refs: Vec<_> = items.iter().collect();
    let skin = deixis::vision::skin_train::train_skin_model(&refs, deixis::vision::skin::ChromaNormalization::WhitePatch, 1.0);
    let analyzer = Analyzer::new(Default::default(), skin);
    let mut per_class = std::collections::BTreeMap::new();
    for r in paper_dataset(1) {
        for iv in &r.annotation.intervals {
            for n in (iv.first..=iv.last).step_by(12) {
                let scene = r.scenario.scene_at(n);
                let true_tip = scene.hand.as_ref().unwrap().tip;
                let fa = analyzer.analyze(&render(&scene), &[]);
                let c: &mut [usize; 3] = per_class.entry(r.annotation.ambiguity_class.key()).or_default();
                c[0] += 1;
                c[1] += fa.hand.as_ref().and_then(|h| h.fingertip()).is_some_and(|t| t.dist(true_tip) <= 10.0) as usize;
                c[2] += (fa.array.as_ref().and_then(|a| a.target.as_deref()) == Some(iv.object.as_str())) as usize;
            }
        }
    }
    for (class, [n, tip, target]) in &per_class {
        eprintln!(
            "{class}: {n} frames, hand and fingertip right {:.1} %, array target right {:.1} %",
            100.0 * *tip as f64 / *n as f64,
            100.0 * *target as f64 / *n as f64
        );
    }
    // On the 12 real frames the fingertip is right every time: so here too.
    assert!(per_class.values().all(|[n, tip, _]| tip == n), "{per_class:?}");
    let [n, _, target] = per_class["a1"];
    assert!(target as f64 >= 0.9 * n as f64, "a1 targets {target}/{n}");
}

#[test]
fn image_and_video_formats_open_as_the_same_recording() {
    let dir = common::temp_dir("synth-formats");
    for format in ["images", "video", "scenario"] {
        let o = deixis(&["synth", "-o", &s(&dir), "--only", "amb1_o2_r1_m", "--format", format, "--no-edge-cases"]);
        assert!(o.status.success(), "{format}: {}", String::from_utf8_lossy(&o.stderr));
    }
    let scenario = deixis::recording::open(&dir.join("amb1_o2_r1_m.scenario.json")).unwrap();
    let images = deixis::recording::open(&dir.join("amb1_o2_r1_m")).unwrap();
    let video = deixis::recording::open(&dir.join("amb1_o2_r1_m.avi")).unwrap();
    assert_eq!(images.info().frames, scenario.info().frames);
    assert_eq!(video.info().frames, scenario.info().frames);
    let n = 100;
    assert!(*images.frame(n).unwrap() == *scenario.frame(n).unwrap(), "PNG frames are lossless");
    // The video is lossy: close, not equal.
    let (a, b) = (video.frame(n).unwrap(), scenario.frame(n).unwrap());
    let mean_diff = a.as_raw().iter().zip(b.as_raw()).map(|(x, y)| (*x as f64 - *y as f64).abs()).sum::<f64>() / a.as_raw().len() as f64;
    assert!(mean_diff < 6.0, "mean difference {mean_diff}");
    assert_eq!(info(&dir)["recordings"], 3, "three annotated recordings");
    assert!(
        !std::fs::read_dir(&dir).unwrap().flatten().any(|e| e.file_name().to_string_lossy().contains("partial")),
        "no partial output left"
    );
}

/// The objects stage of a recording re-checks only the 64-pixel blocks that
/// changed since the last frame and keeps the cleaning of colours whose
/// masks stayed: on every frame of a re-enactment recording, rendered
/// (sensor noise: few blocks repeat) and as MPEG-4 video (most blocks
/// repeat byte for byte), and on the authors' 12 real frames as a folder,
/// it finds what the whole-frame stage finds, and the rest of the pipeline
/// with it.
#[test]
fn the_objects_recheck_equals_the_whole_frame_stage_on_recordings() {
    use deixis::pipeline::Tracker;
    let dir = common::temp_dir("objects-recheck");
    for format in ["scenario", "video"] {
        let o = deixis(&["synth", "-o", &s(&dir), "--format", format, "--only", "amb2_o3_r1_li1", "--no-edge-cases"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let analyzer = Analyzer::new(Default::default(), deixis::vision::skin::builtin_model());
    let mut recordings: Vec<(String, Box<dyn deixis::recording::Recording>)> = ["amb2_o3_r1_li1.scenario.json", "amb2_o3_r1_li1.avi"]
        .iter()
        .map(|name| (name.to_string(), deixis::recording::open(&dir.join(name)).unwrap()))
        .collect();
    // The authors' 12 real frames as a folder, where no block repeats.
    if let Some(nico) = common::nico_dir() {
        recordings.push(("nico frames".into(), deixis::recording::open(&nico.join("skin/images")).unwrap()));
    }
    for (name, rec) in recordings {
        let (mut rechecking, mut whole) = (Tracker::new(), Tracker::without_objects_memory());
        let (mut changed, mut blocks, mut colours_kept) = (0, 0, 0);
        for n in 0..rec.info().frames.min(60) {
            let img = rec.frame(n).unwrap();
            let (a, b) = (rechecking.step(&analyzer, &img), whole.step(&analyzer, &img));
            let stage = |fa: &deixis::pipeline::FrameAnalysis| fa.object_candidates.as_ref().map(|o| o.candidates.clone());
            assert_eq!((&a.object_masks, stage(&a), &a.objects), (&b.object_masks, stage(&b), &b.objects), "{name} frame {n}");
            assert_eq!((&a.skin, &a.hands, &a.array), (&b.skin, &b.hands, &b.array), "{name} frame {n}");
            assert_eq!(a.object_masks, analyzer.candidates(&img, a.chroma_gains).0, "{name} frame {n}: the whole-frame stage");
            assert!(name.starts_with("nico") || !a.objects.is_empty(), "{name} frame {n}: the cubes are found");
            let r = rechecking.last_recheck().unwrap();
            if !r.fresh {
                (changed, blocks) = (changed + r.blocks_changed, blocks + r.blocks);
                colours_kept += (0..a.object_masks.len()).filter(|&c| !r.color_changed(c)).count();
            }
            assert!(whole.last_recheck().is_none());
        }
        let share = changed as f64 / blocks.max(1) as f64;
        eprintln!("{name}: {:.1} % of the compared blocks decided again, {colours_kept} colour cleanings kept", 100.0 * share);
        if name.ends_with(".avi") {
            assert!(blocks > 0 && share < 0.5, "{name}: the video repeats most blocks ({share:.2} decided again)");
            assert!(colours_kept > 0, "{name}: some colour's mask stays from frame to frame");
        }
    }
}
