//! The trained model: network, parameters, feature normalisation, frame
//! size and history, as versioned JSON.
//!
//! Layout (`"format": "deixis-gwr-model"`, `"version": 1`): `params` (see
//! [`GwrParams`]), `normalization` `{"min": [...], "max": [...]}` (raw →
//! `(v − min)/(max − min)` per feature), `frame_size` `[w, h]` (labels are
//! stored divided by it), `nodes` `[{"weight": [...], "label": [x1, y1, x2,
//! y2], "habituation": h}]`, `edges` `[[i, j, age]]` with i < j, `history`
//! (per-epoch statistics).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::network::{LabelBox, Network};
use super::params::GwrParams;
use super::train::EpochStats;
use crate::fsutil::write_atomic;

pub const FORMAT: &str = "deixis-gwr-model";
pub const VERSION: u32 = 1;

/// Min–max normalisation per feature.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeatureNormalization {
    pub min: Vec<f64>,
    pub max: Vec<f64>,
}

impl FeatureNormalization {
    /// The ranges of the given rows.
    pub fn fit(rows: &[Vec<f64>]) -> Self {
        let dim = rows.first().map_or(0, Vec::len);
        let mut min = vec![f64::INFINITY; dim];
        let mut max = vec![f64::NEG_INFINITY; dim];
        for r in rows {
            for d in 0..dim {
                min[d] = min[d].min(r[d]);
                max[d] = max[d].max(r[d]);
            }
        }
        Self { min, max }
    }

    /// Raw → normalised; a feature with no range maps to 0.
    pub fn apply(&self, v: &[f64]) -> Result<Vec<f64>, ObservationError> {
        if v.len() != self.min.len() {
            return Err(ObservationError::Dimensions { got: v.len(), expected: self.min.len() });
        }
        Ok(v.iter().zip(self.min.iter().zip(&self.max)).map(|(x, (lo, hi))| if hi > lo { (x - lo) / (hi - lo) } else { 0.0 }).collect())
    }
}

/// A feature vector the model cannot take.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ObservationError {
    #[error("observation has {got} values, the model expects {expected}")]
    Dimensions { got: usize, expected: usize },
    #[error("observation has a NaN or infinite value")]
    NotFinite,
    #[error("the model has no nodes")]
    EmptyModel,
}

/// Everything needed to predict with, and to audit, a trained network.
#[derive(Clone, Debug, PartialEq)]
pub struct GwrModel {
    pub params: GwrParams,
    pub normalization: FeatureNormalization,
    pub frame_size: [u32; 2],
    pub network: Network,
    pub history: Vec<EpochStats>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct NodeFile {
    weight: Vec<f64>,
    label: LabelBox,
    habituation: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    format: String,
    version: u32,
    params: GwrParams,
    normalization: FeatureNormalization,
    frame_size: [u32; 2],
    nodes: Vec<NodeFile>,
    edges: Vec<(usize, usize, u32)>,
    #[serde(default)]
    history: Vec<EpochStats>,
}

#[derive(Debug, thiserror::Error)]
pub enum ModelFileError {
    #[error("{path}: cannot read: {source}")]
    Read { path: String, source: std::io::Error },
    #[error("{path}: cannot write: {source}")]
    Write { path: String, source: std::io::Error },
    #[error("{path}: not a GWR model: {reason}")]
    Invalid { path: String, reason: String },
    #[error("{path}: GWR model version {found} is not supported (this deixis reads version {VERSION})")]
    Version { path: String, found: u32 },
}

impl GwrModel {
    pub fn to_json(&self) -> String {
        let net = &self.network;
        let file = ModelFile {
            format: FORMAT.into(),
            version: VERSION,
            params: self.params.clone(),
            normalization: self.normalization.clone(),
            frame_size: self.frame_size,
            nodes: (0..net.len())
                .map(|i| NodeFile { weight: net.weight(i).to_vec(), label: net.label(i), habituation: net.habituation(i) })
                .collect(),
            edges: net.edges(),
            history: self.history.clone(),
        };
        serde_json::to_string(&file).unwrap_or_else(|e| unreachable!("models serialise: {e}"))
    }

    pub fn save(&self, path: &Path) -> Result<(), ModelFileError> {
        write_atomic(path, self.to_json().as_bytes()).map_err(|source| ModelFileError::Write { path: path.display().to_string(), source })
    }

    pub fn load(path: &Path) -> Result<GwrModel, ModelFileError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ModelFileError::Read { path: p.clone(), source })?;
        Self::from_json(&text, &p)
    }

    /// Parses and checks a model: format, version, shapes, finite values, edges.
    pub fn from_json(text: &str, path: &str) -> Result<GwrModel, ModelFileError> {
        let invalid = |reason: String| ModelFileError::Invalid { path: path.to_string(), reason };
        match crate::versioned::check_header(text, FORMAT, VERSION) {
            Ok(()) => {}
            Err(crate::versioned::HeaderError::Version(found)) => return Err(ModelFileError::Version { path: path.to_string(), found }),
            Err(crate::versioned::HeaderError::Invalid(reason)) => return Err(invalid(reason)),
        }
        let f: ModelFile = serde_json::from_str(text).map_err(|e| invalid(e.to_string()))?;
        f.params.validate().map_err(|e| invalid(format!("params: {e}")))?;
        let model = build(f).map_err(invalid)?;
        Ok(model)
    }
}

fn build(f: ModelFile) -> Result<GwrModel, String> {
    let dim = f.normalization.min.len();
    if dim == 0 || f.normalization.max.len() != dim {
        return Err(format!("normalization: min has {} values, max {}", dim, f.normalization.max.len()));
    }
    if f.normalization.min.iter().chain(&f.normalization.max).any(|v| !v.is_finite()) {
        return Err("normalization has a NaN or infinite value".into());
    }
    if f.frame_size.contains(&0) {
        return Err(format!("frame_size {:?} must be positive", f.frame_size));
    }
    let mut net = Network::new(dim);
    for (i, n) in f.nodes.iter().enumerate() {
        if n.weight.len() != dim {
            return Err(format!("node {i}: weight has {} values, expected {dim}", n.weight.len()));
        }
        if n.weight.iter().chain(&n.label).any(|v| !v.is_finite()) || !(0.0..=1.0).contains(&n.habituation) {
            return Err(format!("node {i}: values must be finite and habituation within 0–1"));
        }
        net.add_node(&n.weight, n.label, n.habituation);
    }
    let mut dropped = Vec::new();
    for &(a, b, age) in &f.edges {
        if a >= net.len() || b >= net.len() || a == b {
            return Err(format!("edge ({a}, {b}) does not join two of the {} nodes", net.len()));
        }
        net.connect(a, b, usize::MAX, &mut dropped);
        net.set_edge_age(a, b, age);
    }
    Ok(GwrModel { params: f.params, normalization: f.normalization, frame_size: f.frame_size, network: net, history: f.history })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> GwrModel {
        let mut net = Network::new(2);
        net.add_node(&[0.1, 0.2], [0.1, 0.1, 0.2, 0.2], 0.5);
        net.add_node(&[0.3, 0.4], [0.3, 0.3, 0.4, 0.4], 1.0);
        let mut d = Vec::new();
        net.connect(0, 1, 6, &mut d);
        net.set_edge_age(0, 1, 7);
        GwrModel {
            params: GwrParams::default(),
            normalization: FeatureNormalization { min: vec![0.0, 0.0], max: vec![1.0, 2.0] },
            frame_size: [700, 950],
            network: net,
            history: vec![],
        }
    }

    #[test]
    fn json_round_trip_keeps_everything() {
        let m = model();
        assert_eq!(GwrModel::from_json(&m.to_json(), "m.json").unwrap(), m);
    }

    #[test]
    fn bad_models_say_what_is_wrong() {
        let text = model().to_json();
        let err = |t: &str| GwrModel::from_json(t, "m.json").unwrap_err().to_string();
        assert!(err(&text.replace("\"version\":1", "\"version\":2")).contains("version 2"));
        assert!(err(&text.replace("[0.1,0.2]", "[0.1]")).contains("node 0: weight has 1 values"));
        assert!(err(&text.replace("[[0,1,7]]", "[[0,5,7]]")).contains("edge (0, 5)"));
        assert!(err(&text.replace("\"habituation\":0.5", "\"habituation\":1.5")).contains("node 0"));
        assert!(err("[]").contains("not a GWR model"));
        assert!(err(&text.replace("\"frame_size\":[700,950]", "\"frame_size\":[0,950]")).contains("frame_size"));
    }
}
