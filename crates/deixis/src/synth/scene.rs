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
    /// An open hand, palm to the camera, the four fingers together and
    /// pointing along `dir` (a wide, flat end instead of one finger).
    Flat,
}

/// Everything one frame shows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    pub skin_rgb: [u8; 3],
    pub sleeve_rgb: [u8; 3],
    pub hand: Option<HandPose>,
    /// Further hands (drawn under `hand`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub other_hands: Vec<HandPose>,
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
            other_hands: Vec::new(),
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
        // The first finger is the middle one; index, ring and little finger
        // touch it, shorter (fingers pointing down, palm to the camera), and
        // the thumb stands out sideways.
        HandForm::Flat => [(19.0, 0.8, 0.0), (-19.0, 0.9, 0.0), (-38.0, 0.68, 0.0), (24.0, 0.55, 55.0)]
            .iter()
            .map(|&(offset, len, turn_deg)| {
                let root = base.plus(side.scale(offset * s)).minus(d.scale(if turn_deg > 0.0 { 30.0 * s } else { 0.0 }));
                let (c, sn) = (f64::to_radians(turn_deg).cos(), f64::to_radians(turn_deg).sin());
                let fd = Point::new(d.x * c - d.y * sn, d.x * sn + d.y * c);
                (root, root.plus(fd.scale(finger_len * len)), 10.0 * s)
            })
            .collect(),
        _ => Vec::new(),
    };
    let capsule = |a: Point, b: Point, r: f64| BoxPx::new(a.x.min(b.x) - r, a.y.min(b.y) - r, a.x.max(b.x) + r, a.y.max(b.y) + r);
    let (rx, ry) = (40.0 * s, 50.0 * s);
    let mut bounds = BoxPx::new(palm_c.x - rx, palm_c.y - ry, palm_c.x + rx, palm_c.y + ry)
        .union(&capsule(h.tip, base, 10.0 * s))
        .union(&capsule(knuckle_a, knuckle_b, 16.0 * s))
        .union(&capsule(shoulder, wrist, 36.0 * s));
    for &(a, b, r) in &others {
        bounds = bounds.union(&capsule(a, b, r));
    }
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

/// Renders a scene at the paper's frame size (scene coordinates are pixels).
///
/// Row by row: the background in spans (curtain, torso, table, seams), the
/// cubes over their boxes (the first cube on top), the hand over its bounds,
/// then sensor noise. Each pixel is written by the one shape on top.
pub fn render(scene: &Scene) -> RgbImage {
    render_over(&render_background(scene), scene)
}

/// What does not move: backdrop, table and cubes under the scene's light,
/// without hand or noise. A recording renders it once for all its frames.
pub fn render_background(scene: &Scene) -> RgbImage {
    let (w, h) = (FRAME_WIDTH, FRAME_HEIGHT);
    let mut img = RgbImage::new(w, h);
    // The curtain's folds are sin(a·x + b·y): per-column sines and cosines
    // once, per row by the angle-sum rule, instead of a sine per pixel.
    let cols: Vec<(f32, f32)> = (0..w).map(|x| (x as f64 + 0.5) * 0.045).map(|a| (a.sin() as f32, a.cos() as f32)).collect();
    img.par_chunks_exact_mut(w as usize * 3).enumerate().for_each(|(y, row)| {
        let py = y as f64 + 0.5;
        paint_background(Painter { row: &mut *row, gain: scene.light_gain }, py, &cols);
        for cube in scene.cubes.iter().rev() {
            if py >= cube.bbox.y1 && py <= cube.bbox.y2 {
                for x in span(cube.bbox.x1, cube.bbox.x2, w) {
                    Painter { row: &mut *row, gain: scene.light_gain }.put(x, shade_cube(cube, Point::new(x as f64 + 0.5, py)));
                }
            }
        }
    });
    img
}

/// The hand and the sensor noise of `scene` over its rendered background.
pub fn render_over(background: &RgbImage, scene: &Scene) -> RgbImage {
    let w = FRAME_WIDTH;
    let mut img = background.clone();
    // The other hands first, so `hand` is drawn on top.
    let shapes: Vec<HandShape> = scene.other_hands.iter().chain(&scene.hand).map(hand_shape).collect();
    let seed = (scene.seed ^ (scene.seed >> 32)) as u32;
    img.par_chunks_exact_mut(w as usize * 3).enumerate().for_each(|(y, row)| {
        let py = y as f64 + 0.5;
        for hs in shapes.iter().filter(|hs| py >= hs.bounds.y1 && py <= hs.bounds.y2) {
            for x in span(hs.bounds.x1, hs.bounds.x2, w) {
                if let Some(c) = shade_hand(scene, hs, Point::new(x as f64 + 0.5, py)) {
                    Painter { row: &mut *row, gain: scene.light_gain }.put(x, c);
                }
            }
        }
        add_noise(row, y as u32 * w, seed, scene.noise_sigma);
    });
    img
}

/// A drawn hand as an RGBA sprite over its bounds (the photographic style
/// uses it for the open hands no real frame shows, retextured).
pub fn flat_hand_sprite(pose: &HandPose, skin_rgb: [u8; 3], sleeve_rgb: [u8; 3]) -> crate::synth::photo::Sprite {
    let hs = hand_shape(pose);
    let scene = Scene {
        skin_rgb,
        sleeve_rgb,
        hand: None,
        other_hands: Vec::new(),
        cubes: Vec::new(),
        light_gain: [1.0; 3],
        noise_sigma: 0.0,
        seed: 0,
    };
    let b = hs.bounds;
    let (x1, y1) = (b.x1.floor() as i32, b.y1.floor().max(-2000.0) as i32);
    let (w, h) = (((b.x2.ceil() as i32 - x1).max(1)) as u32, ((b.y2.ceil() as i32 - y1).max(1)) as u32);
    let image = image::RgbaImage::from_fn(w, h, |x, y| {
        let p = Point::new((x1 + x as i32) as f64 + 0.5, (y1 + y as i32) as f64 + 0.5);
        match shade_hand(&scene, &hs, p) {
            Some(c) => image::Rgba([c[0].clamp(0.0, 255.0) as u8, c[1].clamp(0.0, 255.0) as u8, c[2].clamp(0.0, 255.0) as u8, 255]),
            None => image::Rgba([0, 0, 0, 0]),
        }
    });
    crate::synth::photo::Sprite { image, origin_px: [x1, y1] }
}

/// Pixel columns whose centres lie in [x1, x2].
fn span(x1: f64, x2: f64, w: u32) -> std::ops::Range<usize> {
    let a = (x1 - 0.5).ceil().max(0.0) as usize;
    let b = ((x2 - 0.5).floor() + 1.0).clamp(0.0, w as f64) as usize;
    a..b.max(a)
}

/// Writes colours into one row, scaled by the light.
struct Painter<'a> {
    row: &'a mut [u8],
    gain: [f32; 3],
}

impl Painter<'_> {
    #[inline]
    fn put(&mut self, x: usize, c: [f32; 3]) {
        let lit = self.lit(c);
        self.row[3 * x..3 * x + 3].copy_from_slice(&lit);
    }

    /// A colour under the scene's light, as stored.
    #[inline]
    fn lit(&self, c: [f32; 3]) -> [u8; 3] {
        std::array::from_fn(|k| (c[k] * self.gain[k]).clamp(0.0, 255.0) as u8)
    }
}

/// Curtain and torso above the table's far edge (slightly curved), the
/// table below with its seams: two lines converging to a vanishing point
/// above the frame, and one across.
fn paint_background(mut p: Painter, py: f64, cols: &[(f32, f32)]) {
    let w = cols.len();
    let (sb, cb) = ((py * 0.01).sin() as f32, (py * 0.01).cos() as f32);
    // Table where |x − 350| < 350·sqrt((y − top) / 6).
    let table = if py < TABLE_TOP_Y {
        0..0
    } else {
        span(350.0 - 350.0 * ((py - TABLE_TOP_Y) / 6.0).sqrt(), 350.0 + 350.0 * ((py - TABLE_TOP_Y) / 6.0).sqrt(), w as u32)
    };
    let k = 1.0 - 0.1 * ((py - TABLE_TOP_Y) / 635.0) as f32;
    let table_rgb = if (py - 470.0).abs() < 1.2 { [25.0, 45.0, 90.0] } else { [40.0 * k, 95.0 * k, 190.0 * k] };
    // Curtain everywhere first, then the torso and table spans over it.
    let g = p.gain;
    let (base, amp) = ([226.0 * g[0], 226.0 * g[1], 230.0 * g[2]], [8.0 * g[0], 8.0 * g[1], 8.0 * g[2]]);
    // `as` saturates and maps NaN to 0, so a scenario's huge or NaN gains
    // give black or white pixels, never undefined behaviour.
    let level = |v: f32| v.clamp(0.0, 255.0) as u8;
    for (px, &(sa, ca)) in p.row.chunks_exact_mut(3).zip(cols) {
        let fold = sa * cb + ca * sb;
        px[0] = level(base[0] + amp[0] * fold);
        px[1] = level(base[1] + amp[1] * fold);
        px[2] = level(base[2] + amp[2] * fold);
    }
    let fill = |p: &mut Painter, xs: std::ops::Range<usize>, c: [f32; 3]| {
        let lit = p.lit(c);
        p.row[3 * xs.start..3 * xs.end].chunks_exact_mut(3).for_each(|px| px.copy_from_slice(&lit));
    };
    if py < 300.0 {
        fill(&mut p, span(210.0, 450.0, w as u32), [28.0, 28.0, 34.0]);
    }
    fill(&mut p, table.clone(), table_rgb);
    if !table.is_empty() {
        let vp = Point::new(350.0, -400.0);
        for bx in [130.0, 570.0] {
            let slope = (bx - vp.x) / (950.0 - vp.y);
            let (cx, half) = (vp.x + slope * (py - vp.y), 1.5 * (1.0 + slope * slope).sqrt());
            for x in span(cx - half, cx + half, w as u32).filter(|x| table.contains(x)) {
                p.put(x, [25.0, 45.0, 90.0]);
            }
        }
    }
}

/// The sum of two 16-bit uniforms from one 32-bit hash of `index ^ seed`,
/// centred: −65536..65534, triangular.
#[inline]
pub(crate) fn noise_sum(index: u32, seed: u32) -> i32 {
    let mut h = index ^ seed;
    h = (h ^ (h >> 16)).wrapping_mul(0x85eb_ca6b);
    h = (h ^ (h >> 13)).wrapping_mul(0xc2b2_ae35);
    h ^= h >> 16;
    ((h >> 16) + (h & 0xffff)) as i32 - 65536
}

/// [`noise_sum`] times `k`, over 2^24: in i64, since for σ above about 53
/// levels the product leaves i32 (the result itself stays within ±2^18).
#[inline]
pub(crate) fn scaled_noise(index: u32, seed: u32, k: i32) -> i32 {
    ((noise_sum(index, seed) as i64 * k as i64) >> 24) as i32
}

/// Sensor noise: the sum of two uniforms from one 32-bit hash per pixel,
/// rounded to whole levels and added to all three channels. Two plain loops
/// (noise per pixel, then per byte) so both vectorise.
fn add_noise(row: &mut [u8], first_pixel: u32, seed: u32, sigma: f32) {
    // (u1 + u2 − 1)·2.45σ with u in 16-bit fixed point: n = (s − 65536)·k >> 24.
    let k = (sigma * 2.45 * 256.0) as i32;
    let mut noise = [0i16; FRAME_WIDTH as usize];
    for (i, n) in noise.iter_mut().enumerate().take(row.len() / 3) {
        // |n| ≤ 625 for σ ≤ 255 (the scenario's limit): the clamp only guards the cast.
        *n = scaled_noise(first_pixel + i as u32, seed, k).clamp(-1024, 1024) as i16;
    }
    for (px, &n) in row.chunks_exact_mut(3).zip(&noise) {
        px[0] = (px[0] as i16 + n).clamp(0, 255) as u8;
        px[1] = (px[1] as i16 + n).clamp(0, 255) as u8;
        px[2] = (px[2] as i16 + n).clamp(0, 255) as u8;
    }
}

fn shade_hand(scene: &Scene, h: &HandShape, p: Point) -> Option<[f32; 3]> {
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
