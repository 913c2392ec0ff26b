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
