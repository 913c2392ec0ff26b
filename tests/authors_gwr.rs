//! The authors' training loop (`TrainingRule::AuthorsCode`) against a trace
//! of their own code.
//!
//! `tests/fixtures/authors-gwr-trace` was written by running the paper
//! repository's `gwr/agwr_class.py` (`AssociativeGWR`, NumPy 2.4, Python 3
//! with only its print statements removed) on 400 five-dimensional samples,
//! 16 holds of 25 samples at five places with σ 0.02, a_T 0.95, 12 epochs,
//! initMethod 1: `samples.npy` and `labels_in.npy` are its input, the rest
//! its state after training (`weights`, `labels`, `habituation`, `edges`,
//! `ages`, `error_count`).

use std::path::Path;

use deixis::gwr::authors_code::train_dense;
use deixis::gwr::params::{GwrParams, TrainingRule};
use deixis::gwr::train::{train, Control, TrainData};
use deixis::npy::read_f64;

fn fixture(name: &str) -> Vec<f64> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/authors-gwr-trace").join(format!("{name}.npy"));
    read_f64(&path, &[None, None]).or_else(|_| read_f64(&path, &[None])).expect(name).data
}

fn input() -> TrainData {
    let labels = fixture("labels_in");
    TrainData { dim: 5, xs: fixture("samples"), labels: labels.chunks(4).map(|c| [c[0], c[1], c[2], c[3]]).collect() }
}

fn params() -> GwrParams {
    GwrParams { insertion_threshold: 0.95, epochs: 12, rule: TrainingRule::AuthorsCode, ..Default::default() }
}

fn close(what: &str, got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= tol, "{what}[{k}]: {g} against their {w}");
    }
}

#[test]
fn the_loop_ends_where_the_authors_code_ends() {
    let (g, trained) = train_dense(&input(), &params(), &mut |_, _| Control::Continue, None).unwrap();
    let weights = fixture("weights");
    assert_eq!(g.len(), weights.len() / 5, "nodes");
    close("weights", &g.weights, &weights, 1e-9);
    close("labels", &g.labels.concat(), &fixture("labels"), 1e-9);
    close("habituation", &g.habituation, &fixture("habituation"), 1e-9);
    let edges: Vec<f64> = g.edges.iter().map(|&e| e as f64).collect();
    assert_eq!(edges, fixture("edges"), "the edge matrix, scrambled as theirs is");
    let ages: Vec<f64> = g.ages.iter().map(|&a| a as f64).collect();
    assert_eq!(ages, fixture("ages"), "the age matrix");
    let errors: Vec<f64> = trained.history.iter().map(|s| s.mean_distance).collect();
    close("error_count", &errors, &fixture("error_count"), 1e-9);
    assert_eq!(trained.network.len(), g.len());
}

#[test]
fn the_rule_is_chosen_by_the_parameters_and_the_scrambling_grows_the_network() {
    let data = input();
    let authors = train(&data, &params(), &mut |_, _| Control::Continue, None).unwrap();
    assert_eq!(authors.network.len(), fixture("weights").len() / 5);
    let paper = train(&data, &GwrParams { rule: TrainingRule::Paper, ..params() }, &mut |_, _| Control::Continue, None).unwrap();
    assert!(
        2 * authors.network.len() > 3 * paper.network.len(),
        "authors' loop {} nodes, paper's {} nodes",
        authors.network.len(),
        paper.network.len()
    );
    let text = serde_json::to_string(&params()).unwrap();
    assert!(text.contains("\"rule\":\"authors_code\""), "{text}");
    let old: GwrParams = serde_json::from_str("{\"insertion_threshold\":0.9}").unwrap();
    assert_eq!(old.rule, TrainingRule::Paper, "files without a rule train as the paper says");
}

#[test]
fn bad_input_is_refused_as_by_the_paper_loop() {
    let mut d = input();
    d.xs[7] = f64::NAN;
    let err = train(&d, &params(), &mut |_, _| Control::Continue, None).unwrap_err();
    assert_eq!(err.to_string(), "sample 1 has a NaN or infinite value");
    assert!("authors".parse::<TrainingRule>().unwrap_err().contains("paper, authors-code"));
    // More samples than its dense matrices can take is refused up front.
    let n = deixis::gwr::authors_code::MAX_SAMPLES + 1;
    let big = TrainData { dim: 1, xs: (0..n).map(|i| i as f64).collect(), labels: vec![[0.0; 4]; n] };
    let err = train(&big, &params(), &mut |_, _| Control::Continue, None).unwrap_err();
    assert!(err.to_string().contains("at most 20000 samples, got 20001"), "{err}");
}
