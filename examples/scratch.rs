use deixis::params::Params;
use deixis::pipeline::Analyzer;
use deixis::vision::regions::largest_region;
use deixis::vision::skin::ChromaNormalization;
use deixis::vision::skin_train::*;
fn main() {
    let d = std::path::Path::new("/work/shared/data/nico/skin");
    let items = load_masked_images(&d.join("images"), &d.join("masks")).unwrap();
    let mut p = Params::default();
    if let Some(a) = std::env::args().nth(1) {
        p.intention.contour_step = a.parse().unwrap();
    }
    if let Some(a) = std::env::args().nth(2) {
        p.hand.contour_spacing_px = a.parse().unwrap();
    }
    for item in &items {
        let rest: Vec<&MaskedImage> = items.iter().filter(|m| m.name != item.name).collect();
        let model = train_skin_model(&rest, ChromaNormalization::WhitePatch, 1.0);
        let an = Analyzer::new(p.clone(), model);
        let fa = an.analyze(&item.image, None);
        let b = fa.hand.as_ref().map(|h| h.hand.bbox);
        let fb = an.analyze(&item.image, b);
        let r = largest_region(&item.skin_mask()).unwrap();
        let ty = r.max_y as f64;
        let tx: Vec<_> = r.runs.iter().filter(|q| q.y == r.max_y).collect();
        let tx = (tx[0].x1 + tx[tx.len() - 1].x2 - 1) as f64 / 2.0;
        let e = |f: &deixis::pipeline::FrameAnalysis| {
            f.hand
                .as_ref()
                .and_then(|h| {
                    h.fingertip()
                        .map(|t| format!("{:.1}{}", ((t.x - tx).powi(2) + (t.y - ty).powi(2)).sqrt(), if h.pointing { "P" } else { "" }))
                })
                .unwrap_or("-".into())
        };
        println!("{} full {} window {}", item.name, e(&fa), e(&fb));
    }
}
