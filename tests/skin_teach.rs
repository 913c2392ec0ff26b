//! Teaching the skin model by painting: a few labels on a cast frame fix it
//! (`deixis skin adapt`, the function the viewer's Skin mode uses).

mod common;

use std::path::Path;
use std::process::{Command, Output};

use deixis::synth::light::{standard_conditions, LightCondition};
use deixis::vision::mask::BitMask;
use deixis::vision::regions::regions;
use deixis::vision::skin::classify_skin;
use deixis::vision::skin_train::{load_masked_images, MaskedImage, MASK_UNLABELLED};
use image::{GrayImage, Luma};

fn deixis(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_deixis")).args(args).output().expect("deixis runs")
}

fn ok(o: Output) -> Output {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

/// The pixel deepest inside the mask (the last survivor of repeated erosion).
fn deepest(mask: &BitMask) -> (u32, u32) {
    let mut m = mask.clone();
    loop {
        let next = m.erode(3, 3);
        if next.count_ones() == 0 {
            break;
        }
        m = next;
    }
    (0..m.height()).flat_map(|y| (0..m.width()).map(move |x| (x, y))).find(|&(x, y)| m.get(x, y)).expect("non-empty")
}

fn disc(mask: &mut GrayImage, (cx, cy): (u32, u32), r: i64, value: u8) {
    for y in cy as i64 - r..=cy as i64 + r {
        for x in cx as i64 - r..=cx as i64 + r {
            let inside = (x - cx as i64).pow(2) + (y - cy as i64).pow(2) <= r * r;
            if inside && x >= 0 && y >= 0 && (x as u32) < mask.width() && (y as u32) < mask.height() {
                mask.put_pixel(x as u32, y as u32, Luma([value]));
            }
        }
    }
}

fn mean_iou(o: &Output) -> f64 {
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    v["mean_iou"].as_f64().expect("mean_iou")
}

fn eval(model: &Path, images: &Path, masks: &Path, raw: bool) -> f64 {
    let mut args = vec!["skin", "eval", "--model", model.to_str().unwrap(), "--images", images.to_str().unwrap()];
    args.extend(["--masks", masks.to_str().unwrap(), "--json"]);
    if raw {
        args.push("--raw");
    }
    mean_iou(&ok(deixis(&args)))
}

#[test]
fn one_skin_stroke_and_four_background_strokes_fix_a_cast_frame() {
    let Some(nico) = common::nico_dir() else { return };
    let items = load_masked_images(&nico.join("skin/images"), &nico.join("skin/masks")).expect("frames");
    let dir = common::temp_dir("teach");
    let sub = |n: &str| {
        let d = dir.join(n);
        std::fs::create_dir_all(&d).expect("mkdir");
        d
    };
    let (train_img, train_mask, cast_img, cast_truth, labels) = (sub("ti"), sub("tm"), sub("ci"), sub("ct"), sub("labels"));
    // The base model: the paper's raw Cb/Cr, trained on frames 1–11.
    for it in &items[1..] {
        it.image.save(train_img.join(format!("{}.png", it.name))).expect("save");
        it.mask.save(train_mask.join(format!("{}.png", it.name))).expect("save");
    }
    let base = dir.join("base.json");
    let t = [train_img.to_str().unwrap(), train_mask.to_str().unwrap(), base.to_str().unwrap()];
    ok(deixis(&["skin", "train", "--images", t[0], "--masks", t[1], "-o", t[2], "--normalization", "none"]));
    // Frame 0 under a strong warm cast: skin turns orange-yellow.
    let warm: LightCondition = standard_conditions().into_iter().find(|c| c.name == "warm_clipped").expect("condition");
    let frame: MaskedImage = items[0].under(&warm);
    frame.image.save(cast_img.join("frame0.png")).expect("save");
    frame.mask.save(cast_truth.join("frame0.png")).expect("save");
    let before = eval(&base, &cast_img, &cast_truth, true);
    // One skin disc (r 10) inside the hand, four not-skin discs (r 25) on
    // the background where the base model is most wrong, as a user paints
    // over what the skin layer shows wrongly.
    let mut label = GrayImage::from_pixel(frame.image.width(), frame.image.height(), Luma([MASK_UNLABELLED]));
    let truth = frame.skin_mask();
    disc(&mut label, deepest(&truth), 10, 255);
    let base_model = deixis::vision::skin_file::load(&base).expect("base model");
    let seen = classify_skin(&frame.image, &base_model.table(5.0), base_model.gains_for(&frame.image));
    let mut wrong = seen.open(5, 5);
    wrong.and_not_assign(&truth.dilate(81, 81));
    let mut blobs = regions(&wrong);
    blobs.sort_by_key(|r| std::cmp::Reverse(r.area));
    assert!(blobs.len() >= 4, "the base model is wrong in several places");
    for r in &blobs[..4] {
        let (p, _) = r.to_cropped_mask(0);
        let (x, y) = deepest(&p);
        disc(&mut label, (x + r.min_x, y + r.min_y), 25, 0);
    }
    label.save(labels.join("frame0.png")).expect("save");
    let taught = dir.join("taught.json");
    let o = ok(deixis(&[
        "skin",
        "adapt",
        "--model",
        base.to_str().unwrap(),
        "--images",
        cast_img.to_str().unwrap(),
        "--masks",
        labels.to_str().unwrap(),
        "-o",
        taught.to_str().unwrap(),
    ]));
    let report = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(report.contains("agreement") && report.contains("after"), "{report}");
    let (raw, pipeline) = (eval(&taught, &cast_img, &cast_truth, true), eval(&taught, &cast_img, &cast_truth, false));
    eprintln!("cast frame IoU: base model {before:.3}; taught model alone {raw:.3}, in the pipeline {pipeline:.3}\n{report}");
    assert!(before < 0.5, "the cast should defeat the base model: {before}");
    assert!(raw >= 0.75 && pipeline >= 0.75, "taught: raw {raw}, pipeline {pipeline}");
}

#[test]
fn labels_that_do_not_fit_are_named() {
    let dir = common::temp_dir("teach-bad");
    let (images, masks) = (dir.join("images"), dir.join("masks"));
    std::fs::create_dir_all(&images).unwrap();
    std::fs::create_dir_all(&masks).unwrap();
    image::RgbImage::from_pixel(40, 30, image::Rgb([200, 140, 110])).save(images.join("f0.png")).unwrap();
    let model = dir.join("m.json");
    std::fs::write(&model, deixis::vision::skin_file::to_json(&deixis::vision::skin::builtin_model())).unwrap();
    let run = || {
        deixis(&[
            "skin",
            "adapt",
            "--model",
            model.to_str().unwrap(),
            "--images",
            images.to_str().unwrap(),
            "--masks",
            masks.to_str().unwrap(),
            "-o",
            dir.join("out.json").to_str().unwrap(),
        ])
    };
    let err = |o: Output| {
        assert_eq!(o.status.code(), Some(1));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let e = err(run());
    assert!(e.contains("masks") && e.contains("no images"), "empty label folder: {e}");
    GrayImage::from_pixel(20, 30, Luma([255])).save(masks.join("f0.png")).unwrap();
    let e = err(run());
    assert!(e.contains("f0.png") && e.contains("20×30") && e.contains("40×30"), "{e}");
    std::fs::remove_file(masks.join("f0.png")).unwrap();
    GrayImage::from_pixel(40, 30, Luma([255])).save(masks.join("other.png")).unwrap();
    let e = err(run());
    assert!(e.contains("other.png") && e.contains("another recording"), "{e}");
    assert!(!dir.join("out.json").exists(), "nothing written");
}
