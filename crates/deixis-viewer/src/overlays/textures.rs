//! GPU textures of the frame on screen and of the skin model's plane,
//! replaced only when what they show changed.

use std::sync::Arc;

use egui::{ColorImage, Context, TextureHandle, TextureOptions};
use image::RgbImage;

use crate::jobs::present::Presented;
use crate::overlays::masks::frame_image;
use crate::panels::pixel::chroma_plane_image;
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
    /// `model_id` changes whenever the skin model does.
    pub fn get(slot: &mut Option<Self>, ctx: &Context, model: &SkinModel, model_id: u64, theta: f64) -> TextureHandle {
        let key = (model_id, theta.to_bits());
        if let Some(t) = slot.as_ref().filter(|t| t.key == key) {
            return t.texture.clone();
        }
        let texture = ctx.load_texture("chroma_plane", chroma_plane_image(model, theta), options());
        *slot = Some(Self { key, texture: texture.clone() });
        texture
    }
}
