fn main() {
    let args: Vec<String> = std::env::args().collect();
    let s = deixis::synth::gesture::Scenario::load(std::path::Path::new(&args[1])).unwrap();
    let frames: Vec<usize> = args[2..].iter().map(|a| a.parse().unwrap()).collect();
    let imgs: Vec<image::RgbImage> = frames.iter().map(|&n| deixis::synth::scene::render(&s.scene_at(n))).collect();
    let mut out = image::RgbImage::new(700 * imgs.len() as u32, 950);
    for (i, im) in imgs.iter().enumerate() {
        image::imageops::overlay(&mut out, im, 700 * i as i64, 0);
    }
    image::imageops::resize(&out, out.width() / 2, 475, image::imageops::FilterType::Triangle).save("/tmp/strip.png").unwrap();
    let t = std::time::Instant::now();
    for _ in 0..20 {
        std::hint::black_box(deixis::synth::scene::render(&s.scene_at(frames[0])));
    }
    println!("render {:.2} ms", t.elapsed().as_secs_f64() * 50.0);
}
