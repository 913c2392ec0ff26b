//! The fuzz targets: every file deixis reads, through the function a user's
//! file reaches. An input may be refused, but only with an error that names
//! the file; a panic, a hang or an error without the file's name is a find.
//! Inputs that load are also used (analysed, rendered, predicted) where
//! that is cheap, since a value can pass a parser and still break its user.

use std::path::Path;

use deixis::annotation::doc::AnnotationDoc;
use deixis::gwr::model_file::GwrModel;
use deixis::params::Params;
use deixis::pipeline::Analyzer;

pub struct Target {
    pub name: &'static str,
    /// Writes `data` as file `file` in the scratch folder `dir` and reads it.
    pub run: fn(dir: &Path, file: &str, data: &[u8], heavy: bool),
    /// Seeds made by the project's own writers (committed to the corpus).
    pub seeds: fn() -> Vec<(String, Vec<u8>)>,
    /// Committed data files used as seeds as they are (repository-relative).
    pub data_seeds: &'static [&'static str],
}

#[cfg_attr(not(feature = "app"), allow(unused_mut))]
pub fn all() -> Vec<Target> {
    let mut t = vec![
        Target { name: "image", run: image, seeds: image_seeds, data_seeds: &[] },
        Target { name: "scenario", run: scenario, seeds: scenario_seeds, data_seeds: &[] },
        Target { name: "skin_model", run: skin_model, seeds: skin_model_seeds, data_seeds: &[] },
        Target {
            name: "skin_npy",
            run: skin_npy,
            seeds: Vec::new,
            data_seeds: &["datasets/nico/reference-skin/cr_cb_skin.npy", "datasets/nico/reference-skin/cr_cb_no_skin.npy"],
        },
        Target { name: "gwr_json", run: gwr_json, seeds: gwr_json_seeds, data_seeds: &[] },
        Target {
            name: "gwr_npy",
            run: gwr_npy,
            seeds: Vec::new,
            data_seeds: &[
                "datasets/nico/reference-gwr/weights.npy",
                "datasets/nico/reference-gwr/labels.npy",
                "datasets/nico/reference-gwr/edges.npy",
                "datasets/nico/reference-gwr/error_count.npy",
            ],
        },
        Target { name: "annotation", run: annotation, seeds: annotation_seeds, data_seeds: &[] },
        Target { name: "authors_csv", run: authors_csv, seeds: Vec::new, data_seeds: &["datasets/nico/labeled_video_data.csv"] },
        Target { name: "params", run: params, seeds: params_seeds, data_seeds: &[] },
        Target { name: "manifest", run: manifest, seeds: manifest_seeds, data_seeds: &[] },
        Target { name: "ffprobe", run: ffprobe, seeds: ffprobe_seeds, data_seeds: &[] },
        Target { name: "features", run: features, seeds: features_seeds, data_seeds: &[] },
    ];
    #[cfg(feature = "app")]
    t.push(Target { name: "session", run: session, seeds: session_seeds, data_seeds: &[] });
    t
}

/// The repository's root (the tests and the fuzz example belong to crates/deixis-cli).
pub fn repo_root() -> std::path::PathBuf {
    std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

fn write(dir: &Path, file: &str, data: &[u8]) -> std::path::PathBuf {
    let p = dir.join(file);
    std::fs::write(&p, data).expect("the scratch folder is writable");
    p
}

/// The oracle for refusals: the message names the file.
fn names_file(e: impl std::fmt::Display, file: &str) {
    let msg = e.to_string();
    assert!(msg.contains(file), "the error does not name {file}: {msg}");
    assert!(!msg.trim().is_empty());
}

fn tiny_frame() -> image::RgbImage {
    let scene = deixis::synth::scene::Scene::sample();
    image::imageops::thumbnail(&deixis::synth::scene::render(&scene), 140, 190)
}

fn analyse_with(params: Params, model: deixis::vision::skin::SkinModel) {
    let a = Analyzer::new(params, model);
    let _ = a.analyze(&tiny_frame(), &[]);
}

fn image(dir: &Path, file: &str, data: &[u8], _: bool) {
    let p = write(dir, file, data);
    if let Err(e) = deixis::imageio::load_rgb(&p) {
        names_file(e, file);
    }
    if let Err(e) = deixis::imageio::header_size(&p) {
        names_file(e, file);
    }
}

fn image_seeds() -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let rgb = image::RgbImage::from_fn(24, 16, |x, y| image::Rgb([(x * 10) as u8, (y * 15) as u8, 128]));
    let mut enc = |name: &str, img: image::DynamicImage, fmt: image::ImageFormat| {
        let mut buf = std::io::Cursor::new(Vec::new());
        img.write_to(&mut buf, fmt).expect("encodes");
        out.push((name.to_string(), buf.into_inner()));
    };
    enc("rgb.png", image::DynamicImage::ImageRgb8(rgb.clone()), image::ImageFormat::Png);
    enc("gray.png", image::DynamicImage::ImageLuma8(image::imageops::grayscale(&rgb)), image::ImageFormat::Png);
    enc("rgba.png", image::DynamicImage::ImageRgba8(image::DynamicImage::ImageRgb8(rgb.clone()).to_rgba8()), image::ImageFormat::Png);
    enc("deep.png", image::DynamicImage::ImageRgb16(image::DynamicImage::ImageRgb8(rgb.clone()).to_rgb16()), image::ImageFormat::Png);
    enc("frame.jpg", image::DynamicImage::ImageRgb8(rgb), image::ImageFormat::Jpeg);
    let frame = image::imageops::thumbnail(&tiny_frame(), 48, 64);
    enc("scene.jpg", image::DynamicImage::ImageRgb8(frame), image::ImageFormat::Jpeg);
    out
}

fn scenario(dir: &Path, file: &str, data: &[u8], heavy: bool) {
    let p = write(dir, "fuzz.scenario.json", data);
    match deixis::recording::open(&p) {
        Err(e) => names_file(e, "fuzz.scenario.json"),
        Ok(r) if heavy => {
            let last = r.info().frames - 1;
            for n in [0, last / 2, last] {
                let _ = r.frame(n);
            }
        }
        Ok(_) => {}
    }
    let _ = file;
}

fn scenario_seeds() -> Vec<(String, Vec<u8>)> {
    let mut recs = deixis::synth::reenact::paper_dataset(1);
    let mut picked = vec![recs.swap_remove(0), recs.swap_remove(60)];
    picked.extend(deixis::synth::reenact::edge_cases(1).into_iter().step_by(7));
    let mut out: Vec<(String, Vec<u8>)> =
        picked.iter().map(|r| (format!("{}.scenario.json", r.scenario.name), r.scenario.to_json_pretty().into_bytes())).collect();
    let mut flat = picked[0].scenario.clone();
    flat.style = deixis::synth::gesture::Style::Flat;
    out.push(("flat.scenario.json".into(), flat.to_json_pretty().into_bytes()));
    out
}

fn skin_model(dir: &Path, file: &str, data: &[u8], heavy: bool) {
    let p = write(dir, file, data);
    match deixis::vision::skin_file::load(&p) {
        Err(e) => names_file(e, file),
        Ok(m) if heavy => analyse_with(Params::default(), m),
        Ok(_) => {}
    }
}

/// Small models in the file's own layout (the built-in one is 3 MB).
fn skin_model_seeds() -> Vec<(String, Vec<u8>)> {
    let model = |normalization: &str, sigma: f64, luma: Option<f64>| {
        let skin: Vec<(u16, u16, f64)> = (0..12).map(|i| (100 + i, 150 + i / 2, 10.0 + i as f64)).collect();
        let non_skin: Vec<(u16, u16, f64)> = (0..12).map(|i| (128 - i, 128 + i, 40.0 - i as f64)).collect();
        let mut v = serde_json::json!({
            "format": "deixis-skin-model", "version": 1, "normalization": normalization, "smoothing_sigma_bins": sigma,
            "skin": {"total": skin.iter().map(|b| b.2).sum::<f64>(), "bins": skin},
            "non_skin": {"total": non_skin.iter().map(|b| b.2).sum::<f64>(), "bins": non_skin},
        });
        if let Some(l) = luma {
            v["reference_luma"] = serde_json::json!(l);
        }
        serde_json::to_vec_pretty(&v).expect("serialises")
    };
    vec![
        ("grey_edge.skin.json".into(), model("grey_edge", 1.5, Some(180.0))),
        ("none.skin.json".into(), model("none", 0.0, None)),
        ("white_patch.skin.json".into(), model("white_patch", 3.0, Some(200.0))),
    ]
}

fn skin_npy(dir: &Path, file: &str, data: &[u8], heavy: bool) {
    let names = ["cr_cb_skin.npy", "cr_cb_no_skin.npy"];
    let other = names.iter().find(|n| **n != file).copied().unwrap_or(names[1]);
    let other_data =
        std::fs::read(repo_root().join("datasets/nico/reference-skin").join(other)).expect("the authors' histograms are in the repository");
    let mine = write(dir, file, data);
    let theirs = write(dir, other, &other_data);
    let (skin, non_skin) = if file == names[0] { (&mine, &theirs) } else { (&theirs, &mine) };
    match deixis::vision::skin_file::import_authors_npy(skin, non_skin) {
        Err(e) => names_file(e, file),
        Ok(m) if heavy => analyse_with(Params::default(), m),
        Ok(_) => {}
    }
}

fn reference_gwr() -> GwrModel {
    let dir = repo_root().join("datasets/nico/reference-gwr");
    deixis::gwr::npy_io::import_npy(&dir, &deixis::gwr::npy_io::AUTHORS_FEATURE_RANGES, [700, 950]).expect("the reference GWR imports").0
}

fn predict_with(m: &GwrModel) {
    let pp = Params::default().gwr;
    for v in [[90.0, 300.0, 300.0, 400.0, 500.0], [0.0; 5], [1e300, -1e300, 0.0, 5.0, 1.0]] {
        let _ = m.predict_raw(&v, &pp);
    }
}

fn gwr_json(dir: &Path, file: &str, data: &[u8], _: bool) {
    let p = write(dir, file, data);
    match GwrModel::load(&p) {
        Err(e) => names_file(e, file),
        Ok(m) => predict_with(&m),
    }
}

fn gwr_json_seeds() -> Vec<(String, Vec<u8>)> {
    vec![("reference.gwr.json".into(), reference_gwr().to_json().into_bytes())]
}

fn gwr_npy(dir: &Path, file: &str, data: &[u8], _: bool) {
    let src = repo_root().join("datasets/nico/reference-gwr");
    for f in ["weights.npy", "labels.npy", "edges.npy", "error_count.npy"] {
        let d = if f == file { data.to_vec() } else { std::fs::read(src.join(f)).expect("the reference GWR is in the repository") };
        write(dir, f, &d);
    }
    match deixis::gwr::npy_io::import_npy(dir, &deixis::gwr::npy_io::AUTHORS_FEATURE_RANGES, [700, 950]) {
        Err(e) => names_file(e, file),
        Ok((m, _)) => predict_with(&m),
    }
}

fn annotation(dir: &Path, file: &str, data: &[u8], _: bool) {
    let p = write(dir, file, data);
    match AnnotationDoc::load(&p) {
        Err(e) => names_file(e, file),
        Ok(doc) => {
            let _ = doc.pointing_frames();
            let _ = (0..doc.pointing_frames().min(50)).filter(|&n| doc.target_at(n).is_some()).count();
            let _ = deixis::annotation::csv_io::export_csv(std::slice::from_ref(&doc), &doc.allowed_colors());
        }
    }
}

fn annotation_seeds() -> Vec<(String, Vec<u8>)> {
    let recs = deixis::synth::reenact::paper_dataset(1);
    [0, 33, 94].iter().map(|&i| (format!("r{i}.deixis.json"), recs[i].annotation.to_json_pretty().into_bytes())).collect()
}

fn authors_csv(_: &Path, file: &str, data: &[u8], _: bool) {
    let text = String::from_utf8_lossy(data);
    match deixis::annotation::csv_io::import_csv(&text, file) {
        Err(e) => names_file(e, file),
        Ok(docs) => {
            for d in docs.iter().take(5) {
                let _ = deixis::annotation::csv_io::export_csv(std::slice::from_ref(d), &d.allowed_colors());
            }
        }
    }
}

fn params(dir: &Path, file: &str, data: &[u8], heavy: bool) {
    let p = write(dir, file, data);
    match Params::load(&p) {
        Err(e) => names_file(e, file),
        Ok(params) if heavy => analyse_with(params, deixis::vision::skin::builtin_model()),
        Ok(_) => {}
    }
}

fn params_seeds() -> Vec<(String, Vec<u8>)> {
    let paper = Params { skin: deixis::params::SkinParams::paper(), ..Params::default() };
    let mut landmarks = Params::default();
    landmarks.hand.source = deixis::vision::landmarks::HandSource::Fused;
    vec![
        ("default.params.json".into(), Params::default().to_json_pretty().into_bytes()),
        ("paper.params.json".into(), paper.to_json_pretty().into_bytes()),
        ("fused.params.json".into(), landmarks.to_json_pretty().into_bytes()),
        ("partial.params.json".into(), br#"{"skin": {"theta": 6.0}, "gwr": {"noise_threshold": 0.2}}"#.to_vec()),
    ]
}

fn manifest(dir: &Path, file: &str, data: &[u8], _: bool) {
    let doc = &deixis::synth::reenact::paper_dataset(1)[0].annotation;
    write(dir, "a.deixis.json", doc.to_json_pretty().as_bytes());
    let p = write(dir, file, data);
    if let Err(e) = deixis::dataset::open_dataset(&p) {
        names_file(e, file);
    }
}

fn manifest_seeds() -> Vec<(String, Vec<u8>)> {
    vec![(
        "dataset.json".into(),
        br#"{"format": "deixis-dataset", "version": 1, "recordings": [{"recording": "a.avi", "annotations": "a.deixis.json"}, {"recording": "b.avi"}]}"#.to_vec(),
    )]
}

fn ffprobe(_: &Path, _: &str, data: &[u8], _: bool) {
    if let Err(e) = deixis::recording::video::parse_ffprobe(data, Path::new("clip.avi")) {
        names_file(e, "clip.avi");
    }
}

fn ffprobe_seeds() -> Vec<(String, Vec<u8>)> {
    let probe = r#"{
    "programs": [

    ],
    "streams": [
        {
            "width": 700,
            "height": 950,
            "r_frame_rate": "25/1",
            "avg_frame_rate": "25/1",
            "start_time": "0.000000",
            "nb_frames": "48",
            "nb_read_packets": "48"
        }
    ]
}"#;
    vec![("probe.json".into(), probe.as_bytes().to_vec()), ("empty.json".into(), br#"{"streams": []}"#.to_vec())]
}

fn features(dir: &Path, file: &str, data: &[u8], _: bool) {
    let p = write(dir, file, data);
    match deixis::gwr::features_file::read_features(&p) {
        Err(e) => names_file(e, file),
        Ok(set) => {
            let norm = set.normalization();
            let _ = set.to_train_data(&norm, set.frame_size.unwrap_or([700, 950]));
        }
    }
}

fn features_seeds() -> Vec<(String, Vec<u8>)> {
    let json = r#"{"frame_size": [700, 950], "samples": [
  {"features": [91.5, 300.0, 420.0, 350.0, 520.0], "box": [280, 500, 360, 600]},
  {"features": [75.0, 310.0, 410.0, 250.0, 515.0], "box": [100, 500, 180, 600]},
  {"features": [104.0, 305.0, 415.0, 460.0, 525.0], "box": [450, 495, 540, 600]}]}"#;
    let csv = "alpha_deg,centroid_x,centroid_y,fingertip_x,fingertip_y,box_x1,box_y1,box_x2,box_y2\n91.5,300,420,350,520,280,500,360,600\n75,310,410,250,515,100,500,180,600\n";
    vec![("samples.json".into(), json.as_bytes().to_vec()), ("samples.csv".into(), csv.as_bytes().to_vec())]
}

#[cfg(feature = "app")]
fn session(dir: &Path, file: &str, data: &[u8], _: bool) {
    let p = write(dir, file, data);
    let (_, message) = deixis_viewer::state::settings::Settings::load(&p);
    if let Some(m) = message {
        names_file(m, file);
    }
}

#[cfg(feature = "app")]
fn session_seeds() -> Vec<(String, Vec<u8>)> {
    let mut s = deixis_viewer::state::settings::Settings { frame: 42, ..Default::default() };
    s.remember(Path::new("/data/o1_r1_m.avi"));
    s.params.skin.theta = 6.5;
    let text = serde_json::to_string_pretty(&s).expect("settings serialise");
    vec![("session.json".into(), text.into_bytes())]
}
