//! The pixel inspector's numbers and the skin model's Cb/Cr plane, both
//! computed outside the UI code.

use egui::{Color32, ColorImage};
use image::RgbImage;

use deixis::vision::color::{rgb_to_hsv, rgb_to_ycbcr, Hsv, YCbCr};
use deixis::vision::skin::{ChromaGains, ChromaTransform, SkinModel};

/// What the inspector shows of the pixel under the cursor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelReadout {
    pub x_px: u32,
    pub y_px: u32,
    pub rgb: [u8; 3],
    pub ycbcr: YCbCr,
    pub hsv: Hsv,
    /// Cb/Cr after the frame's colour correction: where the skin model looks.
    pub corrected_cb: u8,
    pub corrected_cr: u8,
    pub skin_ratio: f32,
    pub is_skin: bool,
}

pub fn readout(img: &RgbImage, x_px: u32, y_px: u32, gains: ChromaGains, model: &SkinModel, theta: f64) -> Option<PixelReadout> {
    let [r, g, b] = img.get_pixel_checked(x_px, y_px)?.0;
    let (cb, cr) = ChromaTransform::new(gains).chroma(r, g, b);
    let ratio = model.ratio(cb, cr);
    Some(PixelReadout {
        x_px,
        y_px,
        rgb: [r, g, b],
        ycbcr: rgb_to_ycbcr(r, g, b),
        hsv: rgb_to_hsv(r, g, b),
        corrected_cb: cb,
        corrected_cr: cr,
        skin_ratio: ratio,
        is_skin: model.is_skin_at(cb, cr, theta),
    })
}

/// The skin model over the Cb (x) / Cr (y, up) plane: log likelihood ratio
/// as brightness, the region at or over Θ tinted, and its boundary drawn.
pub fn chroma_plane_image(model: &SkinModel, theta: f64) -> ColorImage {
    chroma_plane_at(&plane_levels(model), model, theta)
}

/// The brightness of each bin of the plane (its log likelihood ratio), in
/// image order: what does not depend on Θ, made once per model (65 536
/// logarithms, most of the plane's cost).
pub fn plane_levels(model: &SkinModel) -> Vec<u8> {
    (0..256 * 256)
        .map(|i| {
            // Cr grows upwards on screen.
            let (cb, cr) = (i % 256, 255 - i / 256);
            let r = model.ratio(cb as u8, cr as u8).max(1e-6) as f64;
            let level = ((r.ln() + 8.0) / 16.0).clamp(0.0, 1.0);
            (40.0 + 180.0 * level) as u8
        })
        .collect()
}

/// [`chroma_plane_image`] from the model's [`plane_levels`].
pub fn chroma_plane_at(levels: &[u8], model: &SkinModel, theta: f64) -> ColorImage {
    // The analyser's decision at Θ, so that the plane shows what is
    // classified as skin, ties included. Image order: row y holds Cr = 255 − y.
    let inside: Vec<bool> = (0..256 * 256).map(|i| model.is_skin_at((i % 256) as u8, (255 - i / 256) as u8, theta)).collect();
    let at = |x: usize, y: usize| inside[y * 256 + x];
    let pixels = (0..256 * 256)
        .map(|i| {
            let (x, y, v) = (i % 256, i / 256, levels.get(i).copied().unwrap_or(40));
            if !inside[i] {
                return Color32::from_gray(v / 2);
            }
            // The boundary: a bin at or over Θ beside one under it or the plane's edge.
            let edge = x == 0 || y == 0 || x == 255 || y == 255 || !at(x - 1, y) || !at(x + 1, y) || !at(x, y - 1) || !at(x, y + 1);
            if edge {
                Color32::from_rgb(255, 230, 0)
            } else {
                Color32::from_rgb(v, v / 2, v / 3)
            }
        })
        .collect();
    ColorImage { size: [256, 256], source_size: egui::Vec2::new(256.0, 256.0), pixels }
}

#[cfg(test)]
mod tests {
    use super::*;
    use deixis::vision::skin::builtin_model;

    #[test]
    fn a_skin_pixel_reads_as_skin_and_a_blue_one_does_not() {
        let img = RgbImage::from_fn(2, 1, |x, _| if x == 0 { image::Rgb([200, 140, 110]) } else { image::Rgb([30, 60, 200]) });
        let m = builtin_model();
        let skin = readout(&img, 0, 0, ChromaGains::default(), &m, 5.0).unwrap();
        let blue = readout(&img, 1, 0, ChromaGains::default(), &m, 5.0).unwrap();
        assert!(skin.is_skin && !blue.is_skin, "{skin:?} {blue:?}");
        assert_eq!(skin.rgb, [200, 140, 110]);
        assert!(readout(&img, 2, 0, ChromaGains::default(), &m, 5.0).is_none(), "outside the image");
    }

    #[test]
    fn the_plane_marks_the_theta_boundary() {
        let m = builtin_model();
        let low = chroma_plane_image(&m, 1.0);
        let high = chroma_plane_image(&m, 1e5);
        let edges = |i: &ColorImage| i.pixels.iter().filter(|c| **c == Color32::from_rgb(255, 230, 0)).count();
        assert!(edges(&low) > 0);
        assert!(edges(&low) != edges(&high));
    }

    /// The plane as it was drawn bin by bin (Cr up, the 4-neighbour boundary),
    /// pixel for pixel, inside where the analyser's table at Θ says skin.
    #[test]
    fn the_plane_equals_its_bin_by_bin_definition() {
        let m = builtin_model();
        // Θ just above a bin's ratio, by less than an f32 step: the table
        // (which rounds Θ to f32) holds the bin, so the plane must too.
        let tie = m.ratio(94, 162) as f64 * (1.0 + 1e-12);
        assert!(m.table(tie).is_skin(94, 162), "the tie is a tie");
        for theta in [0.5, 5.0, 40.0, tie] {
            let table = m.table(theta);
            let skin = |cb: i32, cr: i32| (0..256).contains(&cb) && (0..256).contains(&cr) && table.is_skin(cb as u8, cr as u8);
            let img = chroma_plane_image(&m, theta);
            for cr in 0..256i32 {
                for cb in 0..256i32 {
                    let r = m.ratio(cb as u8, cr as u8).max(1e-6) as f64;
                    let v = (40.0 + 180.0 * ((r.ln() + 8.0) / 16.0).clamp(0.0, 1.0)) as u8;
                    let inside = skin(cb, cr);
                    let edge = inside && [(1, 0), (-1, 0), (0, 1), (0, -1)].iter().any(|&(dx, dy)| !skin(cb + dx, cr + dy));
                    let want = match (inside, edge) {
                        (_, true) => Color32::from_rgb(255, 230, 0),
                        (true, false) => Color32::from_rgb(v, v / 2, v / 3),
                        _ => Color32::from_gray(v / 2),
                    };
                    assert_eq!(img.pixels[(255 - cr as usize) * 256 + cb as usize], want, "Θ {theta}: ({cb}, {cr})");
                }
            }
        }
    }
}
