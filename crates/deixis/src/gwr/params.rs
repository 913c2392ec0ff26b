//! GWR parameters: the paper's Table (fixed), a_T and epochs per run, and
//! the prediction constants of Section 5.3.

use serde::{Deserialize, Serialize};

/// Training parameters (Marsland et al. 2002; the paper's values as defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GwrParams {
    /// Activity threshold a_T: insert a node when the BMU's activity is below.
    pub insertion_threshold: f64,
    /// Habituation threshold h_T: only well-trained BMUs (h below) spawn nodes.
    pub habituation_threshold: f64,
    /// ε_b, ε_n: learning rates of the BMU and its neighbours.
    pub eps_b: f64,
    pub eps_n: f64,
    /// τ_b, τ_n, α_b, α_n, h_0, S of the habituation.
    pub tau_b: f64,
    pub tau_n: f64,
    pub alpha_b: f64,
    pub alpha_n: f64,
    pub h0: f64,
    pub s: f64,
    /// Edges older than this are removed.
    pub max_age: u32,
    /// At most this many neighbours per node (the oldest edge goes first).
    pub max_neighbours: usize,
    pub epochs: usize,
    /// Seeds the choice of the two starting samples.
    pub seed: u64,
    /// Whose training loop runs: the paper's, or the authors' code's.
    pub rule: TrainingRule,
}

/// Which training loop runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum TrainingRule {
    /// Marsland et al. as the paper states it (`gwr::train`).
    #[default]
    Paper,
    /// The authors' code as it runs, its matrix-resizing bug included
    /// (`gwr::authors_code`), for reproducing Table 4.
    AuthorsCode,
}

impl TrainingRule {
    pub const ALL: [TrainingRule; 2] = [TrainingRule::Paper, TrainingRule::AuthorsCode];

    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            TrainingRule::Paper => "paper",
            TrainingRule::AuthorsCode => "authors-code",
        }
    }
}

impl std::str::FromStr for TrainingRule {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let names = || TrainingRule::ALL.map(TrainingRule::name).join(", ");
        TrainingRule::ALL.into_iter().find(|r| r.name() == s).ok_or_else(|| format!("unknown training rule {s:?}: use one of {}", names()))
    }
}

impl Default for GwrParams {
    fn default() -> Self {
        Self {
            insertion_threshold: 0.9,
            habituation_threshold: 0.1,
            eps_b: 0.1,
            eps_n: 0.01,
            tau_b: 0.3,
            tau_n: 0.1,
            alpha_b: 1.05,
            alpha_n: 1.05,
            h0: 1.0,
            s: 1.0,
            max_age: 200,
            max_neighbours: 6,
            epochs: 30,
            seed: 0,
            rule: TrainingRule::Paper,
        }
    }
}

impl GwrParams {
    /// Checks every value against the parameter schema; the message names
    /// the field and its range.
    pub fn validate(&self) -> Result<(), crate::params::InvalidParameter> {
        crate::params::schema::GWR_TRAINING.iter().try_for_each(|t| t.check(self))
    }
}

/// Which nodes make up the union area A.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum UnionRule {
    /// The F_A(#nodes) best nodes, the BMU included (the paper).
    #[default]
    Paper,
    /// The nodes ranked 2..15 by distance (the authors' code).
    AuthorsCode,
}

/// Prediction constants (paper Section 5.3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PredictParams {
    /// Activations below n_T mean "no pointing" (noise).
    pub noise_threshold: f64,
    /// F_A(n) = ⌈n · fa_slope + fa_offset⌉ best nodes span the union area.
    pub fa_slope: f64,
    pub fa_offset: f64,
    pub union_rule: UnionRule,
    /// An object is inside A when at least this share of its box is.
    pub inside_share: f64,
    /// With ambiguity, the target needs an IoU with the BMU box above this.
    pub target_iou: f64,
}

impl Default for PredictParams {
    fn default() -> Self {
        Self { noise_threshold: 0.5, fa_slope: 0.01, fa_offset: 5.0, union_rule: UnionRule::Paper, inside_share: 0.5, target_iou: 0.5 }
    }
}

impl PredictParams {
    /// F_A(n): how many best nodes span the union area.
    pub fn union_size(&self, nodes: usize) -> usize {
        ((nodes as f64 * self.fa_slope + self.fa_offset).ceil().max(1.0) as usize).min(nodes)
    }

    /// Checks every value against the parameter schema (`gwr.*`).
    pub fn validate(&self) -> Result<(), crate::params::InvalidParameter> {
        crate::params::Params { gwr: self.clone(), ..Default::default() }.validate_section("gwr.")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn union_size_follows_the_paper() {
        let p = PredictParams::default();
        assert_eq!(p.union_size(104), 7); // ⌈1.04 + 5⌉
        assert_eq!(p.union_size(500), 10);
        assert_eq!(p.union_size(3), 3);
        GwrParams::default().validate().unwrap();
        assert!(GwrParams { eps_b: 2.0, ..Default::default() }.validate().unwrap_err().field == "eps_b");
    }
}
