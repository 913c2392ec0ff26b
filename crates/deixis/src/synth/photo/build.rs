//! Builds the photographic assets from real frames of one camera setup:
//! a plate per frame with the arm, hand and cubes removed, the hand and
//! sleeve of each frame as a sprite, and every cube the detector finds
//! untouched by the hand as a sprite.
//!
//! The removed pixels are filled with the per-pixel median of the other
//! frames where those pixels show the bare scene, after each frame's
//! exposure is brought to the set's mean.

use std::path::{Path, PathBuf};

use image::{GrayImage, RgbImage, RgbaImage};
use rayon::prelude::*;

use super::assets::{AssetMeta, AtlasRect, CubeMeta, HandMeta, PlateMeta, META_FORMAT, META_VERSION};
use crate::geometry::{BoxPx, Point};
use crate::imageio::{file_name, load_max_channel, load_rgb};
use crate::params::Params;
use crate::pipeline::Analyzer;
use crate::vision::mask::BitMask;
use crate::vision::regions::regions;
use crate::vision::skin::builtin_model;

/// One real frame with its hand-drawn skin mask and the cubes found on it.
pub struct RealFrame {
    pub name: String,
    pub image: RgbImage,
    /// The mask file's brightest channel (skin over 127; soft at the edge).
    pub mask: GrayImage,
    pub cubes: Vec<RealCube>,
}

pub struct RealCube {
    pub color: String,
    pub bbox: BoxPx,
    /// The detector's cleaned colour mask (whole frame).
    pub mask: BitMask,
}

/// Real frames that cannot make assets; each names the frame or mask file.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    #[error(transparent)]
    Image(#[from] crate::imageio::ImageIoError),
    #[error("{mask}: the mask of {frame}: {source}")]
    Mask { mask: String, frame: String, source: crate::imageio::ImageIoError },
    #[error("no real frames were given")]
    NoFrames,
    #[error("{frame}: frame and mask must both be {width}×{height}")]
    Size { frame: String, width: u32, height: u32 },
    #[error("{frame}: the mask has no skin")]
    NoSkin { frame: String },
}

/// The frames `images` with their masks (same file name in `masks_dir`) and
/// the cubes the default pipeline finds on them, with their raw colour masks.
pub fn load_real_frames(images: &[PathBuf], masks_dir: &Path) -> Result<Vec<RealFrame>, BuildError> {
    let analyzer = Analyzer::new(Params::default(), builtin_model());
    let colors = &analyzer.params().objects.colors;
    images
        .par_iter()
        .map(|path| {
            let name = file_name(path);
            let mask_path = masks_dir.join(&name);
            let image = load_rgb(path)?;
            let mask = load_max_channel(&mask_path).map_err(|source| BuildError::Mask {
                mask: mask_path.display().to_string(),
                frame: name.clone(),
                source,
            })?;
            let raw = analyzer.color_pass().masks(&image);
            let cubes = analyzer
                .analyze(&image, &[])
                .objects
                .into_iter()
                .filter_map(|o| {
                    let i = colors.iter().position(|c| c.name == o.color)?;
                    Some(RealCube { color: o.color, bbox: o.bbox, mask: raw[i].clone() })
                })
                .collect();
            Ok(RealFrame { name, image, mask, cubes })
        })
        .collect()
}

/// What [`build`] makes: plates, the two atlases and their description.
pub struct Built {
    pub plates: Vec<RgbImage>,
    pub hands_atlas: RgbaImage,
    pub cubes_atlas: RgbaImage,
    pub meta: AssetMeta,
}

/// Margins of what is removed from a plate, in pixels.
const HAND_MARGIN_PX: u32 = 30;
const CUBE_MARGIN_PX: f64 = 14.0;
/// Cubes cast their shadow down and to the right (the real frames): the
/// margin is wider there.
const CUBE_SHADOW_MARGIN_PX: f64 = 30.0;
/// Half-width of the corridor above the hand that holds the sleeve.
const SLEEVE_HALF_WIDTH_PX: f64 = 70.0;
/// The arm's shadow falls to the right of the hand (seen on frame0).
const SHADOW_SHIFT_PX: i64 = 55;
/// Sleeve matte: colour distance to the bare scene from which a pixel is
/// wholly sleeve, and below which it is none.
const MATTE_LO: f32 = 18.0;
const MATTE_HI: f32 = 45.0;
/// The curtain is bright and the sleeve grey: in the corridor, a pixel
/// darker than the first luma is sleeve, one brighter than the second is not.
const SLEEVE_LUMA: [f32; 2] = [150.0, 185.0];

/// Builds the assets; `source` names where the frames came from.
pub fn build(frames: &[RealFrame], source: &str) -> Result<Built, BuildError> {
    let first = frames.first().ok_or(BuildError::NoFrames)?;
    let (w, h) = first.image.dimensions();
    for f in frames {
        if f.image.dimensions() != (w, h) || f.mask.dimensions() != (w, h) {
            return Err(BuildError::Size { frame: f.name.clone(), width: w, height: h });
        }
    }
    let hands: Vec<HandGeometry> = frames.iter().map(hand_geometry).collect::<Result<_, _>>()?;
    let excluded: Vec<Vec<bool>> = frames.iter().zip(&hands).map(|(f, g)| exclusion(f, g)).collect();
    let gains = exposure_gains(frames, &excluded);
    let median = median_scene(frames, &excluded, &gains);
    let plates = frames.iter().zip(&excluded).zip(&gains).map(|((f, ex), g)| plate(f, ex, &median, g)).collect();
    let mut hand_sprites = Vec::new();
    let mut hand_meta = Vec::new();
    for ((f, g), gain) in frames.iter().zip(&hands).zip(&gains) {
        let (sprite, origin) = hand_sprite(f, g, &median, gain);
        hand_sprites.push(sprite);
        hand_meta.push(HandMeta {
            frame: f.name.clone(),
            rect: AtlasRect { atlas: [0; 4], origin_px: origin },
            tip_px: Point::new(round4(g.tip.x), round4(g.tip.y)),
            finger_dir: Point::new(round4(g.finger_dir.x), round4(g.finger_dir.y)),
            knuckle_y_px: round4(g.knuckle_y),
            sleeve_top_x_px: round4(g.sleeve_top_x),
            arm_slope: round4(g.arm_slope),
        });
    }
    let mut cube_sprites = Vec::new();
    let mut cube_meta = Vec::new();
    for f in frames {
        let hand = dilated(&f.mask, 127, 6);
        for c in &f.cubes {
            let mut others = BitMask::new(w, h);
            f.cubes.iter().filter(|o| o.color != c.color).for_each(|o| others.or_assign(&o.mask));
            if let Some((sprite, origin)) = cube_sprite(f, c, &hand, &others) {
                cube_sprites.push(sprite);
                cube_meta.push(CubeMeta {
                    frame: f.name.clone(),
                    color: c.color.clone(),
                    rect: AtlasRect { atlas: [0; 4], origin_px: origin },
                    bbox: c.bbox,
                });
            }
        }
    }
    let (hands_atlas, hand_rects) = pack(&hand_sprites);
    let (cubes_atlas, cube_rects) = pack(&cube_sprites);
    hand_meta.iter_mut().zip(hand_rects).for_each(|(m, r)| m.rect.atlas = r);
    cube_meta.iter_mut().zip(cube_rects).for_each(|(m, r)| m.rect.atlas = r);
    let luma = |g: &[f64; 3]| 0.299 * g[0] + 0.587 * g[1] + 0.114 * g[2];
    let mean_luma = gains.iter().map(luma).sum::<f64>() / gains.len() as f64;
    let exposure_sd = (gains.iter().map(|g| (luma(g) - mean_luma).powi(2)).sum::<f64>() / gains.len() as f64).sqrt();
    let meta = AssetMeta {
        format: META_FORMAT.into(),
        version: META_VERSION,
        source: source.into(),
        plates: frames.iter().zip(&gains).map(|(f, g)| PlateMeta { frame: f.name.clone(), gains: g.map(round4) }).collect(),
        hands: hand_meta,
        cubes: cube_meta,
        exposure_sd: round4(exposure_sd),
        noise_sigma: round4(curtain_noise(frames)),
    };
    Ok(Built { plates, hands_atlas, cubes_atlas, meta })
}

/// Rounded so that `photo.json` reads back to the same numbers.
fn round4(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}

/// The pointing hand's shape, read from its mask.
#[derive(Debug)]
struct HandGeometry {
    tip: Point,
    top_y: u32,
    knuckle_y: f64,
    finger_dir: Point,
    /// The arm's centre at the mask's top row.
    sleeve_top_x: f64,
    arm_slope: f64,
}

/// Mask columns per row (first and last skin pixel), `None` for empty rows.
fn row_spans(mask: &GrayImage) -> Vec<Option<(u32, u32)>> {
    (0..mask.height())
        .map(|y| {
            let mut xs = (0..mask.width()).filter(|&x| mask.get_pixel(x, y).0[0] > 127);
            let a = xs.next()?;
            Some((a, xs.next_back().unwrap_or(a)))
        })
        .collect()
}

fn hand_geometry(f: &RealFrame) -> Result<HandGeometry, BuildError> {
    let spans = row_spans(&f.mask);
    let top_y = spans.iter().position(Option::is_some).ok_or_else(|| BuildError::NoSkin { frame: f.name.clone() })? as u32;
    let bottom_y = spans.iter().rposition(Option::is_some).unwrap_or(top_y as usize) as u32;
    let centre = |y: u32| spans[y as usize].map(|(a, b)| (a + b) as f64 / 2.0);
    let width = |y: u32| spans[y as usize].map_or(0, |(a, b)| b - a + 1);
    let tip = Point::new(centre(bottom_y).unwrap_or(0.0), bottom_y as f64);
    // The finger is the narrow run above the tip (its widest row among the
    // 25 above the rounded tip: real fingers are 70–100 px long here, so
    // those rows are all finger); the knuckles are where the row width
    // first exceeds twice the finger's.
    let finger_w = (bottom_y.saturating_sub(30)..bottom_y.saturating_sub(5)).map(width).max().unwrap_or(20).max(8);
    let knuckle_y = (top_y..bottom_y.saturating_sub(10)).rev().find(|&y| width(y) > 2 * finger_w).unwrap_or(top_y + (bottom_y - top_y) / 2);
    let finger_base = Point::new(centre(knuckle_y + 4).unwrap_or(tip.x), knuckle_y as f64 + 4.0);
    let d = tip.minus(finger_base);
    let finger_dir = if d.norm() > 1.0 { d.scale(1.0 / d.norm()) } else { Point::new(0.0, 1.0) };
    let mean_centre = |ys: std::ops::Range<u32>| {
        let v: Vec<f64> = ys.filter_map(|y| centre(y.min(bottom_y))).collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let c_top = mean_centre(top_y..top_y + 20);
    let c_low = mean_centre(top_y + 60..top_y + 80);
    Ok(HandGeometry { tip, top_y, knuckle_y: knuckle_y as f64, finger_dir, sleeve_top_x: c_top, arm_slope: (c_top - c_low) / 60.0 })
}

/// `mask > level`, dilated by `radius` (square), as one flag per pixel.
fn dilated(mask: &GrayImage, level: u8, radius: u32) -> Vec<bool> {
    let bin =
        GrayImage::from_fn(mask.width(), mask.height(), |x, y| image::Luma([if mask.get_pixel(x, y).0[0] > level { 255 } else { 0 }]));
    let d = imageproc::morphology::dilate(&bin, imageproc::distance_transform::Norm::LInf, radius.min(255) as u8);
    d.pixels().map(|p| p.0[0] > 0).collect()
}

/// Whether the sleeve corridor above the hand covers `(x, y)`.
fn in_sleeve_corridor(g: &HandGeometry, x: u32, y: u32) -> bool {
    y <= g.top_y + 25 && (x as f64 - (g.sleeve_top_x + g.arm_slope * (g.top_y as f64 - y as f64))).abs() < SLEEVE_HALF_WIDTH_PX
}

/// Pixels of `f` that do not show the bare scene: the hand and its shadow,
/// the sleeve's corridor and the cubes, with margins.
fn exclusion(f: &RealFrame, g: &HandGeometry) -> Vec<bool> {
    let (w, h) = f.image.dimensions();
    let hand = dilated(&f.mask, 20, HAND_MARGIN_PX);
    let mut ex = hand.clone();
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let shadow = x as i64 >= SHADOW_SHIFT_PX && hand[i - SHADOW_SHIFT_PX as usize];
            let cube = f.cubes.iter().any(|c| {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                px > c.bbox.x1 - CUBE_MARGIN_PX
                    && px < c.bbox.x2 + CUBE_SHADOW_MARGIN_PX
                    && py > c.bbox.y1 - CUBE_MARGIN_PX
                    && py < c.bbox.y2 + CUBE_SHADOW_MARGIN_PX
            });
            ex[i] = ex[i] || shadow || cube || in_sleeve_corridor(g, x, y);
        }
    }
    ex
}

/// Per frame and channel, the gain that brings the pixels no frame excludes
/// to the mean over all frames.
fn exposure_gains(frames: &[RealFrame], excluded: &[Vec<bool>]) -> Vec<[f64; 3]> {
    let n = excluded[0].len();
    let common: Vec<usize> = (0..n).filter(|&i| excluded.iter().all(|e| !e[i])).collect();
    let means: Vec<[f64; 3]> = frames
        .iter()
        .map(|f| {
            let raw = f.image.as_raw();
            let mut s = [0f64; 3];
            for &i in &common {
                (0..3).for_each(|k| s[k] += raw[3 * i + k] as f64);
            }
            s.map(|v| v / common.len().max(1) as f64)
        })
        .collect();
    let overall: [f64; 3] = std::array::from_fn(|k| means.iter().map(|m| m[k]).sum::<f64>() / means.len() as f64);
    means.iter().map(|m| std::array::from_fn(|k| if m[k] > 0.0 { overall[k] / m[k] } else { 1.0 })).collect()
}

/// The per-pixel median of the exposure-matched frames where they show the
/// bare scene; pixels no frame shows are filled from their neighbours.
fn median_scene(frames: &[RealFrame], excluded: &[Vec<bool>], gains: &[[f64; 3]]) -> Vec<[f32; 3]> {
    let n = excluded[0].len();
    let mut out = vec![[0f32; 3]; n];
    let mut known = vec![false; n];
    let mut vals: Vec<f32> = Vec::with_capacity(frames.len());
    for i in 0..n {
        for k in 0..3 {
            vals.clear();
            for (f, (ex, g)) in frames.iter().zip(excluded.iter().zip(gains)) {
                if !ex[i] {
                    vals.push(f.image.as_raw()[3 * i + k] as f32 * g[k] as f32);
                }
            }
            if vals.is_empty() {
                continue;
            }
            vals.sort_by(f32::total_cmp);
            let m = vals.len();
            out[i][k] = if m % 2 == 1 { vals[m / 2] } else { (vals[m / 2 - 1] + vals[m / 2]) / 2.0 };
            known[i] = true;
        }
    }
    fill_unknown(&mut out, &mut known, frames[0].image.width() as usize);
    out
}

/// Onion-peel fill: each unknown pixel next to known ones takes their mean,
/// ring by ring.
fn fill_unknown(px: &mut [[f32; 3]], known: &mut [bool], w: usize) {
    let h = px.len() / w;
    loop {
        let ring: Vec<(usize, [f32; 3])> = (0..px.len())
            .filter(|&i| !known[i])
            .filter_map(|i| {
                let (x, y) = ((i % w) as i64, (i / w) as i64);
                let mut s = [0f32; 3];
                let mut c = 0;
                for (dx, dy) in [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (1, 1), (-1, 1), (1, -1)] {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx >= 0 && ny >= 0 && (nx as usize) < w && (ny as usize) < h && known[ny as usize * w + nx as usize] {
                        let p = px[ny as usize * w + nx as usize];
                        (0..3).for_each(|k| s[k] += p[k]);
                        c += 1;
                    }
                }
                (c > 0).then(|| (i, s.map(|v| v / c as f32)))
            })
            .collect();
        if ring.is_empty() {
            return;
        }
        for (i, v) in ring {
            px[i] = v;
            known[i] = true;
        }
    }
}

/// The frame with what is excluded replaced by the bare scene at this
/// frame's exposure, blended over a 6-pixel seam.
fn plate(f: &RealFrame, excluded: &[bool], median: &[[f32; 3]], gains: &[f64; 3]) -> RgbImage {
    let (w, h) = f.image.dimensions();
    let ex = GrayImage::from_fn(w, h, |x, y| image::Luma([if excluded[(y * w + x) as usize] { 255 } else { 0 }]));
    let grown = imageproc::morphology::dilate(&ex, imageproc::distance_transform::Norm::LInf, 6);
    let weight = imageproc::filter::box_filter(&grown, 6, 6);
    RgbImage::from_fn(w, h, |x, y| {
        let i = (y * w + x) as usize;
        let a = weight.get_pixel(x, y).0[0] as f32 / 255.0;
        let a = if excluded[i] { 1.0 } else { a };
        let o = f.image.get_pixel(x, y).0;
        image::Rgb(std::array::from_fn(|k| (o[k] as f32 * (1.0 - a) + median[i][k] / gains[k] as f32 * a).round().clamp(0.0, 255.0) as u8))
    })
}

/// The hand (mask as alpha) and the sleeve (pixels in the corridor above it
/// that differ from the bare scene, connected to the hand), cut to their box.
fn hand_sprite(f: &RealFrame, g: &HandGeometry, median: &[[f32; 3]], gains: &[f64; 3]) -> (RgbaImage, [i32; 2]) {
    let (w, h) = f.image.dimensions();
    let mut alpha = vec![0u8; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let m = f.mask.get_pixel(x, y).0[0];
            let mut a = if m > 20 { m } else { 0 };
            if in_sleeve_corridor(g, x, y) && y < g.top_y + 25 {
                let p = f.image.get_pixel(x, y).0;
                let diff = (0..3).map(|k| (p[k] as f32 * gains[k] as f32 - median[i][k]).abs()).fold(0.0, f32::max);
                let luma = 0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32;
                let dark = ((SLEEVE_LUMA[1] - luma) / (SLEEVE_LUMA[1] - SLEEVE_LUMA[0])).clamp(0.0, 1.0);
                let t = ((diff - MATTE_LO) / (MATTE_HI - MATTE_LO)).clamp(0.0, 1.0).max(dark);
                a = a.max((255.0 * t * t * (3.0 - 2.0 * t)) as u8);
            }
            alpha[i] = a;
        }
    }
    keep_connected_to_hand(&mut alpha, w as usize, &f.mask);
    let (mut x1, mut y1, mut x2, mut y2) = (w, h, 0, 0);
    for (i, &a) in alpha.iter().enumerate() {
        if a > 0 {
            let (x, y) = (i as u32 % w, i as u32 / w);
            (x1, y1, x2, y2) = (x1.min(x), y1.min(y), x2.max(x + 1), y2.max(y + 1));
        }
    }
    let sprite = RgbaImage::from_fn(x2.saturating_sub(x1).max(1), y2.saturating_sub(y1).max(1), |sx, sy| {
        let (x, y) = ((x1 + sx).min(w - 1), (y1 + sy).min(h - 1));
        let p = f.image.get_pixel(x, y).0;
        image::Rgba([p[0], p[1], p[2], alpha[(y * w + x) as usize]])
    });
    (sprite, [x1 as i32, y1 as i32])
}

/// Zeroes alpha outside the 8-connected regions (alpha > 64) that hold
/// mask pixels, except for the soft edge right next to them.
fn keep_connected_to_hand(alpha: &mut [u8], w: usize, mask: &GrayImage) {
    let h = alpha.len() / w;
    let mut solid = BitMask::new(w as u32, h as u32);
    for (i, &a) in alpha.iter().enumerate() {
        if a > 64 {
            solid.set((i % w) as u32, (i / w) as u32, true);
        }
    }
    let mut kept = BitMask::new(w as u32, h as u32);
    for r in regions(&solid) {
        if r.runs.iter().any(|run| (run.x1..run.x2).any(|x| mask.get_pixel(x, run.y).0[0] > 127)) {
            r.runs.iter().for_each(|run| kept.set_span(run.y, run.x1, run.x2));
        }
    }
    let is_kept = |x: usize, y: usize| x < w && y < h && kept.get(x as u32, y as u32);
    for (i, a) in alpha.iter_mut().enumerate() {
        let (x, y) = (i % w, i / w);
        let edge =
            *a > 0 && [(x.wrapping_sub(1), y), (x + 1, y), (x, y.wrapping_sub(1)), (x, y + 1)].iter().any(|&(nx, ny)| is_kept(nx, ny));
        if !is_kept(x, y) && !edge {
            *a = 0;
        }
    }
}

/// A cube's pixels within its box (colour mask's convex hull, grown by 2 px
/// for the dark edges, less the other cubes' colours), unless the hand
/// touches it.
fn cube_sprite(f: &RealFrame, c: &RealCube, hand: &[bool], others: &BitMask) -> Option<(RgbaImage, [i32; 2])> {
    let (w, h) = f.image.dimensions();
    let m = 6.0;
    let x1 = (c.bbox.x1 - m).max(0.0) as u32;
    let y1 = (c.bbox.y1 - m).max(0.0) as u32;
    let x2 = ((c.bbox.x2 + m) as u32).min(w);
    let y2 = ((c.bbox.y2 + m) as u32).min(h);
    let touched = (y1..y2).any(|y| (x1..x2).any(|x| hand[(y * w + x) as usize]));
    if touched || x2 <= x1 + 10 || y2 <= y1 + 10 {
        return None;
    }
    let pts: Vec<imageproc::point::Point<i32>> = (y1..y2)
        .flat_map(|y| (x1..x2).map(move |x| (x, y)))
        .filter(|&(x, y)| c.mask.get(x, y))
        .map(|(x, y)| imageproc::point::Point::new(x as i32, y as i32))
        .collect();
    if pts.len() < 50 {
        return None;
    }
    let hull: Vec<Point> =
        imageproc::geometry::convex_hull(pts).into_iter().map(|p| Point::new(p.x as f64 + 0.5, p.y as f64 + 0.5)).collect();
    let centre = crate::geometry::centroid(hull.iter().copied())?;
    let grown: Vec<Point> = hull
        .iter()
        .map(|&p| {
            let d = p.minus(centre);
            p.plus(d.scale(2.0 / d.norm().max(1.0)))
        })
        .collect();
    let inside = |p: Point| {
        grown.iter().zip(grown.iter().cycle().skip(1)).all(|(&a, &b)| b.minus(a).cross(p.minus(a)) >= 0.0)
            || grown.iter().zip(grown.iter().cycle().skip(1)).all(|(&a, &b)| b.minus(a).cross(p.minus(a)) <= 0.0)
    };
    let sprite = RgbaImage::from_fn(x2 - x1, y2 - y1, |sx, sy| {
        let p = f.image.get_pixel(x1 + sx, y1 + sy).0;
        // A 4× supersampled alpha for a soft edge.
        if others.get(x1 + sx, y1 + sy) {
            return image::Rgba([p[0], p[1], p[2], 0]);
        }
        let cover = (0..4)
            .filter(|k| inside(Point::new((x1 + sx) as f64 + 0.25 + 0.5 * (k % 2) as f64, (y1 + sy) as f64 + 0.25 + 0.5 * (k / 2) as f64)))
            .count();
        image::Rgba([p[0], p[1], p[2], (cover * 255 / 4) as u8])
    });
    Some((sprite, [x1 as i32, y1 as i32]))
}

/// Shelf packing into rows at most 2048 px wide, in the sprites' order.
fn pack(sprites: &[RgbaImage]) -> (RgbaImage, Vec<[u32; 4]>) {
    const MAX_W: u32 = 2048;
    let (mut x, mut y, mut row_h, mut width) = (0u32, 0u32, 0u32, 0u32);
    let mut rects = Vec::new();
    for s in sprites {
        if x > 0 && x + s.width() > MAX_W {
            (x, y, row_h) = (0, y + row_h, 0);
        }
        rects.push([x, y, s.width(), s.height()]);
        x += s.width();
        row_h = row_h.max(s.height());
        width = width.max(x);
    }
    let mut atlas = RgbaImage::new(width.max(1), (y + row_h).max(1));
    for (s, r) in sprites.iter().zip(&rects) {
        image::imageops::replace(&mut atlas, s, r[0] as i64, r[1] as i64);
    }
    (atlas, rects)
}

/// Noise on the curtain (the top rows beside the person): the SD of a
/// pixel's green minus its 3×3 mean, over the frames.
fn curtain_noise(frames: &[RealFrame]) -> f64 {
    let (mut s, mut n) = (0f64, 0f64);
    for f in frames {
        let g = |x: u32, y: u32| f.image.get_pixel(x, y).0[1] as f64;
        for y in 21..60 {
            for x in (11..60).chain(f.image.width() - 60..f.image.width() - 11) {
                let mean = (0..9).map(|k| g(x + k % 3 - 1, y + k / 3 - 1)).sum::<f64>() / 9.0;
                s += (g(x, y) - mean).powi(2);
                n += 1.0;
            }
        }
    }
    (s / n.max(1.0)).sqrt() * (9.0f64 / 8.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 60×130 frame: grey curtain, a skin "hand" 20 px wide from row 10 to
    /// 70 and a 6 px finger from 70 to 110, a sleeve above it.
    fn hand_frame() -> RealFrame {
        let (w, h) = (60, 130);
        let in_hand =
            |x: u32, y: u32| ((10..70).contains(&y) && (20..40).contains(&x)) || ((70..110).contains(&y) && (27..33).contains(&x));
        let image = RgbImage::from_fn(w, h, |x, y| {
            image::Rgb(if in_hand(x, y) {
                [220, 160, 130]
            } else if y < 10 && (18..42).contains(&x) {
                [70, 70, 75]
            } else {
                [225, 225, 228]
            })
        });
        let mask = GrayImage::from_fn(w, h, |x, y| image::Luma([if in_hand(x, y) { 255 } else { 0 }]));
        RealFrame { name: "t".into(), image, mask, cubes: Vec::new() }
    }

    #[test]
    fn hand_geometry_finds_tip_knuckles_and_direction() {
        let g = hand_geometry(&hand_frame()).unwrap();
        assert_eq!(g.tip, Point::new(29.5, 109.0));
        assert_eq!(g.top_y, 10);
        assert_eq!(g.knuckle_y, 69.0, "the last wide row above the finger");
        assert!(g.finger_dir.y > 0.99, "{:?}", g.finger_dir);
        assert_eq!(g.arm_slope, 0.0);
        let empty = RealFrame { mask: GrayImage::new(60, 130), ..hand_frame() };
        assert!(hand_geometry(&empty).unwrap_err().to_string().contains("no skin"));
    }

    #[test]
    fn the_sprite_holds_hand_and_sleeve_but_not_the_curtain() {
        let f = hand_frame();
        let g = hand_geometry(&f).unwrap();
        let bare = vec![[225f32, 225.0, 228.0]; 60 * 130];
        let (sprite, origin) = hand_sprite(&f, &g, &bare, &[1.0; 3]);
        assert_eq!(origin, [18, 0], "from the sleeve's left edge at the top");
        let at = |x: u32, y: u32| sprite.get_pixel(x - origin[0] as u32, y - origin[1] as u32).0;
        assert_eq!(at(30, 90)[3], 255, "finger");
        assert_eq!(at(30, 5)[3], 255, "sleeve");
        assert_eq!(at(25, 90)[3], 0, "curtain beside the finger");
    }

    #[test]
    fn unknown_pixels_fill_from_their_neighbours_ring_by_ring() {
        let mut px = vec![[10.0, 10.0, 10.0], [0.0; 3], [0.0; 3], [40.0, 40.0, 40.0]];
        let mut known = vec![true, false, false, true];
        fill_unknown(&mut px, &mut known, 4);
        assert_eq!(px[1], [10.0; 3]);
        assert_eq!(px[2], [40.0; 3]);
        assert!(known.iter().all(|&k| k));
    }

    #[test]
    fn packing_places_sprites_side_by_side_without_overlap() {
        let a = RgbaImage::from_pixel(3, 2, image::Rgba([1, 2, 3, 255]));
        let b = RgbaImage::from_pixel(2, 4, image::Rgba([9, 9, 9, 128]));
        let (atlas, rects) = pack(&[a, b]);
        assert_eq!(rects, vec![[0, 0, 3, 2], [3, 0, 2, 4]]);
        assert_eq!(atlas.dimensions(), (5, 4));
        assert_eq!(atlas.get_pixel(4, 3).0, [9, 9, 9, 128]);
        assert_eq!(atlas.get_pixel(0, 3).0[3], 0);
    }

    #[test]
    fn mismatched_frames_are_refused_by_name() {
        let mut f = hand_frame();
        f.mask = GrayImage::new(10, 10);
        let e = build(&[f], "x").err().unwrap();
        assert!(matches!(&e, BuildError::Size { frame, .. } if frame == "t") && e.to_string().contains("t: frame and mask"), "{e}");
        assert!(matches!(build(&[], "x"), Err(BuildError::NoFrames)));
    }
}
