//! Criterion benches of the viewer's per-frame work off the UI thread: the
//! overlay primitives and the mask/frame images of one analysed frame.
//! End-to-end figures (parameter change → redraw, playback frames/s) come
//! from `deixis bench viewer`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use deixis::overlay::overlay_for;
use deixis::params::Params;
use deixis::pipeline::Analyzer;
use deixis::synth::scene::{render, Scene};
use deixis::vision::skin::builtin_model;
use deixis_viewer::overlays::masks::frame_images;

fn viewer(c: &mut Criterion) {
    let img = render(&Scene::sample());
    let analyzer = Analyzer::new(Params::default(), builtin_model());
    let fa = analyzer.analyze(&img, &[]);
    let names: Vec<String> = Params::default().objects.colors.iter().map(|c| c.name.clone()).collect();
    c.bench_function("viewer/overlay_for", |b| b.iter(|| overlay_for(black_box(&fa))));
    c.bench_function("viewer/frame_images", |b| b.iter(|| frame_images(black_box(&img), &fa, &names, false, false)));
    c.bench_function("viewer/mask_images_same_frame", |b| b.iter(|| frame_images(black_box(&img), &fa, &names, true, false)));
    // A change of Θ: the frame and the objects' masks stay.
    c.bench_function("viewer/skin_images_same_objects", |b| b.iter(|| frame_images(black_box(&img), &fa, &names, true, true)));
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = viewer
}
criterion_main!(benches);
