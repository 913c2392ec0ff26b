//! The authors' model layout: `weights.npy` (N×D), `labels.npy` (N×4, boxes
//! normalised by the frame), `edges.npy` (N×N, 0/1) and, when present,
//! `error_count.npy` (mean BMU distance per epoch).

use std::path::Path;

use super::model_file::{FeatureNormalization, GwrModel};
use super::network::Network;
use super::params::GwrParams;
use super::train::EpochStats;
use crate::npy::{read_f64, write_f64, NpyError};
use crate::values::ValueError;

/// The feature ranges the authors' live code normalises an observation by
/// before asking their demo model (`normalize_live_observation`, and the
/// model's `predictions.json`).
pub const AUTHORS_FEATURE_RANGES: [(f64, f64); 5] = [(74.20, 114.01), (86.0, 543.0), (216.0, 375.0), (59.0, 610.0), (384.0, 619.0)];

/// The space the demo model's weights were trained in: α / 180°, x / 700,
/// y / 950 (their `normalize_with_fixed_min_max` for a 700×950 frame). In it
/// the 12 real frames lie 0.014–0.039 from the nearest node (frame1, the
/// one their code gets wrong, 0.18), as close as the nodes lie to each
/// other; under [`AUTHORS_FEATURE_RANGES`] they lie 0.17–1.08 away.
pub const AUTHORS_TRAINING_RANGES: [(f64, f64); 5] = [(0.0, 180.0), (0.0, 700.0), (0.0, 950.0), (0.0, 700.0), (0.0, 950.0)];

#[derive(Debug, thiserror::Error)]
pub enum NpyModelError {
    #[error(transparent)]
    Npy(#[from] NpyError),
    #[error("{path}: {reason}")]
    Invalid { path: String, reason: String },
    #[error("{path}: cannot write: {source}")]
    Write { path: String, source: std::io::Error },
}

/// Reads the authors' layout. Their edge matrix need not be symmetric (their
/// code writes one direction at a time) and may hold self-loops: an edge
/// exists where either direction is set; self-loops are dropped. The notes
/// say what was found. Habituation is not saved by them: nodes get 1.
pub fn import_npy(dir: &Path, ranges: &[(f64, f64)], frame_size: [u32; 2]) -> Result<(GwrModel, Vec<String>), NpyModelError> {
    let weights = read_f64(&dir.join("weights.npy"), &[None, Some(ranges.len())])?;
    let n = weights.shape[0];
    // A shape that disagrees with weights.npy says so: either file may be the wrong one.
    let per_node = |e: NpyError| match e {
        NpyError::Shape { path, expected, found } => NpyModelError::Invalid {
            path,
            reason: format!("expected shape {expected}, one row per node of weights.npy ({n} nodes), found {found:?}"),
        },
        other => other.into(),
    };
    let labels = read_f64(&dir.join("labels.npy"), &[Some(n), Some(4)]).map_err(per_node)?;
    let edges = read_f64(&dir.join("edges.npy"), &[Some(n), Some(n)]).map_err(per_node)?;
    let invalid = |file: &str, reason: String| NpyModelError::Invalid { path: dir.join(file).display().to_string(), reason };
    if weights.data.iter().any(|v| !v.is_finite()) {
        return Err(invalid("weights.npy", "holds a NaN or infinite value".into()));
    }
    if labels.data.iter().any(|v| !v.is_finite()) {
        return Err(invalid("labels.npy", "holds a NaN or infinite value".into()));
    }
    let mut net = Network::new(ranges.len());
    for i in 0..n {
        let l = &labels.data[i * 4..i * 4 + 4];
        net.add_node(&weights.data[i * ranges.len()..(i + 1) * ranges.len()], [l[0], l[1], l[2], l[3]], 1.0);
    }
    let (mut asymmetric, mut loops, mut dropped) = (0, 0, Vec::new());
    for i in 0..n {
        for j in 0..n {
            let (a, b) = (edges.data[i * n + j] != 0.0, edges.data[j * n + i] != 0.0);
            if i == j {
                loops += a as usize;
            } else if j > i && (a || b) {
                asymmetric += (a != b) as usize;
                net.connect(i, j, usize::MAX, &mut dropped);
            }
        }
    }
    let mut notes = Vec::new();
    if asymmetric > 0 {
        notes.push(format!(
            "edges.npy is not symmetric: {asymmetric} node pairs are joined in one direction only; read as undirected edges"
        ));
    }
    if loops > 0 {
        notes.push(format!("edges.npy has {loops} self-loops; dropped"));
    }
    let history = read_history(&dir.join("error_count.npy"))?;
    let normalization = FeatureNormalization { min: ranges.iter().map(|r| r.0).collect(), max: ranges.iter().map(|r| r.1).collect() };
    Ok((GwrModel { params: GwrParams::default(), normalization, frame_size, network: net, history }, notes))
}

/// `error_count.npy` as history; only the mean distance is known (nodes and
/// edges are 0 = not recorded).
fn read_history(path: &Path) -> Result<Vec<EpochStats>, NpyModelError> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let e = read_f64(path, &[None])?;
    Ok(e.data
        .iter()
        .enumerate()
        .map(|(i, &d)| EpochStats { epoch: i + 1, nodes: 0, edges: 0, mean_distance: d, insertions: 0, removed_nodes: 0, elapsed_ms: 0.0 })
        .collect())
}

/// Writes the authors' layout (edges symmetric, ages dropped).
pub fn export_npy(model: &GwrModel, dir: &Path) -> Result<(), NpyModelError> {
    let write_err = |source| NpyModelError::Write { path: dir.display().to_string(), source };
    std::fs::create_dir_all(dir).map_err(write_err)?;
    let net = &model.network;
    let n = net.len();
    let weights: Vec<f64> = (0..n).flat_map(|i| net.weight(i).to_vec()).collect();
    let labels: Vec<f64> = (0..n).flat_map(|i| net.label(i)).collect();
    let mut edges = vec![0.0; n * n];
    for (i, j, _) in net.edges() {
        edges[i * n + j] = 1.0;
        edges[j * n + i] = 1.0;
    }
    let put = |name: &str, shape: &[usize], data: &[f64]| {
        let p = dir.join(name);
        write_f64(&p, shape, data).map_err(|source| NpyModelError::Write { path: p.display().to_string(), source })
    };
    put("weights.npy", &[n, net.dim()], &weights)?;
    put("labels.npy", &[n, 4], &labels)?;
    put("edges.npy", &[n, n], &edges)?;
    if !model.history.is_empty() {
        let errors: Vec<f64> = model.history.iter().map(|h| h.mean_distance).collect();
        put("error_count.npy", &[errors.len()], &errors)?;
    }
    Ok(())
}

/// Parses `"74.20:114.01,86:543,..."`.
pub fn parse_ranges(s: &str) -> Result<Vec<(f64, f64)>, ValueError> {
    s.split(',')
        .map(|part| {
            let fail = |problem: String| ValueError::new("range", part, problem);
            let (lo, hi) = part.split_once(':').ok_or_else(|| fail("is not LO:HI".into()))?;
            let num = |v: &str| v.trim().parse::<f64>().map_err(|_| fail(format!("{v:?} is not a number")));
            let (lo, hi) = (num(lo)?, num(hi)?);
            if !(lo.is_finite() && hi.is_finite() && hi > lo) {
                return Err(fail("needs finite LO < HI".into()));
            }
            Ok((lo, hi))
        })
        .collect()
}

/// Parses `"700x950"`.
pub fn parse_frame_size(s: &str) -> Result<[u32; 2], ValueError> {
    let fail = |problem: String| ValueError::new("frame size", s, problem);
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| fail("is not WxH".into()))?;
    let p = |v: &str| v.trim().parse::<u32>().ok().filter(|&v| v > 0).ok_or_else(|| fail(format!("{v:?} is not a positive integer")));
    Ok([p(w)?, p(h)?])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parsers() {
        assert_eq!(parse_ranges("1:2,3.5:4").unwrap(), vec![(1.0, 2.0), (3.5, 4.0)]);
        assert!(parse_ranges("1:1").is_err() && parse_ranges("x").is_err());
        assert_eq!(parse_frame_size("700x950").unwrap(), [700, 950]);
        assert!(parse_frame_size("700").is_err());
        assert_eq!(parse_frame_size("0x5").unwrap_err().to_string(), r#"frame size "0x5": "0" is not a positive integer"#);
        assert_eq!(parse_ranges("1:2,3:x").unwrap_err().value, "3:x");
    }
}
