//! The skin model file (small, versioned JSON) and import of the authors' histograms.
//!
//! Layout (`"format": "deixis-skin-model"`, `"version": 1`): `normalization`
//! (`"grey_edge"`, `"white_patch"` or `"none"`), `smoothing_sigma_bins`,
//! optionally `reference_luma` (the training frames' exposure), and `skin` /
//! `non_skin`, each `{"total": T, "bins": [[cb, cr, count], ...]}` listing the
//! non-zero bins only.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::skin::{ChromaHistogram, ChromaNormalization, SkinModel, BINS};
use crate::fsutil::write_atomic;

pub const FORMAT: &str = "deixis-skin-model";
pub const VERSION: u32 = 1;

#[derive(Debug, thiserror::Error)]
pub enum SkinFileError {
    #[error("{path}: cannot read: {source}")]
    Read { path: String, source: std::io::Error },
    #[error("{path}: not a skin model: {reason}")]
    Invalid { path: String, reason: String },
    #[error("{path}: skin model version {found} is not supported (this deixis reads version {VERSION})")]
    Version { path: String, found: u32 },
    #[error("{path}: cannot write: {source}")]
    Write { path: String, source: std::io::Error },
    #[error(transparent)]
    Npy(#[from] crate::npy::NpyError),
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SparseHistogram {
    total: f64,
    bins: Vec<(u16, u16, f64)>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SkinModelFile {
    format: String,
    version: u32,
    normalization: ChromaNormalization,
    smoothing_sigma_bins: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    reference_luma: Option<f64>,
    skin: SparseHistogram,
    non_skin: SparseHistogram,
}

fn to_sparse(h: &ChromaHistogram) -> SparseHistogram {
    let bins = (0..BINS * BINS).filter(|&i| h.counts[i] != 0.0).map(|i| ((i % BINS) as u16, (i / BINS) as u16, h.counts[i])).collect();
    SparseHistogram { total: h.total(), bins }
}

fn from_sparse(s: &SparseHistogram, what: &str) -> Result<ChromaHistogram, String> {
    let mut h = ChromaHistogram::default();
    for &(cb, cr, c) in &s.bins {
        if cb as usize >= BINS || cr as usize >= BINS {
            return Err(format!("{what}: bin ({cb}, {cr}) is outside 0..255"));
        }
        if !c.is_finite() || c < 0.0 {
            return Err(format!("{what}: bin ({cb}, {cr}) has count {c}; counts must be finite and ≥ 0"));
        }
        h.counts[cr as usize * BINS + cb as usize] = c;
    }
    if h.total() <= 0.0 {
        return Err(format!("{what}: histogram is empty"));
    }
    Ok(h)
}

/// Serialises a model to JSON text.
pub fn to_json(model: &SkinModel) -> String {
    let file = SkinModelFile {
        format: FORMAT.into(),
        version: VERSION,
        normalization: model.normalization,
        smoothing_sigma_bins: model.smoothing_sigma_bins,
        reference_luma: Some(model.reference_luma),
        skin: to_sparse(&model.skin),
        non_skin: to_sparse(&model.non_skin),
    };
    serde_json::to_string(&file).unwrap_or_else(|e| unreachable!("skin model serialises: {e}"))
}

/// Writes the model atomically: a failed write leaves an older file intact.
pub fn save(model: &SkinModel, path: &Path) -> Result<(), SkinFileError> {
    write_atomic(path, to_json(model).as_bytes()).map_err(|source| SkinFileError::Write { path: path.display().to_string(), source })
}

/// Parses a model from JSON text; `path` names it in errors.
pub fn from_json(text: &str, path: &str) -> Result<SkinModel, SkinFileError> {
    let invalid = |reason: String| SkinFileError::Invalid { path: path.to_string(), reason };
    match crate::versioned::check_header(text, FORMAT, VERSION) {
        Ok(()) => {}
        Err(crate::versioned::HeaderError::Version(found)) => return Err(SkinFileError::Version { path: path.to_string(), found }),
        Err(crate::versioned::HeaderError::Invalid(reason)) => return Err(invalid(reason)),
    }
    let file: SkinModelFile = serde_json::from_str(text).map_err(|e| invalid(e.to_string()))?;
    if !file.smoothing_sigma_bins.is_finite() || !(0.0..=32.0).contains(&file.smoothing_sigma_bins) {
        return Err(invalid(format!("smoothing_sigma_bins {} is outside 0..32", file.smoothing_sigma_bins)));
    }
    let skin = from_sparse(&file.skin, "skin").map_err(invalid)?;
    let non_skin = from_sparse(&file.non_skin, "non_skin").map_err(invalid)?;
    let model = SkinModel::new(skin, non_skin, file.normalization, file.smoothing_sigma_bins);
    match file.reference_luma {
        Some(l) if !l.is_finite() || !(1.0..=255.0).contains(&l) => Err(invalid(format!("reference_luma {l} is outside 1..255"))),
        Some(l) => Ok(model.with_reference_luma(l)),
        None => Ok(model),
    }
}

/// A skin model from a deixis model file, or from a folder holding the
/// authors' two histograms (`cr_cb_skin.npy`, `cr_cb_no_skin.npy`); the
/// built-in model when `path` is `None`.
pub fn load_any(path: Option<&Path>) -> Result<SkinModel, SkinFileError> {
    match path {
        None => Ok(super::skin::builtin_model()),
        Some(p) if p.is_dir() => import_authors_npy(&p.join("cr_cb_skin.npy"), &p.join("cr_cb_no_skin.npy")),
        Some(p) => load(p),
    }
}

pub fn load(path: &Path) -> Result<SkinModel, SkinFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| SkinFileError::Read { path: path.display().to_string(), source })?;
    from_json(&text, &path.display().to_string())
}

/// Imports the authors' histograms: 256×256 float64 counts indexed [Cr][Cb]
/// (`cr_cb_skin.npy`, `cr_cb_no_skin.npy`). Their model reads raw chroma,
/// unsmoothed, so the import keeps it that way.
pub fn import_authors_npy(skin_npy: &Path, non_skin_npy: &Path) -> Result<SkinModel, SkinFileError> {
    let read = |p: &Path, what: &str| -> Result<ChromaHistogram, SkinFileError> {
        let a = crate::npy::read_f64(p, &[Some(BINS), Some(BINS)])?;
        let h = ChromaHistogram { counts: a.data };
        let bad = h.counts.iter().any(|c| !c.is_finite() || *c < 0.0);
        if bad || h.total() <= 0.0 {
            let reason = format!("{what} counts must be finite, ≥ 0 and not all zero");
            return Err(SkinFileError::Invalid { path: p.display().to_string(), reason });
        }
        Ok(h)
    };
    // [Cr][Cb] row-major is exactly our cr·256 + cb layout.
    Ok(SkinModel::new(read(skin_npy, "skin")?, read(non_skin_npy, "non-skin")?, ChromaNormalization::None, 0.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> SkinModel {
        let (mut s, mut n) = (ChromaHistogram::default(), ChromaHistogram::default());
        s.add(100, 160);
        s.add(101, 160);
        n.add(128, 128);
        SkinModel::new(s, n, ChromaNormalization::WhitePatch, 1.5)
    }

    #[test]
    fn json_round_trip() {
        let m = model();
        assert_eq!(from_json(&to_json(&m), "m.json").unwrap(), m);
    }

    #[test]
    fn wrong_version_and_garbage_are_named() {
        let text = to_json(&model()).replace("\"version\":1", "\"version\":7");
        let e = from_json(&text, "m.json").unwrap_err().to_string();
        assert!(e.contains("version 7") && e.contains("m.json"), "{e}");
        assert!(from_json("{", "m.json").unwrap_err().to_string().starts_with("m.json: not a skin model"));
        let bad = to_json(&model()).replace("[100,160,1.0]", "[300,160,1.0]");
        assert!(from_json(&bad, "m.json").unwrap_err().to_string().contains("outside"));
    }
}
