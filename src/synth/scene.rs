//! Renders the paper's scene: white curtain, blue table in perspective with
//! its seams, a person's dark torso, a sleeved arm and a skin-coloured hand
//! whose index finger points down, and shaded cubes with pips.

use image::RgbImage;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::geometry::{BoxPx, Point};

/// Frame size of the paper's crops.
pub const FRAME_WIDTH: u32 = 700;
pub const FRAME_HEIGHT: u32 = 950;
/// The table's far edge in the frame (the real crops: about y = 310).
pub const TABLE_TOP_Y: f64 = 315.0;

/// One cube: its colour name, RGB and the box it covers in the frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cube {
    pub color: String,
    pub rgb: [u8; 3],
    #[serde(rename = "box")]
    pub bbox: BoxPx,
}

/// The pointing hand: fingertip, the direction the finger points (unit,
/// image coordinates) and its size.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HandPose {
    pub tip: Point,
    pub dir: Point,
    /// 1.0 is the size in the real frames (finger about 90 px long).
    pub scale: f64,
    pub shape: HandForm,
}

/// What the hand does with its fingers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HandForm {
    /// Index finger extended, the others curled.
    Pointing,
    /// All fingers curled.
    Fist,
    /// All five fingers extended and spread.
    Open,
}

/// Everything one frame shows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    pub skin_rgb: [u8; 3],
    pub sleeve_rgb: [u8; 3],
    pub hand: Option<HandPose>,
    pub cubes: Vec<Cube>,
    /// Per-channel gain of the light (a yellow cast lowers blue).
    pub light_gain: [f32; 3],
    /// Standard deviation of the sensor noise, in 8-bit levels.
    pub noise_sigma: f32,
    pub seed: u64,
}

impl Scene {
    /// The scene of the real frames: one hand pointing at the middle cube.
    pub fn sample() -> Scene {
        let cube =
            |color: &str, rgb: [u8; 3], x: f64, y: f64| Cube { color: color.into(), rgb, bbox: BoxPx::new(x, y, x + 88.0, y + 98.0) };
        Scene {
            skin_rgb: [222, 160, 130],
            sleeve_rgb: [70, 72, 78],
            hand: Some(HandPose { tip: Point::new(300.0, 470.0), dir: Point::new(0.0, 1.0), scale: 1.0, shape: HandForm::Pointing }),
            cubes: vec![
                cube("red", [200, 45, 35], 140.0, 500.0),
                cube("yellow", [235, 200, 30], 256.0, 560.0),
                cube("green", [60, 160, 45], 430.0, 495.0),
            ],
            light_gain: [1.0, 1.0, 1.0],
            noise_sigma: 2.0,
            seed: 1,
        }
    }
}

/// Distance from `p` to the segment `a–b`.
fn segment_dist(p: Point, a: Point, b: Point) -> f64 {
    let ab = b.minus(a);
    let t = (p.minus(a).dot(ab) / ab.dot(ab).max(1e-12)).clamp(0.0, 1.0);
    p.dist(a.plus(ab.scale(t)))
}

/// A cheap deterministic hash → [0, 1).
fn hash01(mut x: u64) -> f32 {
    x ^= x >> 33;
    x = x.wrapping_mul(0xff51afd7ed558ccd);
    x ^= x >> 33;
    x = x.wrapping_mul(0xc4ceb9fe1a85ec53);
    x ^= x >> 33;
    (x >> 40) as f32 / (1u64 << 24) as f32
}

/// The hand's parts in frame coordinates.
struct HandShape {
    finger: (Point, Point, f64),
    /// Further extended fingers of an open hand.
    others: Vec<(Point, Point, f64)>,
    /// A conservative bounding box: pixels outside are never hand.
    bounds: BoxPx,
    palm: (Point, f64, f64),
    knuckles: (Point, Point, f64),
    arm: (Point, Point, f64),
    sleeve_end_y: f64,
}

fn hand_shape(h: &HandPose) -> HandShape {
    let s = h.scale;
    let d = h.dir.scale(1.0 / h.dir.norm().max(1e-9));
    let side = Point::new(-d.y, d.x);
    let finger_len = if h.shape == HandForm::Fist { 20.0 * s } else { 95.0 * s };
    let base = h.tip.minus(d.scale(finger_len));
    let palm_c = base.minus(d.scale(38.0 * s)).plus(side.scale(-12.0 * s));
    let knuckle_a = base.plus(side.scale(-8.0 * s)).minus(d.scale(5.0 * s));
    let knuckle_b = base.plus(side.scale(-40.0 * s)).minus(d.scale(12.0 * s));
    let wrist = palm_c.minus(d.scale(45.0 * s));
    let shoulder = Point::new(wrist.x - 60.0 * s, -60.0);
    let others: Vec<(Point, Point, f64)> = match h.shape {
        HandForm::Open => [(-18.0, 0.93, -8.0), (-36.0, 0.85, -18.0), (-52.0, 0.7, -30.0), (22.0, 0.55, 45.0)]
            .iter()
            .map(|&(offset, len, turn_deg)| {
                let root = base.plus(side.scale(offset * s)).minus(d.scale(6.0 * s));
                let (c, sn) = (f64::to_radians(turn_deg).cos(), f64::to_radians(turn_deg).sin());
                let fd = Point::new(d.x * c - d.y * sn, d.x * sn + d.y * c);
                (root, root.plus(fd.scale(finger_len * len)), 9.5 * s)
            })
            .collect(),
        _ => Vec::new(),
    };
    let reach = finger_len + 160.0 * s;
    let bounds = BoxPx::new(h.tip.x - reach, -100.0, h.tip.x + reach, h.tip.y.max(wrist.y) + reach * 0.6);
    HandShape {
        others,
        bounds,
        finger: (h.tip.minus(d.scale(9.0 * s)), base, 10.0 * s),
        palm: (palm_c, 40.0 * s, 50.0 * s),
        knuckles: (knuckle_a, knuckle_b, 16.0 * s),
        arm: (shoulder, wrist, 36.0 * s),
        sleeve_end_y: wrist.y - 30.0 * s,
    }
}

/// Renders a scene at the paper's frame size.
pub fn render(scene: &Scene) -> RgbImage {
    render_sized(scene, FRAME_WIDTH, FRAME_HEIGHT)
}

/// Renders a scene at any size (coordinates stay in 700×950 units).
pub fn render_sized(scene: &Scene, width: u32, height: u32) -> RgbImage {
    let mut img = RgbImage::new(width, height);
    let shape = scene.hand.as_ref().map(hand_shape);
    let (sx, sy) = (FRAME_WIDTH as f64 / width as f64, FRAME_HEIGHT as f64 / height as f64);
    img.par_chunks_exact_mut(width as usize * 3).enumerate().for_each(|(y, row)| {
        for (x, px) in row.chunks_exact_mut(3).enumerate() {
            let p = Point::new((x as f64 + 0.5) * sx, (y as f64 + 0.5) * sy);
            let base = shade(scene, shape.as_ref(), p);
            let n = (y as u64) << 32 | x as u64 ^ scene.seed.wrapping_mul(0x9e3779b97f4a7c15);
            let noise = (hash01(n) + hash01(n ^ 0xabcdef) - 1.0) * scene.noise_sigma * 2.45;
            for c in 0..3 {
                px[c] = (base[c] * scene.light_gain[c] + noise).clamp(0.0, 255.0) as u8;
            }
        }
    });
    img
}

fn shade(scene: &Scene, hand: Option<&HandShape>, p: Point) -> [f32; 3] {
    if let Some(h) = hand {
        if let Some(c) = shade_hand(scene, h, p) {
            return c;
        }
    }
    for cube in &scene.cubes {
        if cube.bbox.contains(p) {
            return shade_cube(cube, p);
        }
    }
    if p.y < TABLE_TOP_Y + 6.0 * ((p.x - 350.0) / 350.0).powi(2) {
        return shade_backdrop(p);
    }
    shade_table(p)
}

fn shade_hand(scene: &Scene, h: &HandShape, p: Point) -> Option<[f32; 3]> {
    if !h.bounds.contains(p) {
        return None;
    }
    let skin = scene.skin_rgb.map(f32::from);
    let (fa, fb, fr) = h.finger;
    let (pc, prx, pry) = h.palm;
    let palm_q = ((p.x - pc.x) / prx).powi(2) + ((p.y - pc.y) / pry).powi(2);
    let (ka, kb, kr) = h.knuckles;
    let (aa, ab, ar) = h.arm;
    let on_arm = segment_dist(p, aa, ab) < ar;
    if on_arm && p.y < h.sleeve_end_y {
        return Some(scene.sleeve_rgb.map(f32::from));
    }
    let d_f = h.others.iter().map(|&(a, b, r)| segment_dist(p, a, b) * fr / r).fold(segment_dist(p, fa, fb), f64::min);
    let in_hand = d_f < fr || palm_q < 1.0 || segment_dist(p, ka, kb) < kr || on_arm;
    if !in_hand {
        return None;
    }
    // Rounder edges are darker; the finger's side is lit from the left.
    let edge = if d_f < fr { (d_f / fr) as f32 } else { palm_q.sqrt().min(1.0) as f32 };
    let k = 1.0 - 0.22 * edge * edge;
    Some(skin.map(|c| c * k))
}

fn shade_cube(cube: &Cube, p: Point) -> [f32; 3] {
    let b = &cube.bbox;
    let (u, v) = ((p.x - b.x1) / b.width(), (p.y - b.y1) / b.height());
    let top = v < 0.18;
    let mut k = if top { 1.08 } else { 0.92 - 0.12 * u as f32 };
    // Pips: three dimples on the front face.
    let pips = [(0.3, 0.45), (0.5, 0.62), (0.7, 0.8)];
    if !top && pips.iter().any(|&(px, py)| (u - px).powi(2) + (v - py).powi(2) < 0.005) {
        k *= 0.8;
    }
    cube.rgb.map(|c| (c as f32 * k).min(255.0))
}

fn shade_backdrop(p: Point) -> [f32; 3] {
    // Dark torso behind the arm, white curtain with soft folds elsewhere.
    if (p.x - 330.0).abs() < 120.0 && p.y < 300.0 {
        return [28.0, 28.0, 34.0];
    }
    let fold = (p.x * 0.045 + p.y * 0.01).sin() as f32 * 8.0;
    [226.0 + fold, 226.0 + fold, 230.0 + fold]
}

fn shade_table(p: Point) -> [f32; 3] {
    // Seams: two lines converging to a vanishing point above the frame, one across.
    let vp = Point::new(350.0, -400.0);
    let seam =
        [Point::new(130.0, 950.0), Point::new(570.0, 950.0)].iter().any(|&b| segment_dist(p, vp, b) < 1.5) || (p.y - 470.0).abs() < 1.2;
    if seam {
        return [25.0, 45.0, 90.0];
    }
    let k = 1.0 - 0.1 * ((p.y - TABLE_TOP_Y) / 635.0) as f32;
    [40.0 * k, 95.0 * k, 190.0 * k]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_frame_shows_hand_cubes_and_table() {
        let scene = Scene::sample();
        let img = render(&scene);
        assert_eq!(img.dimensions(), (FRAME_WIDTH, FRAME_HEIGHT));
        let at = |x: u32, y: u32| img.get_pixel(x, y).0;
        assert!(at(300, 440)[0] > 150, "finger is skin-coloured: {:?}", at(300, 440));
        assert!(at(300, 610)[0] > 180 && at(300, 610)[2] < 80, "yellow cube");
        assert!(at(650, 900)[2] > 120 && at(650, 900)[0] < 80, "blue table");
        assert!(at(650, 50)[0] > 200, "white curtain");
        assert_eq!(render(&scene), img, "rendering is deterministic");
    }
}
