//! Criterion benches of the per-frame hot paths on the built-in 700×950 frame.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use deixis::params::Params;
use deixis::pipeline::Analyzer;
use deixis::synth::scene::{render, Scene};
use deixis::vision::illuminant::grey_edge_exposure_gains;
use deixis::vision::objects::{clean_color_mask, color_masks, default_colors};
use deixis::vision::skin::{builtin_model, classify_skin, white_patch_gains, ChromaGains};
use deixis::vision::skin_adapt::refit_table;
use deixis::vision::skin_train::{adapt_skin_model, MaskedImage};

fn stages(c: &mut Criterion) {
    let img = render(&Scene::sample());
    let model = builtin_model();
    let table = model.table(5.0);
    let gains = ChromaGains { rgb: [1.02, 1.0, 0.97] };
    c.bench_function("synth/render_frame", |b| b.iter(|| render(black_box(&Scene::sample()))));
    // A photographic frame of a re-enactment recording: hold and approach
    // (motion blur), the recording's still part prepared once.
    let rec = deixis::synth::reenact::paper_dataset(1).swap_remove(40);
    let g = rec.scenario.gestures[0].clone();
    let photo = deixis::synth::render::Renderer::new(rec.scenario);
    let (hold, moving) = (g.hold[0] + 5, g.hold[0] - g.approach_frames / 2);
    c.bench_function("synth/render_photo_hold", |b| b.iter(|| photo.frame(black_box(hold))));
    c.bench_function("synth/render_photo_moving", |b| b.iter(|| photo.frame(black_box(moving))));
    c.bench_function("grayscale (yardstick)", |b| b.iter(|| image::imageops::grayscale(black_box(&img))));
    c.bench_function("skin/decision_table_for_theta", |b| b.iter(|| model.table(black_box(7.5))));
    c.bench_function("skin/white_patch_gains", |b| b.iter(|| white_patch_gains(black_box(&img))));
    c.bench_function("skin/classify", |b| b.iter(|| classify_skin(black_box(&img), &table, gains)));
    let colors = default_colors();
    c.bench_function("objects/color_masks", |b| b.iter(|| color_masks(black_box(&img), &colors)));
    let analyzer = Analyzer::new(Params::default(), model);
    let fa = analyzer.analyze(&img, &[]);
    c.bench_function("hand/open_2x2", |b| b.iter(|| fa.skin_raw.open(2, 2)));
    c.bench_function("pipeline/analyze", |b| b.iter(|| analyzer.analyze(black_box(&img), &[])));
    let model = analyzer.skin_model().clone();
    c.bench_function("skin/grey_edge_exposure_gains", |b| b.iter(|| grey_edge_exposure_gains(black_box(&img), 108.5)));
    let refit = deixis::vision::skin_adapt::RefitParams::default();
    c.bench_function("skin/refit_table", |b| b.iter(|| refit_table(black_box(&img), &model, gains, 5.0, &refit)));
    // Teaching: a base model adapted to one frame's painted labels (a disc
    // of skin, four of not skin), as after each stroke in the viewer.
    let mut mask = image::GrayImage::from_pixel(img.width(), img.height(), image::Luma([128]));
    for (x, y, r, v) in [(300, 420, 10, 255u8), (80, 80, 25, 0), (620, 120, 25, 0), (600, 860, 25, 0), (90, 820, 25, 0)] {
        for yy in y - r..=y + r {
            for xx in x - r..=x + r {
                if (xx - x) * (xx - x) + (yy - y) * (yy - y) <= r * r {
                    mask.put_pixel(xx as u32, yy as u32, image::Luma([v]));
                }
            }
        }
    }
    let item = MaskedImage { name: "f".into(), image: img.clone(), mask };
    c.bench_function("skin/adapt_to_one_labelled_frame", |b| b.iter(|| adapt_skin_model(&model, &[black_box(&item)], 1.0)));
    // A real frame of the authors' data (datasets/nico, or $DEIXIS_SHARED/data/nico).
    let nico = std::env::var("DEIXIS_SHARED")
        .map(|s| std::path::Path::new(&s).join("data/nico"))
        .unwrap_or_else(|_| std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("datasets/nico"));
    if let Ok(real) = deixis::imageio::load_rgb(&nico.join("skin/images/frame1.jpg")) {
        c.bench_function("pipeline/analyze_real_frame1", |b| b.iter(|| analyzer.analyze(black_box(&real), &[])));
        c.bench_function("skin/classify_real_frame1", |b| b.iter(|| classify_skin(black_box(&real), &table, gains)));
        c.bench_function("objects/color_masks_real_frame1", |b| b.iter(|| color_masks(black_box(&real), &colors)));
        // Colour-mask cleaning: red is eroded 3×3 and dilated 17×17 (its four 5×5 passes).
        let raw = color_masks(&real, &colors);
        c.bench_function("objects/clean_red_mask_real_frame1", |b| b.iter(|| clean_color_mask(black_box(&raw[0]), &colors[0], None)));
        let real_gains = model.gains_for(&real);
        c.bench_function("skin/refit_table_real_frame1", |b| b.iter(|| refit_table(black_box(&real), &model, real_gains, 5.0, &refit)));
    }
}

fn gwr(c: &mut Criterion) {
    use deixis::gwr::{
        params::GwrParams,
        synthetic::bench_set,
        train::{train, Control},
    };
    let data = bench_set();
    let p = GwrParams { insertion_threshold: 0.9, epochs: 10, ..Default::default() };
    let net = train(&data, &p, &mut |_, _| Control::Continue, None).unwrap().network;
    let o = data.x(17).to_vec();
    c.bench_function(&format!("gwr/bmu_search_{}_nodes", net.len()), |b| b.iter(|| net.nearest_two(black_box(&o))));
    // A network of thousands of nodes, as a_T 0.95 grows.
    let big = train(&data, &GwrParams { insertion_threshold: 0.99, epochs: 3, ..Default::default() }, &mut |_, _| Control::Continue, None)
        .unwrap()
        .network;
    c.bench_function(&format!("gwr/bmu_search_{}_nodes", big.len()), |b| b.iter(|| big.nearest_two(black_box(&o))));
    let one = GwrParams { epochs: 1, ..p };
    c.bench_function("gwr/one_epoch_5000_samples", |b| b.iter(|| train(&data, &one, &mut |_, _| Control::Continue, None)));
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = stages, gwr
}
criterion_main!(benches);
