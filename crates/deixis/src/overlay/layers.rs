//! The overlay layers: a fixed drawing order (the order of [`Layer::ALL`]),
//! each with a visibility toggle, an opacity and a solo hotkey. Labels of
//! every visible layer are drawn after all layers.

use serde::{Deserialize, Serialize};

use crate::params::InvalidParameter;
use crate::values::ValueError;

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Layer {
    Frame,
    SkinRaw,
    SkinClean,
    ObjectMasks,
    ObjectBoxes,
    HandContour,
    Hull,
    Triangles,
    Defects,
    Fingertips,
    PointingArray,
    Gwr,
    GwrTopology,
    GroundTruth,
    SkinLabels,
    Landmarks,
}

impl Layer {
    /// Drawing order, bottom to top.
    pub const ALL: [Layer; 16] = [
        Layer::Frame,
        Layer::SkinRaw,
        Layer::SkinClean,
        Layer::ObjectMasks,
        Layer::ObjectBoxes,
        Layer::HandContour,
        Layer::Hull,
        Layer::Triangles,
        Layer::Defects,
        Layer::Fingertips,
        Layer::PointingArray,
        Layer::Gwr,
        Layer::GwrTopology,
        Layer::GroundTruth,
        Layer::SkinLabels,
        Layer::Landmarks,
    ];

    pub fn title(self) -> &'static str {
        match self {
            Layer::Frame => "Frame",
            Layer::SkinRaw => "Skin mask (raw)",
            Layer::SkinClean => "Skin mask (cleaned)",
            Layer::ObjectMasks => "Object masks",
            Layer::ObjectBoxes => "Object boxes",
            Layer::HandContour => "Hand contour",
            Layer::Hull => "Convex hull",
            Layer::Triangles => "Hull triangles (δ)",
            Layer::Defects => "Convexity defects",
            Layer::Fingertips => "Fingertip clusters",
            Layer::PointingArray => "Pointing array (φ)",
            Layer::Gwr => "GWR (BMU, union A)",
            Layer::GwrTopology => "GWR topology",
            Layer::GroundTruth => "Ground truth",
            Layer::SkinLabels => "Painted skin labels",
            Layer::Landmarks => "Hand landmarks",
        }
    }

    /// The name in settings files and layer lists (`skin_raw`, `hull`, …).
    pub fn name(self) -> &'static str {
        match self {
            Layer::Frame => "frame",
            Layer::SkinRaw => "skin_raw",
            Layer::SkinClean => "skin_clean",
            Layer::ObjectMasks => "object_masks",
            Layer::ObjectBoxes => "object_boxes",
            Layer::HandContour => "hand_contour",
            Layer::Hull => "hull",
            Layer::Triangles => "triangles",
            Layer::Defects => "defects",
            Layer::Fingertips => "fingertips",
            Layer::PointingArray => "pointing_array",
            Layer::Gwr => "gwr",
            Layer::GwrTopology => "gwr_topology",
            Layer::GroundTruth => "ground_truth",
            Layer::SkinLabels => "skin_labels",
            Layer::Landmarks => "landmarks",
        }
    }

    /// The layer of a [`Layer::name`]; `array` is the pointing array.
    pub fn from_name(name: &str) -> Option<Layer> {
        if name == "array" {
            return Some(Layer::PointingArray);
        }
        Layer::ALL.into_iter().find(|l| l.name() == name)
    }

    /// The key that solos this layer (the frame has none).
    pub fn solo_key(self) -> Option<&'static str> {
        const KEYS: [&str; 15] = ["1", "2", "3", "4", "5", "6", "7", "8", "9", "0", "G", "N", "T", "L", "M"];
        Layer::ALL.iter().position(|&l| l == self).and_then(|i| i.checked_sub(1)).map(|i| KEYS[i])
    }

    /// Mask layers are drawn as textures, the others as shapes.
    pub fn is_mask(self) -> bool {
        matches!(self, Layer::SkinRaw | Layer::SkinClean | Layer::ObjectMasks | Layer::SkinLabels)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LayerStyle {
    pub visible: bool,
    /// 0 (invisible) to 1 (opaque).
    pub opacity: f32,
}

/// Visibility and opacity per layer, in drawing order, plus the soloed one.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LayerSettings {
    pub styles: Vec<(Layer, LayerStyle)>,
    /// When set, only the frame and this layer are drawn.
    pub solo: Option<Layer>,
    pub labels: bool,
}

impl Default for LayerSettings {
    fn default() -> Self {
        let styles = Layer::ALL
            .iter()
            .map(|&l| {
                // Masks cover the frame: off by default, half transparent when on.
                // Painted labels show only where there are any: on by default.
                let (visible, opacity) = match l {
                    Layer::SkinLabels => (true, 0.6),
                    _ if l.is_mask() => (false, 0.5),
                    _ => (true, 1.0),
                };
                (l, LayerStyle { visible, opacity })
            })
            .collect();
        Self { styles, solo: None, labels: true }
    }
}

impl LayerSettings {
    /// Every opacity is finite and in 0–1; names the first layer that is not.
    pub fn validate(&self) -> Result<(), InvalidParameter> {
        for (layer, style) in &self.styles {
            if !style.opacity.is_finite() || !(0.0..=1.0).contains(&style.opacity) {
                let field = format!("layers.{}.opacity", layer.name());
                return Err(InvalidParameter { field, value: style.opacity.to_string(), allowed: "0–1".into() });
            }
        }
        Ok(())
    }

    /// The layers of a list such as `skin_raw:0.5,hull,array,gwr,labels`:
    /// only those named are drawn (the frame always), each at its opacity
    /// (default 1); `labels` turns the labels on. Names are
    /// [`Layer::name`]s, with `array` for `pointing_array`.
    pub fn from_spec(spec: &str) -> Result<LayerSettings, ValueError> {
        let mut s = LayerSettings::default();
        for (_, st) in &mut s.styles {
            st.visible = false;
        }
        s.style_mut(Layer::Frame).visible = true;
        s.labels = false;
        for part in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let fail = |problem: String| ValueError::new("layer", part, problem);
            let (name, opacity) = match part.split_once(':') {
                Some((n, o)) => {
                    let o: f32 = o.trim().parse().map_err(|_| fail(format!("opacity {o:?} is not a number")))?;
                    if !(0.0..=1.0).contains(&o) {
                        return Err(fail(format!("opacity {o} is outside 0–1")));
                    }
                    (n.trim(), o)
                }
                None => (part, 1.0),
            };
            if name == "labels" {
                s.labels = true;
                continue;
            }
            let layer = Layer::from_name(name).ok_or_else(|| {
                let known: Vec<&str> = Layer::ALL.iter().map(|l| l.name()).collect();
                fail(format!("unknown layer (known: {}, array, labels)", known.join(", ")))
            })?;
            *s.style_mut(layer) = LayerStyle { visible: true, opacity };
        }
        Ok(s)
    }

    /// Every layer visible at full opacity (masks at half).
    pub fn all_on() -> Self {
        let mut s = Self::default();
        for (_, st) in &mut s.styles {
            st.visible = true;
        }
        s
    }

    /// Only `layer` (and the frame) visible.
    pub fn only(layer: Layer) -> Self {
        let mut s = Self::default();
        for (l, st) in &mut s.styles {
            st.visible = *l == layer || *l == Layer::Frame;
        }
        s
    }

    pub fn style(&self, layer: Layer) -> LayerStyle {
        self.styles.iter().find(|(l, _)| *l == layer).map_or(LayerStyle { visible: true, opacity: 1.0 }, |(_, s)| *s)
    }

    pub fn style_mut(&mut self, layer: Layer) -> &mut LayerStyle {
        if let Some(i) = self.styles.iter().position(|(l, _)| *l == layer) {
            return &mut self.styles[i].1;
        }
        // A layer missing from an older settings file is added back.
        self.styles.push((layer, LayerStyle { visible: true, opacity: 1.0 }));
        self.styles.sort_by_key(|(l, _)| *l);
        let i = self.styles.iter().position(|(l, _)| *l == layer).unwrap_or(0);
        &mut self.styles[i].1
    }

    /// The opacity `layer` is drawn with now; 0 when hidden.
    pub fn effective_opacity(&self, layer: Layer) -> f32 {
        if let Some(solo) = self.solo {
            if layer != solo && layer != Layer::Frame {
                return 0.0;
            }
            return self.style(layer).opacity.max(if layer == solo { 0.05 } else { 0.0 });
        }
        let s = self.style(layer);
        if s.visible {
            s.opacity
        } else {
            0.0
        }
    }

    /// Solos `layer`, or ends the solo when it is already soloed.
    pub fn toggle_solo(&mut self, layer: Layer) {
        self.solo = if self.solo == Some(layer) { None } else { Some(layer) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solo_shows_only_the_frame_and_the_soloed_layer() {
        let mut s = LayerSettings::default();
        s.toggle_solo(Layer::Hull);
        for l in Layer::ALL {
            let on = s.effective_opacity(l) > 0.0;
            assert_eq!(on, l == Layer::Hull || l == Layer::Frame, "{l:?}");
        }
        s.toggle_solo(Layer::Hull);
        assert_eq!(s.solo, None);
        assert_eq!(s.effective_opacity(Layer::SkinRaw), 0.0, "masks start hidden");
        assert!(s.effective_opacity(Layer::Hull) > 0.0);
    }

    #[test]
    fn every_layer_but_the_frame_has_a_distinct_key() {
        let keys: Vec<_> = Layer::ALL.iter().filter_map(|l| l.solo_key()).collect();
        assert_eq!(keys.len(), Layer::ALL.len() - 1);
        let set: std::collections::BTreeSet<_> = keys.iter().collect();
        assert_eq!(set.len(), keys.len());
        assert_eq!(Layer::Frame.solo_key(), None);
    }

    #[test]
    fn names_are_the_serde_names() {
        for l in Layer::ALL {
            assert_eq!(serde_json::to_string(&l).unwrap(), format!("\"{}\"", l.name()));
            assert_eq!(Layer::from_name(l.name()), Some(l));
        }
    }

    #[test]
    fn a_layer_list_names_the_layers_drawn_and_their_opacity() {
        let s = LayerSettings::from_spec("skin_raw:0.5,hull,array,gwr,labels").unwrap();
        assert_eq!(s.effective_opacity(Layer::SkinRaw), 0.5);
        assert_eq!(s.effective_opacity(Layer::Hull), 1.0);
        assert_eq!(s.effective_opacity(Layer::PointingArray), 1.0);
        assert_eq!(s.effective_opacity(Layer::Frame), 1.0);
        assert_eq!(s.effective_opacity(Layer::Triangles), 0.0);
        assert!(s.labels);
        let e = LayerSettings::from_spec("hull,hul").unwrap_err();
        assert!(e.to_string().contains("\"hul\": unknown layer (known: frame, skin_raw"), "{e}");
        assert!(LayerSettings::from_spec("hull:2").unwrap_err().to_string().contains("outside 0–1"));
        assert!(LayerSettings::from_spec("hull:x").is_err());
        let mut bad = LayerSettings::default();
        bad.style_mut(Layer::Gwr).opacity = f32::NAN;
        assert_eq!(bad.validate().unwrap_err().field, "layers.gwr.opacity");
    }

    #[test]
    fn settings_missing_a_layer_get_it_back() {
        let mut s = LayerSettings { styles: vec![], solo: None, labels: true };
        s.style_mut(Layer::Gwr).opacity = 0.3;
        assert_eq!(s.style(Layer::Gwr).opacity, 0.3);
    }
}
