//! The pointing array as the computer-vision baseline (paper Tables 2–3).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::extract::RecordingFeatures;
use super::metrics::{outcome, Counts, Scores};

/// Counts and scores per class and overall.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClassTable {
    pub counts: BTreeMap<String, Counts>,
    pub scores: BTreeMap<String, Scores>,
}

impl ClassTable {
    pub fn from_counts(mut counts: BTreeMap<String, Counts>) -> Self {
        let mut overall = Counts::default();
        counts.iter().filter(|(k, _)| k.as_str() != "overall").for_each(|(_, c)| overall.merge(c));
        counts.insert("overall".into(), overall);
        let scores = counts.iter().map(|(k, c)| (k.clone(), c.scores())).collect();
        Self { counts, scores }
    }
}

/// Classes reported, in the paper's order (ambiguous configurations).
pub const CLASSES: [&str; 5] = ["none", "a1", "a2", "a3", "a4"];

pub fn empty_counts() -> BTreeMap<String, Counts> {
    CLASSES.iter().map(|c| (c.to_string(), Counts::default())).collect()
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArrayReport {
    pub table: ClassTable,
    /// Frames of recordings without a target in which it still returned one.
    pub noise_frames: usize,
    pub noise_returned: usize,
    pub noise_share: Option<f64>,
}

pub fn evaluate_array(recs: &[RecordingFeatures]) -> ArrayReport {
    let mut counts = empty_counts();
    let (mut noise_frames, mut noise_returned) = (0, 0);
    for r in recs {
        for s in &r.samples {
            if !r.has_targets() {
                noise_frames += 1;
                noise_returned += s.array_target.is_some() as usize;
                continue;
            }
            let Some(truth) = r.annotation.target_at(s.frame) else { continue };
            let returned =
                s.array_target.as_ref().and_then(|c| s.objects.iter().find(|o| &o.color == c)).map(|o| (o.color.as_str(), &o.bbox));
            counts.entry(r.class().key().to_string()).or_default().add(outcome(returned, (&truth.color, &truth.bbox)));
        }
    }
    let noise_share = (noise_frames > 0).then(|| 100.0 * noise_returned as f64 / noise_frames as f64);
    ArrayReport { table: ClassTable::from_counts(counts), noise_frames, noise_returned, noise_share }
}
