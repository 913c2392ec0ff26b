//! Two hands and open hands: only a single extended index finger points.

use deixis::geometry::Point;
use deixis::params::Params;
use deixis::pipeline::{Analyzer, FrameAnalysis};
use deixis::synth::scene::{render, HandForm, HandPose, Scene};
use deixis::vision::skin::builtin_model;

fn pose(x: f64, shape: HandForm) -> HandPose {
    HandPose { tip: Point::new(x, 470.0), dir: Point::new(0.0, 1.0), scale: 1.0, shape }
}

fn analyse(hands: &[HandPose]) -> FrameAnalysis {
    let mut scene = Scene::sample();
    scene.hand = hands.first().copied();
    scene.other_hands = hands[1..].to_vec();
    Analyzer::new(Params::default(), builtin_model()).analyze(&render(&scene), &[])
}

#[test]
fn one_pointing_hand_points() {
    let fa = analyse(&[pose(300.0, HandForm::Pointing)]);
    assert_eq!(fa.hands.len(), 1);
    let h = fa.hand.as_ref().expect("a hand");
    assert!(h.pointing, "finger width {:?}", h.finger_width_px);
    assert!(fa.array.is_some());
}

#[test]
fn an_open_hand_with_fingers_together_does_not_point() {
    let fa = analyse(&[pose(330.0, HandForm::Flat)]);
    let h = fa.hand.as_ref().expect("a hand");
    assert!(!h.pointing, "flat hand reported as pointing (finger width {:?})", h.finger_width_px);
    assert!(fa.array.is_none());
}

#[test]
fn two_open_hands_do_not_point() {
    for shape in [HandForm::Flat, HandForm::Open] {
        let fa = analyse(&[pose(250.0, shape), pose(520.0, shape)]);
        assert_eq!(fa.hands.len(), 2, "{shape:?}: both hands found");
        assert!(
            fa.hands.iter().all(|h| !h.pointing),
            "{shape:?}: widths {:?}",
            fa.hands.iter().map(|h| h.finger_width_px).collect::<Vec<_>>()
        );
        assert!(fa.array.is_none(), "{shape:?}");
    }
}

#[test]
fn beside_an_open_hand_the_pointing_hand_is_the_hand() {
    let fa = analyse(&[pose(520.0, HandForm::Open), pose(250.0, HandForm::Pointing)]);
    assert_eq!(fa.hands.len(), 2);
    let h = fa.hand.as_ref().expect("a hand");
    assert!(h.pointing && (h.fingertip().expect("tip").x - 250.0).abs() < 15.0, "{:?}", h.fingertip());
    assert_eq!(fa.hands.iter().filter(|h| h.pointing).count(), 1);
    // The JSON carries both hands and the primary one.
    let json = serde_json::to_value(&fa).expect("serialises");
    assert_eq!(json["hands"].as_array().map(Vec::len), Some(2));
    assert!(json["hand"]["pointing"].as_bool().unwrap_or(false));
}

#[test]
fn both_hands_are_tracked_through_a_recording() {
    let analyzer = Analyzer::new(Params::default(), builtin_model());
    let mut tracker = deixis::pipeline::Tracker::new();
    for k in 0..4 {
        let mut scene = Scene::sample();
        scene.hand = Some(pose(250.0 + 3.0 * k as f64, HandForm::Pointing));
        scene.other_hands = vec![pose(520.0, HandForm::Flat)];
        let fa = tracker.step(&analyzer, &render(&scene));
        assert_eq!(fa.hands.len(), 2, "frame {k}");
        assert!(fa.hand.as_ref().is_some_and(|h| h.pointing), "frame {k}");
        if k > 0 {
            assert!(fa.search_window.is_some(), "frame {k} tracked");
        }
    }
}

#[test]
fn a_static_skin_coloured_square_stops_being_a_hand() {
    use deixis::pipeline::STATIC_SQUARE_FRAMES;
    let analyzer = Analyzer::new(Params::default(), builtin_model());
    let mut tracker = deixis::pipeline::Tracker::new();
    let mut counts = Vec::new();
    for k in 0..STATIC_SQUARE_FRAMES + 3 {
        let mut scene = Scene::sample();
        scene.hand = Some(pose(330.0 + 2.0 * k as f64, HandForm::Pointing));
        // A skin-coloured box on the table, in no cube colour's range.
        let (x, y) = (520.0, 700.0);
        scene.cubes.push(deixis::synth::scene::Cube {
            color: "beige".into(),
            rgb: scene.skin_rgb,
            bbox: deixis::geometry::BoxPx::new(x, y, x + 95.0, y + 100.0),
        });
        let fa = tracker.step(&analyzer, &render(&scene));
        if k == 0 {
            assert_eq!(fa.skin_squares.len(), 1, "the square is seen");
        }
        counts.push(fa.hands.len());
        assert!(fa.hand.as_ref().is_some_and(|h| h.pointing), "frame {k}: the pointing hand stays the hand");
    }
    assert_eq!(counts[0], 2, "at first the square is a second hand: {counts:?}");
    assert_eq!(*counts.last().unwrap(), 1, "once static it is not: {counts:?}");
}

#[test]
fn a_cube_in_skin_like_orange_is_neither_skin_nor_lost() {
    let mut scene = Scene::sample();
    // The red cube in orange, its lit side close to skin.
    scene.cubes[0].rgb = [235, 120, 70];
    let fa = Analyzer::new(Params::default(), builtin_model()).analyze(&render(&scene), &[]);
    let b = scene.cubes[0].bbox;
    let mut on_cube = 0;
    for y in b.y1 as u32..b.y2 as u32 {
        on_cube += (b.x1 as u32..b.x2 as u32).filter(|&x| fa.skin.get(x, y)).count();
    }
    let share = on_cube as f64 / b.width() / b.height();
    assert!(share < 0.05, "{:.0} % of the orange cube is skin", share * 100.0);
    assert!(fa.objects.iter().any(|o| o.color == "red" && o.bbox.iou(&b) > 0.6), "{:?}", fa.objects);
    assert!(fa.hand.as_ref().is_some_and(|h| h.pointing));
}

#[test]
fn a_recording_reuses_the_skin_correction_while_tracking_and_refits_on_schedule() {
    let analyzer = Analyzer::new(Params::default(), builtin_model());
    let mut p = Params::default();
    p.skin.refit_every_frames = 1;
    let every_frame = Analyzer::new(p, builtin_model());
    let every = Params::default().skin.refit_every_frames;
    let (mut reusing, mut fitting) = (deixis::pipeline::Tracker::new(), deixis::pipeline::Tracker::new());
    let mut ages = Vec::new();
    for k in 0..every + 3 {
        let mut scene = Scene::sample();
        scene.hand = Some(pose(300.0 + k as f64, HandForm::Pointing));
        let img = render(&scene);
        let (fa, fresh) = (reusing.step(&analyzer, &img), fitting.step(&every_frame, &img));
        ages.push(fa.skin_stage.age_frames);
        assert_eq!(fresh.skin_stage.age_frames, 0);
        // Reusing the correction finds what fitting it anew on every frame finds.
        let (a, b) = (fa.hand.as_ref().unwrap(), fresh.hand.as_ref().unwrap());
        let d = a.fingertip().unwrap().dist(b.fingertip().unwrap());
        assert!(a.pointing && b.pointing && d < 1.0, "frame {k}: fingertips {d:.2} px apart");
    }
    let want: Vec<usize> = (0..every + 3).map(|k| k % every).collect();
    assert_eq!(ages, want);
}
