//! Coloured cube detection by HSV ranges (paper Section 4.2).

use serde::{Deserialize, Serialize};

use super::contour::contour_longer_than;
use super::mask::BitMask;
use super::regions::{largest_region, regions, Region};
use crate::geometry::BoxPx;

/// An inclusive HSV box in OpenCV's convention (H 0–180, S and V 0–255).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HsvRange {
    pub h: [u8; 2],
    pub s: [u8; 2],
    pub v: [u8; 2],
}

impl HsvRange {
    pub const fn new(h: [u8; 2], s: [u8; 2], v: [u8; 2]) -> Self {
        Self { h, s, v }
    }
    #[inline(always)]
    pub fn contains(&self, h: u8, s: u8, v: u8) -> bool {
        (self.h[0]..=self.h[1]).contains(&h) && (self.s[0]..=self.s[1]).contains(&s) && (self.v[0]..=self.v[1]).contains(&v)
    }
}

/// Any range that passes validation (lo ≤ hi in each channel, H ≤ 180),
/// for property tests.
#[cfg(test)]
pub(crate) fn arbitrary_range() -> impl proptest::strategy::Strategy<Value = HsvRange> {
    use proptest::prelude::*;
    let pair = |max: u8| (0..=max, 0..=max).prop_map(|(a, b)| [a.min(b), a.max(b)]);
    (pair(180), pair(255), pair(255)).prop_map(|(h, s, v)| HsvRange::new(h, s, v))
}

/// A repeated rectangular erosion or dilation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Morph {
    pub kernel_px: u32,
    pub iterations: u32,
}

impl Morph {
    pub const NONE: Morph = Morph { kernel_px: 0, iterations: 0 };
}

/// One object colour: the union of its ranges, then erosion, then dilation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectColor {
    pub name: String,
    pub ranges: Vec<HsvRange>,
    pub erode: Morph,
    pub dilate: Morph,
}

/// The authors' three cube colours (METHOD.md).
pub fn default_colors() -> Vec<ObjectColor> {
    let dilate3 = Morph { kernel_px: 3, iterations: 1 };
    vec![
        ObjectColor {
            name: "red".into(),
            ranges: vec![HsvRange::new([0, 10], [145, 255], [175, 255]), HsvRange::new([130, 180], [50, 255], [10, 255])],
            erode: Morph { kernel_px: 3, iterations: 1 },
            dilate: Morph { kernel_px: 5, iterations: 4 },
        },
        ObjectColor {
            name: "yellow".into(),
            ranges: vec![HsvRange::new([17, 37], [130, 255], [80, 255])],
            erode: Morph::NONE,
            dilate: dilate3,
        },
        ObjectColor {
            name: "green".into(),
            ranges: vec![HsvRange::new([40, 90], [78, 255], [26, 255])],
            erode: Morph::NONE,
            dilate: dilate3,
        },
    ]
}

/// A detected object: its colour and the box of its largest region.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DetectedObject {
    pub color: String,
    /// `[x1, y1, x2, y2)` in image pixels.
    #[serde(rename = "box")]
    pub bbox: BoxPx,
    pub area_px: u64,
}

pub use super::hsv_pass::color_masks;

/// What a cube looks like in the frame. The authors' boxes at 700×950 are
/// 73–119 px wide and 96–123 px high, with sides in a ratio of at most 1.56.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CubeShape {
    /// Both sides of a cube's box lie in `[lo, hi]` pixels.
    pub side_px: [f64; 2],
    /// Longer side over shorter side, at most.
    pub max_aspect: f64,
    /// The region covers at least this share of its box (a cube is solid).
    pub min_fill: f64,
    /// A candidate with more of its pixels classified as skin than this
    /// share is skin-coloured: it is a hand when its skin reaches outside
    /// its box (an arm), else a skin-coloured cube.
    pub max_skin_share: f64,
}

impl Default for CubeShape {
    fn default() -> Self {
        Self { side_px: [45.0, 170.0], max_aspect: 1.9, min_fill: 0.35, max_skin_share: 0.5 }
    }
}

impl CubeShape {
    /// Whether a region's box and fill look like a cube.
    pub fn fits(&self, r: &Region) -> bool {
        let (w, h) = ((r.max_x - r.min_x + 1) as f64, (r.max_y - r.min_y + 1) as f64);
        let [lo, hi] = self.side_px;
        let sides = (lo..=hi).contains(&w) && (lo..=hi).contains(&h);
        sides && w.max(h) / w.min(h) <= self.max_aspect && r.area as f64 / (w * h) >= self.min_fill
    }
}

/// A region that may be a cube of colour `color` (an index into the colours).
#[derive(Clone, Debug, PartialEq)]
pub struct CubeCandidate {
    pub color: usize,
    pub region: Region,
}

impl CubeCandidate {
    /// `[x1, y1, x2, y2)` of the region.
    pub fn box_px(&self) -> [u32; 4] {
        let r = &self.region;
        [r.min_x, r.min_y, r.max_x + 1, r.max_y + 1]
    }
}

/// The regions of a cleaned colour mask that look like a cube and whose
/// contour has more than `min_contour_points` points, largest first.
pub fn cube_candidates(cleaned: &BitMask, color: usize, min_contour_points: usize, shape: &CubeShape) -> Vec<CubeCandidate> {
    let mut found: Vec<CubeCandidate> = regions(cleaned)
        .into_iter()
        .filter(|r| shape.fits(r) && contour_longer_than(r, min_contour_points))
        .map(|region| CubeCandidate { color, region })
        .collect();
    found.sort_by_key(|c| std::cmp::Reverse(c.region.area));
    found
}

/// Pixels of `region` that are set in `mask`.
pub fn region_overlap(region: &Region, mask: &BitMask) -> u64 {
    region.runs.iter().map(|r| mask.count_span(r.y, r.x1, r.x2)).sum()
}

/// Pixels of `r` inside the box `b` (`[x1, y1, x2, y2)`); regions whose
/// bounds miss the box are answered without reading their runs (a noisy
/// skin mask has thousands of regions, each candidate reads them all).
fn inside(r: &Region, b: [u32; 4]) -> u64 {
    if r.max_x < b[0] || r.min_x >= b[2] || r.max_y < b[1] || r.min_y >= b[3] {
        return 0;
    }
    r.runs.iter().filter(|run| run.y >= b[1] && run.y < b[3]).map(|run| run.x2.min(b[2]).saturating_sub(run.x1.max(b[0])) as u64).sum()
}

/// Keeps cubes and skin apart, before the hand is searched:
/// - a candidate mostly *not* skin is a cube: skin regions lying (90 %)
///   inside its box are its shaded side, not skin, and are cleared;
/// - a candidate mostly skin whose skin reaches outside its box by more than
///   its own area is a hand in cube colours: dropped;
/// - otherwise it is a skin-coloured cube: its skin is cleared.
///
/// Returns the candidates that stay cubes; `skin` loses what they cover.
pub fn separate_cubes_from_skin(candidates: Vec<CubeCandidate>, skin: &mut BitMask, shape: &CubeShape) -> Vec<CubeCandidate> {
    let skin_regions = regions(skin);
    // Cleared once every candidate has read the skin it covers.
    let mut clear: Vec<&Region> = Vec::new();
    let mut kept = Vec::new();
    for c in candidates {
        let b = c.box_px();
        let touching: Vec<&Region> = skin_regions.iter().filter(|r| inside(r, b) > 0).collect();
        let skin_share = region_overlap(&c.region, skin) as f64 / c.region.area.max(1) as f64;
        let outside: u64 = touching.iter().map(|r| r.area - inside(r, b)).sum();
        if skin_share > shape.max_skin_share && outside > c.region.area {
            continue;
        }
        clear.extend(touching.iter().filter(|r| skin_share > shape.max_skin_share || inside(r, b) * 10 >= r.area * 9));
        kept.push(c);
    }
    clear.iter().flat_map(|r| &r.runs).for_each(|run| skin.clear_span(run.y, run.x1, run.x2));
    kept
}

/// The object of each colour: its largest candidate that does not lie on a
/// hand (less than `max_hand_overlap` of its pixels in `hands`).
pub fn pick_objects(candidates: &[CubeCandidate], colors: &[ObjectColor], hands: &BitMask, max_hand_overlap: f64) -> Vec<DetectedObject> {
    colors
        .iter()
        .enumerate()
        .filter_map(|(i, color)| {
            let c = candidates
                .iter()
                .filter(|c| c.color == i)
                .find(|c| (region_overlap(&c.region, hands) as f64) < max_hand_overlap * c.region.area as f64)?;
            let r = &c.region;
            let bbox = BoxPx::new(r.min_x as f64, r.min_y as f64, (r.max_x + 1) as f64, (r.max_y + 1) as f64);
            Some(DetectedObject { color: color.name.clone(), bbox, area_px: r.area })
        })
        .collect()
}

/// A colour's mask with the hand box blanked and its morphology applied.
pub fn clean_color_mask(raw: &BitMask, color: &ObjectColor, hand_box: Option<[u32; 4]>) -> BitMask {
    use std::borrow::Cow;
    // A copy only when the hand box must be blanked; each morphology step makes its own.
    let mut m = match hand_box {
        Some([x, y, w, h]) => {
            let mut m = raw.clone();
            m.clear_rect(x, y, x + w, y + h);
            Cow::Owned(m)
        }
        None => Cow::Borrowed(raw),
    };
    for (step, erode) in [(&color.erode, true), (&color.dilate, false)] {
        if step.iterations > 0 && step.kernel_px > 0 {
            m = Cow::Owned(m.iterate(step.kernel_px, step.kernel_px, erode, step.iterations));
        }
    }
    m.into_owned()
}

/// The object of one colour: the largest region of its cleaned mask whose
/// contour has more than `min_contour_points` points.
pub fn detect_object(cleaned: &BitMask, color: &ObjectColor, min_contour_points: usize) -> Option<DetectedObject> {
    let region = largest_region(cleaned)?;
    if !contour_longer_than(&region, min_contour_points) {
        return None;
    }
    let bbox = BoxPx::new(region.min_x as f64, region.min_y as f64, (region.max_x + 1) as f64, (region.max_y + 1) as f64);
    Some(DetectedObject { color: color.name.clone(), bbox, area_px: region.area })
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::RgbImage;

    proptest::proptest! {
        /// The bounds shortcut of `inside` gives what the runs give, for
        /// regions of random masks against random boxes.
        #[test]
        fn inside_equals_the_sum_over_runs(
            bits in proptest::collection::vec(proptest::prelude::any::<bool>(), 24 * 18),
            b in (0u32..30, 0u32..22, 0u32..30, 0u32..22),
        ) {
            let mut m = BitMask::new(24, 18);
            for (i, _) in bits.iter().enumerate().filter(|(_, &on)| on) {
                m.set(i as u32 % 24, i as u32 / 24, true);
            }
            let bx = [b.0.min(b.2), b.1.min(b.3), b.0.max(b.2), b.1.max(b.3)];
            for r in regions(&m) {
                let by_runs: u64 = r.runs.iter().filter(|run| run.y >= bx[1] && run.y < bx[3])
                    .map(|run| run.x2.min(bx[2]).saturating_sub(run.x1.max(bx[0])) as u64).sum();
                proptest::prop_assert_eq!(inside(&r, bx), by_runs);
            }
        }
    }

    #[test]
    fn finds_each_cube_and_ignores_the_hand_box() {
        let mut img = RgbImage::from_pixel(120, 80, image::Rgb([60, 90, 200])); // blue table
        for y in 10..30 {
            for x in 10..30 {
                img.put_pixel(x, y, image::Rgb([220, 30, 30]));
            }
            for x in 50..75 {
                img.put_pixel(x, y, image::Rgb([230, 210, 20]));
            }
        }
        for y in 50..70 {
            for x in 90..110 {
                img.put_pixel(x, y, image::Rgb([30, 180, 40]));
            }
        }
        let colors = default_colors();
        let masks = color_masks(&img, &colors);
        let found: Vec<DetectedObject> =
            colors.iter().zip(&masks).filter_map(|(c, m)| detect_object(&clean_color_mask(m, c, None), c, 10)).collect();
        assert_eq!(found.len(), 3);
        assert_eq!(found[0].color, "red");
        // Red is eroded once (3×3) and dilated four times (5×5): grows by 7 px.
        assert_eq!(found[0].bbox, BoxPx::new(3.0, 3.0, 37.0, 37.0));
        assert_eq!(found[1].bbox, BoxPx::new(49.0, 9.0, 76.0, 31.0));
        assert_eq!(found[2].bbox, BoxPx::new(89.0, 49.0, 111.0, 71.0));
        let blanked = clean_color_mask(&masks[2], &colors[2], Some([85, 45, 30, 30]));
        assert!(detect_object(&blanked, &colors[2], 10).is_none());
    }
}
