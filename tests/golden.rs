//! Golden images: the built-in sample frame and its skin mask must not
//! change unnoticed. Regenerate with `UPDATE_GOLDEN=1 cargo test --test golden`.

use std::path::PathBuf;

use deixis::pipeline::Analyzer;
use deixis::synth::scene::{render, Scene};
use deixis::vision::skin::builtin_model;
use image::GrayImage;

fn golden(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden").join(name)
}

fn check(name: &str, img: &GrayImage) {
    let path = golden(name);
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        img.save(&path).unwrap();
    }
    let want = image::open(&path).unwrap_or_else(|e| panic!("{}: {e} (run with UPDATE_GOLDEN=1 once)", path.display())).into_luma8();
    assert_eq!(want.dimensions(), img.dimensions(), "{name}: size");
    let differing = want.pixels().zip(img.pixels()).filter(|(a, b)| a != b).count();
    assert_eq!(differing, 0, "{name}: {differing} pixels differ from the golden image");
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
