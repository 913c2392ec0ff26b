//! The GWR protocol: k-fold cross-validation split by recording, over a grid
//! of a_T and epochs (paper Tables 4–13). One training per fold and a_T runs
//! to the largest epoch count; the smaller ones are snapshots on the way
//! (training is deterministic, so a 30-epoch run is the first 30 epochs of a
//! 100-epoch run).

use std::collections::BTreeMap;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::array::{empty_counts, ClassTable};
use super::extract::RecordingFeatures;
use super::metrics::{box_outcome, mean_std, outcome, Counts, MeanStd};
use super::EvalError;
use crate::gwr::model_file::{FeatureNormalization, GwrModel};
use crate::gwr::network::Network;
use crate::gwr::params::{GwrParams, PredictParams};
use crate::gwr::train::{train, Control, TrainData};
use crate::rng::Rng;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridConfig {
    pub folds: usize,
    pub insertion_thresholds: Vec<f64>,
    pub epochs: Vec<usize>,
    pub seed: u64,
    pub base: GwrParams,
    pub predict: PredictParams,
}

impl Default for GridConfig {
    fn default() -> Self {
        Self {
            folds: 3,
            insertion_thresholds: vec![0.85, 0.90, 0.95],
            epochs: vec![30, 50, 100],
            seed: 0,
            base: GwrParams::default(),
            predict: PredictParams::default(),
        }
    }
}

/// One fold of one grid cell.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FoldResult {
    pub fold: usize,
    pub test_recordings: Vec<String>,
    pub train_samples: usize,
    pub test_frames: usize,
    pub nodes: usize,
    pub edges: usize,
    pub error: f64,
    /// BMU box against the true target (no objects, no noise rule).
    pub individual: ClassTable,
    pub mean_iou: BTreeMap<String, Option<f64>>,
    /// With ambiguity and noise detection against the detected objects.
    pub with_objects: ClassTable,
    pub ambiguous_frames: usize,
    pub ambiguous_correct: usize,
    /// CDA: ambiguous frames resolved to the right object, %.
    pub cda: Option<f64>,
    /// FDN: pointing frames taken for noise, %.
    pub fdn: Option<f64>,
    pub noise_frames: usize,
    pub noise_returned: usize,
    pub noise_share: Option<f64>,
}

/// A grid cell over all folds, with mean ± std of what the paper tabulates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellResult {
    pub insertion_threshold: f64,
    pub epochs: usize,
    pub nodes: MeanStd,
    pub edges: MeanStd,
    pub error: MeanStd,
    /// Per class: recall and mean IoU of the individual GWR.
    pub individual_recall: BTreeMap<String, MeanStd>,
    pub individual_iou: BTreeMap<String, MeanStd>,
    /// Per class: precision, recall, F1 and miss of the GWR with objects.
    pub with_objects: BTreeMap<String, [MeanStd; 4]>,
    pub cda: MeanStd,
    pub fdn: MeanStd,
    pub noise_share: MeanStd,
    pub folds: Vec<FoldResult>,
}

/// Recordings with targets, shuffled with the seed and dealt into folds.
pub fn split_folds(recs: &[RecordingFeatures], k: usize, seed: u64) -> Result<Vec<Vec<usize>>, EvalError> {
    let mut idx: Vec<usize> = (0..recs.len()).filter(|&i| recs[i].has_targets()).collect();
    if k < 2 {
        return Err(EvalError::TooFewFolds(k));
    }
    if idx.len() < k {
        return Err(EvalError::TooFewRecordings { folds: k, recordings: idx.len() });
    }
    Rng::new(seed).shuffle(&mut idx);
    let mut folds = vec![Vec::new(); k];
    for (j, i) in idx.into_iter().enumerate() {
        folds[j % k].push(i);
    }
    Ok(folds)
}

/// Training rows of the recordings `train`: features, target boxes divided
/// by the frame size, and the frame size.
pub fn training_data(recs: &[RecordingFeatures], train: &[usize]) -> (Vec<Vec<f64>>, Vec<[f64; 4]>, [u32; 2]) {
    let frame = recs.first().map(|r| r.annotation.frame_size).unwrap_or([700, 950]);
    let (w, h) = (frame[0] as f64, frame[1] as f64);
    let (mut xs, mut labels) = (Vec::new(), Vec::new());
    for &i in train {
        let r = &recs[i];
        for s in &r.samples {
            if let (Some(f), Some(t)) = (s.features, r.annotation.target_at(s.frame)) {
                xs.push(f.to_vec());
                labels.push([t.bbox.x1 / w, t.bbox.y1 / h, t.bbox.x2 / w, t.bbox.y2 / h]);
            }
        }
    }
    (xs, labels, frame)
}

/// Runs the whole grid; `progress` is told each finished training.
pub fn evaluate_gwr(recs: &[RecordingFeatures], cfg: &GridConfig, progress: &(dyn Fn() + Sync)) -> Result<Vec<CellResult>, EvalError> {
    let folds = split_folds(recs, cfg.folds, cfg.seed)?;
    let mut epochs = cfg.epochs.clone();
    epochs.sort_unstable();
    epochs.dedup();
    let max_epochs = *epochs.last().ok_or(EvalError::NoEpochs)?;
    let jobs: Vec<(usize, f64)> = cfg.insertion_thresholds.iter().flat_map(|&a| (0..folds.len()).map(move |f| (f, a))).collect();
    let results: Vec<Vec<(usize, f64, usize, FoldResult)>> = jobs
        .par_iter()
        .map(|&(f, a_t)| {
            let train_idx: Vec<usize> = folds.iter().enumerate().filter(|(g, _)| *g != f).flat_map(|(_, v)| v.clone()).collect();
            let (xs, labels, frame_size) = training_data(recs, &train_idx);
            let normalization = FeatureNormalization::fit(&xs);
            let data = TrainData { dim: 5, xs: xs.iter().flat_map(|x| normalization.apply(x).unwrap_or_default()).collect(), labels };
            let params =
                GwrParams { insertion_threshold: a_t, epochs: max_epochs, seed: cfg.seed.wrapping_add(f as u64), ..cfg.base.clone() };
            let mut snapshots: Vec<(usize, Network, f64)> = Vec::new();
            let trained = train(
                &data,
                &params,
                &mut |s, net| {
                    if epochs.contains(&s.epoch) {
                        snapshots.push((s.epoch, net.clone(), s.mean_distance));
                    }
                    Control::Continue
                },
                None,
            )
            .map_err(|source| EvalError::Training { fold: f, insertion_threshold: a_t, source })?;
            progress();
            let history = trained.history;
            Ok(snapshots
                .into_iter()
                .map(|(e, network, error)| {
                    let model = GwrModel {
                        params: GwrParams { epochs: e, ..params.clone() },
                        normalization: normalization.clone(),
                        frame_size,
                        network,
                        history: history[..e].to_vec(),
                    };
                    let r = test_fold(recs, &folds[f], &model, cfg, f, data.len(), error);
                    (f, a_t, e, r)
                })
                .collect())
        })
        .collect::<Result<_, EvalError>>()?;
    let mut by_cell: BTreeMap<(u64, usize), Vec<FoldResult>> = BTreeMap::new();
    for (_, a_t, e, r) in results.into_iter().flatten() {
        by_cell.entry((a_t.to_bits(), e)).or_default().push(r);
    }
    let mut cells: Vec<CellResult> = by_cell
        .into_iter()
        .map(|((a, e), mut folds)| {
            folds.sort_by_key(|r| r.fold);
            summarize_cell(f64::from_bits(a), e, folds)
        })
        .collect();
    cells.sort_by(|x, y| x.insertion_threshold.total_cmp(&y.insertion_threshold).then(x.epochs.cmp(&y.epochs)));
    Ok(cells)
}

fn test_fold(
    recs: &[RecordingFeatures],
    test: &[usize],
    model: &GwrModel,
    cfg: &GridConfig,
    fold: usize,
    train_samples: usize,
    error: f64,
) -> FoldResult {
    let (mut individual, mut with_objects) = (empty_counts(), empty_counts());
    let mut iou_sum: BTreeMap<String, (f64, usize)> = BTreeMap::new();
    let (mut amb, mut amb_ok, mut noise_flags, mut test_frames) = (0, 0, 0, 0);
    for (rec, s) in test.iter().flat_map(|&i| recs[i].samples.iter().map(move |s| (&recs[i], s))) {
        let Some(truth) = rec.annotation.target_at(s.frame) else { continue };
        let class = rec.class().key().to_string();
        test_frames += 1;
        let verdict = s.features.and_then(|f| model.verdict(&f, &s.objects, &cfg.predict).ok());
        let others: Vec<crate::geometry::BoxPx> =
            rec.annotation.objects.iter().filter(|o| o.color != truth.color).map(|o| o.bbox).collect();
        let bmu_box = verdict.as_ref().map(|v| v.prediction.bmu_box);
        individual.entry(class.clone()).or_default().add(box_outcome(bmu_box.as_ref(), &truth.bbox, &others));
        let e = iou_sum.entry(class.clone()).or_default();
        e.0 += bmu_box.map_or(0.0, |b| b.iou(&truth.bbox));
        e.1 += 1;
        let returned = verdict
            .as_ref()
            .and_then(|v| v.target.as_ref())
            .and_then(|c| s.objects.iter().find(|o| &o.color == c))
            .map(|o| (o.color.as_str(), &o.bbox));
        let o = outcome(returned, (&truth.color, &truth.bbox));
        with_objects.entry(class).or_default().add(o);
        if verdict.as_ref().is_some_and(|v| v.ambiguous) {
            amb += 1;
            amb_ok += (o == super::metrics::Outcome::Tp) as usize;
        }
        noise_flags += verdict.as_ref().is_some_and(|v| v.noise) as usize;
    }
    let (mut noise_frames, mut noise_returned) = (0, 0);
    for r in recs.iter().filter(|r| !r.has_targets()) {
        for s in &r.samples {
            noise_frames += 1;
            let v = s.features.and_then(|f| model.verdict(&f, &s.objects, &cfg.predict).ok());
            noise_returned += v.is_some_and(|v| v.target.is_some()) as usize;
        }
    }
    let pct = |n: usize, d: usize| (d > 0).then(|| 100.0 * n as f64 / d as f64);
    FoldResult {
        fold,
        test_recordings: test.iter().map(|&i| recs[i].name.clone()).collect(),
        train_samples,
        test_frames,
        nodes: model.network.len(),
        edges: model.network.edge_count(),
        error,
        individual: ClassTable::from_counts(individual),
        mean_iou: iou_sum.into_iter().map(|(k, (s, n))| (k, (n > 0).then(|| s / n as f64))).collect(),
        with_objects: ClassTable::from_counts(with_objects),
        ambiguous_frames: amb,
        ambiguous_correct: amb_ok,
        cda: pct(amb_ok, amb),
        fdn: pct(noise_flags, test_frames),
        noise_frames,
        noise_returned,
        noise_share: pct(noise_returned, noise_frames),
    }
}

fn summarize_cell(a_t: f64, epochs: usize, folds: Vec<FoldResult>) -> CellResult {
    let classes: Vec<String> = folds.first().map(|f| f.with_objects.scores.keys().cloned().collect()).unwrap_or_default();
    let per = |get: &dyn Fn(&FoldResult, &str) -> Option<f64>| -> BTreeMap<String, MeanStd> {
        classes.iter().map(|c| (c.clone(), mean_std(folds.iter().map(|f| get(f, c))))).collect()
    };
    let individual_recall = per(&|f, c| f.individual.scores[c].recall);
    let mut individual_iou = per(&|f, c| f.mean_iou.get(c).copied().flatten());
    // The overall mean IoU weighs every test frame alike.
    individual_iou.insert(
        "overall".into(),
        mean_std(folds.iter().map(|f| {
            let (s, n) = f.mean_iou.iter().fold((0.0, 0usize), |(s, n), (c, v)| {
                let frames = f.individual.counts.get(c).map_or(0, Counts::total);
                (s + v.unwrap_or(0.0) * frames as f64, n + frames)
            });
            (n > 0).then(|| s / n as f64)
        })),
    );
    let with_objects = classes
        .iter()
        .map(|c| {
            let s = |g: fn(&super::metrics::Scores) -> Option<f64>| mean_std(folds.iter().map(|f| g(&f.with_objects.scores[c])));
            (c.clone(), [s(|x| x.precision), s(|x| x.recall), s(|x| x.f1), s(|x| x.miss)])
        })
        .collect();
    CellResult {
        insertion_threshold: a_t,
        epochs,
        nodes: mean_std(folds.iter().map(|f| Some(f.nodes as f64))),
        edges: mean_std(folds.iter().map(|f| Some(f.edges as f64))),
        error: mean_std(folds.iter().map(|f| Some(f.error))),
        individual_recall,
        individual_iou,
        with_objects,
        cda: mean_std(folds.iter().map(|f| f.cda)),
        fdn: mean_std(folds.iter().map(|f| f.fdn)),
        noise_share: mean_std(folds.iter().map(|f| f.noise_share)),
        folds,
    }
}
