//! RGB to YUV 4:2:0 (BT.601, limited range) for the video encoder: done
//! here on vector lanes, it halves the bytes piped to ffmpeg and spares its
//! scaler, which took a quarter of a render's CPU time converting rgb24.

use image::RgbImage;

use crate::vision::simd::{deinterleave_scalar, Planes, BLOCK};

/// The size of the encoded picture: H.264 and 4:2:0 want even sides, so an
/// odd last column or row is repeated.
pub fn even_size((w, h): (u32, u32)) -> (u32, u32) {
    (w + (w & 1), h + (h & 1))
}

/// `img` as planar YUV 4:2:0 of [`even_size`] into `out` (Y, then U, then
/// V, as ffmpeg's `yuv420p`): Y per pixel, U and V from each 2×2 block's
/// mean colour.
pub fn rgb_to_yuv420(img: &RgbImage, out: &mut Vec<u8>) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { convert_avx2(img, out) };
    }
    convert(img, out, deinterleave_scalar)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn convert_avx2(img: &RgbImage, out: &mut Vec<u8>) {
    convert(img, out, |px, p| crate::vision::simd::deinterleave_avx2(px, p))
}

/// One row's colour planes, `pw` pixels (an odd row's last one repeated).
struct RowPlanes {
    r: Vec<u8>,
    g: Vec<u8>,
    b: Vec<u8>,
}

impl RowPlanes {
    fn new(pw: usize) -> Self {
        RowPlanes { r: vec![0; pw], g: vec![0; pw], b: vec![0; pw] }
    }

    #[inline(always)]
    fn fill(&mut self, row: &[u8], split: impl Fn(&[u8], &mut Planes) -> usize) {
        let mut planes = Planes::default();
        let w = row.len() / 3;
        for (k, chunk) in row.chunks(BLOCK * 3).enumerate() {
            let n = split(chunk, &mut planes);
            let at = k * BLOCK;
            self.r[at..at + n].copy_from_slice(&planes.r[..n]);
            self.g[at..at + n].copy_from_slice(&planes.g[..n]);
            self.b[at..at + n].copy_from_slice(&planes.b[..n]);
        }
        for p in [&mut self.r, &mut self.g, &mut self.b] {
            if p.len() > w && w > 0 {
                p[w] = p[w - 1];
            }
        }
    }
}

#[inline(always)]
fn convert(img: &RgbImage, out: &mut Vec<u8>, split: impl Fn(&[u8], &mut Planes) -> usize + Copy) {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let (pw, ph) = even_size((w as u32, h as u32));
    let (pw, ph) = (pw as usize, ph as usize);
    let (cw, ch) = (pw / 2, ph / 2);
    out.clear();
    out.resize(pw * ph + 2 * cw * ch, 0);
    if w == 0 || h == 0 {
        return;
    }
    let (luma, chroma) = out.split_at_mut(pw * ph);
    let (u_plane, v_plane) = chroma.split_at_mut(cw * ch);
    let mut rows = [RowPlanes::new(pw), RowPlanes::new(pw)];
    let mut sums = [vec![0u16; cw], vec![0u16; cw], vec![0u16; cw]];
    let stride = w * 3;
    for cy in 0..ch {
        for (i, planes) in rows.iter_mut().enumerate() {
            let y = (2 * cy + i).min(h - 1);
            planes.fill(&img.as_raw()[y * stride..(y + 1) * stride], split);
            luma_row(planes, &mut luma[(2 * cy + i) * pw..(2 * cy + i + 1) * pw]);
        }
        chroma_row(&rows, &mut sums, &mut u_plane[cy * cw..(cy + 1) * cw], &mut v_plane[cy * cw..(cy + 1) * cw]);
    }
}

/// Y = 16 + (66 R + 129 G + 25 B + 128) / 256 (fits 16 bits: 56 228 at most).
#[inline(always)]
fn luma_row(p: &RowPlanes, y: &mut [u8]) {
    for (((y, &r), &g), &b) in y.iter_mut().zip(&p.r).zip(&p.g).zip(&p.b) {
        *y = (((66 * r as u16 + 129 * g as u16 + 25 * b as u16 + 128) >> 8) + 16) as u8;
    }
}

/// U and V of each 2×2 block from its colour sums (4 × the mean).
#[inline(always)]
fn chroma_row(rows: &[RowPlanes; 2], sums: &mut [Vec<u16>; 3], u: &mut [u8], v: &mut [u8]) {
    let [a, b] = rows;
    for (s, (p0, p1)) in sums.iter_mut().zip([(&a.r, &b.r), (&a.g, &b.g), (&a.b, &b.b)]) {
        for ((o, q0), q1) in s.iter_mut().zip(p0.chunks_exact(2)).zip(p1.chunks_exact(2)) {
            *o = q0[0] as u16 + q0[1] as u16 + q1[0] as u16 + q1[1] as u16;
        }
    }
    let [rs, gs, bs] = sums;
    for ((((u, v), &r), &g), &b) in u.iter_mut().zip(v.iter_mut()).zip(rs.iter()).zip(gs.iter()).zip(bs.iter()) {
        let (r, g, b) = (r as i32, g as i32, b as i32);
        *u = (((-38 * r - 74 * g + 112 * b + 512) >> 10) + 128) as u8;
        *v = (((112 * r - 94 * g - 18 * b + 512) >> 10) + 128) as u8;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// BT.601 limited range in floating point.
    fn reference(r: f64, g: f64, b: f64) -> [f64; 3] {
        let y = 16.0 + (65.481 * r + 128.553 * g + 24.966 * b) / 255.0;
        let u = 128.0 + (-37.797 * r - 74.203 * g + 112.0 * b) / 255.0;
        let v = 128.0 + (112.0 * r - 93.786 * g - 18.214 * b) / 255.0;
        [y, u, v]
    }

    fn noise(w: u32, h: u32, seed: u64) -> RgbImage {
        let mut rng = crate::rng::Rng::new(seed);
        RgbImage::from_fn(w, h, |_, _| image::Rgb([rng.below(256) as u8, rng.below(256) as u8, rng.below(256) as u8]))
    }

    #[test]
    fn planes_agree_with_bt601_within_one_level_at_any_size() {
        for (w, h) in [(1, 1), (3, 2), (64, 4), (67, 41), (130, 9), (200, 3)] {
            let img = noise(w, h, (w * h) as u64);
            let mut out = Vec::new();
            rgb_to_yuv420(&img, &mut out);
            let (pw, ph) = even_size((w, h));
            let (pw, ph) = (pw as usize, ph as usize);
            assert_eq!(out.len(), pw * ph * 3 / 2, "{w}×{h}");
            let at = |x: usize, y: usize| img.get_pixel((x as u32).min(w - 1), (y as u32).min(h - 1)).0.map(|c| c as f64);
            for y in 0..ph {
                for x in 0..pw {
                    let [r, g, b] = at(x, y);
                    let want = reference(r, g, b)[0];
                    assert!((out[y * pw + x] as f64 - want).abs() <= 1.0, "{w}×{h} Y at {x},{y}");
                }
            }
            let (cw, ch) = (pw / 2, ph / 2);
            for cy in 0..ch {
                for cx in 0..cw {
                    let mut m = [0.0; 3];
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let p = at(2 * cx + dx, 2 * cy + dy);
                        (0..3).for_each(|c| m[c] += p[c] / 4.0);
                    }
                    let [_, u, v] = reference(m[0], m[1], m[2]);
                    let (gu, gv) = (out[pw * ph + cy * cw + cx] as f64, out[pw * ph + cw * ch + cy * cw + cx] as f64);
                    assert!((gu - u).abs() <= 1.0 && (gv - v).abs() <= 1.0, "{w}×{h} UV at {cx},{cy}: {gu},{gv} want {u},{v}");
                }
            }
        }
    }

    #[test]
    fn the_vector_and_scalar_splits_give_the_same_planes() {
        let img = noise(301, 7, 5);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        rgb_to_yuv420(&img, &mut a);
        convert(&img, &mut b, deinterleave_scalar);
        assert_eq!(a, b);
    }
}
