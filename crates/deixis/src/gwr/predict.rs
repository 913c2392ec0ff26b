//! Prediction (paper Section 5.3): the BMU's label is the box pointed at;
//! low activation means noise; the labels of the best nodes span the union
//! area A, and two or more objects inside A mean ambiguity.

use serde::{Deserialize, Serialize};

use super::model_file::{GwrModel, ObservationError};
use super::network::LabelBox;
use super::params::{PredictParams, UnionRule};
use crate::geometry::BoxPx;
use crate::vision::objects::DetectedObject;

/// What the network says about one observation, boxes in pixels.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Prediction {
    pub bmu: usize,
    pub activation: f64,
    pub bmu_box: BoxPx,
    /// The nodes whose labels span the union area, nearest first.
    pub union_nodes: Vec<usize>,
    pub union_box: BoxPx,
}

/// The GWR's verdict on a frame, next to the pointing array's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GwrVerdict {
    pub prediction: Prediction,
    /// The normalised observation the network saw.
    pub observation: Vec<f64>,
    /// Activation below the noise threshold: not a pointing gesture.
    pub noise: bool,
    /// Objects inside the union area, in detection order.
    pub candidates: Vec<String>,
    pub ambiguous: bool,
    pub target: Option<String>,
}

impl GwrModel {
    fn label_px(&self, l: &LabelBox) -> BoxPx {
        let (w, h) = (self.frame_size[0] as f64, self.frame_size[1] as f64);
        BoxPx::new(l[0] * w, l[1] * h, l[2] * w, l[3] * h)
    }

    /// Prediction for an observation already in the model's normalised space.
    pub fn predict_normalized(&self, o: &[f64], pp: &PredictParams) -> Result<Prediction, ObservationError> {
        let net = &self.network;
        if o.len() != net.dim() {
            return Err(ObservationError::Dimensions { got: o.len(), expected: net.dim() });
        }
        if o.iter().any(|v| !v.is_finite()) {
            return Err(ObservationError::NotFinite);
        }
        if net.is_empty() {
            return Err(ObservationError::EmptyModel);
        }
        let (k, skip) = match pp.union_rule {
            UnionRule::Paper => (pp.union_size(net.len()), 0),
            UnionRule::AuthorsCode => (15, 1),
        };
        let ranked = net.ranked(o, k.max(1));
        let (bmu, dist) = ranked[0];
        let union_nodes: Vec<usize> = ranked.iter().skip(skip).map(|r| r.0).collect();
        let union_box = union_nodes
            .iter()
            .map(|&i| self.label_px(&net.label(i)))
            .reduce(|a, b| a.union(&b))
            .unwrap_or_else(|| self.label_px(&net.label(bmu)));
        Ok(Prediction { bmu, activation: (-dist).exp(), bmu_box: self.label_px(&net.label(bmu)), union_nodes, union_box })
    }

    /// Prediction for raw features (α in degrees, pixels), normalised first.
    pub fn predict_raw(&self, v: &[f64], pp: &PredictParams) -> Result<Prediction, ObservationError> {
        self.predict_normalized(&self.normalization.apply(v)?, pp)
    }

    /// Prediction and ambiguity resolution against the detected objects.
    pub fn verdict(&self, raw: &[f64], objects: &[DetectedObject], pp: &PredictParams) -> Result<GwrVerdict, ObservationError> {
        let observation = self.normalization.apply(raw)?;
        let prediction = self.predict_normalized(&observation, pp)?;
        Ok(resolve(prediction, observation, objects, pp))
    }
}

/// The paper's ambiguity rule: objects inside A are candidates; one is the
/// target; of several, the one whose box overlaps the BMU box with IoU
/// above the threshold; noise returns no target.
pub fn resolve(prediction: Prediction, observation: Vec<f64>, objects: &[DetectedObject], pp: &PredictParams) -> GwrVerdict {
    let noise = prediction.activation < pp.noise_threshold;
    let a = &prediction.union_box;
    let candidates: Vec<&DetectedObject> =
        objects.iter().filter(|o| o.bbox.area() > 0.0 && o.bbox.intersection_area(a) / o.bbox.area() >= pp.inside_share).collect();
    let ambiguous = candidates.len() >= 2;
    let target = match candidates.as_slice() {
        _ if noise => None,
        [] => None,
        [only] => Some(only.color.clone()),
        many => many
            .iter()
            .map(|o| (o, o.bbox.iou(&prediction.bmu_box)))
            .filter(|(_, iou)| *iou > pp.target_iou)
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(o, _)| o.color.clone()),
    };
    GwrVerdict { candidates: candidates.iter().map(|o| o.color.clone()).collect(), prediction, observation, noise, ambiguous, target }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obj(color: &str, b: [f64; 4]) -> DetectedObject {
        DetectedObject { color: color.into(), bbox: b.into(), area_px: 0 }
    }

    fn prediction(activation: f64) -> Prediction {
        Prediction {
            bmu: 0,
            activation,
            bmu_box: [100.0, 100.0, 200.0, 200.0].into(),
            union_nodes: vec![0],
            union_box: [80.0, 80.0, 400.0, 260.0].into(),
        }
    }

    #[test]
    fn ambiguity_is_resolved_by_the_bmu_box() {
        let objects = [
            obj("red", [105.0, 105.0, 195.0, 195.0]),
            obj("green", [250.0, 100.0, 350.0, 200.0]),
            obj("yellow", [500.0, 500.0, 600.0, 600.0]),
        ];
        let v = resolve(prediction(0.9), vec![], &objects, &PredictParams::default());
        assert_eq!(v.candidates, ["red", "green"]);
        assert!(v.ambiguous && !v.noise);
        assert_eq!(v.target.as_deref(), Some("red"));
        let lone = resolve(prediction(0.9), vec![], &objects[1..], &PredictParams::default());
        assert_eq!((lone.ambiguous, lone.target.as_deref()), (false, Some("green")));
        let noise = resolve(prediction(0.3), vec![], &objects, &PredictParams::default());
        assert!(noise.noise && noise.target.is_none());
    }
}
