//! Criterion benches of the landmark front end on a real frame: the crops,
//! each model, and a whole detected and tracked frame (one thread).

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use deixis::vision::landmarks::model::{HandModels, HAND_INPUT_PX};
use deixis::vision::landmarks::palm::hand_rect_from_palm;
use deixis::vision::landmarks::rect::{letterbox_rect, sample_rect, Border};
use deixis::vision::landmarks::{find_hands, LandmarkParams};

fn landmarks(c: &mut Criterion) {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("datasets/nico/skin/images/frame2.jpg");
    let img = image::open(&path).expect("datasets/nico/skin/images/frame2.jpg").to_rgb8();
    let models = HandModels::bundled().expect("models");
    let p = LandmarkParams { max_hands: 1, ..LandmarkParams::default() };
    let palm = models.detect_palms(&img, 0.5, 1).expect("runs").remove(0);
    let rect = hand_rect_from_palm(&palm);
    let (first, _) = find_hands(&models, &img, &[], 0, &p).expect("runs");
    let frame = letterbox_rect(img.width(), img.height());
    c.bench_function("landmarks/palm_crop_192", |b| b.iter(|| sample_rect(black_box(&img), &frame, 192, Border::Zero)));
    c.bench_function("landmarks/hand_crop_224", |b| b.iter(|| sample_rect(black_box(&img), &rect, HAND_INPUT_PX, Border::Replicate)));
    c.bench_function("landmarks/palm_detector", |b| b.iter(|| models.detect_palms(black_box(&img), 0.5, 1)));
    c.bench_function("landmarks/hand_model", |b| b.iter(|| models.hand_in(black_box(&img), &rect)));
    c.bench_function("landmarks/detected_frame", |b| b.iter(|| find_hands(&models, black_box(&img), &[], 0, &p)));
    c.bench_function("landmarks/tracked_frame", |b| b.iter(|| find_hands(&models, black_box(&img), &first, 1, &p)));
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(3));
    targets = landmarks
}
criterion_main!(benches);
