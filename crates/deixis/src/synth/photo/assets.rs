//! The photographic re-enactment's assets: scene plates and sprites cut out
//! of the authors' 12 real frames (MIT, see `assets/reenactment/README.md`),
//! compiled into the binary and decoded once.

use std::sync::OnceLock;

use image::{RgbImage, RgbaImage};
use serde::{Deserialize, Serialize};

use super::sprite::Sprite;
use crate::geometry::{BoxPx, Point};

pub const META_FORMAT: &str = "deixis-photo-assets";
pub const META_VERSION: u32 = 1;
/// One plate per real frame.
pub const PLATES: usize = 12;

/// Where each sprite sits in its atlas and in the frame it was cut from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AtlasRect {
    /// `[x, y, width, height]` in the atlas.
    pub atlas: [u32; 4],
    /// Where the sprite's top-left pixel was in its frame.
    pub origin_px: [i32; 2],
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HandMeta {
    pub frame: String,
    pub rect: AtlasRect,
    /// The fingertip (lowest mask pixel) in frame pixels.
    pub tip_px: Point,
    /// Unit direction from the finger's base to its tip.
    pub finger_dir: Point,
    /// Frame row where the extended finger leaves the curled fingers.
    pub knuckle_y_px: f64,
    /// Where the sleeve leaves the frame's top, and its width there:
    /// the sprite is extended upward from this row.
    pub sleeve_top_x_px: f64,
    /// Sideways shift of the arm per row upward (x per −y).
    pub arm_slope: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CubeMeta {
    pub frame: String,
    pub color: String,
    pub rect: AtlasRect,
    /// The detector's box in the frame.
    #[serde(rename = "box")]
    pub bbox: BoxPx,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlateMeta {
    pub frame: String,
    /// Per-channel gain that brings this frame to the set's mean exposure.
    pub gains: [f64; 3],
}

/// `photo.json`: what the builder measured and where everything is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AssetMeta {
    pub format: String,
    pub version: u32,
    pub source: String,
    pub plates: Vec<PlateMeta>,
    pub hands: Vec<HandMeta>,
    pub cubes: Vec<CubeMeta>,
    /// Standard deviation of the frames' exposure gains (the luma of `gains`).
    pub exposure_sd: f64,
    /// Noise measured on the curtain: SD of a pixel minus its 3×3 mean, in levels.
    pub noise_sigma: f64,
}

/// Decoded assets, sprites cut from their atlases.
pub struct PhotoAssets {
    pub meta: AssetMeta,
    pub plates: Vec<RgbImage>,
    /// Per plate: which pixels are table (they take the arm's shadow).
    pub table: Vec<Vec<bool>>,
    pub hands: Vec<Sprite>,
    pub cubes: Vec<Sprite>,
}

macro_rules! plate_bytes {
    ($($i:literal),*) => { [$(include_bytes!(concat!("../../../../../assets/reenactment/plate", $i, ".jpg")).as_slice()),*] };
}

const PLATE_JPEGS: [&[u8]; PLATES] = plate_bytes!(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11);
const HANDS_PNG: &[u8] = include_bytes!("../../../../../assets/reenactment/hands.png");
const CUBES_PNG: &[u8] = include_bytes!("../../../../../assets/reenactment/cubes.png");
const META_JSON: &str = include_str!("../../../../../assets/reenactment/photo.json");

/// How far a hand sprite is extended above the frame: enough for a hand
/// held up to this much lower than where it was photographed (the real
/// fingertips are at y 440–540, the layouts' holds at 430–560).
pub const SLEEVE_EXTENSION_PX: u32 = 240;

/// The exposure SD and curtain noise the builder measured (only the JSON
/// is read). The JSON is compiled in and its decoding tested: a build whose
/// copy does not read fails here rather than inventing numbers.
pub fn bundled_measurements() -> (f64, f64) {
    static M: OnceLock<(f64, f64)> = OnceLock::new();
    *M.get_or_init(|| match serde_json::from_str::<AssetMeta>(META_JSON) {
        Ok(m) => (m.exposure_sd, m.noise_sigma),
        Err(e) => unreachable!("the bundled photo.json reads (tests/photo_reenactment.rs): {e}"),
    })
}

/// Photo assets that do not decode; each names the part (`photo.json`,
/// `plate2.jpg`, `hands.png`, …).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AssetsError {
    #[error("photo.json: {0}")]
    Meta(String),
    #[error("photo.json: expected {META_FORMAT} version {META_VERSION}")]
    Version,
    #[error("photo.json lists {listed} plates, {given} were given")]
    PlateCount { listed: usize, given: usize },
    #[error("{part}: {source}")]
    Image { part: String, source: crate::imageio::DecodeError },
    #[error("{part}: {reason}")]
    Atlas { part: &'static str, reason: String },
    #[error("photo.json: atlas rect {rect:?} leaves the {width}×{height} atlas")]
    Rect { rect: [u32; 4], width: u32, height: u32 },
}

impl PhotoAssets {
    /// The bundled assets, decoded on first use.
    pub fn bundled() -> Result<&'static PhotoAssets, AssetsError> {
        static ASSETS: OnceLock<Result<PhotoAssets, AssetsError>> = OnceLock::new();
        ASSETS.get_or_init(|| Self::decode(META_JSON, &PLATE_JPEGS, HANDS_PNG, CUBES_PNG)).as_ref().map_err(Clone::clone)
    }

    /// Assets from their encoded parts (the bundled ones, or a builder's output).
    pub fn decode(meta: &str, plates: &[&[u8]], hands: &[u8], cubes: &[u8]) -> Result<PhotoAssets, AssetsError> {
        let meta: AssetMeta = serde_json::from_str(meta).map_err(|e| AssetsError::Meta(e.to_string()))?;
        if meta.format != META_FORMAT || meta.version != META_VERSION {
            return Err(AssetsError::Version);
        }
        let plates = plates
            .iter()
            .enumerate()
            .map(|(i, b)| crate::imageio::decode_rgb(b).map_err(|source| AssetsError::Image { part: format!("plate{i}.jpg"), source }))
            .collect::<Result<Vec<_>, _>>()?;
        if plates.len() != meta.plates.len() {
            return Err(AssetsError::PlateCount { listed: meta.plates.len(), given: plates.len() });
        }
        let atlas = |b: &[u8], part: &'static str| {
            image::load_from_memory_with_format(b, image::ImageFormat::Png)
                .map(|i| i.to_rgba8())
                .map_err(|e| AssetsError::Atlas { part, reason: e.to_string() })
        };
        let (hands_atlas, cubes_atlas) = (atlas(hands, "hands.png")?, atlas(cubes, "cubes.png")?);
        let hands = meta.hands.iter().map(|h| cut(&hands_atlas, &h.rect).map(|s| extend_sleeve(s, h))).collect::<Result<_, _>>()?;
        let cubes = meta.cubes.iter().map(|c| cut(&cubes_atlas, &c.rect)).collect::<Result<_, _>>()?;
        let table = plates.iter().map(table_pixels).collect();
        Ok(PhotoAssets { meta, plates, table, hands, cubes })
    }
}

fn cut(atlas: &RgbaImage, r: &AtlasRect) -> Result<Sprite, AssetsError> {
    let [x, y, w, h] = r.atlas;
    if x.checked_add(w).is_none_or(|e| e > atlas.width()) || y.checked_add(h).is_none_or(|e| e > atlas.height()) {
        return Err(AssetsError::Rect { rect: r.atlas, width: atlas.width(), height: atlas.height() });
    }
    Ok(Sprite { image: image::imageops::crop_imm(atlas, x, y, w, h).to_image(), origin_px: r.origin_px })
}

/// The table: blue pixels below the curtain's edge (B clearly over R and G).
fn table_pixels(plate: &RgbImage) -> Vec<bool> {
    plate.pixels().map(|p| p.0[2] as i32 > p.0[0] as i32 + 40 && p.0[2] as i32 > p.0[1] as i32 + 15).collect()
}

/// A hand sprite whose sleeve reaches the frame's top, continued upward
/// along the arm, so the hand can be placed lower than it was photographed.
fn extend_sleeve(s: Sprite, h: &HandMeta) -> Sprite {
    // Only a sleeve cut at the frame's top row continues above it.
    if s.origin_px[1] != 0 {
        return s;
    }
    let (w, old_h) = (s.image.width(), s.image.height());
    let ext = SLEEVE_EXTENSION_PX;
    // Margin for the arm's slope, on both sides.
    let margin = (h.arm_slope.abs() * ext as f64).ceil() as u32 + 2;
    let mut out = RgbaImage::new(w + 2 * margin, old_h + ext);
    for y in 0..out.height() {
        for x in 0..w {
            // Above the frame: the top row, shifted along the arm.
            let (src_y, shift) = if y < ext { (0, h.arm_slope * (ext - y) as f64) } else { (y - ext, 0.0) };
            let dx = (x as f64 + margin as f64 + shift).round() as i64;
            if dx >= 0 && (dx as u32) < out.width() {
                out.put_pixel(dx as u32, y, *s.image.get_pixel(x, src_y));
            }
        }
    }
    Sprite { image: out, origin_px: [s.origin_px[0] - margin as i32, -(ext as i32)] }
}
