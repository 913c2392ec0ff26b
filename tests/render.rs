//! `deixis render` and the core rasteriser: outputs by name, clear errors,
//! a video that ffprobe reads, and one golden image per layer.

mod common;

use std::path::PathBuf;
use std::process::{Command, Output};

use deixis::overlay::{Layer, LayerSettings};
use deixis::pipeline::{Analyzer, Tracker};
use deixis::render::FrameRenderer;

fn deixis(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_deixis")).args(args).output().expect("deixis runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A re-enacted recording with its annotation (ground truth drawn too).
fn scenario() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("datasets/reenactment/amb1_o2_r1_m.scenario.json")
}

fn pointing_frame() -> usize {
    let doc = deixis::annotation::AnnotationDoc::load(&deixis::annotation::doc::sidecar_path(&scenario())).unwrap();
    doc.intervals[0].first + 12
}

#[test]
fn one_frame_to_png_and_frames_to_a_folder() {
    let dir = common::temp_dir("render-png");
    let png = dir.join("f.png");
    let n = pointing_frame().to_string();
    let o = deixis(&["render", scenario().to_str().unwrap(), "-o", png.to_str().unwrap(), "--frames", &n, "--scale", "0.5"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (350, 475));
    let frames = format!("{}..{}", pointing_frame(), pointing_frame() + 3);
    let o = deixis(&[
        "render",
        scenario().to_str().unwrap(),
        "-o",
        dir.to_str().unwrap(),
        "--frames",
        &frames,
        "--layers",
        "hull,array,labels",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let pngs: Vec<_> =
        std::fs::read_dir(&dir).unwrap().flatten().filter(|e| e.file_name().to_string_lossy().starts_with("frame")).collect();
    assert_eq!(pngs.len(), 3);
    assert!(dir.join(format!("frame{:06}.png", pointing_frame())).is_file());
}

#[test]
fn bad_outputs_and_layers_are_clear_errors() {
    let dir = common::temp_dir("render-bad");
    let s = scenario();
    let s = s.to_str().unwrap();
    let cases: [(Vec<String>, &str); 4] = [
        (vec!["-o".into(), dir.join("x.gif").display().to_string()], "not a render output"),
        (vec!["-o".into(), dir.join("x.png").display().to_string()], "a .png holds one frame"),
        (
            vec!["-o".into(), dir.join("x.png").display().to_string(), "--frames".into(), "3".into(), "--layers".into(), "hul".into()],
            "unknown layer",
        ),
        (
            vec!["-o".into(), dir.join("x.png").display().to_string(), "--frames".into(), "3".into(), "--scale".into(), "0".into()],
            "--scale",
        ),
    ];
    for (args, needle) in cases {
        let mut all = vec!["render", s];
        all.extend(args.iter().map(String::as_str));
        let o = deixis(&all);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(!err.contains("panicked") && err.contains(needle), "{needle}: {err}");
    }
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0, "nothing written");
}

#[test]
fn a_video_is_written_under_its_name_only_when_finished() {
    if Command::new("ffmpeg").arg("-version").output().is_err() {
        panic!("ffmpeg is needed (scripts/test installs it)");
    }
    let dir = common::temp_dir("render-video");
    let mp4 = dir.join("clip.mp4");
    let frames = format!("{}..{}", pointing_frame(), pointing_frame() + 10);
    let o = deixis(&["render", scenario().to_str().unwrap(), "-o", mp4.to_str().unwrap(), "--frames", &frames, "--scale", "0.5"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("encoding with"), "says which codec: {}", stderr(&o));
    let probe = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-count_frames",
            "-select_streams",
            "v:0",
            "-show_entries",
            "stream=nb_read_frames,width,height",
            "-of",
            "csv=p=0",
        ])
        .arg(&mp4)
        .output()
        .unwrap();
    assert_eq!(String::from_utf8_lossy(&probe.stdout).trim(), "350,476,10", "even height for yuv420p; 10 frames");
    assert!(deixis::render::video::partial_files(&mp4).is_empty(), "no temporary file left");
    // A writer dropped before it finishes leaves nothing under either name.
    let abandoned = dir.join("abandoned.mp4");
    let mut w = deixis::render::VideoWriter::create(&abandoned, (64, 48), 10.0).unwrap();
    w.write(&image::RgbImage::new(64, 48)).unwrap();
    drop(w);
    assert!(!abandoned.exists() && deixis::render::video::partial_files(&abandoned).is_empty());
}

fn render_layer(layer: Layer, fa_frame: usize) -> image::RgbImage {
    let rec = deixis::recording::open(&scenario()).unwrap();
    let analyzer = Analyzer::new(Default::default(), deixis::vision::skin::builtin_model());
    let mut tracker = Tracker::new();
    let mut last = None;
    for (_, img) in rec.frames(0..fa_frame + 1) {
        let img = img.unwrap();
        let fa = tracker.step(&analyzer, &img);
        last = Some((img, fa));
    }
    let (img, fa) = last.unwrap();
    // The frame left out: flat backgrounds keep the goldens small.
    let layers = LayerSettings::from_spec(&format!("frame:0,{},labels", layer.name())).unwrap();
    let doc = deixis::annotation::AnnotationDoc::load(&deixis::annotation::doc::sidecar_path(&scenario())).unwrap();
    let r = FrameRenderer { layers, scale: 0.5, annotation: Some(doc), gwr: None };
    r.render(fa_frame, &img, &fa, &analyzer)
}

/// One golden image per layer of the core rasteriser on a pointing frame
/// (`tests/golden/render/`, renewed with `UPDATE_GOLDEN=1`).
#[test]
fn each_layer_renders_as_its_golden_image() {
    let n = pointing_frame();
    for layer in [
        Layer::SkinRaw,
        Layer::ObjectBoxes,
        Layer::HandContour,
        Layer::Hull,
        Layer::Triangles,
        Layer::Defects,
        Layer::Fingertips,
        Layer::PointingArray,
        Layer::GroundTruth,
    ] {
        let img = render_layer(layer, n);
        let lit = img.pixels().filter(|p| p.0.iter().any(|&c| c > 60)).count();
        assert!(lit > 30, "{layer:?} draws something ({lit} px)");
        common::check_golden(&format!("render/{}.png", layer.name()), &image::DynamicImage::ImageRgb8(img));
    }
}

/// The colours of a video written by the renderer's writer come back from
/// ffmpeg's decoder as they went in (the YUV conversion done here and the
/// BT.601 tags agree), at an odd size padded to an even one.
#[test]
fn video_colours_come_back_from_ffmpegs_decoder() {
    let dir = common::temp_dir("render-colours");
    let mp4 = dir.join("colours.mp4");
    let colours = [[200u8, 40, 30], [30, 180, 60], [40, 60, 210], [128, 128, 128]];
    let (w, h) = (65u32, 47u32);
    let img = image::RgbImage::from_fn(w, h, |x, y| image::Rgb(colours[(x * 2 / w + 2 * (y * 2 / h)) as usize]));
    let mut writer = deixis::render::VideoWriter::create(&mp4, (w, h), 10.0).unwrap();
    for _ in 0..3 {
        writer.write(&img).unwrap();
    }
    writer.finish().unwrap();
    let out = Command::new("ffmpeg")
        .args(["-hide_banner", "-loglevel", "error", "-i"])
        .arg(&mp4)
        .args(["-frames:v", "1", "-f", "rawvideo", "-pix_fmt", "rgb24", "-"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(out.stdout.len(), 66 * 48 * 3, "padded to 66×48");
    for (i, want) in colours.iter().enumerate() {
        let (x, y) = (16 + 32 * (i % 2), 12 + 24 * (i / 2));
        let at = (y * 66 + x) * 3;
        let got = &out.stdout[at..at + 3];
        let off = got.iter().zip(want).map(|(a, b)| a.abs_diff(*b)).max().unwrap();
        assert!(off <= 6, "quadrant {i}: {got:?} for {want:?}");
    }
}

/// `--side-by-side`: the default parameters on the left and the file's on
/// the right, each under its name; the left half is the plain render.
#[test]
fn side_by_side_renders_both_parameter_sets_under_their_names() {
    let dir = common::temp_dir("render-side");
    let strict = dir.join("strict.json");
    // A far stricter Θ: the right half's raw skin mask all but vanishes.
    std::fs::write(&strict, r#"{"skin":{"theta":100000}}"#).unwrap();
    let (pair, single) = (dir.join("pair.png"), dir.join("single.png"));
    let n = pointing_frame().to_string();
    let common_args = |out: &std::path::Path| {
        vec![
            "render".to_string(),
            scenario().display().to_string(),
            "-o".into(),
            out.display().to_string(),
            "--frames".into(),
            n.clone(),
            "--layers".into(),
            "skin_raw".into(),
        ]
    };
    let mut args = common_args(&pair);
    args.extend(["--side-by-side".to_string(), strict.display().to_string()]);
    let o = deixis(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", stderr(&o));
    let o = deixis(&common_args(&single).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", stderr(&o));
    let (pair, single) = (image::open(&pair).unwrap().to_rgb8(), image::open(&single).unwrap().to_rgb8());
    let (w, h) = single.dimensions();
    assert_eq!(pair.dimensions(), (2 * w + 8, h), "two frames and a gap of 8 px");
    // Below the names, the left half is the plain render, and the right one
    // shows less skin.
    let below_names = 40;
    let differing = |x0: u32, y0: u32, y1: u32| {
        (y0..y1).flat_map(|y| (0..w).map(move |x| (x, y))).filter(|&(x, y)| pair.get_pixel(x0 + x, y) != single.get_pixel(x, y)).count()
    };
    assert_eq!(differing(0, below_names, h), 0, "the left half is the default render");
    assert!(differing(w + 8, below_names, h) > 500, "the stricter Θ marks less skin");
    // The names are drawn over the top-left corner of each half.
    assert!(differing(0, 0, below_names) > 30, "the left name");
    let o = deixis(&[
        "render",
        scenario().to_str().unwrap(),
        "-o",
        dir.join("x.png").to_str().unwrap(),
        "--frames",
        &n,
        "--side-by-side",
        dir.join("none.json").to_str().unwrap(),
    ]);
    assert!(!o.status.success() && stderr(&o).contains("none.json"), "{}", stderr(&o));
}
