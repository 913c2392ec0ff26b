//! Every numeric tunable of [`Params`], declared once: its JSON path, the
//! panel group and label, the valid range (inclusive), slider step and
//! scale, unit and doc. Validation ([`Params::validate`]), the viewer's
//! sliders and tooltips, `deixis params --schema` and the README's parameter
//! table all read this list; the defaults come from `Params::default()`.
//! Choices (enums), colour ranges and model paths are not numbers and are
//! validated where they are declared.

use super::Params;

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    Float,
    Int,
}

/// One tunable of the parameter set `P` (the pipeline's [`Params`], or the
/// GWR's training parameters).
pub struct Tunable<P: 'static = Params> {
    /// The JSON path, e.g. `skin.theta`.
    pub path: &'static str,
    /// The parameter panel's group.
    pub group: &'static str,
    /// The slider's label.
    pub label: &'static str,
    pub kind: Kind,
    /// The valid range, inclusive; the slider spans it.
    pub min: f64,
    pub max: f64,
    /// A logarithmic slider (ranges over several decades).
    pub log: bool,
    pub unit: &'static str,
    pub doc: &'static str,
    pub get: fn(&P) -> f64,
    pub set: fn(&mut P, f64),
}

impl<P: Default> Tunable<P> {
    pub fn default_value(&self) -> f64 {
        (self.get)(&P::default())
    }

    /// The value of `p` when it is finite, in range (and whole for an `Int`).
    pub fn check(&self, p: &P) -> Result<(), crate::params::InvalidParameter> {
        let v = (self.get)(p);
        let whole = self.kind == Kind::Float || v.fract() == 0.0;
        if v.is_finite() && whole && (self.min..=self.max).contains(&v) {
            Ok(())
        } else {
            Err(crate::params::InvalidParameter { field: self.path.into(), value: v.to_string(), allowed: self.range_text() })
        }
    }

    /// `lo–hi` with the unit, as messages and the README write it.
    pub fn range_text(&self) -> String {
        let unit = if self.unit.is_empty() { String::new() } else { format!(" {}", self.unit) };
        format!("{}–{}{unit}", number(self.min), number(self.max))
    }
}

/// A number as people write it: no trailing `.0`, large ones plain.
pub fn number(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else {
        format!("{v}")
    }
}

macro_rules! tunable {
    ($group:literal, $label:literal, $($field:ident).+ : $kind:ident, $min:expr, $max:expr, $log:expr, $unit:literal, $doc:literal) => {
        tunable!(Params; $group, $label, $($field).+ : $kind, $min, $max, $log, $unit, $doc)
    };
    ($root:ty; $group:literal, $label:literal, $($field:ident).+ : $kind:ident, $min:expr, $max:expr, $log:expr, $unit:literal, $doc:literal) => {
        Tunable::<$root> {
            path: stringify!($($field).+),
            group: $group,
            label: $label,
            kind: Kind::$kind,
            min: $min as f64,
            max: $max as f64,
            log: $log,
            unit: $unit,
            doc: $doc,
            get: |p: &$root| p.$($field).+ as f64,
            // Values come from sliders within [min, max] or from checked
            // JSON, so the conversion back never saturates.
            set: |p: &mut $root, v: f64| p.$($field).+ = v as _,
        }
    };
}

/// Every numeric tunable, in the panel's order.
pub static TUNABLES: &[Tunable] = &[
    tunable!("Skin", "Θ", skin.theta: Float, 0.01, 1e6, true, "", "skin where P(CbCr|skin) / P(CbCr|¬skin) ≥ Θ (paper: 5)"),
    tunable!("Skin", "refit every frames", skin.refit_every_frames: Int, 1, 10_000, true, "frames", "in a recording, while hands are tracked, the gains and the refitted model of a frame serve this many frames"),
    tunable!("Skin refit", "core Θ factor", skin.refit.core_theta_factor: Float, 1, 1e4, true, "", "the refit's skin core is where the ratio is at least this many times Θ"),
    tunable!("Skin refit", "core erosion px", skin.refit.core_erode_px: Int, 0, 50, false, "px", "the core is eroded this far before sampling"),
    tunable!("Skin refit", "background gap px", skin.refit.background_gap_px: Int, 1, 200, false, "px", "background samples lie at least this far from any skin"),
    tunable!("Skin refit", "seed Θ factor", skin.refit.seed_theta_factor: Float, 1e-4, 1, true, "", "regions seeded at this share of Θ grow the hand"),
    tunable!("Skin refit", "min region px", skin.refit.min_region_px: Int, 0, 10_000_000, true, "px", "smaller skin regions do not take part in the refit"),
    tunable!("Skin refit", "min core px", skin.refit.min_core_px: Int, 0, 10_000_000, true, "px", "with fewer core pixels the refit is skipped"),
    tunable!("Skin refit", "smoothing bins", skin.refit.smoothing_bins: Float, 0, 16, false, "bins", "σ of the refitted histograms' Gaussian smoothing"),
    tunable!("Skin refit", "prior weight", skin.refit.prior_weight: Float, 0, 8, false, "", "weight of the base model against the frame's samples"),
    tunable!("Hand", "opening kernel px", hand.open_kernel_px: Int, 0, 15, false, "px", "side of the square kernel of the opening (0: none)"),
    tunable!("Hand", "min contour points", hand.min_contour_points: Int, 0, 100_000, true, "points", "the largest region is a hand only when its contour has more points"),
    tunable!("Hand", "contour spacing px", hand.contour_spacing_px: Float, 0.5, 100, true, "px", "arc length between the points of a resampled contour"),
    tunable!("Hand", "track padding px", hand.track_padding_px: Int, 0, 1000, false, "px", "padding around the last hand box that bounds the search in recordings"),
    tunable!("Hand", "track blur px", hand.track_blur_px: Int, 0, 51, false, "px", "Gaussian kernel side (odd) of the blur inside the search window"),
    tunable!("Hand", "track threshold", hand.track_threshold: Int, 0, 255, false, "", "threshold applied to the blurred search window"),
    tunable!("Hand", "max hands", hand.max_hands: Int, 1, 2, false, "hands", "up to this many hands are found (the authors track two)"),
    tunable!("Hand", "second hand share", hand.second_hand_min_share: Float, 0, 1, false, "", "a second region is a hand when its area is at least this share of the first's"),
    tunable!("Hand", "max finger width px", hand.max_finger_width_px: Float, 1, 1000, true, "px", "a pointing finger is at most this wide; wider is an open hand with its fingers together"),
    tunable!("Objects", "min contour points", objects.min_contour_points: Int, 0, 100_000, true, "points", "colour regions with fewer contour points are noise"),
    tunable!("Objects", "max aspect", objects.shape.max_aspect: Float, 1, 100, true, "", "a cube's box is at most this elongated"),
    tunable!("Objects", "min fill", objects.shape.min_fill: Float, 0, 1, false, "", "a cube fills at least this share of its box"),
    tunable!("Objects", "max skin share", objects.shape.max_skin_share: Float, 0, 1, false, "", "a cube-shaped skin region with more skin than this is a hand, not a cube"),
    tunable!("Objects", "max hand overlap", objects.max_hand_overlap: Float, 0, 1, false, "", "a colour region with at least this share on a hand region is part of the hand"),
    tunable!("Pointing intention", "contour step", intention.contour_step: Int, 1, 500, true, "points", "contour steps from P0 to P1 and P2"),
    tunable!("Pointing intention", "fingertip angle δ", intention.max_angle_deg: Float, 0.1, 180, false, "°", "a hull point is a fingertip candidate when δ is below this"),
    tunable!("Pointing intention", "cluster distance", intention.cluster_cut_px: Float, 0, 1e4, true, "px", "single-linkage distance cut for clustering candidates"),
    tunable!("Pointing intention", "defect depth", intention.defect_min_depth_px: Float, 0, 1e4, true, "px", "convexity defects at most this deep are ignored"),
    tunable!("Pointing intention", "defects near tip", intention.max_defects_near_tip: Int, 0, 1000, true, "", "pointing allows at most this many defects near the fingertip"),
    tunable!("Pointing intention", "extremity slack", intention.extremity_slack_px: Float, 0, 1e4, true, "px", "the fingertip is the farthest point from the centroid in its direction, within this slack"),
    tunable!("Pointing array, features", "φ cutoff", array.min_phi: Float, 0, 1, false, "", "box hits with φ below this are dropped (paper: 0.2)"),
    tunable!("Pointing array, features", "α window", features.alpha_window_frames: Int, 1, 1000, true, "frames", "in recordings, α is averaged over this many frames (the authors: 5)"),
    tunable!("GWR", "noise threshold n_T", gwr.noise_threshold: Float, 0, 1, false, "", "activations below n_T mean no pointing (noise)"),
    tunable!("GWR", "F_A slope", gwr.fa_slope: Float, 0, 1, false, "", "F_A(n) = ⌈n · slope + offset⌉ best nodes span the union area"),
    tunable!("GWR", "F_A offset", gwr.fa_offset: Float, 0, 1e6, true, "nodes", "see F_A slope"),
    tunable!("GWR", "inside share", gwr.inside_share: Float, 0, 1, false, "", "an object is inside the union area when this share of its box is"),
    tunable!("GWR", "target IoU", gwr.target_iou: Float, 0, 1, false, "", "the BMU's box names the target when it overlaps the object this much"),
    tunable!("Landmarks", "min palm score", landmarks.min_palm_score: Float, 0, 1, false, "", "palm detections below this score are dropped"),
    tunable!("Landmarks", "min presence", landmarks.min_presence: Float, 0, 1, false, "", "a tracked hand below this presence is lost"),
    tunable!("Landmarks", "max hands", landmarks.max_hands: Int, 1, 4, false, "hands", "the landmark models follow up to this many hands"),
    tunable!("Landmarks", "redetect every", landmarks.redetect_every_frames: Int, 1, 10_000, true, "frames", "the palm detector runs this often while fewer than max hands are tracked"),
    tunable!("Landmarks", "index bend ≤", landmarks.max_index_bend_deg: Float, 0, 360, false, "°", "the index finger is straight when its joints bend at most this much"),
    tunable!("Landmarks", "others curled ≥", landmarks.min_curl_deg: Float, 0, 360, false, "°", "the other fingers are curled when they bend at least this much"),
    tunable!("Landmarks", "tip extension", landmarks.tip_extension: Float, -1, 5, false, "×|7→8|", "the fingertip is landmark 8 plus this many times the last joint's length"),
];

use crate::gwr::params::GwrParams;

/// The GWR's training parameters (Marsland et al. 2002; the paper's values
/// as defaults), as the training panel and model files use them.
pub static GWR_TRAINING: &[Tunable<GwrParams>] = &[
    tunable!(GwrParams; "GWR training", "insertion threshold a_T", insertion_threshold: Float, 0, 1, false, "", "insert a node when the BMU's activity is below a_T"),
    tunable!(GwrParams; "GWR training", "habituation threshold h_T", habituation_threshold: Float, 0, 1, false, "", "only BMUs habituated below h_T spawn nodes"),
    tunable!(GwrParams; "GWR training", "ε_b", eps_b: Float, 0, 1, false, "", "learning rate of the BMU"),
    tunable!(GwrParams; "GWR training", "ε_n", eps_n: Float, 0, 1, false, "", "learning rate of the BMU's neighbours"),
    tunable!(GwrParams; "GWR training", "τ_b", tau_b: Float, 0, 1, false, "", "habituation rate of the BMU"),
    tunable!(GwrParams; "GWR training", "τ_n", tau_n: Float, 0, 1, false, "", "habituation rate of the neighbours"),
    tunable!(GwrParams; "GWR training", "α_b", alpha_b: Float, 0.01, 100, true, "", "habituation curve of the BMU"),
    tunable!(GwrParams; "GWR training", "α_n", alpha_n: Float, 0.01, 100, true, "", "habituation curve of the neighbours"),
    tunable!(GwrParams; "GWR training", "h_0", h0: Float, 0.01, 100, true, "", "a new node's habituation"),
    tunable!(GwrParams; "GWR training", "S", s: Float, 0.01, 100, true, "", "habituation stimulus strength"),
    tunable!(GwrParams; "GWR training", "max edge age", max_age: Int, 1, 10_000, true, "epochs", "edges older than this are removed"),
    tunable!(GwrParams; "GWR training", "max neighbours", max_neighbours: Int, 1, 1000, true, "", "at most this many neighbours per node (the oldest edge goes first)"),
    tunable!(GwrParams; "GWR training", "epochs", epochs: Int, 1, 100_000, true, "", "passes over the training samples"),
];

/// The tunable at `path`.
pub fn tunable(path: &str) -> Option<&'static Tunable> {
    TUNABLES.iter().find(|t| t.path == path)
}

/// The README's parameter table (a test keeps the README equal to it).
pub fn markdown_table() -> String {
    let mut out = String::from("| parameter | default | range | what it does |\n| --- | --- | --- | --- |\n");
    for t in TUNABLES {
        out += &row(t);
    }
    out += "\nThe GWR's training parameters (`deixis gwr train`, the training panel, a model file's `params`):\n\n";
    out += "| parameter | default | range | what it does |\n| --- | --- | --- | --- |\n";
    for t in GWR_TRAINING {
        out += &row(t);
    }
    out
}

fn row<P: Default>(t: &Tunable<P>) -> String {
    format!("| `{}` | {} | {} | {} |\n", t.path, number(t.default_value()), t.range_text(), t.doc.replace('|', "\\|"))
}

/// The list as JSON (`deixis params --schema`).
pub fn to_json() -> serde_json::Value {
    fn rows<P: Default>(set: &str, list: &[Tunable<P>]) -> Vec<serde_json::Value> {
        list.iter()
            .map(|t| {
                serde_json::json!({
                    "set": set, "path": t.path, "group": t.group, "label": t.label, "kind": t.kind, "default": t.default_value(),
                    "min": t.min, "max": t.max, "log": t.log, "unit": t.unit, "doc": t.doc,
                })
            })
            .collect()
    }
    let mut all = rows("pipeline", TUNABLES);
    all.extend(rows("gwr_training", GWR_TRAINING));
    serde_json::Value::Array(all)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_default_is_valid_and_every_bound_is_checked() {
        let mut paths = std::collections::BTreeSet::new();
        for t in TUNABLES {
            assert!(paths.insert(t.path), "{} twice", t.path);
            assert!(t.min < t.max && t.check(&Params::default()).is_ok(), "{}", t.path);
            for bad in [t.min - 1.0, t.max + 1.0] {
                let mut p = Params::default();
                (t.set)(&mut p, bad);
                let read = (t.get)(&p);
                // Unsigned fields cannot hold a value below 0: the set saturates.
                if read == bad {
                    let e = p.validate().unwrap_err();
                    assert_eq!(e.field, t.path, "{e}");
                    assert!(e.to_string().starts_with(t.path), "{e}");
                }
            }
            let mut p = Params::default();
            (t.set)(&mut p, t.max);
            assert_eq!((t.get)(&p), t.max, "{} holds its maximum", t.path);
        }
    }

    #[test]
    fn the_training_parameters_are_checked() {
        for t in GWR_TRAINING {
            assert!(t.check(&GwrParams::default()).is_ok(), "{}", t.path);
            let mut p = GwrParams::default();
            (t.set)(&mut p, t.max * 2.0);
            assert_eq!(p.validate().unwrap_err().field, t.path);
        }
    }

    #[test]
    fn the_contour_spacing_is_checked() {
        let e = Params::from_json(r#"{"hand": {"contour_spacing_px": 0}}"#, "p.json").unwrap_err().to_string();
        assert!(e.contains("hand.contour_spacing_px = 0 is out of range (0.5–100 px)"), "{e}");
    }
}

#[cfg(test)]
mod readme {
    /// The README's table is the one `deixis params` prints.
    #[test]
    fn the_readme_table_is_generated_from_the_schema() {
        let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md")).expect("README.md");
        let begin = "<!-- params:begin (generated by `deixis params`) -->\n";
        let start = readme.find(begin).expect("the README marks the parameter table") + begin.len();
        let end = readme[start..].find("<!-- params:end -->").expect("the table's end marker") + start;
        assert_eq!(
            &readme[start..end],
            super::markdown_table(),
            "README.md's parameter table is stale: paste `deixis params` between the markers"
        );
    }
}
