//! GPU textures of the frame on screen, of the skin model's plane and of
//! the painted labels, and the labels' chroma, replaced only when what they
//! show changed. The root prepares them before the panels draw.

use std::sync::Arc;

use egui::{Color32, ColorImage, Context, TextureHandle, TextureOptions};
use image::RgbImage;

use crate::deixis_app::PaintedPoints;
use crate::jobs::present::Presented;
use crate::overlays::masks::frame_image;
use crate::panels::pixel::chroma_plane_image;
use crate::state::document::Document;
use deixis::vision::skin::SkinModel;

pub struct FrameTextures {
    /// The image the frame texture shows.
    frame_of: Arc<RgbImage>,
    pub frame: TextureHandle,
    pub skin_raw: TextureHandle,
    pub skin_clean: TextureHandle,
    pub objects: TextureHandle,
}

fn options() -> TextureOptions {
    // Nearest when magnified: researchers zoom in to see single pixels.
    TextureOptions { magnification: egui::TextureFilter::Nearest, minification: egui::TextureFilter::Linear, ..Default::default() }
}

impl FrameTextures {
    /// Uploads what `shown` brought that is not on the GPU yet (its images
    /// are taken, not copied).
    pub fn sync(slot: &mut Option<Self>, ctx: &Context, shown: &mut Presented) {
        let Some(images) = shown.images.take() else { return };
        let frame = match images.frame {
            Some(f) => Some(f),
            // A frame image is left out when it repeats the last one; make it
            // here should the texture show another (a skipped presentation).
            None if !slot.as_ref().is_some_and(|t| Arc::ptr_eq(&t.frame_of, &shown.image)) => Some(frame_image(&shown.image)),
            None => None,
        };
        match slot {
            Some(t) => {
                if let Some(f) = frame {
                    t.frame.set(f, options());
                    t.frame_of = shown.image.clone();
                }
                t.skin_raw.set(images.skin_raw, options());
                t.skin_clean.set(images.skin_clean, options());
                t.objects.set(images.objects, options());
            }
            None => {
                let load = |name: &str, img: ColorImage| ctx.load_texture(name, img, options());
                *slot = Some(Self {
                    frame_of: shown.image.clone(),
                    frame: load("frame", frame.unwrap_or_else(|| frame_image(&shown.image))),
                    skin_raw: load("skin_raw", images.skin_raw),
                    skin_clean: load("skin_clean", images.skin_clean),
                    objects: load("objects", images.objects),
                });
            }
        }
    }
}

/// The Cb/Cr plane of the skin model at Θ.
pub struct ChromaPlaneTexture {
    key: (u64, u64),
    pub texture: TextureHandle,
}

impl ChromaPlaneTexture {
    /// Renews the plane when the model or Θ changed; `model_id` changes
    /// whenever the skin model does.
    pub fn sync(slot: &mut Option<Self>, ctx: &Context, model: &SkinModel, model_id: u64, theta: f64) {
        let key = (model_id, theta.to_bits());
        if slot.as_ref().is_some_and(|t| t.key == key) {
            return;
        }
        let texture = ctx.load_texture("chroma_plane", chroma_plane_image(model, theta), options());
        *slot = Some(Self { key, texture });
    }
}

/// The painted labels of the frame shown as a texture (skin green, not
/// skin red), rebuilt only when the frame or its labels changed; kept as
/// (frame, label version, texture).
pub fn sync_labels_texture(cache: &mut Option<(usize, u64, TextureHandle)>, ctx: &Context, doc: &Document) {
    let Some(frame) = doc.shown.as_ref().map(|s| s.frame) else { return };
    let version = doc.teach.version;
    let Some(mask) = doc.teach.labels.frame(frame) else { return };
    if cache.as_ref().is_some_and(|(f, v, _)| *f == frame && *v == version) {
        return;
    }
    let (w, h) = mask.dimensions();
    let pixels = mask
        .as_raw()
        .iter()
        .map(|&v| match v {
            v if v >= deixis::vision::skin_train::MASK_SKIN_MIN => Color32::from_rgba_unmultiplied(60, 255, 100, 200),
            v if v <= deixis::vision::skin_train::MASK_NON_SKIN_MAX => Color32::from_rgba_unmultiplied(255, 60, 60, 200),
            _ => Color32::TRANSPARENT,
        })
        .collect();
    let image = ColorImage { size: [w as usize, h as usize], source_size: egui::Vec2::new(w as f32, h as f32), pixels };
    *cache = Some((frame, version, ctx.load_texture("skin-labels", image, TextureOptions::NEAREST)));
}

/// The painted pixels' chroma for the inspector, recomputed when the frame,
/// its labels or its gains change.
pub fn sync_painted_points(cache: &mut Option<PaintedPoints>, doc: &Document) {
    let Some(shown) = &doc.shown else { return };
    let Some(mask) = doc.teach.labels.frame(shown.frame) else { return };
    let key = (shown.frame, doc.teach.version, shown.analysis.chroma_gains.rgb.map(f32::to_bits));
    if cache.as_ref().map(|(k, _)| *k) != Some(key) {
        *cache = Some((key, painted_chroma(mask, &shown.image, shown.analysis.chroma_gains)));
    }
}

/// (Cb, Cr, skin?) of up to ~3000 labelled pixels of `mask` on `image`.
fn painted_chroma(mask: &image::GrayImage, image: &image::RgbImage, gains: deixis::vision::skin::ChromaGains) -> Vec<(u8, u8, bool)> {
    use deixis::vision::skin_train::{MASK_NON_SKIN_MAX, MASK_SKIN_MIN};
    let t = deixis::vision::skin::ChromaTransform::new(gains);
    let labelled = |v: u8| v >= MASK_SKIN_MIN || v <= MASK_NON_SKIN_MAX;
    let step = (mask.as_raw().iter().filter(|&&v| labelled(v)).count() / 3000).max(1);
    let img = image.as_raw();
    mask.as_raw()
        .iter()
        .enumerate()
        .filter(|(_, &v)| labelled(v))
        .step_by(step)
        .map(|(i, &v)| {
            let (cb, cr) = t.chroma(img[3 * i], img[3 * i + 1], img[3 * i + 2]);
            (cb, cr, v >= MASK_SKIN_MIN)
        })
        .collect()
}
