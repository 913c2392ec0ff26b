use deixis::vision::contour::*;
use deixis::vision::objects::*;
use deixis::vision::regions::*;
use std::time::Instant;
fn t<T>(name: &str, n: usize, mut f: impl FnMut() -> T) {
    let s = Instant::now();
    for _ in 0..n {
        std::hint::black_box(f());
    }
    println!("{name}: {:.1} µs", s.elapsed().as_secs_f64() * 1e6 / n as f64);
}
fn main() {
    let path = std::env::args().nth(1);
    let img = match path {
        Some(p) => deixis::imageio::load_rgb(std::path::Path::new(&p)).unwrap(),
        None => deixis::synth::scene::render(&deixis::synth::scene::Scene::sample()),
    };
    let colors = default_colors();
    let masks = color_masks(&img, &colors);
    for (c, m) in colors.iter().zip(&masks) {
        println!("{}: ones {}", c.name, m.count_ones());
        t("  clean", 50, || clean_color_mask(m, c, None));
        let cl = clean_color_mask(m, c, None);
        t("  regions", 50, || regions(&cl));
        println!("  n regions {}", regions(&cl).len());
        let r = largest_region(&cl).unwrap();
        t("  contour", 50, || outer_contour(&r));
    }
    t("color_masks", 100, || color_masks(&img, &colors));
    let m = deiximg(&img);
    t("classify", 100, || deixis::vision::skin::classify_skin(&img, &m.0, deixis::vision::skin::ChromaGains::default()));
    t("gains", 100, || deixis::vision::skin::white_patch_gains(&img));
    t("erode3", 100, || masks[0].erode(3, 3));
    t("dilate5", 100, || masks[0].dilate(5, 5));
}

fn deiximg(_img: &image::RgbImage) -> (deixis::vision::skin::SkinTable,) {
    (deixis::vision::skin::builtin_model().table(5.0),)
}
