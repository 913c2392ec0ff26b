//! GPU textures of the frame on screen and of the skin model's plane,
//! replaced only when what they show changed.

use egui::{Context, TextureHandle, TextureOptions};

use super::masks::FrameImages;
use super::pixel::chroma_plane_image;
use crate::vision::skin::SkinModel;

pub struct FrameTextures {
    /// (frame, generation) the textures show.
    pub key: (usize, u64),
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
    pub fn new(ctx: &Context, key: (usize, u64), images: &FrameImages) -> Self {
        let load = |name: &str, img: &egui::ColorImage| ctx.load_texture(name, img.clone(), options());
        Self {
            key,
            frame: load("frame", &images.frame),
            skin_raw: load("skin_raw", &images.skin_raw),
            skin_clean: load("skin_clean", &images.skin_clean),
            objects: load("objects", &images.objects),
        }
    }

    pub fn update(&mut self, key: (usize, u64), images: &FrameImages) {
        if self.key == key {
            return;
        }
        self.key = key;
        self.frame.set(images.frame.clone(), options());
        self.skin_raw.set(images.skin_raw.clone(), options());
        self.skin_clean.set(images.skin_clean.clone(), options());
        self.objects.set(images.objects.clone(), options());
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
