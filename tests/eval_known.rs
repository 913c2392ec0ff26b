//! The evaluation on tiny hand-made datasets with known answers.

mod common;

use deixis::annotation::{AmbiguityClass, AnnotatedObject, AnnotationDoc, Interval, RecordingKind};
use deixis::eval::array::evaluate_array;
use deixis::eval::extract::{FrameSample, RecordingFeatures};
use deixis::eval::gwr_cv::{evaluate_gwr, split_folds, GridConfig};
use deixis::eval::metrics::Counts;
use deixis::geometry::BoxPx;
use deixis::vision::objects::DetectedObject;

const RED: [f64; 4] = [100.0, 500.0, 190.0, 600.0];
const YELLOW: [f64; 4] = [400.0, 500.0, 490.0, 600.0];

fn doc(name: &str, class: AmbiguityClass, intervals: &[(&str, usize, usize)]) -> AnnotationDoc {
    let mut d = AnnotationDoc::new(name, [700, 950]);
    d.ambiguity_class = class;
    d.objects =
        vec![AnnotatedObject { color: "red".into(), bbox: RED.into() }, AnnotatedObject { color: "yellow".into(), bbox: YELLOW.into() }];
    d.intervals = intervals.iter().map(|&(o, a, b)| Interval { object: o.into(), first: a, last: b }).collect();
    d
}

fn objects() -> Vec<DetectedObject> {
    vec![
        DetectedObject { color: "red".into(), bbox: RED.into(), area_px: 0 },
        DetectedObject { color: "yellow".into(), bbox: YELLOW.into(), area_px: 0 },
    ]
}

fn sample(frame: usize, target: Option<&str>, features: Option<[f64; 5]>) -> FrameSample {
    FrameSample { frame, features, pointing: target.is_some(), array_target: target.map(String::from), objects: objects() }
}

#[test]
fn array_tables_have_the_right_counts_and_arithmetic() {
    let mut shifted = sample(1, Some("red"), None);
    shifted.objects[0].bbox = BoxPx::new(150.0, 500.0, 240.0, 600.0); // IoU with the truth < 0.5
    let a = RecordingFeatures {
        name: "amb1_o2_x".into(),
        annotation: doc("amb1_o2_x", AmbiguityClass::A1, &[("red", 0, 3)]),
        samples: vec![sample(0, Some("red"), None), shifted, sample(2, Some("yellow"), None), sample(3, None, None)],
    };
    let b = RecordingFeatures {
        name: "amb2_o2_x".into(),
        annotation: doc("amb2_o2_x", AmbiguityClass::A2, &[("yellow", 10, 11)]),
        samples: vec![sample(10, Some("yellow"), None), sample(11, Some("yellow"), None)],
    };
    let mut noise_doc = doc("edge_wave", AmbiguityClass::None, &[]);
    noise_doc.kind = RecordingKind::Noise;
    let c = RecordingFeatures {
        name: "edge_wave".into(),
        annotation: noise_doc,
        samples: vec![sample(0, Some("red"), None), sample(1, None, None), sample(2, None, None)],
    };
    let r = evaluate_array(&[a, b, c]);
    let t = &r.table;
    assert_eq!(t.counts["a1"], Counts { tp: 1, fp: 1, fn_: 1, miss: 1 });
    assert_eq!(t.counts["a2"], Counts { tp: 2, fp: 0, fn_: 0, miss: 0 });
    assert_eq!(t.counts["overall"], Counts { tp: 3, fp: 1, fn_: 1, miss: 1 });
    let o = t.scores["overall"];
    assert_eq!((o.precision, o.recall, o.total), (Some(75.0), Some(50.0), 6));
    assert!((o.f1.unwrap() - 60.0).abs() < 1e-9 && (o.miss.unwrap() - 100.0 / 6.0).abs() < 1e-9);
    let a1 = t.scores["a1"];
    assert_eq!((a1.precision, a1.recall, a1.miss), (Some(50.0), Some(25.0), Some(25.0)));
    // Empty classes are reported empty, never NaN.
    let a3 = t.scores["a3"];
    assert_eq!((a3.precision, a3.recall, a3.f1, a3.miss, a3.total), (None, None, None, None, 0));
    assert_eq!((r.noise_frames, r.noise_returned), (3, 1));
    assert!((r.noise_share.unwrap() - 100.0 / 3.0).abs() < 1e-9);
}

/// Six recordings: the hand at one of two places, pointing at red or yellow.
fn separable_dataset() -> Vec<RecordingFeatures> {
    let at_red = [80.0, 140.0, 300.0, 105.0, 500.0];
    let at_yellow = [100.0, 500.0, 300.0, 520.0, 500.0];
    (0..6)
        .map(|i| {
            let name = format!("amb1_o2_r{i}");
            let jitter = |v: [f64; 5], k: usize| v.map(|x| x + ((i * 7 + k * 3) % 5) as f64 * 0.5);
            let samples = (0..10)
                .map(|f| sample(f, Some("red"), Some(jitter(at_red, f))))
                .chain((20..30).map(|f| sample(f, Some("yellow"), Some(jitter(at_yellow, f)))))
                .collect();
            RecordingFeatures {
                name: name.clone(),
                annotation: doc(&name, AmbiguityClass::A1, &[("red", 0, 9), ("yellow", 20, 29)]),
                samples,
            }
        })
        .collect()
}

#[test]
fn gwr_grid_on_separable_features_is_perfect_and_complete() {
    let recs = separable_dataset();
    let cfg = GridConfig { folds: 3, insertion_thresholds: vec![0.85, 0.95], epochs: vec![3, 5], seed: 4, ..Default::default() };
    let trainings = std::sync::atomic::AtomicUsize::new(0);
    let cells = evaluate_gwr(&recs, &cfg, &|| {
        trainings.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    })
    .unwrap();
    assert_eq!(trainings.into_inner(), 2 * 3, "one training per a_T and fold; epochs are snapshots");
    assert_eq!(cells.len(), 4);
    for c in &cells {
        assert_eq!(c.folds.len(), 3);
        let mut tested: Vec<String> = c.folds.iter().flat_map(|f| f.test_recordings.clone()).collect();
        tested.sort();
        assert_eq!(tested.len(), 6, "every recording is tested exactly once");
        tested.dedup();
        assert_eq!(tested.len(), 6);
        for f in &c.folds {
            assert_eq!(f.test_frames, 40);
            assert_eq!(f.train_samples, 80);
            assert_eq!(
                f.with_objects.counts["a1"],
                Counts { tp: 40, ..Default::default() },
                "a_T {} e {}",
                c.insertion_threshold,
                c.epochs
            );
            assert_eq!(f.individual.counts["a1"].tp, 40);
            let iou = f.mean_iou["a1"].unwrap();
            assert!(iou > 0.5 && iou <= 1.0, "mean IoU {iou}");
            assert_eq!(f.fdn, Some(0.0));
            if f.ambiguous_frames > 0 {
                assert_eq!(f.cda, Some(100.0));
            }
        }
        assert_eq!(c.with_objects["a1"][1].mean, Some(100.0));
        assert_eq!(c.with_objects["a1"][1].std, Some(0.0));
        assert_eq!(c.with_objects["a2"][1].mean, None, "a class without frames is empty");
    }
}

#[test]
fn folds_without_test_data_are_refused() {
    let recs: Vec<RecordingFeatures> = separable_dataset().into_iter().take(2).collect();
    let e = split_folds(&recs, 3, 0).unwrap_err();
    assert!(
        matches!(e, deixis::eval::EvalError::TooFewRecordings { folds: 3, recordings: 2 }) && e.to_string().contains("no test data"),
        "{e}"
    );
    assert!(split_folds(&recs, 1, 0).unwrap_err().to_string().contains("at least 2 folds"));
}
