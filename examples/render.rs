fn main() {
    let img = deixis::synth::scene::render(&deixis::synth::scene::Scene::sample());
    img.save("/tmp/sample.png").unwrap();
    let a = deixis::pipeline::Analyzer::new(Default::default(), deixis::vision::skin::builtin_model());
    let fa = a.analyze(&img, None);
    println!("{:?}", fa.array);
    fa.skin_raw.to_gray().save("/tmp/sample_skin.png").unwrap();
}
