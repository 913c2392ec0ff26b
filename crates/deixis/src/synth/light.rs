//! Realistic light changes applied to real frames: white balance along the
//! Planckian (colour-temperature) locus and exposure, computed in linear RGB
//! with the sRGB transfer curve, clipped as a sensor clips.
//!
//! The frames of the authors' camera are taken as balanced for D65 (the
//! sRGB white, ~6500 K): a condition at `kelvin` multiplies linear RGB by
//! the white of that temperature relative to D65's, normalised so that the
//! strongest channel keeps its level (a camera's white balance keeps the
//! brightest channel), then by `exposure`.

use image::RgbImage;
use serde::Serialize;

/// One light condition.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LightCondition {
    pub name: &'static str,
    /// Colour temperature of the light the camera was not balanced for.
    pub kelvin: f64,
    /// Linear exposure factor (1 = as recorded).
    pub exposure: f64,
    /// A stress test beyond the target range: reported, not held to the target.
    pub stress: bool,
}

/// The conditions the skin stage is measured under (README): the plain
/// frames, warm to cool casts, under- and over-exposure, and a strong warm
/// cast with an over-exposed red channel, where skin turns orange-yellow.
/// Two stress conditions clip most skin pixels (+0.7 EV; the warm cast at
/// +0.6 EV): there chroma no longer tells skin, and they are reported apart.
pub fn standard_conditions() -> Vec<LightCondition> {
    let c = |name, kelvin, exposure| LightCondition { name, kelvin, exposure, stress: false };
    let stress = |name, kelvin, exposure| LightCondition { name, kelvin, exposure, stress: true };
    vec![
        c("as_recorded", 6504.0, 1.0),
        c("2800K", 2800.0, 1.0),
        c("3400K", 3400.0, 1.0),
        c("4200K", 4200.0, 1.0),
        c("5000K", 5000.0, 1.0),
        c("8000K", 8000.0, 1.0),
        c("dark_0.55", 6504.0, 0.55),
        c("bright_1.3", 6504.0, 1.3),
        c("warm_strong", 3400.0, 1.25),
        stress("bright_1.6", 6504.0, 1.6),
        stress("warm_clipped", 3400.0, 1.5),
    ]
}

/// CIE 1931 xy of a black body at `kelvin` (Kim et al. 2002 cubic fit, 1667–25000 K).
pub fn planckian_xy(kelvin: f64) -> (f64, f64) {
    let t = kelvin.clamp(1667.0, 25_000.0);
    let x = if t < 4000.0 {
        -0.2661239e9 / t.powi(3) - 0.2343589e6 / t.powi(2) + 0.8776956e3 / t + 0.179910
    } else {
        -3.0258469e9 / t.powi(3) + 2.1070379e6 / t.powi(2) + 0.2226347e3 / t + 0.240390
    };
    let y = if t < 2222.0 {
        -1.1063814 * x.powi(3) - 1.34811020 * x.powi(2) + 2.18555832 * x - 0.20219683
    } else if t < 4000.0 {
        -0.9549476 * x.powi(3) - 1.37418593 * x.powi(2) + 2.09137015 * x - 0.16748867
    } else {
        3.0817580 * x.powi(3) - 5.87338670 * x.powi(2) + 3.75112997 * x - 0.37001483
    };
    (x, y)
}

/// Linear sRGB of the black body's white, with G = 1.
pub fn white_linear_rgb(kelvin: f64) -> [f64; 3] {
    let (x, y) = planckian_xy(kelvin);
    let (cx, cz) = (x / y, (1.0 - x - y) / y);
    let m = [[3.2406, -1.5372, -0.4986], [-0.9689, 1.8758, 0.0415], [0.0557, -0.2040, 1.0570]];
    let rgb: [f64; 3] = std::array::from_fn(|i| m[i][0] * cx + m[i][1] + m[i][2] * cz);
    rgb.map(|c| c / rgb[1])
}

/// The linear gains of a condition (see the module docs).
pub fn linear_gains(c: &LightCondition) -> [f64; 3] {
    let (w, d65) = (white_linear_rgb(c.kelvin), white_linear_rgb(6504.0));
    let g: [f64; 3] = std::array::from_fn(|i| w[i] / d65[i]);
    let top = g.iter().cloned().fold(f64::MIN, f64::max);
    g.map(|v| v / top * c.exposure)
}

/// An 8-bit sRGB level as linear light (0–1).
pub fn srgb_to_linear(v: u8) -> f64 {
    let c = v as f64 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear light (clipped to 0–1) as an 8-bit sRGB level.
pub fn linear_to_srgb(l: f64) -> u8 {
    let l = l.clamp(0.0, 1.0);
    let c = if l <= 0.003_130_8 { 12.92 * l } else { 1.055 * l.powf(1.0 / 2.4) - 0.055 };
    (255.0 * c).round() as u8
}

/// Per channel, what each 8-bit level becomes under `condition`.
pub fn luts(condition: &LightCondition) -> [[u8; 256]; 3] {
    let g = linear_gains(condition);
    std::array::from_fn(|k| std::array::from_fn(|v| linear_to_srgb(srgb_to_linear(v as u8) * g[k])))
}

pub use crate::vision::illuminant::apply_luts;

/// `img` as it would look under `condition`.
pub fn apply(img: &RgbImage, condition: &LightCondition) -> RgbImage {
    let mut out = img.clone();
    apply_luts(&mut out, &luts(condition));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn d65_is_neutral_and_warm_light_lowers_blue() {
        let n = linear_gains(&LightCondition { name: "n", kelvin: 6504.0, exposure: 1.0, stress: false });
        assert!(n.iter().all(|&g| (g - 1.0).abs() < 0.01), "{n:?}");
        let w = linear_gains(&LightCondition { name: "w", kelvin: 2800.0, exposure: 1.0, stress: false });
        assert!(w[0] == 1.0 && w[1] < 0.6 && w[2] < 0.2, "{w:?}");
        let c = linear_gains(&LightCondition { name: "c", kelvin: 8000.0, exposure: 1.0, stress: false });
        assert!(c[2] == 1.0 && c[0] < 0.9, "{c:?}");
    }

    #[test]
    fn apply_keeps_neutral_frames_and_clips_over_exposure() {
        let img = RgbImage::from_fn(4, 1, |x, _| image::Rgb([60 * x as u8, 60 * x as u8, 60 * x as u8]));
        assert_eq!(apply(&img, &LightCondition { name: "n", kelvin: 6504.0, exposure: 1.0, stress: false }), img);
        let bright = apply(&img, &LightCondition { name: "b", kelvin: 6504.0, exposure: 4.0, stress: false });
        assert_eq!(bright.get_pixel(3, 0).0, [255, 255, 255]);
        let warm = apply(&img, &LightCondition { name: "w", kelvin: 2800.0, exposure: 1.0, stress: false });
        let p = warm.get_pixel(2, 0).0;
        assert!(p[0] == 120 && p[1] < p[0] && p[2] < p[1], "{p:?}");
    }
}
