//! Every tunable of the per-frame pipeline, with the paper's defaults;
//! JSON with unknown fields rejected and every value range-checked.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::gwr::params::PredictParams;
use crate::vision::hand::HandParams;
use crate::vision::landmarks::LandmarkParams;
use crate::vision::objects::{default_colors, CubeShape, ObjectColor};
use crate::vision::skin::ChromaNormalization;
use crate::vision::skin_adapt::{RefitParams, SkinAdaptation};

pub mod schema;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SkinParams {
    /// Θ: skin where P(CbCr|skin)/P(CbCr|¬skin) ≥ Θ (paper: 5).
    pub theta: f64,
    /// Chroma normalisation before the lookup; `null` uses the model's own
    /// (the one it was trained with). `"none"` is the paper's raw Cb/Cr.
    pub normalization: Option<ChromaNormalization>,
    /// Per-frame adaptation of the model (`"none"`: the paper).
    pub adaptation: SkinAdaptation,
    pub refit: RefitParams,
    /// Holes inside skin regions (clipped highlights, nails) are filled.
    pub fill_holes: bool,
    /// In a recording, while hands are tracked, the gains and the refitted
    /// model are fitted anew every this many frames (1: every frame).
    pub refit_every_frames: usize,
}

impl Default for SkinParams {
    fn default() -> Self {
        Self {
            theta: 5.0,
            normalization: None,
            adaptation: SkinAdaptation::Refit,
            refit: RefitParams::default(),
            fill_holes: true,
            refit_every_frames: 10,
        }
    }
}

impl SkinParams {
    /// The paper's skin stage: Θ on raw Cb/Cr, no adaptation.
    pub fn paper() -> Self {
        Self { normalization: Some(ChromaNormalization::None), adaptation: SkinAdaptation::None, fill_holes: false, ..Self::default() }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObjectParams {
    pub colors: Vec<ObjectColor>,
    /// An object region needs a contour with more points than this.
    pub min_contour_points: usize,
    /// What a cube looks like; regions that do not are not objects.
    pub shape: CubeShape,
    /// A colour region with at least this share of its pixels on a hand
    /// region is part of the hand, not an object.
    pub max_hand_overlap: f64,
    /// The HSV ranges are applied to the frame under the skin stage's
    /// colour correction, so a cast does not move cubes out of their ranges.
    pub correct_light: bool,
}

impl Default for ObjectParams {
    fn default() -> Self {
        Self { colors: default_colors(), min_contour_points: 10, shape: CubeShape::default(), max_hand_overlap: 0.3, correct_light: true }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IntentionParams {
    /// Contour steps from P0 to P1 and P2.
    pub contour_step: usize,
    /// A hull point is a fingertip candidate when δ is below this.
    pub max_angle_deg: f64,
    /// Single-linkage distance cut for clustering candidates.
    pub cluster_cut_px: f64,
    /// Convexity defects at most this deep are ignored.
    pub defect_min_depth_px: f64,
    /// Pointing allows at most this many defects near the fingertip.
    pub max_defects_near_tip: usize,
    /// The fingertip must be the hand's farthest point from the centroid in
    /// its direction, within this slack (an open hand's thumb is not).
    pub extremity_slack_px: f64,
}

impl Default for IntentionParams {
    fn default() -> Self {
        Self {
            contour_step: 12,
            max_angle_deg: 40.0,
            cluster_cut_px: 20.0,
            defect_min_depth_px: 4.0,
            max_defects_near_tip: 2,
            extremity_slack_px: 8.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArrayParams {
    /// Box hits with φ below this are dropped (paper: 0.2).
    pub min_phi: f64,
}

impl Default for ArrayParams {
    fn default() -> Self {
        Self { min_phi: 0.2 }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FeatureParams {
    /// In recordings, α is averaged over this many frames (the authors: 5).
    pub alpha_window_frames: usize,
}

impl Default for FeatureParams {
    fn default() -> Self {
        Self { alpha_window_frames: 5 }
    }
}

fn validate_side(c: &CubeShape) -> Result<(), InvalidParameter> {
    let [lo, hi] = c.side_px;
    check(
        lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi && hi <= 10_000.0,
        "objects.shape.side_px",
        format!("{:?}", c.side_px),
        "0 ≤ lo ≤ hi ≤ 10000",
    )
}

/// All pipeline parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    pub skin: SkinParams,
    pub hand: HandParams,
    pub objects: ObjectParams,
    pub intention: IntentionParams,
    pub array: ArrayParams,
    pub features: FeatureParams,
    /// Prediction constants of the GWR (used when a model is loaded).
    pub gwr: PredictParams,
    /// The landmark hand front end (`hand.source` `landmarks` or `fused`).
    pub landmarks: LandmarkParams,
}

#[derive(Debug, thiserror::Error)]
pub enum ParamsError {
    #[error("{path}: cannot read: {source}")]
    Read { path: String, source: std::io::Error },
    /// Not JSON, or not the parameters' shape (unknown or mistyped fields).
    #[error("{path}: {reason}")]
    Invalid { path: String, reason: String },
    /// Well-formed, but a value is not allowed.
    #[error("{path}: {source}")]
    Value { path: String, source: InvalidParameter },
}

/// A parameter whose value is not allowed: which one (its JSON path), the
/// value, and what is allowed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field} = {value} is out of range ({allowed})")]
pub struct InvalidParameter {
    pub field: String,
    pub value: String,
    pub allowed: String,
}

fn check(ok: bool, field: &str, value: impl std::fmt::Display, range: &str) -> Result<(), InvalidParameter> {
    if ok {
        Ok(())
    } else {
        Err(InvalidParameter { field: field.into(), value: value.to_string(), allowed: range.into() })
    }
}

impl Params {
    /// Checks every value; the message names the field and its allowed
    /// range. Numbers are checked against [`schema::TUNABLES`].
    pub fn validate(&self) -> Result<(), InvalidParameter> {
        schema::TUNABLES.iter().try_for_each(|t| t.check(self))?;
        self.validate_colors()?;
        validate_side(&self.objects.shape)
    }

    /// The tunables under `prefix` (e.g. `gwr.`), for the sections that are
    /// also validated on their own.
    pub fn validate_section(&self, prefix: &str) -> Result<(), InvalidParameter> {
        schema::TUNABLES.iter().filter(|t| t.path.starts_with(prefix)).try_for_each(|t| t.check(self))
    }

    fn validate_colors(&self) -> Result<(), InvalidParameter> {
        let o = &self.objects;
        for c in &o.colors {
            check(!c.name.trim().is_empty(), "objects.colors[].name", "\"\"", "a non-empty name")?;
            check(!c.ranges.is_empty(), &format!("objects.colors[{}].ranges", c.name), "[]", "at least one range")?;
            for r in &c.ranges {
                let f = format!("objects.colors[{}].ranges", c.name);
                check(r.h[0] <= r.h[1] && r.h[1] <= 180, &format!("{f}.h"), format!("{:?}", r.h), "0 ≤ lo ≤ hi ≤ 180")?;
                check(r.s[0] <= r.s[1], &format!("{f}.s"), format!("{:?}", r.s), "lo ≤ hi")?;
                check(r.v[0] <= r.v[1], &format!("{f}.v"), format!("{:?}", r.v), "lo ≤ hi")?;
            }
            for (what, m) in [("erode", c.erode), ("dilate", c.dilate)] {
                let f = format!("objects.colors[{}].{what}", c.name);
                check(m.kernel_px <= 31 && m.iterations <= 20, &f, format!("{m:?}"), "kernel ≤ 31, iterations ≤ 20")?;
            }
        }
        let names: std::collections::BTreeSet<&str> = o.colors.iter().map(|c| c.name.as_str()).collect();
        check(names.len() == o.colors.len(), "objects.colors", "duplicate names", "unique colour names")
    }

    /// Parses and validates parameters; `path` names them in errors.
    pub fn from_json(text: &str, path: &str) -> Result<Params, ParamsError> {
        let invalid = |reason: String| ParamsError::Invalid { path: path.to_string(), reason };
        let p: Params = serde_json::from_str(text).map_err(|e| invalid(e.to_string()))?;
        p.validate().map_err(|source| ParamsError::Value { path: path.to_string(), source })?;
        Ok(p)
    }

    pub fn load(path: &Path) -> Result<Params, ParamsError> {
        let text = std::fs::read_to_string(path).map_err(|source| ParamsError::Read { path: path.display().to_string(), source })?;
        Self::from_json(&text, &path.display().to_string())
    }

    pub fn to_json_pretty(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| unreachable!("params serialise: {e}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip_and_validate() {
        let p = Params::default();
        p.validate().unwrap();
        assert_eq!(Params::from_json(&p.to_json_pretty(), "p.json").unwrap(), p);
        assert_eq!(Params::from_json("{}", "p.json").unwrap(), p);
    }

    #[test]
    fn unknown_and_out_of_range_fields_are_named() {
        let e = Params::from_json(r#"{"skin":{"theta":5,"thetaa":1}}"#, "p.json").unwrap_err().to_string();
        assert!(e.contains("p.json") && e.contains("thetaa"), "{e}");
        let e = Params::from_json(r#"{"skin":{"theta":-1}}"#, "p.json").unwrap_err().to_string();
        assert!(e.contains("skin.theta"), "{e}");
        let e = Params::from_json(r#"{"array":{"min_phi":2}}"#, "p.json").unwrap_err().to_string();
        assert!(e.contains("array.min_phi"), "{e}");
    }
}
