//! Training features on disk, in raw units (α in degrees, pixels).
//!
//! JSON: either an array of rows or `{"frame_size": [w, h], "samples":
//! [rows]}`; a row is `{"features": [α, c_x, c_y, ρ_x, ρ_y], "box": [x1, y1,
//! x2, y2]}`. CSV: a header `alpha_deg,centroid_x,centroid_y,fingertip_x,
//! fingertip_y,box_x1,box_y1,box_x2,box_y2`, then one row per sample.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::model_file::FeatureNormalization;
use super::train::TrainData;

/// The number of hand features, V = (α, c_x, c_y, ρ_x, ρ_y).
pub const FEATURES: usize = 5;
pub const CSV_HEADER: [&str; 9] =
    ["alpha_deg", "centroid_x", "centroid_y", "fingertip_x", "fingertip_y", "box_x1", "box_y1", "box_x2", "box_y2"];

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeatureRow {
    pub features: Vec<f64>,
    #[serde(rename = "box")]
    pub bbox: [f64; 4],
}

#[derive(Deserialize)]
#[serde(untagged)]
enum JsonFile {
    Rows(Vec<FeatureRow>),
    Wrapped { frame_size: Option<[u32; 2]>, samples: Vec<FeatureRow> },
}

/// A features file that cannot be used: which file, and why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{path}: {problem}")]
pub struct FeaturesError {
    pub path: String,
    pub problem: FeaturesProblem,
}

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FeaturesProblem {
    #[error("cannot read: {0}")]
    Read(String),
    #[error("not a features file ({0}); expected rows {{\"features\": [5 numbers], \"box\": [x1, y1, x2, y2]}}")]
    NotFeatures(String),
    #[error("{0}")]
    Csv(String),
    #[error("the header must be {}", CSV_HEADER.join(","))]
    Header,
    #[error("line {line}: {reason}")]
    Line { line: usize, reason: String },
    #[error("line {line}: {value:?} is not a number")]
    NotANumber { line: usize, value: String },
    #[error("line {line}: {got} values, expected {}", CSV_HEADER.len())]
    Values { line: usize, got: usize },
    #[error("sample {sample} has {got} features, expected {FEATURES}")]
    Dimensions { sample: usize, got: usize },
    #[error("sample {0} has a NaN or infinite value")]
    NotFinite(usize),
    #[error("training needs at least two samples, found {0}")]
    TooFewSamples(usize),
}

/// Samples with their frame size (when the file names one).
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureSet {
    pub rows: Vec<FeatureRow>,
    pub frame_size: Option<[u32; 2]>,
}

impl FeatureSet {
    /// Checks dimensions, finiteness and count; names the first bad row.
    pub fn validate(&self, what: &str) -> Result<(), FeaturesError> {
        let fail = |problem| Err(FeaturesError { path: what.into(), problem });
        for (i, r) in self.rows.iter().enumerate() {
            if r.features.len() != FEATURES {
                return fail(FeaturesProblem::Dimensions { sample: i, got: r.features.len() });
            }
            if r.features.iter().chain(&r.bbox).any(|v| !v.is_finite()) {
                return fail(FeaturesProblem::NotFinite(i));
            }
        }
        if self.rows.len() < 2 {
            return fail(FeaturesProblem::TooFewSamples(self.rows.len()));
        }
        Ok(())
    }

    /// Normalised training data: features by `norm`, boxes by the frame size.
    pub fn to_train_data(
        &self,
        norm: &FeatureNormalization,
        frame_size: [u32; 2],
    ) -> Result<TrainData, super::model_file::ObservationError> {
        let (w, h) = (frame_size[0] as f64, frame_size[1] as f64);
        let mut data = TrainData { dim: FEATURES, ..Default::default() };
        for r in &self.rows {
            data.xs.extend(norm.apply(&r.features)?);
            data.labels.push([r.bbox[0] / w, r.bbox[1] / h, r.bbox[2] / w, r.bbox[3] / h]);
        }
        Ok(data)
    }

    pub fn normalization(&self) -> FeatureNormalization {
        FeatureNormalization::fit(&self.rows.iter().map(|r| r.features.clone()).collect::<Vec<_>>())
    }
}

/// Reads JSON or CSV (by the file's ending; `.csv` is CSV).
pub fn read_features(path: &Path) -> Result<FeatureSet, FeaturesError> {
    let p = path.display().to_string();
    let text =
        std::fs::read_to_string(path).map_err(|e| FeaturesError { path: p.clone(), problem: FeaturesProblem::Read(e.to_string()) })?;
    let set = if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv")) { parse_csv(&text, &p)? } else { parse_json(&text, &p)? };
    set.validate(&p)?;
    Ok(set)
}

pub fn parse_json(text: &str, what: &str) -> Result<FeatureSet, FeaturesError> {
    match serde_json::from_str::<JsonFile>(text) {
        Ok(JsonFile::Rows(rows)) => Ok(FeatureSet { rows, frame_size: None }),
        Ok(JsonFile::Wrapped { frame_size, samples }) => Ok(FeatureSet { rows: samples, frame_size }),
        Err(e) => Err(FeaturesError { path: what.into(), problem: FeaturesProblem::NotFeatures(e.to_string()) }),
    }
}

pub fn parse_csv(text: &str, what: &str) -> Result<FeatureSet, FeaturesError> {
    let err = |problem| FeaturesError { path: what.into(), problem };
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).from_reader(text.as_bytes());
    let header = reader.headers().map_err(|e| err(FeaturesProblem::Csv(e.to_string())))?.clone();
    if header.iter().collect::<Vec<_>>() != CSV_HEADER {
        return Err(err(FeaturesProblem::Header));
    }
    let mut rows = Vec::new();
    for (i, rec) in reader.records().enumerate() {
        let line = i + 2;
        let rec = rec.map_err(|e| err(FeaturesProblem::Line { line, reason: e.to_string() }))?;
        let vals: Vec<f64> = rec
            .iter()
            .map(|v| v.parse::<f64>().map_err(|_| err(FeaturesProblem::NotANumber { line, value: v.into() })))
            .collect::<Result<_, _>>()?;
        if vals.len() != CSV_HEADER.len() {
            return Err(err(FeaturesProblem::Values { line, got: vals.len() }));
        }
        rows.push(FeatureRow { features: vals[..FEATURES].to_vec(), bbox: [vals[5], vals[6], vals[7], vals[8]] });
    }
    Ok(FeatureSet { rows, frame_size: None })
}

/// Writes rows as JSON (`{"frame_size", "samples"}`).
pub fn features_json(rows: &[FeatureRow], frame_size: [u32; 2]) -> String {
    serde_json::json!({ "frame_size": frame_size, "samples": rows }).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_and_json_agree_and_errors_name_the_row() {
        let csv = format!("{}\n80,140,320,100,510,80,570,170,680\n90,300,280,340,460,300,560,390,660\n", CSV_HEADER.join(","));
        let a = parse_csv(&csv, "f.csv").unwrap();
        let json = features_json(&a.rows, [700, 950]);
        let b = parse_json(&json, "f.json").unwrap();
        assert_eq!(a.rows, b.rows);
        assert_eq!(b.frame_size, Some([700, 950]));
        a.validate("f.csv").unwrap();
        let bad = csv.replace("90,300", "NaN,300");
        let e = parse_csv(&bad, "f.csv").unwrap().validate("f.csv").unwrap_err();
        assert_eq!((e.path.as_str(), &e.problem), ("f.csv", &FeaturesProblem::NotFinite(1)));
        assert_eq!(e.to_string(), "f.csv: sample 1 has a NaN or infinite value");
        let short = r#"[{"features":[1,2,3],"box":[0,0,1,1]},{"features":[1,2,3,4,5],"box":[0,0,1,1]}]"#;
        let e = parse_json(short, "f.json").unwrap().validate("f.json").unwrap_err();
        assert!(e.to_string().contains("sample 0 has 3 features"), "{e}");
        assert_eq!(parse_csv("a,b\n1,2\n", "f.csv").unwrap_err().problem, FeaturesProblem::Header);
        let e = parse_csv(&format!("{}\n1,2,x,4,5,6,7,8,9\n", CSV_HEADER.join(",")), "f.csv").unwrap_err();
        assert_eq!(e.to_string(), "f.csv: line 2: \"x\" is not a number");
        assert!(parse_json("{", "f.json").unwrap_err().to_string().starts_with("f.json: not a features file"));
    }
}
