//! Golden images: the built-in sample frame and its skin mask must not
//! change unnoticed. Regenerate with `UPDATE_GOLDEN=1 cargo test --test golden`.

use deixis::pipeline::Analyzer;
use deixis::synth::scene::{render, Scene};
use deixis::vision::skin::builtin_model;
use image::GrayImage;

mod common;

fn check(name: &str, img: &GrayImage) {
    common::check_golden(name, &image::DynamicImage::ImageLuma8(img.clone()));
}

#[test]
fn sample_frame_and_its_masks_match_the_golden_images() {
    let frame = render(&Scene::sample());
    check("sample_frame_luma.png", &image::imageops::grayscale(&frame));
    let fa = Analyzer::new(Default::default(), builtin_model()).analyze(&frame, &[]);
    check("sample_skin_clean.png", &fa.skin_clean.to_gray());
    let mut objects = fa.object_masks[0].clone();
    fa.object_masks[1..].iter().for_each(|m| objects.or_assign(m));
    check("sample_object_masks.png", &objects.to_gray());
}

/// Every snapshot and golden image stays in the history forever: together
/// they stay under 6 MB (renewed snapshots are stored at half size).
#[test]
fn snapshot_and_golden_images_stay_under_6_mb() {
    let root = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("tests");
    let mut total = 0u64;
    for dir in ["snapshots", "golden"] {
        for e in std::fs::read_dir(root.join(dir)).unwrap().flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let scratch = [".new.", ".diff.", ".old."].iter().any(|s| name.contains(s));
            if name.ends_with(".png") && !scratch {
                total += e.metadata().unwrap().len();
            }
        }
    }
    assert!(total < 6_000_000, "snapshots and golden images take {total} bytes (limit 6 MB)");
}
