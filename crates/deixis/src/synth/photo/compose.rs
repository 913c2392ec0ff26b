//! Photographic frames of a scenario: the real plate of its camera under
//! the recording's light, real cube crops at the layout's boxes, and the
//! real hand and sleeve, turned to the gesture's direction, with its shadow
//! on the table, motion blur while it moves, exposure drift and noise.
//!
//! Everything that does not change between frames is prepared once per
//! recording; a frame is a copy, a few sprite blits and one pass for light
//! and noise.

use image::{RgbImage, RgbaImage};

use super::assets::{HandMeta, PhotoAssets};
use super::sprite::{alpha_spans, blit_over, blurred_alpha, shade_under, transformed, transformed_with_cuts, Sprite, Turned};
use crate::geometry::Point;
use crate::synth::gesture::{GestureKind, Scenario};
use crate::synth::light::{apply_luts, luts, LightCondition};
use crate::synth::photo::PLATES;
use crate::synth::scene::{flat_hand_sprite, scaled_noise, HandForm, HandPose, FRAME_WIDTH};

/// The arm's shadow: where it falls from the hand at the hold (measured on
/// frame0's plate residue: about 55 px to the right), and how dark.
const SHADOW_OFFSET_PX: [f64; 2] = [55.0, 8.0];
const SHADOW_STRENGTH: f32 = 0.3;

/// A gesture's hand in its three stages of finger extension, placed with
/// the fingertip on the gesture's hold tip.
struct GestureSprites {
    hold_tip: Point,
    /// Fist, finger half out, finger out (open hands: the same sprite thrice).
    stages: [Sprite; 3],
    /// The stages' and the shadow's [`alpha_spans`].
    stage_spans: [Vec<[usize; 2]>; 3],
    shadow: Sprite,
    shadow_spans: Vec<[usize; 2]>,
    /// The second hand: the same at its own hold tip.
    other: Option<Box<GestureSprites>>,
}

/// What a recording's frames share.
pub struct Prepared {
    background: RgbImage,
    table: &'static [bool],
    gestures: Vec<GestureSprites>,
    /// Noise per byte (the same on a pixel's three channels), a frame and a
    /// half long: each frame reads it from its own offset (one hash per
    /// pixel per recording, not per frame).
    noise: Vec<i8>,
}

/// Sensor noise: the sum of two uniforms from one 32-bit hash per pixel,
/// scaled to `sigma` levels (as the flat style's).
fn noise_table(len: usize, seed: u64, sigma: f32) -> Vec<i8> {
    let amp = (sigma * 2.45 * 256.0) as i32;
    let seed = (seed ^ (seed >> 32)) as u32;
    // Filled in place: collecting a flat map pushed byte by byte.
    let mut out = vec![0i8; 3 * len];
    for (i, px) in (0..len as u32).zip(out.chunks_exact_mut(3)) {
        px.fill(scaled_noise(i, seed, amp).clamp(-127, 127) as i8);
    }
    out
}

fn light_rgba(img: &mut RgbaImage, luts: &[[u8; 256]; 3]) {
    for p in img.pixels_mut() {
        for k in 0..3 {
            p.0[k] = luts[k][p.0[k] as usize];
        }
    }
}

/// Prepares `s` (photo style) from `assets`.
pub fn prepare(s: &Scenario, assets: &'static PhotoAssets) -> Prepared {
    let cam = &s.camera;
    let plate = cam.plate.min(assets.plates.len() - 1);
    let luts = luts(&LightCondition { name: "scenario", kelvin: cam.kelvin, exposure: cam.exposure, stress: false });
    let mut background = assets.plates[plate].clone();
    // Cubes, the first on top; each from the crop of its colour taken
    // nearest its position, so shading and lens distortion fit.
    for cube in s.cubes.iter().rev() {
        let best = assets
            .meta
            .cubes
            .iter()
            .enumerate()
            .filter(|(_, m)| m.color == cube.color)
            .min_by(|a, b| a.1.bbox.center().dist(cube.bbox.center()).total_cmp(&b.1.bbox.center().dist(cube.bbox.center())));
        if let Some((i, m)) = best {
            let scale = (cube.bbox.area() / m.bbox.area().max(1.0)).sqrt();
            let src = &assets.cubes[i];
            let pivot = m.bbox.center().minus(Point::new(src.origin_px[0] as f64, src.origin_px[1] as f64));
            let placed = transformed(&src.image, pivot, cube.bbox.center(), 0.0, scale);
            blit_over(&mut background, &placed, &alpha_spans(&placed), [0, 0], 1.0, 256);
        }
    }
    apply_luts(&mut background, &luts);
    let hand = &assets.hands[plate];
    let meta = &assets.meta.hands[plate];
    // The other arm is another frame's, mirrored: a left arm from a right one.
    let other_plate = (plate + PLATES / 2) % PLATES;
    let other_hand = mirrored(&assets.hands[other_plate]);
    let other_meta = mirrored_meta(&assets.meta.hands[other_plate]);
    let gestures = s
        .gestures
        .iter()
        .map(|g| {
            let mut sprites = gesture_sprites(s, g.kind, g.tip, g.dir, hand, meta, &luts);
            sprites.other = g
                .other_tip
                .map(|o| Box::new(gesture_sprites(s, g.kind, o, Point::new(-g.dir.x, g.dir.y), &other_hand, &other_meta, &luts)));
            sprites
        })
        .collect();
    let pixels = (background.width() * background.height()) as usize;
    let noise = noise_table(pixels + pixels / 2, s.seed, cam.noise_sigma);
    debug_assert_eq!(noise.len(), 3 * (pixels + pixels / 2));
    Prepared { background, table: &assets.table[plate], gestures, noise }
}

/// The hand of one gesture turned to its direction, at its three stages.
fn gesture_sprites(
    s: &Scenario,
    kind: GestureKind,
    tip: Point,
    dir: Point,
    hand: &Sprite,
    meta: &HandMeta,
    luts: &[[u8; 256]; 3],
) -> GestureSprites {
    let scale = s.look.hand_scale;
    let open = matches!(kind, GestureKind::OpenHand | GestureKind::Wave);
    let mut stages = if open {
        let (skin, sleeve) = sampled_colours(hand, meta);
        let pose = HandPose { tip, dir, scale, shape: HandForm::Open };
        let sprite = textured(flat_hand_sprite(&pose, skin, sleeve), hand, meta, sleeve);
        let spans = alpha_spans(&sprite);
        let turned: Turned = (sprite, spans);
        [turned.clone(), turned.clone(), turned]
    } else {
        let angle = dir.y.atan2(dir.x) - meta.finger_dir.y.atan2(meta.finger_dir.x);
        let pivot = meta.tip_px.minus(Point::new(hand.origin_px[0] as f64, hand.origin_px[1] as f64));
        // The finger cut at a fraction of the way from the knuckles to the
        // tip: the sprite's first row below that line.
        let cut = |fraction: f64| {
            let from_y = meta.knuckle_y_px + 3.0 + fraction * (meta.tip_px.y - meta.knuckle_y_px - 3.0);
            (0..hand.image.height()).find(|&y| (y as i32 + hand.origin_px[1]) as f64 > from_y).unwrap_or(hand.image.height())
        };
        let turned = transformed_with_cuts(&hand.image, pivot, tip, angle, scale, &[cut(0.0), cut(0.5)]);
        <[Turned; 3]>::try_from(turned).unwrap_or_else(|_| unreachable!("two cut copies and the whole sprite"))
    };
    for (st, _) in &mut stages {
        light_rgba(&mut st.image, luts);
    }
    let [(a, a_spans), (b, b_spans), (c, c_spans)] = stages;
    let shadow = blurred_alpha(&c, 7);
    let shadow_spans = alpha_spans(&shadow);
    GestureSprites { hold_tip: tip, stages: [a, b, c], stage_spans: [a_spans, b_spans, c_spans], shadow, shadow_spans, other: None }
}

/// `s` flipped left to right about the frame's vertical centre line.
fn mirrored(s: &Sprite) -> Sprite {
    let image = image::imageops::flip_horizontal(&s.image);
    Sprite { origin_px: [FRAME_WIDTH as i32 - s.origin_px[0] - s.image.width() as i32, s.origin_px[1]], image }
}

fn mirrored_meta(m: &HandMeta) -> HandMeta {
    let w = FRAME_WIDTH as f64;
    HandMeta {
        tip_px: Point::new(w - m.tip_px.x, m.tip_px.y),
        finger_dir: Point::new(-m.finger_dir.x, m.finger_dir.y),
        sleeve_top_x_px: w - m.sleeve_top_x_px,
        arm_slope: -m.arm_slope,
        ..m.clone()
    }
}

/// Mean skin (the hand between its top and the knuckles) and sleeve (the
/// rows above the hand) of a real hand sprite.
fn sampled_colours(hand: &Sprite, meta: &HandMeta) -> ([u8; 3], [u8; 3]) {
    let top_y = meta.knuckle_y_px - 90.0;
    let (mut skin, mut sleeve) = (([0f64; 3], 0f64), ([0f64; 3], 0f64));
    for (_, y, p) in hand.image.enumerate_pixels() {
        if p.0[3] < 250 {
            continue;
        }
        let fy = (y as i32 + hand.origin_px[1]) as f64;
        let acc = if fy > top_y && fy < meta.knuckle_y_px {
            &mut skin
        } else if fy < top_y - 40.0 {
            &mut sleeve
        } else {
            continue;
        };
        (0..3).for_each(|k| acc.0[k] += p.0[k] as f64);
        acc.1 += 1.0;
    }
    let mean = |a: ([f64; 3], f64), d: [u8; 3]| if a.1 > 0.0 { a.0.map(|v| (v / a.1) as u8) } else { d };
    (mean(skin, [222, 160, 130]), mean(sleeve, [70, 72, 78]))
}

/// A drawn hand given the real hand's skin texture: each skin pixel's level
/// follows a third of the real palm's relative luma at the same place, the
/// 32 px patch mirrored at its edges so that no seams show. The sleeve
/// (exactly `sleeve`, unshaded) keeps its colour.
fn textured(mut drawn: Sprite, hand: &Sprite, meta: &HandMeta, sleeve: [u8; 3]) -> Sprite {
    let tile_y0 = ((meta.knuckle_y_px - 60.0) as i32 - hand.origin_px[1]).max(0) as u32;
    let tile: Vec<f32> = (0..32u32)
        .flat_map(|y| (0..32u32).map(move |x| (x, y)))
        .map(|(x, y)| {
            let cx = (hand.image.width() / 2).saturating_sub(16) + x;
            let p = hand.image.get_pixel(cx.min(hand.image.width() - 1), (tile_y0 + y).min(hand.image.height() - 1)).0;
            0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32
        })
        .collect();
    let mean = tile.iter().sum::<f32>() / tile.len() as f32;
    let fold = |v: u32| if v % 64 < 32 { v % 64 } else { 63 - v % 64 };
    for (x, y, p) in drawn.image.enumerate_pixels_mut() {
        if p.0[3] == 0 || [p.0[0], p.0[1], p.0[2]] == sleeve {
            continue;
        }
        let k = 1.0 + (tile[(fold(y) * 32 + fold(x)) as usize] / mean.max(1.0) - 1.0) / 3.0;
        for c in 0..3 {
            p.0[c] = (p.0[c] as f32 * k).clamp(0.0, 255.0) as u8;
        }
    }
    drawn
}

/// Frame `n` of `s`.
pub fn render(s: &Scenario, p: &Prepared, n: usize) -> RgbImage {
    let gain = drift_gain(s, n);
    let mut img = lit_background(p, gain, n);
    if let Some(h) = s.hand_at(n) {
        let g = &p.gestures[h.gesture];
        let stage = match (h.pose.shape, h.progress) {
            (HandForm::Pointing | HandForm::Open | HandForm::Flat, _) => 2,
            (HandForm::Fist, t) if t > 0.4 && s.gestures[h.gesture].kind == GestureKind::Point => 1,
            (HandForm::Fist, _) => 0,
        };
        let previous = n.checked_sub(1).and_then(|m| s.hand_at(m)).filter(|o| o.gesture == h.gesture);
        // The other hand first, so the first one is on top.
        if let (Some(og), Some(other)) = (&g.other, h.other) {
            let before = previous.and_then(|o| o.other).map_or(other.tip, |o| o.tip);
            draw_hand(&mut img, p, s, og, stage, other.tip, before, h.progress, gain);
        }
        let before = previous.map_or(h.pose.tip, |o| o.pose.tip);
        draw_hand(&mut img, p, s, g, stage, h.pose.tip, before, h.progress, gain);
    }
    img
}

/// One hand with its shadow, smeared over its move from `before` to `tip`.
#[allow(clippy::too_many_arguments)]
fn draw_hand(
    img: &mut RgbImage,
    p: &Prepared,
    s: &Scenario,
    g: &GestureSprites,
    stage: usize,
    tip: Point,
    before: Point,
    progress: f64,
    gain: i16,
) {
    let offset_of = |tip: Point| [(tip.x - g.hold_tip.x).round() as i32, (tip.y - g.hold_tip.y).round() as i32];
    let t = progress as f32;
    let at = offset_of(tip);
    let shadow_shift = [at[0] + (SHADOW_OFFSET_PX[0] * (2.0 - progress)) as i32, at[1] + SHADOW_OFFSET_PX[1] as i32];
    shade_under(img, &g.shadow, &g.shadow_spans, shadow_shift, SHADOW_STRENGTH * t * t, p.table);
    let motion = tip.minus(before);
    // Exposure of about a frame: the hand smears over its last move.
    let steps = if s.camera.motion_blur { (motion.norm() / 3.0).ceil().clamp(1.0, 6.0) as usize } else { 1 };
    for k in 0..steps {
        let f = if steps == 1 { 0.0 } else { 1.0 - k as f64 / (steps - 1) as f64 };
        let at = offset_of(tip.minus(motion.scale(f)));
        blit_over(img, &g.stages[stage], &g.stage_spans[stage], at, 1.0 / (k + 1) as f32, gain as u16);
    }
}

/// The exposure drift of frame `n` as a gain on stored (sRGB) levels in
/// 8.8 fixed point: a drift of a few percent is within a level of the
/// linear-light gain.
fn drift_gain(s: &Scenario, n: usize) -> i16 {
    let cam = &s.camera;
    let phase = (s.seed % 1000) as f64 / 1000.0 * std::f64::consts::TAU;
    let k = 1.0 + cam.drift * (std::f64::consts::TAU * n as f64 / cam.drift_period_frames + phase).sin();
    // Camera::validate bounds the drift to 0.5: the gain stays in 256 ± 127.
    (k.powf(1.0 / 2.2) * 256.0).round().clamp(129.0, 383.0) as i16
}

/// The background under the frame's drift, with sensor noise, in one pass
/// from the prepared background (the hand sprites carry their own real noise).
fn lit_background(p: &Prepared, gain: i16, n: usize) -> RgbImage {
    let (w, h) = p.background.dimensions();
    let bytes = p.background.as_raw().len();
    let start = 3 * ((n.wrapping_mul(0x9E37_79B9) >> 7) % ((p.noise.len() - bytes) / 3 + 1));
    let noise = &p.noise[start..start + bytes];
    let out = lit(p.background.as_raw(), noise, gain - 256);
    RgbImage::from_raw(w, h, out).unwrap_or_else(|| unreachable!("the buffer has the background's size"))
}

crate::vision::simd::avx2_build! {
    /// `v + v·δ/256 + z` per byte, in 16 bits (|v·δ| ≤ 255·127 fits); built
    /// for AVX2 (integer arithmetic: the same bytes).
    fn lit(background: &[u8], noise: &[i8], delta: i16) -> Vec<u8> = lit_body, features = "avx2"
}

#[inline(always)]
fn lit_body(background: &[u8], noise: &[i8], delta: i16) -> Vec<u8> {
    background.iter().zip(noise).map(|(&v, &z)| (v as i16 + ((v as i16 * delta) >> 8) + z as i16).clamp(0, 255) as u8).collect()
}
