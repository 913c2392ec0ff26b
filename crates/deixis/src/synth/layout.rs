//! The paper's object configurations (Section 6, Table 1) as pixel layouts,
//! calibrated to the authors' annotated boxes (`labeled_video_data.csv`):
//! rows 1 and 2, positions li1 … re1, and the spacing of each class.

use crate::annotation::AmbiguityClass;
use crate::geometry::BoxPx;

/// Cube size and top edge per row, from the authors' boxes (means).
pub const ROW1: RowGeometry = RowGeometry { y1: 502.0, width: 88.0, height: 104.0 };
pub const ROW2: RowGeometry = RowGeometry { y1: 576.0, width: 101.0, height: 113.0 };

/// Edge-to-edge gap between neighbouring cubes per class, pixels (row 1):
/// a1 10 cm, a2 5 cm, a3 0 cm (measured −6 px: touching).
pub const GAP_A1: f64 = 120.0;
pub const GAP_A2: f64 = 49.0;
pub const GAP_A3: f64 = -4.0;
/// a4: cubes on both rows overlapping by 2 cm (of 5.8) as the robot sees them.
pub const A4_OVERLAP_SHARE: f64 = 2.0 / 5.8;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RowGeometry {
    pub y1: f64,
    pub width: f64,
    pub height: f64,
}

/// Horizontal centre of a group per position name and row (authors' means).
pub fn position_x(position: &str, row: u8) -> f64 {
    let base = position.split('_').next().unwrap_or(position);
    let (r1, r2) = match base {
        "li1" => (139.0, 114.0),
        "li5" => (184.0, 152.0),
        "re5" => (491.0, 507.0),
        "re1" => (534.0, 546.0),
        _ => (330.0, 332.0),
    };
    if row == 1 {
        r1
    } else {
        r2
    }
}

/// One configuration: its name, class and cubes (colour, box).
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    pub name: String,
    pub class: AmbiguityClass,
    pub cubes: Vec<(String, BoxPx)>,
}

const COLORS: [&str; 3] = ["red", "yellow", "green"];

fn row_of(r: u8) -> RowGeometry {
    if r == 1 {
        ROW1
    } else {
        ROW2
    }
}

/// `k` cubes side by side on one row, centred on `cx` and kept in the frame.
fn in_a_row(k: usize, row: u8, cx: f64, gap: f64) -> Vec<BoxPx> {
    let g = row_of(row);
    let total = k as f64 * g.width + (k as f64 - 1.0) * gap;
    let left = (cx - total / 2.0).clamp(8.0, 692.0 - total);
    (0..k).map(|i| left + i as f64 * (g.width + gap)).map(|x| BoxPx::new(x, g.y1, x + g.width, g.y1 + g.height)).collect()
}

/// a4: cubes alternating between the rows, each overlapping the next by 2 cm.
fn staggered(k: usize, cx: f64, front_first: bool) -> Vec<BoxPx> {
    let step = ROW2.width * (1.0 - A4_OVERLAP_SHARE);
    let total = step * (k as f64 - 1.0) + ROW2.width;
    let left = (cx - total / 2.0).clamp(8.0, 692.0 - total);
    (0..k)
        .map(|i| {
            let g = if (i % 2 == 0) == front_first { ROW2 } else { ROW1 };
            let x = left + i as f64 * step + (ROW2.width - g.width) / 2.0;
            BoxPx::new(x, g.y1, x + g.width, g.y1 + g.height)
        })
        .collect()
}

fn layout(name: String, class: AmbiguityClass, boxes: Vec<BoxPx>, colors: &[&str]) -> Layout {
    Layout { name, class, cubes: boxes.into_iter().zip(colors).map(|(b, c)| (c.to_string(), b)).collect() }
}

/// The 95 configurations of the paper's Table 1: 16 single cubes; for two
/// and three cubes a1 6/4, a2 10/12, a3 10/10, a4 7/20.
pub fn paper_layouts() -> Vec<Layout> {
    let mut out = Vec::new();
    let singles = ["li1", "li5", "li5_2", "m", "m_2", "re1", "re5", "re5_2"];
    for row in [1u8, 2] {
        for (i, pos) in singles.iter().enumerate() {
            let color = if i % 2 == 0 { "green" } else { "red" };
            out.push(layout(format!("o1_r{row}_{pos}"), AmbiguityClass::None, in_a_row(1, row, position_x(pos, row), 0.0), &[color]));
        }
    }
    let rows = |class: AmbiguityClass, k: usize, gap: f64, positions: &[&str], out: &mut Vec<Layout>| {
        let amb = class as usize;
        for row in [1u8, 2] {
            for pos in positions {
                let boxes = in_a_row(k, row, position_x(pos, row), gap);
                out.push(layout(format!("amb{amb}_o{k}_r{row}_{pos}"), class, boxes, &COLORS));
            }
        }
    };
    rows(AmbiguityClass::A1, 2, GAP_A1, &["li5", "m", "re5"], &mut out);
    rows(AmbiguityClass::A1, 3, GAP_A1, &["m", "m_2"], &mut out);
    rows(AmbiguityClass::A2, 2, GAP_A2, &["li1", "li5", "m", "re5", "re1"], &mut out);
    rows(AmbiguityClass::A2, 3, GAP_A2, &["li1", "li5", "m", "m_2", "re5", "re1"], &mut out);
    rows(AmbiguityClass::A3, 2, GAP_A3, &["li1", "li5", "m", "re5", "re1"], &mut out);
    rows(AmbiguityClass::A3, 3, GAP_A3, &["li1", "li5", "m", "re5", "re1"], &mut out);
    for pos in ["li1", "li5", "m_al", "m_ar", "m_as", "re1", "re5"] {
        let front_first = !pos.ends_with("ar");
        out.push(layout(format!("amb4_o2_{pos}"), AmbiguityClass::A4, staggered(2, position_x(pos, 2), front_first), &COLORS));
    }
    for pos in ["li1", "li5", "m", "re5", "re1"] {
        for (mark, front_first) in [("^", false), ("v", true)] {
            for variant in ["", "_2"] {
                let cx = position_x(pos, 2) + if variant.is_empty() { 0.0 } else { 18.0 };
                out.push(layout(format!("amb4_o3_{pos}{variant}_{mark}"), AmbiguityClass::A4, staggered(3, cx, front_first), &COLORS));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_1_counts_and_boxes_inside_the_frame() {
        let l = paper_layouts();
        assert_eq!(l.len(), 95);
        let count = |c: AmbiguityClass, k: usize| l.iter().filter(|x| x.class == c && x.cubes.len() == k).count();
        assert_eq!(count(AmbiguityClass::None, 1), 16);
        assert_eq!((count(AmbiguityClass::A1, 2), count(AmbiguityClass::A1, 3)), (6, 4));
        assert_eq!((count(AmbiguityClass::A2, 2), count(AmbiguityClass::A2, 3)), (10, 12));
        assert_eq!((count(AmbiguityClass::A3, 2), count(AmbiguityClass::A3, 3)), (10, 10));
        assert_eq!((count(AmbiguityClass::A4, 2), count(AmbiguityClass::A4, 3)), (7, 20));
        let frame = BoxPx::new(0.0, 0.0, 700.0, 950.0);
        assert!(l.iter().flat_map(|x| &x.cubes).all(|(_, b)| frame.contains_box(b)));
        let mut names: Vec<&str> = l.iter().map(|x| x.name.as_str()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), 95, "names are unique");
        // a4 cubes overlap horizontally; a1 cubes are 10 cm apart.
        let a4 = l.iter().find(|x| x.name == "amb4_o2_m_al").unwrap();
        assert!(a4.cubes[0].1.x2 > a4.cubes[1].1.x1);
        let a1 = l.iter().find(|x| x.name == "amb1_o2_r1_m").unwrap();
        assert!((a1.cubes[1].1.x1 - a1.cubes[0].1.x2 - GAP_A1).abs() < 1e-9);
    }
}
