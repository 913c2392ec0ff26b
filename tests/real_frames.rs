//! The pipeline on the paper's real frames (`datasets/nico/skin`).

mod common;

use deixis::params::Params;
use deixis::pipeline::Analyzer;
use deixis::synth::light::standard_conditions;
use deixis::vision::mask::BitMask;
use deixis::vision::regions::largest_region;
use deixis::vision::skin::ChromaNormalization;
use deixis::vision::skin_train::{
    leave_one_out, leave_one_out_under, load_masked_images, mean_iou, train_skin_model, MaskedImage, Scoring,
};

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
fn skin_stage_leave_one_out_holds_under_every_light_condition() {
    let Some(items) = items() else { return };
    let pipeline = Scoring::Pipeline(Box::default());
    for c in standard_conditions() {
        let scores = leave_one_out_under(&items, ChromaNormalization::GreyEdge, 1.0, &pipeline, Some(&c));
        let paper = leave_one_out_under(&items, ChromaNormalization::None, 1.0, &Scoring::Raw { theta: 5.0 }, Some(&c));
        let (mean, min) = (mean_iou(&scores), scores.iter().map(|s| s.iou).fold(1.0, f64::min));
        eprintln!("{:<13} pipeline mean IoU {mean:.4} (min {min:.3}); the paper's raw Cb/Cr {:.4}", c.name, mean_iou(&paper));
        let target = match (c.name, c.stress) {
            ("as_recorded", _) => 0.90,
            (_, false) => 0.85,
            (_, true) => 0.70,
        };
        assert!(mean >= target, "{}: mean IoU {mean:.4} < {target}", c.name);
        assert!(mean > mean_iou(&paper), "{}: no better than the paper's method", c.name);
    }
}

#[test]
fn under_warm_casts_the_hand_is_found_and_no_object_sits_on_it() {
    let Some(items) = items() else { return };
    for c in standard_conditions().into_iter().filter(|c| c.name.starts_with("warm")) {
        let mut pointing = 0;
        for (i, item) in items.iter().enumerate() {
            let rest: Vec<&MaskedImage> = items.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, m)| m).collect();
            let model = train_skin_model(&rest, ChromaNormalization::GreyEdge, 1.0);
            let cast = item.under(&c);
            let fa = Analyzer::new(Params::default(), model).analyze(&cast.image, &[]);
            let truth = item.skin_mask();
            for o in &fa.objects {
                let b = o.bbox;
                let mut on_hand = 0u64;
                for y in b.y1 as u32..b.y2 as u32 {
                    on_hand += (b.x1 as u32..b.x2 as u32).filter(|&x| truth.get(x, y)).count() as u64;
                }
                let share = on_hand as f64 / ((b.x2 - b.x1) * (b.y2 - b.y1)).max(1.0);
                assert!(share < 0.2, "{} {}: the {} box is {:.0} % hand", c.name, item.name, o.color, share * 100.0);
            }
            let hand = fa.hand.as_ref().unwrap_or_else(|| panic!("{} {}: no hand", c.name, item.name));
            let tip = hand.fingertip().unwrap_or_else(|| panic!("{} {}: no fingertip", c.name, item.name));
            let (tx, ty) = lowest_point(&truth);
            let err = ((tip.x - tx).powi(2) + (tip.y - ty).powi(2)).sqrt();
            eprintln!(
                "{} {}: fingertip error {err:.1} px, pointing {}, objects {:?}",
                c.name,
                item.name,
                hand.pointing,
                fa.objects.iter().map(|o| &o.color).collect::<Vec<_>>()
            );
            assert!(err <= 15.0, "{} {}: fingertip {err:.1} px off", c.name, item.name);
            pointing += hand.pointing as usize;
            if !c.stress {
                assert_eq!(fa.objects.len(), 3, "{} {}: the three cubes", c.name, item.name);
            }
        }
        // A clipped highlight on the back of the hand can cut a notch that
        // the paper's defect test reads as a second finger (frame3).
        eprintln!("{}: pointing on {pointing} of 12 frames", c.name);
        assert!(c.stress || pointing >= 11, "{}: pointing on {pointing} of 12 frames", c.name);
    }
}

#[test]
fn fingertip_within_10_px_on_every_frame_leave_one_out() {
    let Some(items) = items() else { return };
    let mut worst = 0.0f64;
    for (i, item) in items.iter().enumerate() {
        let rest: Vec<&MaskedImage> = items.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, m)| m).collect();
        let model = train_skin_model(&rest, ChromaNormalization::GreyEdge, 1.0);
        let fa = Analyzer::new(Params::default(), model).analyze(&item.image, &[]);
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

/// The objects stage's colour masks (vector pass with its block screen)
/// equal OpenCV's HSV conversion tested pixel by pixel, on every real frame,
/// as recorded and under every light condition of the re-enactment.
#[test]
fn colour_masks_equal_the_per_pixel_test_on_every_real_frame() {
    use deixis::vision::color::rgb_to_hsv;
    use deixis::vision::objects::{color_masks, default_colors};
    let Some(items) = items() else { return };
    let colors = default_colors();
    for item in &items {
        for light in standard_conditions() {
            let img = deixis::synth::light::apply(&item.image, &light);
            let masks = color_masks(&img, &colors);
            for (px, py, p) in img.enumerate_pixels() {
                let hsv = rgb_to_hsv(p.0[0], p.0[1], p.0[2]);
                for (c, color) in colors.iter().enumerate() {
                    let want = color.ranges.iter().any(|r| r.contains(hsv.h, hsv.s, hsv.v));
                    assert_eq!(masks[c].get(px, py), want, "{} {} {} at ({px}, {py})", item.name, light.name, color.name);
                }
            }
        }
    }
}

/// The block screen lets few blocks through to the HSV arithmetic on the
/// real frames (most of a frame is table, wall and clothes), and every
/// block holding a pixel of a colour.
#[test]
fn the_hsv_screen_passes_few_blocks_of_a_real_frame() {
    use deixis::vision::hsv_screen::Screen;
    use deixis::vision::objects::{color_masks, default_colors};
    use deixis::vision::simd::{deinterleave_scalar, pack_flags_scalar, Planes, BLOCK};
    let Some(items) = items() else { return };
    let colors = default_colors();
    let screen = Screen::new(&colors);
    for item in &items {
        let masks = color_masks(&item.image, &colors);
        let (mut passed, mut blocks) = (0, 0);
        let mut planes = Planes::default();
        for (y, row) in item.image.as_raw().chunks_exact(item.image.width() as usize * 3).enumerate() {
            for (wi, chunk) in row.chunks(BLOCK * 3).enumerate() {
                let n = deinterleave_scalar(chunk, &mut planes);
                let pass = screen.may_hold(&planes, n, pack_flags_scalar);
                let held = masks.iter().any(|m| m.row(y as u32)[wi] != 0);
                assert!(pass || !held, "{}: block {wi} of row {y} holds a colour but was screened out", item.name);
                (passed, blocks) = (passed + pass as usize, blocks + 1);
            }
        }
        let share = passed as f64 / blocks as f64;
        eprintln!("{}: {:.1} % of blocks pass the screen", item.name, 100.0 * share);
        assert!(share < 0.3, "{}: {:.1} % of blocks pass", item.name, 100.0 * share);
    }
}
