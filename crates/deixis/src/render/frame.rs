//! One frame of a render: the analysis' primitives, the ground truth and
//! the GWR topology, with the mask layers, rasterised at a scale; two
//! parameter sets side by side for before/after figures.

use std::sync::Arc;

use image::RgbImage;

use crate::annotation::AnnotationDoc;
use crate::gwr::model_file::GwrModel;
use crate::overlay::masks::mask_layers;
use crate::overlay::raster::{caption, rasterise, Scene};
use crate::overlay::topology::{topology_overlay, NodeColour, Topology};
use crate::overlay::{ground_truth, overlay_for, Layer, LayerSettings, Overlay};
use crate::pipeline::{Analyzer, FrameAnalysis};

/// Draws analysed frames as the viewer shows them.
pub struct FrameRenderer {
    pub layers: LayerSettings,
    pub scale: f32,
    pub annotation: Option<AnnotationDoc>,
    pub gwr: Option<Arc<GwrModel>>,
}

impl FrameRenderer {
    /// Frame `n` (`img`, analysed as `fa` by `analyzer`) with its layers.
    pub fn render(&self, n: usize, img: &RgbImage, fa: &FrameAnalysis, analyzer: &Analyzer) -> RgbImage {
        let names: Vec<String> = analyzer.params().objects.colors.iter().map(|c| c.name.clone()).collect();
        let masks = mask_layers(fa, &names);
        let analysis = overlay_for(fa);
        let gt = self.annotation.as_ref().map(|a| ground_truth(a, n)).unwrap_or_default();
        let topo = self.topology(fa);
        let scene = Scene { frame: img, masks: &masks, overlays: &[&analysis, &gt, &topo], layers: &self.layers };
        rasterise(&scene, self.scale)
    }

    fn topology(&self, fa: &FrameAnalysis) -> Overlay {
        match &self.gwr {
            Some(m) if self.layers.effective_opacity(Layer::GwrTopology) > 0.0 => {
                let t = Topology { network: &m.network, normalization: &m.normalization, frame_size: m.frame_size };
                topology_overlay(&t, fa.gwr.as_ref(), NodeColour::Habituation, None)
            }
            _ => Overlay::default(),
        }
    }
}

/// `left` and `right` next to each other, each with its name on top.
pub fn side_by_side(left: &RgbImage, left_name: &str, right: &RgbImage, right_name: &str) -> RgbImage {
    let gap = 8;
    let (w, h) = (left.width() + gap + right.width(), left.height().max(right.height()));
    let mut out = RgbImage::from_pixel(w, h, image::Rgb([24, 24, 24]));
    image::imageops::replace(&mut out, left, 0, 0);
    image::imageops::replace(&mut out, right, (left.width() + gap) as i64, 0);
    caption(&mut out, left_name, [8.0, 8.0]);
    caption(&mut out, right_name, [(left.width() + gap) as f32 + 8.0, 8.0]);
    out
}
