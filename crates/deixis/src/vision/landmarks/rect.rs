//! Rotated rectangles in frame pixels, and the mapping between a rectangle
//! and a model's square input tensor, as MediaPipe's `ImageToTensorCalculator`
//! (OpenCV path) and `LandmarkProjectionCalculator` do it.

use image::RgbImage;

use crate::geometry::Point;

/// A rectangle in frame pixels, rotated by `rotation_rad` about its centre
/// (clockwise on screen, y down). Width and height are in pixels.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RotatedRect {
    pub center: Point,
    pub width_px: f64,
    pub height_px: f64,
    pub rotation_rad: f64,
}

/// An angle brought into [−π, π).
pub fn normalize_radians(a: f64) -> f64 {
    a - 2.0 * std::f64::consts::PI * ((a + std::f64::consts::PI) / (2.0 * std::f64::consts::PI)).floor()
}

impl RotatedRect {
    /// The frame point at normalised rectangle coordinates (`u`, `v` in [0, 1],
    /// (0, 0) the rectangle's top-left corner before rotation).
    pub fn frame_from_unit(&self, u: f64, v: f64) -> Point {
        let (s, c) = self.rotation_rad.sin_cos();
        let (x, y) = ((u - 0.5) * self.width_px, (v - 0.5) * self.height_px);
        Point::new(self.center.x + c * x - s * y, self.center.y + s * x + c * y)
    }

    /// MediaPipe's `RectTransformationCalculator`: shift along the rotated
    /// axes by fractions of the size, make square on the long side, scale.
    pub fn transformed(&self, scale: f64, shift_y: f64) -> RotatedRect {
        let (s, c) = self.rotation_rad.sin_cos();
        let dy = self.height_px * shift_y;
        let center = Point::new(self.center.x - dy * s, self.center.y + dy * c);
        let long = self.width_px.max(self.height_px) * scale;
        RotatedRect { center, width_px: long, height_px: long, rotation_rad: self.rotation_rad }
    }

    /// The four corners, top-left first, clockwise on screen.
    pub fn corners(&self) -> [Point; 4] {
        [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)].map(|(u, v)| self.frame_from_unit(u, v))
    }

    pub fn is_finite(&self) -> bool {
        [self.center.x, self.center.y, self.width_px, self.height_px, self.rotation_rad].iter().all(|v| v.is_finite())
    }
}

/// What to sample outside the frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Border {
    /// Black, as the palm detector's input (`BORDER_ZERO`).
    Zero,
    /// The nearest edge pixel, as the landmark model's input.
    Replicate,
}

/// Samples `rect` of `img` into a `side`×`side` RGB tensor in [0, 1], HWC
/// order, bilinear: tensor pixel (i, j) is the frame point at
/// `(i / side, j / side)` of the rectangle, as OpenCV's `warpPerspective`
/// maps the rectangle's corners onto the tensor's.
pub fn sample_rect(img: &RgbImage, rect: &RotatedRect, side: usize, border: Border) -> Vec<f32> {
    let mut out = vec![0f32; side * side * 3];
    let (w, h) = (img.width() as i64, img.height() as i64);
    if w == 0 || h == 0 || !rect.is_finite() {
        return out;
    }
    let raw = img.as_raw();
    let (s, c) = rect.rotation_rad.sin_cos();
    let (du, dv) = (rect.width_px / side as f64, rect.height_px / side as f64);
    let origin = rect.frame_from_unit(0.0, 0.0);
    // One step right in the tensor is (c·du, s·du) in the frame; one step down (−s·dv, c·dv).
    let (step_x, step_y) = (c * du, s * du);
    for j in 0..side {
        let (row_x, row_y) = (origin.x - s * (j as f64 * dv), origin.y + c * (j as f64 * dv));
        for i in 0..side {
            // Far outside: the corner's value without stepping integers out of range.
            let fx = (row_x + step_x * i as f64).clamp(-2.0, w as f64 + 1.0);
            let fy = (row_y + step_y * i as f64).clamp(-2.0, h as f64 + 1.0);
            // floor() without the libm call baseline x86-64 makes of it:
            // fx, fy ≥ −2, so truncating fx + 4 is flooring it.
            let (x0, y0) = ((fx + 4.0) as i64 - 4, (fy + 4.0) as i64 - 4);
            let (ax, ay) = ((fx - x0 as f64) as f32, (fy - y0 as f64) as f32);
            let o = (j * side + i) * 3;
            let px = |x: i64, y: i64| -> Option<usize> {
                let (x, y) = match border {
                    Border::Replicate => (x.clamp(0, w - 1), y.clamp(0, h - 1)),
                    Border::Zero if x < 0 || y < 0 || x >= w || y >= h => return None,
                    Border::Zero => (x, y),
                };
                Some((y * w + x) as usize * 3)
            };
            let lerp = |p00: f32, p10: f32, p01: f32, p11: f32| {
                let top = p00 + (p10 - p00) * ax;
                let bottom = p01 + (p11 - p01) * ax;
                (top + (bottom - top) * ay) * (1.0 / 255.0)
            };
            let dst = &mut out[o..o + 3];
            if x0 >= 0 && y0 >= 0 && x0 + 1 < w && y0 + 1 < h {
                // Inside: the four neighbours straight from the rows.
                let k = ((y0 * w + x0) * 3) as usize;
                let (a, b) = (&raw[k..k + 6], &raw[k + w as usize * 3..k + w as usize * 3 + 6]);
                for (ch, d) in dst.iter_mut().enumerate() {
                    *d = lerp(a[ch] as f32, a[ch + 3] as f32, b[ch] as f32, b[ch + 3] as f32);
                }
            } else {
                // Byte offsets of the four neighbours (None: black border).
                let taps = [px(x0, y0), px(x0 + 1, y0), px(x0, y0 + 1), px(x0 + 1, y0 + 1)];
                let at = |t: Option<usize>, ch: usize| t.map_or(0.0, |k| raw[k + ch] as f32);
                for (ch, d) in dst.iter_mut().enumerate() {
                    *d = lerp(at(taps[0], ch), at(taps[1], ch), at(taps[2], ch), at(taps[3], ch));
                }
            }
        }
    }
    out
}

/// The square that holds the whole frame, centred on it: the palm
/// detector's letterboxed view.
pub fn letterbox_rect(width: u32, height: u32) -> RotatedRect {
    let side = width.max(height) as f64;
    RotatedRect { center: Point::new(width as f64 / 2.0, height as f64 / 2.0), width_px: side, height_px: side, rotation_rad: 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_square_maps_to_the_corners() {
        let r = RotatedRect { center: Point::new(50.0, 40.0), width_px: 20.0, height_px: 10.0, rotation_rad: 0.0 };
        assert_eq!(r.frame_from_unit(0.0, 0.0), Point::new(40.0, 35.0));
        assert_eq!(r.frame_from_unit(1.0, 1.0), Point::new(60.0, 45.0));
        let q = RotatedRect { rotation_rad: std::f64::consts::FRAC_PI_2, ..r };
        // A quarter turn clockwise on screen: the rectangle's +u axis runs down the frame (+y).
        let p = q.frame_from_unit(1.0, 0.5);
        assert!((p.x - 50.0).abs() < 1e-9 && (p.y - 50.0).abs() < 1e-9, "{p:?}");
    }

    #[test]
    fn transform_shifts_along_the_rotated_axis_and_squares() {
        let r = RotatedRect { center: Point::new(0.0, 0.0), width_px: 10.0, height_px: 20.0, rotation_rad: 0.0 };
        let t = r.transformed(2.0, -0.5);
        assert_eq!((t.center, t.width_px, t.height_px), (Point::new(0.0, -10.0), 40.0, 40.0));
        let q = RotatedRect { rotation_rad: std::f64::consts::FRAC_PI_2, ..r }.transformed(1.0, -0.5);
        assert!((q.center.x - 10.0).abs() < 1e-9 && q.center.y.abs() < 1e-9, "{:?}", q.center);
    }

    #[test]
    fn sampling_reads_the_pixels_under_the_rect() {
        let img = RgbImage::from_fn(8, 8, |x, y| image::Rgb([(x * 30) as u8, (y * 30) as u8, 255]));
        let r = RotatedRect { center: Point::new(4.0, 4.0), width_px: 8.0, height_px: 8.0, rotation_rad: 0.0 };
        let t = sample_rect(&img, &r, 8, Border::Zero);
        // Tensor pixel (i, j) reads frame pixel (i, j).
        assert!((t[(2 * 8 + 3) * 3] - 90.0 / 255.0).abs() < 1e-6);
        assert!((t[(2 * 8 + 3) * 3 + 1] - 60.0 / 255.0).abs() < 1e-6);
        assert_eq!(t[2], 1.0);
        let out = RotatedRect { center: Point::new(-100.0, 4.0), ..r };
        assert!(sample_rect(&img, &out, 4, Border::Zero).iter().all(|&v| v == 0.0));
        assert!(sample_rect(&img, &out, 4, Border::Replicate).chunks(3).all(|p| p[0] == 0.0 && p[2] == 1.0));
    }

    #[test]
    fn radians_normalise() {
        assert!((normalize_radians(3.0 * std::f64::consts::PI) + std::f64::consts::PI).abs() < 1e-12);
        assert!((normalize_radians(0.5) - 0.5).abs() < 1e-12);
    }

    /// The plain definition: every tap through the border rule.
    fn reference(img: &RgbImage, rect: &RotatedRect, side: usize, border: Border) -> Vec<f32> {
        let (w, h) = (img.width() as i64, img.height() as i64);
        let px = |x: i64, y: i64, ch: usize| -> f32 {
            let (x, y) = match border {
                Border::Replicate => (x.clamp(0, w - 1), y.clamp(0, h - 1)),
                Border::Zero if x < 0 || y < 0 || x >= w || y >= h => return 0.0,
                Border::Zero => (x, y),
            };
            img.get_pixel(x as u32, y as u32)[ch] as f32
        };
        let mut out = Vec::new();
        for j in 0..side {
            for i in 0..side {
                let p = rect.frame_from_unit(i as f64 / side as f64, j as f64 / side as f64);
                let (fx, fy) = (p.x.clamp(-2.0, w as f64 + 1.0), p.y.clamp(-2.0, h as f64 + 1.0));
                let (x0, y0) = (fx.floor() as i64, fy.floor() as i64);
                let (ax, ay) = ((fx - fx.floor()) as f32, (fy - fy.floor()) as f32);
                for ch in 0..3 {
                    let top = px(x0, y0, ch) + (px(x0 + 1, y0, ch) - px(x0, y0, ch)) * ax;
                    let bottom = px(x0, y0 + 1, ch) + (px(x0 + 1, y0 + 1, ch) - px(x0, y0 + 1, ch)) * ax;
                    out.push((top + (bottom - top) * ay) / 255.0);
                }
            }
        }
        out
    }

    proptest::proptest! {
        #[test]
        fn the_fast_sampler_matches_the_definition(
            cx in -20.0f64..60.0, cy in -20.0f64..50.0, size in 1.0f64..80.0, rot in -4.0f64..4.0, zero in proptest::bool::ANY,
        ) {
            let img = RgbImage::from_fn(40, 30, |x, y| image::Rgb([(x * 6) as u8, (y * 8) as u8, ((x * y) % 251) as u8]));
            let rect = RotatedRect { center: Point::new(cx, cy), width_px: size, height_px: size, rotation_rad: rot };
            let border = if zero { Border::Zero } else { Border::Replicate };
            let (fast, slow) = (sample_rect(&img, &rect, 12, border), reference(&img, &rect, 12, border));
            for (a, b) in fast.iter().zip(&slow) {
                proptest::prop_assert!((a - b).abs() < 1e-3, "{a} vs {b}");
            }
        }
    }
}
