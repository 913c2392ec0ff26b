//! GPU textures of the frame on screen, of the skin model's plane and of
//! the painted labels, and the labels' chroma, replaced only when what they
//! show changed. The root prepares them before the panels draw.

use std::sync::Arc;

use egui::{Color32, ColorImage, Context, TextureHandle, TextureOptions};
use image::RgbImage;

use crate::deixis_app::PaintedPoints;
use crate::jobs::present::Presented;
use crate::overlays::masks::{frame_image, MaskPatch, ObjectsShown};
use crate::panels::pixel::{chroma_plane_at, plane_levels};
use crate::state::document::Document;
use deixis::vision::skin::SkinModel;

pub struct FrameTextures {
    /// The image the frame texture shows.
    frame_of: Arc<RgbImage>,
    pub frame: TextureHandle,
    pub skin_raw: MaskTexture,
    pub skin_clean: MaskTexture,
    /// The object masks the objects texture shows.
    objects_of: ObjectsShown,
    pub objects: MaskTexture,
}

/// A full-frame mask texture updated in place over what changed: the box
/// of the new patch, and the box it showed before where that reaches out.
pub struct MaskTexture {
    pub handle: TextureHandle,
    size: [usize; 2],
    /// Where the texture may hold set pixels.
    shown_px: Option<[usize; 4]>,
}

impl MaskTexture {
    fn new(ctx: &Context, name: &str, patch: MaskPatch) -> Self {
        let handle = ctx.load_texture(name, patch.to_full_image(), options());
        Self { handle, size: patch.frame_size, shown_px: patch.box_px }
    }

    /// Shows `patch`: the old box is cleared where the new one does not
    /// cover it, then the new box is written.
    fn show(&mut self, patch: MaskPatch) {
        if patch.frame_size != self.size {
            self.handle.set(patch.to_full_image(), options());
            (self.size, self.shown_px) = (patch.frame_size, patch.box_px);
            return;
        }
        let covers = |new: Option<[usize; 4]>, old: [usize; 4]| {
            new.is_some_and(|n| n[0] <= old[0] && n[1] <= old[1] && n[2] >= old[2] && n[3] >= old[3])
        };
        if let Some(old) = self.shown_px.filter(|&old| !covers(patch.box_px, old)) {
            let clear = ColorImage::filled([old[2] - old[0], old[3] - old[1]], Color32::TRANSPARENT);
            self.handle.set_partial([old[0], old[1]], clear, options());
        }
        if let Some(b) = patch.box_px {
            self.handle.set_partial([b[0], b[1]], patch.image, options());
        }
        self.shown_px = patch.box_px;
    }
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
        let objects_of = shown.objects.clone();
        // Likewise the objects' patch, known by the analysis it was made from.
        let objects = match images.objects {
            Some(p) => Some(p),
            None if !slot.as_ref().is_some_and(|t| t.objects_of.is(&objects_of)) => Some(objects_of.patch()),
            None => None,
        };
        match slot {
            Some(t) => {
                if let Some(f) = frame {
                    t.frame.set(f, options());
                    t.frame_of = shown.image.clone();
                }
                t.skin_raw.show(images.skin_raw);
                t.skin_clean.show(images.skin_clean);
                if let Some(p) = objects {
                    t.objects.show(p);
                }
                t.objects_of = objects_of;
            }
            None => {
                *slot = Some(Self {
                    frame_of: shown.image.clone(),
                    frame: ctx.load_texture("frame", frame.unwrap_or_else(|| frame_image(&shown.image)), options()),
                    skin_raw: MaskTexture::new(ctx, "skin_raw", images.skin_raw),
                    skin_clean: MaskTexture::new(ctx, "skin_clean", images.skin_clean),
                    objects: MaskTexture::new(ctx, "objects", objects.unwrap_or_else(|| objects_of.patch())),
                    objects_of,
                });
            }
        }
    }
}

/// The Cb/Cr plane of the skin model at Θ.
pub struct ChromaPlaneTexture {
    key: (u64, u64),
    /// The model's brightness per bin (kept while the model stays: a change
    /// of Θ alone redraws the region and its boundary only).
    levels: Vec<u8>,
    pub texture: TextureHandle,
}

impl ChromaPlaneTexture {
    /// Renews the plane when the model or Θ changed; `model_id` changes
    /// whenever the skin model does.
    pub fn sync(slot: &mut Option<Self>, ctx: &Context, model: &SkinModel, model_id: u64, theta: f64) {
        let key = (model_id, theta.to_bits());
        match slot {
            Some(t) if t.key == key => {}
            Some(t) => {
                if t.key.0 != model_id {
                    t.levels = plane_levels(model);
                }
                t.texture.set(chroma_plane_at(&t.levels, model, theta), options());
                t.key = key;
            }
            None => {
                let levels = plane_levels(model);
                let texture = ctx.load_texture("chroma_plane", chroma_plane_at(&levels, model, theta), options());
                *slot = Some(Self { key, levels, texture });
            }
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use deixis::vision::mask::BitMask;

    /// The texture as the GPU holds it: every delta of `handle` applied in
    /// order. Returns the pixels sent.
    fn apply_deltas(ctx: &Context, handle: &TextureHandle, gpu: &mut ColorImage) -> usize {
        let delta = ctx.tex_manager().write().take_delta();
        let mut sent = 0;
        for d in delta.set.get(&handle.id()).into_iter().flatten() {
            let egui::ImageData::Color(img) = &d.image;
            sent += img.pixels.len();
            let Some([x0, y0]) = d.pos else {
                *gpu = (**img).clone();
                continue;
            };
            let w = gpu.width();
            for (y, row) in img.pixels.chunks_exact(img.width()).enumerate() {
                gpu.pixels[(y0 + y) * w + x0..][..row.len()].copy_from_slice(row);
            }
        }
        sent
    }

    fn patch_with(size: [usize; 2], boxes: &[[u32; 4]]) -> MaskPatch {
        let mut m = BitMask::new(size[0] as u32, size[1] as u32);
        for b in boxes {
            (b[1]..b[3]).for_each(|y| m.set_span(y, b[0], b[2]));
        }
        MaskPatch::of(size, &[(&m, Color32::RED)])
    }

    #[test]
    fn partial_updates_leave_the_texture_equal_to_the_last_mask() {
        let ctx = Context::default();
        let size = [90, 40];
        let steps: [&[[u32; 4]]; 6] = [
            &[[10, 5, 30, 20]],
            &[[12, 6, 28, 18]],                // inside the last box: no clearing needed
            &[[50, 10, 80, 35], [0, 0, 3, 3]], // elsewhere, and a speck far away
            &[],                               // nothing set: the old box is cleared
            &[[0, 0, 90, 40]],
            &[[40, 30, 41, 31]],
        ];
        let mut tex = MaskTexture::new(&ctx, "t", patch_with(size, steps[0]));
        let mut gpu = ColorImage::filled(size, Color32::BLACK);
        apply_deltas(&ctx, &tex.handle, &mut gpu);
        for boxes in &steps[1..] {
            let patch = patch_with(size, boxes);
            let want = patch.to_full_image();
            tex.show(patch);
            let sent = apply_deltas(&ctx, &tex.handle, &mut gpu);
            assert!(gpu.pixels == want.pixels, "after {boxes:?}");
            if boxes.len() == 1 && boxes[0][2] < 41 {
                assert!(sent < 90 * 40 / 2, "only the boxes are sent: {sent} pixels after {boxes:?}");
            }
        }
        // A frame of another size: the texture is made anew.
        tex.show(patch_with([20, 10], &[[1, 1, 4, 4]]));
        apply_deltas(&ctx, &tex.handle, &mut gpu);
        assert_eq!(gpu.size, [20, 10]);
        assert_eq!(gpu.pixels, patch_with([20, 10], &[[1, 1, 4, 4]]).to_full_image().pixels);
    }

    /// The objects' patch is left out where it repeats the last one, and
    /// the texture still follows the masks when the UI skipped the
    /// presentations that changed them.
    #[test]
    fn objects_texture_follows_the_masks_across_left_out_and_skipped_patches() {
        use crate::jobs::present::{present, LastPresented};
        use deixis::pipeline::Analyzer;
        use deixis::worker::Analysed;
        let img = Arc::new(RgbImage::from_fn(70, 40, |x, y| {
            image::Rgb(if (10..30).contains(&x) && (5..25).contains(&y) { [220, 30, 30] } else { [60, 90, 200] })
        }));
        let analyzer = Analyzer::new(deixis::params::Params::default(), deixis::vision::skin::builtin_model());
        let first = analyzer.analyze(&img, &[]);
        let mut moved = first.clone();
        moved.object_masks[0] = BitMask::new(70, 40);
        (0..10).for_each(|y| moved.object_masks[0].set_span(y, 40, 60));
        let mut last = LastPresented::default();
        let mut show = |fa: &deixis::pipeline::FrameAnalysis| {
            let a = Analysed { frame: 0, generation: 0, image: img.clone(), analysis: Arc::new(fa.clone()), elapsed_ms: 0.0 };
            present(a, &analyzer, &mut last)
        };
        let mut shown = [show(&first), show(&first), show(&moved), show(&moved)];
        let has_objects = shown.iter().map(|p| p.images.as_ref().is_some_and(|i| i.objects.is_some())).collect::<Vec<_>>();
        assert_eq!(has_objects, [true, false, true, false], "made only when the masks changed");
        let ctx = Context::default();
        let mut slot = None;
        FrameTextures::sync(&mut slot, &ctx, &mut shown[0]);
        let handle = slot.as_ref().map(|t| t.objects.handle.clone()).expect("textures");
        let mut gpu = ColorImage::filled([70, 40], Color32::BLACK);
        apply_deltas(&ctx, &handle, &mut gpu);
        let want = |p: &Presented| {
            ObjectsShown { analysis: p.analysis.clone(), color_names: p.objects.color_names.clone() }.patch().to_full_image()
        };
        assert!(gpu.pixels == want(&shown[0]).pixels);
        // The second and third presentations were never drawn.
        FrameTextures::sync(&mut slot, &ctx, &mut shown[3]);
        apply_deltas(&ctx, &handle, &mut gpu);
        assert!(gpu.pixels == want(&shown[3]).pixels, "the moved masks, made on the UI thread");
        assert!(want(&shown[3]).pixels != want(&shown[0]).pixels);
    }
}
