//! The present step: a frame's analysis (and the annotation's ground truth)
//! as draw primitives in image coordinates. Built off the UI thread; the
//! viewer maps them to the screen, `deixis render` rasterises them.

use super::layers::Layer;
use super::primitives::{color_for, ImagePos, Overlay, Primitive, Rgba};
use crate::annotation::doc::AnnotationDoc;
use crate::geometry::{BoxPx, Point};
use crate::pipeline::FrameAnalysis;

fn pos(p: Point) -> ImagePos {
    ImagePos::from(p)
}

const HAND: Rgba = Rgba::rgb(0, 230, 255);
const HULL: Rgba = Rgba::rgb(255, 140, 0);
const CANDIDATE: Rgba = Rgba::rgb(255, 60, 200);
const DEFECT: Rgba = Rgba::rgb(160, 110, 255);
const RAY: Rgba = Rgba::WHITE;
const GWR: Rgba = Rgba::rgb(120, 255, 140);
const GWR_UNION: Rgba = Rgba::rgb(60, 160, 255);
const LANDMARK: Rgba = Rgba::rgb(255, 235, 90);
const LANDMARK_BONE: Rgba = Rgba::rgb(255, 255, 255);

trait Shapes {
    fn rect(&mut self, layer: Layer, b: &BoxPx, width_pt: f32, color: Rgba, fill: Rgba);
    fn label(&mut self, layer: Layer, at: Point, text: String, color: Rgba);
    fn line(&mut self, layer: Layer, points: &[Point], closed: bool, width_pt: f32, color: Rgba);
    fn finish(self) -> Self;
}

impl Shapes for Overlay {
    fn rect(&mut self, layer: Layer, b: &BoxPx, width_pt: f32, color: Rgba, fill: Rgba) {
        let (min_in_image, max_in_image) = (ImagePos::new(b.x1 as f32, b.y1 as f32), ImagePos::new(b.x2 as f32, b.y2 as f32));
        self.push(layer, Primitive::Rect { min_in_image, max_in_image, width_pt, color, fill });
    }

    fn label(&mut self, layer: Layer, at: Point, text: String, color: Rgba) {
        self.push(layer, Primitive::Label { at_in_image: pos(at), text, color });
    }

    fn line(&mut self, layer: Layer, points: &[Point], closed: bool, width_pt: f32, color: Rgba) {
        let points_in_image = points.iter().map(|&p| pos(p)).collect();
        self.push(layer, Primitive::Polyline { points_in_image, closed, width_pt, color });
    }

    /// Sorts items into drawing order; stable, so each layer keeps its order.
    fn finish(mut self) -> Self {
        self.items.sort_by_key(|(l, _)| *l);
        self
    }
}

/// MediaPipe's hands: the skeleton, the 21 points (tips larger), the
/// rectangle the model read, and handedness with presence.
fn landmarks(o: &mut Overlay, fa: &FrameAnalysis) {
    use crate::vision::landmarks::skeleton::BONES;
    for h in &fa.landmarks {
        let p = h.points();
        for &(a, b) in &BONES {
            o.line(Layer::Landmarks, &[p[a], p[b]], false, 1.5, LANDMARK_BONE);
        }
        for (i, &q) in p.iter().enumerate() {
            let tip = matches!(i, 4 | 8 | 12 | 16 | 20);
            o.push(Layer::Landmarks, Primitive::Dot { centre_in_image: pos(q), radius_pt: if tip { 3.5 } else { 2.5 }, color: LANDMARK });
        }
        o.line(Layer::Landmarks, &h.rect.corners(), true, 1.0, LANDMARK_BONE.gamma_multiply(0.5));
        let side = match h.handedness {
            crate::vision::landmarks::Handedness::Left => "left",
            crate::vision::landmarks::Handedness::Right => "right",
        };
        let how = if h.palm.is_some() { "detected" } else { "tracked" };
        let text = format!("{side} {:.2} · presence {:.2} · {how}", h.handedness_score, h.presence);
        o.label(Layer::Landmarks, h.rect.corners()[0].clamp_to(fa.width, fa.height), text, LANDMARK);
    }
    if let Some(e) = &fa.landmark_error {
        o.label(Layer::Landmarks, Point::new(8.0, 8.0), format!("landmarks: {e}"), LANDMARK);
    }
}

/// Every shape of one frame's analysis.
pub fn overlay_for(fa: &FrameAnalysis) -> Overlay {
    let mut o = Overlay::default();
    objects(&mut o, fa);
    landmarks(&mut o, fa);
    if let Some(h) = &fa.hand {
        let c = &h.hand.contour;
        o.line(Layer::HandContour, c, true, 1.5, HAND);
        let [x1, y1, ..] = h.hand.bbox;
        o.label(Layer::HandContour, Point::new(x1 as f64, y1 as f64 - 4.0), format!("hand {} px²", h.hand.area_px), HAND);
        let hull: Vec<Point> = h.hull.iter().map(|&i| c[i]).collect();
        o.line(Layer::Hull, &hull, true, 1.5, HULL);
        for t in &h.triangles {
            let color = if t.candidate { CANDIDATE } else { HULL.gamma_multiply(0.6) };
            o.line(Layer::Triangles, &[t.p1, t.p0, t.p2], false, if t.candidate { 1.5 } else { 1.0 }, color);
            if t.candidate {
                o.label(Layer::Triangles, t.p0.plus(Point::new(6.0, 0.0)), format!("δ {:.0}°", t.delta_deg), CANDIDATE);
            }
        }
        for d in &h.defects {
            o.line(Layer::Defects, &[c[d.start], c[d.far], c[d.end]], false, 1.0, DEFECT);
            o.push(Layer::Defects, Primitive::Dot { centre_in_image: pos(c[d.far]), radius_pt: 3.5, color: DEFECT });
            o.label(Layer::Defects, c[d.far].plus(Point::new(5.0, 5.0)), format!("{:.0} px", d.depth_px), DEFECT);
        }
        fingertips(&mut o, h);
    }
    array(&mut o, fa);
    gwr(&mut o, fa);
    o.finish()
}

fn objects(o: &mut Overlay, fa: &FrameAnalysis) {
    for d in &fa.objects {
        let c = color_for(&d.color);
        o.rect(Layer::ObjectBoxes, &d.bbox, 1.5, c, Rgba::TRANSPARENT);
        o.label(Layer::ObjectBoxes, Point::new(d.bbox.x1, d.bbox.y2 + 4.0), format!("{} {} px²", d.color, d.area_px), c);
    }
}

fn fingertips(o: &mut Overlay, h: &crate::pipeline::HandAnalysis) {
    for (i, cl) in h.clusters.iter().enumerate() {
        let primary = h.primary_cluster == Some(i);
        let color = if primary { Rgba::rgb(255, 255, 0) } else { CANDIDATE };
        for &m in &cl.members {
            if let Some(t) = h.triangles.get(m) {
                o.push(Layer::Fingertips, Primitive::Dot { centre_in_image: pos(t.p0), radius_pt: 2.5, color: CANDIDATE });
            }
        }
        o.line(Layer::Fingertips, &[cl.psi1, cl.psi2], false, 1.0, color);
        o.push(Layer::Fingertips, Primitive::Dot { centre_in_image: pos(cl.rho), radius_pt: if primary { 5.0 } else { 3.5 }, color });
        o.label(Layer::Fingertips, cl.rho.plus(Point::new(8.0, -8.0)), format!("ρ{}", i + 1), color);
        o.label(Layer::Fingertips, cl.psi1.plus(Point::new(4.0, 4.0)), "Ψ1".into(), color);
        o.label(Layer::Fingertips, cl.psi2.plus(Point::new(4.0, 4.0)), "Ψ2".into(), color);
    }
    if let Some(f) = &h.features {
        let text = format!("{} α {:.1}°", if h.pointing { "pointing" } else { "not pointing" }, f.alpha_deg);
        o.label(Layer::Fingertips, h.hand.centroid, text, Rgba::WHITE);
    }
}

fn array(o: &mut Overlay, fa: &FrameAnalysis) {
    let Some(a) = &fa.array else { return };
    o.line(Layer::PointingArray, &[a.start, a.end], false, 2.0, RAY);
    for hit in &a.hits {
        let Some(d) = fa.objects.iter().find(|d| d.color == hit.color) else { continue };
        let c = color_for(&hit.color);
        let fill = if hit.kept { c.gamma_multiply(0.25) } else { Rgba::TRANSPARENT };
        o.rect(Layer::PointingArray, &d.bbox, if a.target.as_deref() == Some(&hit.color) { 3.0 } else { 1.0 }, c, fill);
        let kept = if hit.kept { "" } else { " (dropped)" };
        o.label(Layer::PointingArray, Point::new(d.bbox.x2 + 4.0, d.bbox.y1), format!("φ {:.2}{kept}", hit.phi), c);
    }
    let verdict = a.target.as_ref().map_or("array: no target".to_string(), |t| format!("array → {t}"));
    o.label(Layer::PointingArray, a.end.plus(Point::new(0.0, -14.0)).clamp_to(fa.width, fa.height), verdict, RAY);
}

fn gwr(o: &mut Overlay, fa: &FrameAnalysis) {
    let Some(v) = &fa.gwr else { return };
    let p = &v.prediction;
    o.rect(Layer::Gwr, &p.union_box, 2.0, GWR_UNION, GWR_UNION.gamma_multiply(0.12));
    o.rect(Layer::Gwr, &p.bmu_box, 2.0, GWR, Rgba::TRANSPARENT);
    let verdict = match (&v.target, v.noise, v.ambiguous) {
        (_, true, _) => "noise".to_string(),
        (Some(t), _, true) => format!("ambiguous → {t}"),
        (Some(t), _, false) => format!("→ {t}"),
        (None, _, _) => "no target".to_string(),
    };
    let text = format!("GWR a {:.2} {verdict}", p.activation);
    o.label(Layer::Gwr, Point::new(p.union_box.x1, p.union_box.y1 - 16.0).clamp_to(fa.width, fa.height), text, GWR);
}

/// Ground-truth boxes of `doc`; the object pointed at in `frame` is bold.
pub fn ground_truth(doc: &AnnotationDoc, frame: usize) -> Overlay {
    let mut o = Overlay::default();
    let target = doc.target_at(frame).map(|t| t.color.clone());
    for obj in &doc.objects {
        let c = color_for(&obj.color);
        let bold = target.as_deref() == Some(&obj.color);
        o.rect(Layer::GroundTruth, &obj.bbox, if bold { 3.0 } else { 1.0 }, c, Rgba::TRANSPARENT);
        let text = if bold { format!("GT {} (pointed at)", obj.color) } else { format!("GT {}", obj.color) };
        o.label(Layer::GroundTruth, Point::new(obj.bbox.x1, obj.bbox.y1 - 16.0), text, c);
    }
    o
}

trait ClampTo {
    fn clamp_to(self, w: u32, h: u32) -> Self;
}

impl ClampTo for Point {
    /// Keeps labels inside the image (rays end on the border).
    fn clamp_to(self, w: u32, h: u32) -> Point {
        Point::new(self.x.clamp(0.0, (w as f64 - 120.0).max(0.0)), self.y.clamp(0.0, (h as f64 - 16.0).max(0.0)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;
    use crate::pipeline::Analyzer;
    use crate::recording::synthetic::SyntheticRecording;
    use crate::recording::Recording;
    use crate::synth::reenact::paper_dataset;

    #[test]
    fn a_pointing_frame_has_shapes_on_every_analysis_layer_in_order() {
        let r = paper_dataset(1).remove(60);
        let frame = r.annotation.intervals[0].first + 10;
        let img = SyntheticRecording::new(r.scenario, "t").frame(frame).unwrap();
        let fa = Analyzer::new(Params::default(), crate::vision::skin::builtin_model()).analyze(&img, &[]);
        let o = overlay_for(&fa);
        for l in [Layer::ObjectBoxes, Layer::HandContour, Layer::Hull, Layer::Triangles, Layer::Fingertips, Layer::PointingArray] {
            assert!(o.items.iter().any(|(x, _)| *x == l), "{l:?} missing");
        }
        assert!(o.items.windows(2).all(|w| w[0].0 <= w[1].0), "drawing order is the layer order");
        assert_eq!(overlay_for(&fa), o, "deterministic");
        let gt = ground_truth(&r.annotation, frame);
        assert_eq!(gt.items.iter().filter(|(_, p)| matches!(p, Primitive::Rect { .. })).count(), r.annotation.objects.len());
    }
}
