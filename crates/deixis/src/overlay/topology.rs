//! The GWR topology over the frame: every node at its fingertip (features
//! ρ_x, ρ_y de-normalised), its edges, colour by habituation or by
//! activation for the current frame, the BMU and the union nodes marked,
//! and the hovered node's label box.

use super::layers::Layer;
use super::primitives::{ImagePos, Overlay, Primitive, Rgba};
use crate::gwr::model_file::FeatureNormalization;
use crate::gwr::network::Network;
use crate::gwr::predict::GwrVerdict;

/// Features 3 and 4 of V = (α, c_x, c_y, ρ_x, ρ_y) are the fingertip.
const RHO: [usize; 2] = [3, 4];

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum NodeColour {
    #[default]
    Habituation,
    Activation,
}

/// A network to draw and how to read it.
pub struct Topology<'a> {
    pub network: &'a Network,
    pub normalization: &'a FeatureNormalization,
    pub frame_size: [u32; 2],
}

impl Topology<'_> {
    /// Node `i`'s fingertip in image pixels.
    pub fn node_in_image(&self, i: usize) -> Option<ImagePos> {
        let w = self.network.weight(i);
        let (lo, hi) = (&self.normalization.min, &self.normalization.max);
        let at = |d: usize| Some(lo.get(d)? + w.get(d)? * (hi.get(d)? - lo.get(d)?));
        Some(ImagePos::new(at(RHO[0])? as f32, at(RHO[1])? as f32))
    }

    /// The node nearest `p_in_image` within `radius_px`.
    pub fn node_at(&self, p_in_image: ImagePos, radius_px: f32) -> Option<usize> {
        (0..self.network.len())
            .filter_map(|i| self.node_in_image(i).map(|q| (i, q.distance(p_in_image))))
            .filter(|(_, d)| *d <= radius_px)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }
}

fn ramp(t: f64) -> Rgba {
    // Dark blue (0) to bright yellow (1).
    let t = t.clamp(0.0, 1.0) as f32;
    Rgba::rgb((40.0 + 215.0 * t) as u8, (60.0 + 180.0 * t) as u8, (200.0 - 170.0 * t) as u8)
}

fn activation(w: &[f64], o: &[f64]) -> f64 {
    (-w.iter().zip(o).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt()).exp()
}

/// Shapes of the topology layer.
pub fn topology_overlay(t: &Topology, verdict: Option<&GwrVerdict>, colour: NodeColour, hovered: Option<usize>) -> Overlay {
    let mut items = Vec::new();
    let net = t.network;
    for i in 0..net.len() {
        let Some(a) = t.node_in_image(i) else { continue };
        for l in net.links(i).iter().filter(|l| l.node as usize > i) {
            if let Some(b) = t.node_in_image(l.node as usize) {
                items.push((
                    Layer::GwrTopology,
                    Primitive::Polyline {
                        points_in_image: vec![a, b],
                        closed: false,
                        width_pt: 1.0,
                        color: Rgba::gray(170).gamma_multiply(0.7),
                    },
                ));
            }
        }
    }
    let union: &[usize] = verdict.map_or(&[], |v| &v.prediction.union_nodes);
    for i in 0..net.len() {
        let Some(c) = t.node_in_image(i) else { continue };
        let value = match (colour, verdict) {
            (NodeColour::Activation, Some(v)) => activation(net.weight(i), &v.observation),
            (NodeColour::Activation, None) => 0.0,
            (NodeColour::Habituation, _) => 1.0 - net.habituation(i),
        };
        let bmu = verdict.is_some_and(|v| v.prediction.bmu == i);
        let (radius_pt, color) = if bmu {
            (6.0, Rgba::rgb(120, 255, 140))
        } else if union.contains(&i) {
            (4.5, Rgba::rgb(60, 160, 255))
        } else {
            (3.0, ramp(value))
        };
        items.push((Layer::GwrTopology, Primitive::Dot { centre_in_image: c, radius_pt, color }));
    }
    if let Some(i) = hovered.filter(|&i| i < net.len()) {
        let [x1, y1, x2, y2] = net.label(i);
        let (w, h) = (t.frame_size[0] as f32, t.frame_size[1] as f32);
        let (min_in_image, max_in_image) = (ImagePos::new(x1 as f32 * w, y1 as f32 * h), ImagePos::new(x2 as f32 * w, y2 as f32 * h));
        items.push((
            Layer::GwrTopology,
            Primitive::Rect { min_in_image, max_in_image, width_pt: 2.0, color: Rgba::WHITE, fill: Rgba::white_alpha(20) },
        ));
        if let Some(c) = t.node_in_image(i) {
            let text = format!("node {i} · h {:.2}", net.habituation(i));
            items.push((Layer::GwrTopology, Primitive::Label { at_in_image: c.offset(8.0, -8.0), text, color: Rgba::WHITE }));
        }
    }
    Overlay { items }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nodes_sit_at_their_denormalised_fingertips_and_are_found_by_position() {
        let mut net = Network::new(5);
        net.add_node(&[0.5, 0.5, 0.5, 0.0, 1.0], [0.1, 0.1, 0.2, 0.2], 1.0);
        net.add_node(&[0.5, 0.5, 0.5, 1.0, 0.0], [0.5, 0.5, 0.6, 0.6], 0.3);
        let mut dropped = Vec::new();
        net.connect(0, 1, 10, &mut dropped);
        let norm = FeatureNormalization { min: vec![0.0, 0.0, 0.0, 100.0, 200.0], max: vec![1.0, 1.0, 1.0, 300.0, 600.0] };
        let t = Topology { network: &net, normalization: &norm, frame_size: [700, 950] };
        assert_eq!(t.node_in_image(0), Some(ImagePos::new(100.0, 600.0)));
        assert_eq!(t.node_in_image(1), Some(ImagePos::new(300.0, 200.0)));
        assert_eq!(t.node_at(ImagePos::new(298.0, 203.0), 6.0), Some(1));
        assert_eq!(t.node_at(ImagePos::new(200.0, 400.0), 6.0), None);
        let o = topology_overlay(&t, None, NodeColour::Habituation, Some(1));
        let edges = o.items.iter().filter(|(_, p)| matches!(p, Primitive::Polyline { .. })).count();
        let dots = o.items.iter().filter(|(_, p)| matches!(p, Primitive::Dot { .. })).count();
        assert_eq!((edges, dots), (1, 2));
        assert!(
            o.items.iter().any(|(_, p)| matches!(p, Primitive::Rect { min_in_image, .. } if *min_in_image == ImagePos::new(350.0, 475.0))),
            "the hovered node's box"
        );
    }
}
