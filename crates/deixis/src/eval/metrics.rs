//! Per-frame outcomes and the paper's scores.
//!
//! A method returns an object (its detected box) or nothing for a frame in
//! which a known object is pointed at:
//! - **TP**: the right object, its box overlapping the true box by IoU ≥ 0.5;
//! - **miss**: the right object, but IoU < 0.5 (found in the wrong place);
//! - **FP**: another object;
//! - **FN**: nothing.
//!
//! precision = TP / (TP + FP); recall = TP / all frames; F1 their harmonic
//! mean; miss % = miss / all frames. These reproduce the paper's own
//! arithmetic (its array figures: P 96.8, R 84.55 → F1 90.26).

use serde::{Deserialize, Serialize};

use crate::geometry::BoxPx;

/// IoU a returned box needs with the truth.
pub const HIT_IOU: f64 = 0.5;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    Tp,
    Fp,
    Fn,
    Miss,
}

/// The outcome of returning `(colour, box)` when `truth` is pointed at.
pub fn outcome(returned: Option<(&str, &BoxPx)>, truth: (&str, &BoxPx)) -> Outcome {
    match returned {
        None => Outcome::Fn,
        Some((color, b)) if color == truth.0 => {
            if b.iou(truth.1) >= HIT_IOU {
                Outcome::Tp
            } else {
                Outcome::Miss
            }
        }
        Some(_) => Outcome::Fp,
    }
}

/// The outcome of returning a bare box (the individual GWR): TP when it
/// overlaps the target, FP when it overlaps another object instead, miss
/// otherwise, FN when nothing is returned.
pub fn box_outcome(returned: Option<&BoxPx>, truth: &BoxPx, others: &[BoxPx]) -> Outcome {
    match returned {
        None => Outcome::Fn,
        Some(b) if b.iou(truth) >= HIT_IOU => Outcome::Tp,
        Some(b) if others.iter().any(|o| b.iou(o) >= HIT_IOU) => Outcome::Fp,
        Some(_) => Outcome::Miss,
    }
}

/// Counts behind one table cell.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counts {
    pub tp: usize,
    pub fp: usize,
    pub fn_: usize,
    pub miss: usize,
}

impl Counts {
    pub fn add(&mut self, o: Outcome) {
        match o {
            Outcome::Tp => self.tp += 1,
            Outcome::Fp => self.fp += 1,
            Outcome::Fn => self.fn_ += 1,
            Outcome::Miss => self.miss += 1,
        }
    }
    pub fn merge(&mut self, o: &Counts) {
        self.tp += o.tp;
        self.fp += o.fp;
        self.fn_ += o.fn_;
        self.miss += o.miss;
    }
    pub fn total(&self) -> usize {
        self.tp + self.fp + self.fn_ + self.miss
    }
    /// The scores, `None` where a denominator is zero (an empty class).
    pub fn scores(&self) -> Scores {
        let ratio = |n: usize, d: usize| (d > 0).then(|| 100.0 * n as f64 / d as f64);
        let precision = ratio(self.tp, self.tp + self.fp);
        let recall = ratio(self.tp, self.total());
        let f1 = match (precision, recall) {
            (Some(p), Some(r)) if p + r > 0.0 => Some(2.0 * p * r / (p + r)),
            (Some(_), Some(_)) => Some(0.0),
            _ => None,
        };
        Scores { precision, recall, f1, miss: ratio(self.miss, self.total()), total: self.total() }
    }
}

/// Percentages; `None` means "no frames to score" (never a division by zero).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scores {
    pub precision: Option<f64>,
    pub recall: Option<f64>,
    pub f1: Option<f64>,
    pub miss: Option<f64>,
    pub total: usize,
}

/// Mean and standard deviation (population) of the present values.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeanStd {
    pub mean: Option<f64>,
    pub std: Option<f64>,
    pub n: usize,
}

pub fn mean_std(values: impl IntoIterator<Item = Option<f64>>) -> MeanStd {
    let v: Vec<f64> = values.into_iter().flatten().collect();
    if v.is_empty() {
        return MeanStd { mean: None, std: None, n: 0 };
    }
    let m = v.iter().sum::<f64>() / v.len() as f64;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len() as f64;
    MeanStd { mean: Some(m), std: Some(var.sqrt()), n: v.len() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_arithmetic() {
        // 100 frames: 84.55 % right, 2.8 % other object, 12.65 % missed.
        let c = Counts { tp: 8455, fp: 280, fn_: 0, miss: 1265 };
        let s = c.scores();
        assert!((s.precision.unwrap() - 96.79).abs() < 0.01);
        assert!((s.recall.unwrap() - 84.55).abs() < 1e-9);
        assert!((s.f1.unwrap() - 90.26).abs() < 0.01);
        assert!((s.miss.unwrap() - 12.65).abs() < 1e-9);
    }

    #[test]
    fn outcomes_and_empty_cells() {
        let t = BoxPx::new(0.0, 0.0, 10.0, 10.0);
        let shifted = BoxPx::new(6.0, 0.0, 16.0, 10.0);
        assert_eq!(outcome(Some(("red", &t)), ("red", &t)), Outcome::Tp);
        assert_eq!(outcome(Some(("red", &shifted)), ("red", &t)), Outcome::Miss);
        assert_eq!(outcome(Some(("green", &t)), ("red", &t)), Outcome::Fp);
        assert_eq!(outcome(None, ("red", &t)), Outcome::Fn);
        let other = BoxPx::new(20.0, 0.0, 30.0, 10.0);
        assert_eq!(box_outcome(Some(&BoxPx::new(21.0, 0.0, 31.0, 10.0)), &t, &[other]), Outcome::Fp);
        assert_eq!(box_outcome(Some(&shifted), &t, &[other]), Outcome::Miss);
        let empty = Counts::default().scores();
        assert_eq!((empty.precision, empty.recall, empty.f1, empty.miss), (None, None, None, None));
        let all_fn = Counts { fn_: 3, ..Default::default() }.scores();
        assert_eq!((all_fn.precision, all_fn.recall, all_fn.f1), (None, Some(0.0), None));
        let ms = mean_std([Some(1.0), None, Some(3.0)]);
        assert_eq!((ms.mean, ms.std, ms.n), (Some(2.0), Some(1.0), 2));
    }
}
