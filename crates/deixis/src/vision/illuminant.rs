//! Per-frame colour and exposure correction before the skin lookup.
//!
//! Real recordings drift in white balance and exposure, and Cb/Cr move with
//! both: a warm cast pushes skin towards yellow, and chroma offsets shrink
//! with brightness (Cb − 128 is proportional to B − Y). Both are undone by
//! RGB gains, which [`super::skin::ChromaTransform`] folds into its
//! coefficients at no per-pixel cost.
//!
//! - **Illuminant: grey edge** (van de Weijer, Gevers and Gijsenij 2007): the
//!   mean absolute derivative of each channel is taken to be grey. Edges of
//!   the curtain, the table seams and the cubes' dots carry the light's colour
//!   whatever the scene's own colours are, so a blue table does not bias it
//!   as it biases grey-world. Pixels with a clipped channel are left out:
//!   clipping destroys the colour of exactly the brightest pixels that
//!   white-patch relies on, which is why white patch fails under a strong
//!   warm cast with an over-exposed curtain.
//! - **Exposure:** one common gain brings the frame's median luma to the
//!   model's reference (the median of its training frames).

use image::RgbImage;

use super::skin::{ChromaGains, TRANSFORM_GAIN_RANGE};

/// The 90 % luma quantile of the 12 shared real frames after their grey-edge gains:
/// the reference exposure of models that do not record their own.
pub const DEFAULT_REFERENCE_LUMA: f64 = 233.0;
/// A channel at or above this level may be clipped: its pixel is skipped.
const CLIPPED_LEVEL: u8 = 250;
/// Samples every `SAMPLE_STEP`-th pixel of every `SAMPLE_STEP`-th row.
const SAMPLE_STEP: usize = 3;
/// The luma quantile the exposure is read from (see [`median_luma`]).
pub const EXPOSURE_QUANTILE: f64 = 0.9;
/// The exposure gain is kept inside this range.
const EXPOSURE_RANGE: (f64, f64) = (0.5, 2.0);

crate::vision::simd::avx2_build! {
    /// Grey-edge channel gains of `img` (normalised to a mean of 1), or unit
    /// gains when the frame has no unclipped edges. (Built for AVX2 where
    /// the CPU has it; the sums run in the same order either way.)
    pub fn grey_edge_gains(img: &RgbImage) -> ChromaGains = grey_edge_gains_body, features = "avx2"
}

#[inline(always)]
fn grey_edge_gains_body(img: &RgbImage) -> ChromaGains {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let (raw, stride) = (img.as_raw(), w * 3);
    // A sample's right neighbour is the next sample of its row, and its
    // lower one the same sample of the next sampled row: each sampled row
    // is split into channel planes once (one more sample for the last
    // right neighbour). The squared gradients are 0 at a pixel with a
    // clipped channel (it adds nothing); their square roots are summed on
    // vector lanes: each is of an integer as f32, 0 or at least 1, so a
    // multiple of 2⁻²³, and f64 holds such sums exactly below 2³⁰ (at most
    // 361 per sample: 2³⁰ is about three million samples, a 27-megapixel
    // frame), so the sum does not depend on the order.
    const LANES: usize = 8;
    let samples = w.saturating_sub(SAMPLE_STEP).div_ceil(SAMPLE_STEP);
    let padded = samples.div_ceil(LANES) * LANES;
    let planes_of = |y: usize, planes: &mut [Vec<i32>; 3]| {
        let row = &raw[y * stride..(y + 1) * stride];
        for (c, plane) in planes.iter_mut().enumerate() {
            for (k, v) in plane[..=samples].iter_mut().enumerate() {
                *v = row[3 * SAMPLE_STEP * k + c] as i32;
            }
        }
    };
    if samples == 0 || h <= SAMPLE_STEP {
        return ChromaGains::default(); // no pixel has both neighbours
    }
    let fresh = || [vec![0i32; padded + 1], vec![0i32; padded + 1], vec![0i32; padded + 1]];
    let (mut cur, mut next, mut squared) = (fresh(), fresh(), vec![0f32; padded]);
    let (mut keep, mut sum, mut n) = (vec![false; padded], [[0f64; LANES]; 3], 0u64);
    planes_of(0, &mut cur);
    for y in (0..h - SAMPLE_STEP).step_by(SAMPLE_STEP) {
        planes_of(y + SAMPLE_STEP, &mut next);
        let clip = CLIPPED_LEVEL as i32;
        for (k, kept) in keep[..samples].iter_mut().enumerate() {
            *kept = (cur[0][k] < clip) & (cur[1][k] < clip) & (cur[2][k] < clip);
        }
        n += keep[..samples].iter().filter(|&&k| k).count() as u64;
        for ((p, below), lanes) in cur.iter().zip(&next).zip(&mut sum) {
            for (k, sq) in squared[..samples].iter_mut().enumerate() {
                let (gx, gy) = (p[k] - p[k + 1], p[k] - below[k]);
                *sq = if keep[k] { (gx * gx + gy * gy) as f32 } else { 0.0 };
            }
            for chunk in squared.chunks_exact(LANES) {
                lanes.iter_mut().zip(chunk).for_each(|(s, &m)| *s += m.sqrt() as f64);
            }
        }
        std::mem::swap(&mut cur, &mut next);
    }
    let sum = sum.map(|lanes| lanes.iter().sum::<f64>());
    if n == 0 || sum.iter().any(|&s| s <= 0.0) {
        return ChromaGains::default();
    }
    let mean = (sum[0] + sum[1] + sum[2]) / 3.0;
    ChromaGains { rgb: sum.map(|s| (mean / s) as f32) }
}

/// The luma below which [`EXPOSURE_QUANTILE`] of `img`'s pixels lie, with
/// `gains` applied (every 4th pixel and row). A high quantile reads the
/// exposure off the scene's bright surfaces (the curtain) rather than off
/// how much of the frame the dark table fills.
pub fn median_luma(img: &RgbImage, gains: ChromaGains) -> f64 {
    luma_quantile(img, gains, EXPOSURE_QUANTILE)
}

crate::vision::simd::avx2_build! {
    /// The luma quantile `q` (0–1) of `img` with `gains` applied. (Built
    /// for AVX2 where the CPU has it: rounding is then one instruction, not
    /// a call; the same values.)
    pub fn luma_quantile(img: &RgbImage, gains: ChromaGains, q: f64) -> f64 = luma_quantile_body, features = "avx2"
}

#[inline(always)]
fn luma_quantile_body(img: &RgbImage, gains: ChromaGains, q: f64) -> f64 {
    let [gr, gg, gb] = gains.rgb.map(f64::from);
    let k = [0.299 * gr, 0.587 * gg, 0.114 * gb];
    // Four histograms taken in turn, so that runs of one level (the
    // curtain) do not wait on one counter; added up after.
    let mut hists = [[0u32; 256]; 4];
    let w = img.width() as usize;
    // A row's samples as channel planes first, so the arithmetic runs on
    // vector lanes (the same operations in the same order per sample).
    let n = w.div_ceil(4);
    let (mut planes, mut levels) = ([vec![0f64; n], vec![0f64; n], vec![0f64; n]], vec![0u8; n]);
    for row in img.as_raw().chunks_exact((w * 3).max(1)).step_by(4) {
        for (i, p) in row.chunks_exact(3).step_by(4).enumerate() {
            (planes[0][i], planes[1][i], planes[2][i]) = (p[0] as f64, p[1] as f64, p[2] as f64);
        }
        for (((l, &r), &g), &b) in levels.iter_mut().zip(&planes[0]).zip(&planes[1]).zip(&planes[2]) {
            *l = (k[0] * r + k[1] * g + k[2] * b).round().clamp(0.0, 255.0) as u8;
        }
        for (i, &l) in levels.iter().enumerate() {
            hists[i % 4][l as usize] += 1;
        }
    }
    quantile_of(&std::array::from_fn(|l| hists.iter().map(|h| h[l]).sum()), q)
}

/// The least level whose cumulative count reaches `q` of the total (0 for
/// an empty histogram).
fn quantile_of(hist: &[u32; 256], q: f64) -> f64 {
    let total: u32 = hist.iter().sum();
    let mut seen = 0;
    for (l, &c) in hist.iter().enumerate() {
        seen += c;
        if seen as f64 >= q * total as f64 && total > 0 {
            return l as f64;
        }
    }
    0.0
}

/// Grey-edge gains times the exposure gain towards `reference_luma`,
/// scaled down together when one would leave [`TRANSFORM_GAIN_RANGE`].
pub fn grey_edge_exposure_gains(img: &RgbImage, reference_luma: f64) -> ChromaGains {
    let colour = grey_edge_gains(img);
    let median = median_luma(img, colour);
    let exposure = if median > 0.0 { (reference_luma / median).clamp(EXPOSURE_RANGE.0, EXPOSURE_RANGE.1) } else { 1.0 };
    let mut rgb = colour.rgb.map(|g| g as f64 * exposure);
    let (lo, hi) = (TRANSFORM_GAIN_RANGE.0 as f64, TRANSFORM_GAIN_RANGE.1 as f64);
    let top = rgb.iter().cloned().fold(0.0, f64::max);
    if top > hi {
        rgb = rgb.map(|g| g * hi / top);
    }
    ChromaGains { rgb: rgb.map(|g| g.clamp(lo, hi) as f32) }
}

/// `img` with `gains` applied per channel (saturating), for stages that
/// threshold colours themselves (the HSV cube ranges).
pub fn corrected(img: &RgbImage, gains: ChromaGains) -> RgbImage {
    let mut out = img.clone();
    apply_luts(&mut out, &correction_luts(gains));
    out
}

crate::vision::simd::avx2_build! {
    /// Looks every pixel's channels up in `luts`, in place, in an image or
    /// a row of RGB bytes (the frame's correction here and in the objects'
    /// re-check, a light condition in the re-enactment). Built for AVX2
    /// where the CPU has it: the same bytes.
    pub fn apply_luts(rgb: &mut [u8], luts: &[[u8; 256]; 3]) = apply_luts_body, features = "avx2"
}

#[inline(always)]
fn apply_luts_body(rgb: &mut [u8], luts: &[[u8; 256]; 3]) {
    for px in rgb.chunks_exact_mut(3) {
        px[0] = luts[0][px[0] as usize];
        px[1] = luts[1][px[1] as usize];
        px[2] = luts[2][px[2] as usize];
    }
}

/// Per channel, every level times its gain, rounded and saturated.
pub(crate) fn correction_luts(gains: ChromaGains) -> [[u8; 256]; 3] {
    std::array::from_fn(|k| std::array::from_fn(|v| (v as f32 * gains.rgb[k]).round().clamp(0.0, 255.0) as u8))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The gains summed one sample after another, as first written.
    fn grey_edge_gains_in_order(img: &RgbImage) -> ChromaGains {
        let (w, h) = (img.width() as usize, img.height() as usize);
        let (raw, stride) = (img.as_raw(), w * 3);
        let (mut sum, mut n) = ([0f64; 3], 0u64);
        for y in (0..h.saturating_sub(SAMPLE_STEP)).step_by(SAMPLE_STEP) {
            let (row, below) = (&raw[y * stride..(y + 1) * stride], &raw[(y + SAMPLE_STEP) * stride..(y + SAMPLE_STEP + 1) * stride]);
            for x in (0..w.saturating_sub(SAMPLE_STEP)).step_by(SAMPLE_STEP) {
                let i = 3 * x;
                let (p, right, down) = (&row[i..i + 3], &row[i + 3 * SAMPLE_STEP..i + 3 * SAMPLE_STEP + 3], &below[i..i + 3]);
                if p.iter().any(|&c| c >= CLIPPED_LEVEL) {
                    continue;
                }
                for c in 0..3 {
                    let (gx, gy) = (p[c] as f32 - right[c] as f32, p[c] as f32 - down[c] as f32);
                    sum[c] += (gx * gx + gy * gy).sqrt() as f64;
                }
                n += 1;
            }
        }
        if n == 0 || sum.iter().any(|&s| s <= 0.0) {
            return ChromaGains::default();
        }
        let mean = (sum[0] + sum[1] + sum[2]) / 3.0;
        ChromaGains { rgb: sum.map(|s| (mean / s) as f32) }
    }

    /// The quantile from one histogram filled sample by sample, as first written.
    fn luma_quantile_one_by_one(img: &RgbImage, gains: ChromaGains, q: f64) -> f64 {
        let [gr, gg, gb] = gains.rgb.map(f64::from);
        let mut hist = [0u32; 256];
        let w = img.width() as usize;
        for row in img.as_raw().chunks_exact((w * 3).max(1)).step_by(4) {
            for p in row.chunks_exact(3).step_by(4) {
                let l = 0.299 * gr * p[0] as f64 + 0.587 * gg * p[1] as f64 + 0.114 * gb * p[2] as f64;
                hist[l.round().clamp(0.0, 255.0) as usize] += 1;
            }
        }
        quantile_of(&hist, q)
    }

    /// Frames of the shared data, noise and gradients of awkward sizes.
    fn frames() -> Vec<RgbImage> {
        let mut rng = crate::rng::Rng::new(3);
        let mut out = Vec::new();
        for (w, h) in [(700, 950), (1, 1), (3, 4), (4, 5), (10, 3), (64, 64), (97, 31)] {
            out.push(RgbImage::from_fn(w, h, |_, _| image::Rgb([0, 1, 2].map(|_| rng.below(256) as u8))));
            out.push(RgbImage::from_fn(w, h, |x, y| image::Rgb([(x % 251) as u8, (y % 253) as u8, ((x + y) % 256) as u8])));
        }
        let nico = concat!(env!("CARGO_MANIFEST_DIR"), "/../../datasets/nico/skin/images");
        let mut paths: Vec<_> = std::fs::read_dir(nico).into_iter().flatten().flatten().map(|f| f.path()).collect();
        paths.sort();
        out.extend(paths.iter().map(|p| crate::imageio::load_rgb(p).expect("a shared frame")));
        out
    }

    #[test]
    fn vector_forms_equal_the_sample_by_sample_ones() {
        for img in frames() {
            let size = img.dimensions();
            let gains = grey_edge_gains(&img);
            assert_eq!(gains, grey_edge_gains_in_order(&img), "{size:?}");
            for q in [0.0, 0.5, 0.9, 1.0] {
                assert_eq!(luma_quantile(&img, gains, q), luma_quantile_one_by_one(&img, gains, q), "{size:?} q {q}");
            }
        }
    }

    /// Grey stripes under a cast: the gains undo the cast on the stripes.
    fn striped(cast: [f32; 3]) -> RgbImage {
        RgbImage::from_fn(64, 64, |x, _| {
            let v = if (x / 4) % 2 == 0 { 180.0 } else { 60.0 };
            image::Rgb(cast.map(|c| (v * c) as u8))
        })
    }

    #[test]
    fn grey_edge_undoes_a_cast_on_edges() {
        let g = grey_edge_gains(&striped([1.0, 0.8, 0.5]));
        let corrected: Vec<f32> = (0..3).map(|c| 120.0 * [1.0, 0.8, 0.5][c] * g.rgb[c]).collect();
        assert!((corrected[0] - corrected[1]).abs() < 1.0 && (corrected[1] - corrected[2]).abs() < 1.0, "{g:?}");
        // No cast: unit gains.
        let g = grey_edge_gains(&striped([1.0, 1.0, 1.0]));
        assert!(g.rgb.iter().all(|&v| (v - 1.0).abs() < 1e-6));
    }

    #[test]
    fn flat_and_clipped_frames_get_unit_gains() {
        assert_eq!(grey_edge_gains(&RgbImage::from_pixel(16, 16, image::Rgb([90, 90, 90]))), ChromaGains::default());
        assert_eq!(grey_edge_gains(&RgbImage::from_pixel(16, 16, image::Rgb([255, 255, 255]))), ChromaGains::default());
        assert_eq!(grey_edge_gains(&RgbImage::new(1, 1)), ChromaGains::default());
    }

    #[test]
    fn exposure_brings_the_median_to_the_reference_within_range() {
        let dark = striped([0.5, 0.5, 0.5]);
        let g = grey_edge_exposure_gains(&dark, 2.0 * median_luma(&dark, ChromaGains::default()));
        assert!(g.rgb.iter().all(|&v| (v - 1.95).abs() < 0.06), "{g:?}");
        let g = grey_edge_exposure_gains(&dark, 1e9);
        assert!(g.rgb.iter().all(|&v| v <= TRANSFORM_GAIN_RANGE.1));
    }
}
