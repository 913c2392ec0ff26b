//! The pipeline on the paper's real frames (`../shared/data/nico/skin`).

mod common;

use deixis::params::Params;
use deixis::pipeline::Analyzer;
use deixis::vision::mask::BitMask;
use deixis::vision::regions::largest_region;
use deixis::vision::skin::ChromaNormalization;
use deixis::vision::skin_train::{leave_one_out, load_masked_images, mean_iou, train_skin_model, MaskedImage};

fn items() -> Option<Vec<MaskedImage>> {
    let dir = common::nico_dir()?;
    Some(load_masked_images(&dir.join("skin/images"), &dir.join("skin/masks")).expect("real frames load"))
}

/// The lowest pixel of the mask's largest region: the true fingertip when
/// the finger points down.
fn lowest_point(mask: &BitMask) -> (f64, f64) {
    let r = largest_region(mask).expect("mask has a hand");
    let last = r.runs.iter().filter(|run| run.y == r.max_y).collect::<Vec<_>>();
    let (x1, x2) = (last.iter().map(|r| r.x1).min().unwrap(), last.iter().map(|r| r.x2).max().unwrap());
    ((x1 + x2 - 1) as f64 / 2.0, r.max_y as f64)
}

#[test]
fn skin_leave_one_out_mean_iou_at_least_0_88() {
    let Some(items) = items() else { return };
    assert_eq!(items.len(), 12);
    let scores = leave_one_out(&items, ChromaNormalization::WhitePatch, 1.0, 5.0);
    let mean = mean_iou(&scores);
    eprintln!(
        "leave-one-out IoU: {:?} mean {mean:.4}",
        scores.iter().map(|s| (s.name.clone(), (s.iou * 1000.0).round() / 1000.0)).collect::<Vec<_>>()
    );
    assert!(mean >= 0.88, "mean IoU {mean}");
}

#[test]
fn fingertip_within_10_px_on_every_frame_leave_one_out() {
    let Some(items) = items() else { return };
    let mut worst = 0.0f64;
    for (i, item) in items.iter().enumerate() {
        let rest: Vec<&MaskedImage> = items.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, m)| m).collect();
        let model = train_skin_model(&rest, ChromaNormalization::WhitePatch, 1.0);
        let fa = Analyzer::new(Params::default(), model).analyze(&item.image, None);
        let hand = fa.hand.as_ref().unwrap_or_else(|| panic!("{}: no hand found", item.name));
        let tip = hand.fingertip().unwrap_or_else(|| panic!("{}: no fingertip", item.name));
        let (tx, ty) = lowest_point(&item.skin_mask());
        let err = ((tip.x - tx).powi(2) + (tip.y - ty).powi(2)).sqrt();
        eprintln!(
            "{}: fingertip ({:.1}, {:.1}) truth ({tx:.1}, {ty:.1}) error {err:.1} px, pointing {}",
            item.name, tip.x, tip.y, hand.pointing
        );
        worst = worst.max(err);
        assert!(err <= 10.0, "{}: fingertip {err:.1} px from the truth", item.name);
    }
    eprintln!("worst fingertip error {worst:.1} px");
}

#[test]
fn authors_model_imported_scores_as_they_report() {
    let Some(dir) = common::nico_dir() else {
        return;
    };
    let items = items().unwrap_or_default();
    let refs: Vec<&MaskedImage> = items.iter().collect();
    let r = dir.join("reference-skin");
    let model = deixis::vision::skin_file::import_authors_npy(&r.join("cr_cb_skin.npy"), &r.join("cr_cb_no_skin.npy")).expect("imports");
    // The authors threshold their ratio at > 10; they report mean IoU 0.86.
    let mean = mean_iou(&deixis::vision::skin_train::evaluate_skin(&model, &model.table(10.0), &refs));
    eprintln!("authors' model through deixis (ratio ≥ 10): mean IoU {mean:.4}");
    assert!(mean > 0.85, "{mean}");
}

/// Multiplies each channel of every frame, as a colour cast of the light does.
fn cast(items: &[MaskedImage], gain: [f32; 3]) -> Vec<MaskedImage> {
    items
        .iter()
        .map(|m| {
            let mut m = m.clone();
            m.image.pixels_mut().for_each(|p| (0..3).for_each(|c| p.0[c] = (p.0[c] as f32 * gain[c]).min(255.0) as u8));
            m
        })
        .collect()
}

#[test]
fn white_patch_normalisation_withstands_a_yellow_cast() {
    let Some(items) = items() else { return };
    // Train on the first half as recorded, test on the second half under a
    // yellow cast (blue down 22 %, red up 6 %).
    let (train, test) = items.split_at(6);
    let test = cast(test, [1.06, 0.97, 0.78]);
    let test_refs: Vec<&MaskedImage> = test.iter().collect();
    let train_refs: Vec<&MaskedImage> = train.iter().collect();
    let score = |n: ChromaNormalization| {
        let model = train_skin_model(&train_refs, n, 1.0);
        mean_iou(&deixis::vision::skin_train::evaluate_skin(&model, &model.table(5.0), &test_refs))
    };
    let (with, without) = (score(ChromaNormalization::WhitePatch), score(ChromaNormalization::None));
    eprintln!("yellow cast: IoU {with:.4} with white patch, {without:.4} with raw chroma (the paper)");
    assert!(with >= 0.85 && with > without + 0.1, "with {with}, without {without}");
}
