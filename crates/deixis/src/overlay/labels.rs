//! Label placement, shared by the viewer and `deixis render`: near the hand
//! a dozen labels would pile onto each other at their anchors. Labels are
//! placed greedily in rank order, each at the first free spot of a ring of
//! candidates around its anchor; a label moved away from its anchor gets a
//! short leader line, and a label with no free spot is dropped (the lowest
//! ranks go first). Everything here is in output coordinates (screen points
//! or render pixels), since text has the same size at any zoom.

use super::layers::Layer;

/// An axis-aligned box in output coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutRect {
    pub min: [f32; 2],
    pub max: [f32; 2],
}

impl OutRect {
    pub fn from_min_size(min: [f32; 2], size: [f32; 2]) -> Self {
        OutRect { min, max: [min[0] + size[0], min[1] + size[1]] }
    }

    pub fn intersects(&self, o: &OutRect) -> bool {
        self.min[0] < o.max[0] && o.min[0] < self.max[0] && self.min[1] < o.max[1] && o.min[1] < self.max[1]
    }

    pub fn contains_rect(&self, o: &OutRect) -> bool {
        o.min[0] >= self.min[0] && o.min[1] >= self.min[1] && o.max[0] <= self.max[0] && o.max[1] <= self.max[1]
    }

    /// The point of the box nearest `p` (on its border when `p` is outside).
    pub fn nearest_point(&self, p: [f32; 2]) -> [f32; 2] {
        [p[0].clamp(self.min[0], self.max[0]), p[1].clamp(self.min[1], self.max[1])]
    }
}

/// A label to place: where its text would start, and its size with backing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LabelBox {
    pub anchor: [f32; 2],
    pub size: [f32; 2],
    pub layer: Layer,
}

/// Where a label goes: the box of its text and backing, and a leader line
/// from its anchor when it was moved away from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placed {
    /// Index into the labels given.
    pub index: usize,
    pub rect: OutRect,
    pub leader: Option<([f32; 2], [f32; 2])>,
}

/// Rank of a layer's labels, most important first: the verdicts, then the
/// objects, then the details of the hand.
pub fn label_rank(layer: Layer) -> u8 {
    match layer {
        Layer::PointingArray => 0,
        Layer::Gwr => 1,
        Layer::Fingertips => 2,
        Layer::ObjectBoxes => 3,
        Layer::GroundTruth => 4,
        Layer::HandContour => 5,
        Layer::Landmarks => 6,
        Layer::GwrTopology => 7,
        Layer::Triangles => 8,
        Layer::Defects => 9,
        _ => 10,
    }
}

/// A marker this far around each anchor is kept free of other labels.
const ANCHOR_KEEP_OUT: f32 = 3.0;
/// Candidate offsets grow in steps of the label's height plus this gap.
const GAP: f32 = 3.0;
/// Rings of candidates tried before a label is dropped.
const RINGS: usize = 4;
/// A label whose box is farther than this from its anchor gets a leader.
const LEADER_FROM: f32 = 6.0;

/// Places `labels` inside `bounds`, avoiding each other, every anchor and
/// the `obstacles`. Deterministic; the result is in rank order (ties in the
/// order given), without the dropped labels.
pub fn place_labels(labels: &[LabelBox], obstacles: &[OutRect], bounds: OutRect) -> Vec<Placed> {
    let mut order: Vec<usize> = (0..labels.len()).collect();
    order.sort_by_key(|&i| label_rank(labels[i].layer));
    let keep_out = |a: [f32; 2]| OutRect {
        min: [a[0] - ANCHOR_KEEP_OUT, a[1] - ANCHOR_KEEP_OUT],
        max: [a[0] + ANCHOR_KEEP_OUT, a[1] + ANCHOR_KEEP_OUT],
    };
    let mut taken: Vec<OutRect> = obstacles.to_vec();
    let mut out = Vec::new();
    for i in order {
        let l = labels[i];
        // Anchors at this label's own spot cannot be kept free of it.
        let own = keep_out(l.anchor);
        let others = labels.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, o)| keep_out(o.anchor)).filter(|r| !r.intersects(&own));
        let blocked: Vec<OutRect> = taken.iter().copied().chain(others).collect();
        let free = |r: &OutRect| bounds.contains_rect(r) && !blocked.iter().any(|b| b.intersects(r));
        let Some(rect) = candidates(l).find(free) else { continue };
        let near = rect.nearest_point(l.anchor);
        let far = (near[0] - l.anchor[0]).hypot(near[1] - l.anchor[1]) > LEADER_FROM;
        taken.push(rect);
        out.push(Placed { index: i, rect, leader: far.then_some((l.anchor, near)) });
    }
    out
}

/// The label at its anchor, then rings of eight positions around it.
fn candidates(l: LabelBox) -> impl Iterator<Item = OutRect> {
    let [w, h] = l.size;
    let [ax, ay] = l.anchor;
    let at_anchor = std::iter::once(OutRect::from_min_size([ax, ay], l.size));
    let rings = (1..=RINGS).flat_map(move |k| {
        let d = k as f32 * (h + GAP);
        // Right, below, above, left, then the diagonals.
        let offsets = [(d, 0.0), (0.0, d), (0.0, -d), (-w - d, 0.0), (d, d), (d, -d), (-w - d, d), (-w - d, -d)];
        offsets.into_iter().map(move |(dx, dy)| OutRect::from_min_size([ax + dx, ay + dy], [w, h]))
    });
    at_anchor.chain(rings)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bounds() -> OutRect {
        OutRect { min: [0.0, 0.0], max: [400.0, 300.0] }
    }

    fn label(x: f32, y: f32, layer: Layer) -> LabelBox {
        LabelBox { anchor: [x, y], size: [60.0, 14.0], layer }
    }

    #[test]
    fn a_lone_label_stays_at_its_anchor_without_a_leader() {
        let p = place_labels(&[label(100.0, 100.0, Layer::Hull)], &[], bounds());
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].rect.min, [100.0, 100.0]);
        assert_eq!(p[0].leader, None);
    }

    #[test]
    fn piled_labels_do_not_overlap_and_moved_ones_have_leaders() {
        let labels: Vec<LabelBox> = (0..10).map(|i| label(150.0 + i as f32, 150.0, Layer::Defects)).collect();
        let p = place_labels(&labels, &[], bounds());
        assert!(p.len() >= 8, "most find room: {}", p.len());
        for (i, a) in p.iter().enumerate() {
            assert!(bounds().contains_rect(&a.rect));
            for b in &p[i + 1..] {
                assert!(!a.rect.intersects(&b.rect), "{a:?} overlaps {b:?}");
            }
            // A leader starts at the anchor and ends on the label's box.
            if let Some((from, to)) = a.leader {
                assert_eq!(from, labels[a.index].anchor);
                assert_eq!(a.rect.nearest_point(to), to);
            }
        }
        assert!(p.iter().filter(|q| q.leader.is_some()).count() >= 6);
    }

    #[test]
    fn without_room_the_lowest_rank_is_dropped_and_order_is_deterministic() {
        // Room for exactly one label.
        let tight = OutRect { min: [0.0, 0.0], max: [61.0, 15.0] };
        let labels = [label(0.0, 0.0, Layer::Defects), label(0.0, 0.0, Layer::PointingArray)];
        let p = place_labels(&labels, &[], tight);
        assert_eq!(p.iter().map(|q| q.index).collect::<Vec<_>>(), vec![1], "the array's verdict is kept");
        assert_eq!(place_labels(&labels, &[], tight), p);
    }

    #[test]
    fn labels_keep_off_obstacles_and_other_anchors() {
        let obstacle = OutRect { min: [95.0, 95.0], max: [170.0, 120.0] };
        let p = place_labels(&[label(100.0, 100.0, Layer::Hull), label(180.0, 104.0, Layer::Hull)], &[obstacle], bounds());
        for q in &p {
            assert!(!q.rect.intersects(&obstacle));
        }
        assert_eq!(p.len(), 2);
    }
}
