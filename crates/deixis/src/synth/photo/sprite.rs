//! RGBA sprites cut out of real frames: transformed once per recording
//! (rotation and scale about an anchor, bilinear), then laid over each
//! frame at an integer offset.

use image::{RgbImage, RgbaImage};

use crate::geometry::Point;

/// An RGBA image whose pixel (0, 0) sits at `origin_px` in the frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Sprite {
    pub image: RgbaImage,
    pub origin_px: [i32; 2],
}

/// Premultiplied bilinear sample of the first `rows` rows of `img`;
/// outside them is transparent (a tap left out adds what a transparent one
/// would: +0).
#[inline(always)]
fn sample(img: &RgbaImage, x: f64, y: f64, rows: u32) -> [f32; 4] {
    let (x0, y0) = ((x - 0.5).floor(), (y - 0.5).floor());
    let (fx, fy) = ((x - 0.5 - x0) as f32, (y - 0.5 - y0) as f32);
    let mut acc = [0f32; 4];
    for (dy, wy) in [(0, 1.0 - fy), (1, fy)] {
        for (dx, wx) in [(0, 1.0 - fx), (1, fx)] {
            let (sx, sy) = (x0 as i64 + dx, y0 as i64 + dy);
            if sx < 0 || sy < 0 || sx >= img.width() as i64 || sy >= rows.min(img.height()) as i64 {
                continue;
            }
            let p = img.get_pixel(sx as u32, sy as u32).0;
            let w = wx * wy * p[3] as f32 / 255.0;
            for k in 0..3 {
                acc[k] += w * p[k] as f32;
            }
            acc[3] += w;
        }
    }
    acc
}

/// A premultiplied sample as a pixel; `None` where it is transparent.
#[inline(always)]
fn unpremultiplied([r, g, b, a]: [f32; 4]) -> Option<[u8; 4]> {
    // Colours are at most 255·a, so the +0.5 truncation rounds within u8.
    (a > 0.0).then(|| [(r / a + 0.5) as u8, (g / a + 0.5) as u8, (b / a + 0.5) as u8, (a * 255.0 + 0.5) as u8])
}

/// `src` rotated by `angle_rad` and scaled by `scale` about `pivot_src`
/// (sprite pixels), with the pivot landing on `pivot_frame`.
pub fn transformed(src: &RgbaImage, pivot_src: Point, pivot_frame: Point, angle_rad: f64, scale: f64) -> Sprite {
    transformed_skipping(src, pivot_src, pivot_frame, angle_rad, scale, true)
}

/// The turn of a sprite into the frame: the output box and, per output
/// pixel, the source point it samples.
struct Turn {
    pivot_src: Point,
    pivot_frame: Point,
    /// cos and sin of the angle, times the scale, and 1 / scale².
    c: f64,
    s: f64,
    k: f64,
    x1: f64,
    y1: f64,
    size: (u32, u32),
}

impl Turn {
    #[inline(always)]
    fn new(src: &RgbaImage, pivot_src: Point, pivot_frame: Point, angle_rad: f64, scale: f64) -> Self {
        let (c, s) = (angle_rad.cos() * scale, angle_rad.sin() * scale);
        let to_frame = |p: Point| {
            let d = p.minus(pivot_src);
            Point::new(pivot_frame.x + c * d.x - s * d.y, pivot_frame.y + s * d.x + c * d.y)
        };
        let (w, h) = (src.width() as f64, src.height() as f64);
        let corners = [Point::new(0.0, 0.0), Point::new(w, 0.0), Point::new(0.0, h), Point::new(w, h)].map(to_frame);
        let x1 = corners.iter().map(|p| p.x).fold(f64::MAX, f64::min).floor();
        let y1 = corners.iter().map(|p| p.y).fold(f64::MAX, f64::min).floor();
        let x2 = corners.iter().map(|p| p.x).fold(f64::MIN, f64::max).ceil();
        let y2 = corners.iter().map(|p| p.y).fold(f64::MIN, f64::max).ceil();
        let size = ((x2 - x1).max(1.0) as u32, (y2 - y1).max(1.0) as u32);
        Turn { pivot_src, pivot_frame, c, s, k: 1.0 / (scale * scale), x1, y1, size }
    }

    /// The source point output pixel `(ox, oy)` samples (the inverse
    /// rotation and scale).
    #[inline(always)]
    fn source_of(&self, ox: u32, oy: u32) -> Point {
        let (c, s, k) = (self.c, self.s, self.k);
        let d = Point::new(self.x1 + ox as f64 + 0.5 - self.pivot_frame.x, self.y1 + oy as f64 + 0.5 - self.pivot_frame.y);
        Point::new(self.pivot_src.x + k * (c * d.x + s * d.y), self.pivot_src.y + k * (-s * d.x + c * d.y))
    }

    fn sprite(&self, image: RgbaImage) -> Sprite {
        Sprite { image, origin_px: [self.x1 as i32, self.y1 as i32] }
    }
}

/// Which output pixels of a turn sample `src`: those whose bilinear taps
/// may hold an opaque pixel (with `skip`, pixels whose four taps are all
/// transparent, most of a hand sprite's box, are passed over too).
struct Sampled<'a> {
    turn: &'a Turn,
    size: (f64, f64),
    /// The columns of each source row that hold opaque pixels.
    spans: Vec<[usize; 2]>,
    skip: bool,
}

impl<'a> Sampled<'a> {
    fn new(turn: &'a Turn, src: &RgbaImage, skip: bool) -> Self {
        Sampled { turn, size: (src.width() as f64, src.height() as f64), spans: image_alpha_spans(src), skip }
    }

    /// The source point of output pixel `(ox, oy)` and its upper taps'
    /// row, or `None` where it is transparent without sampling. Inlined
    /// into each turn's own loop, built with its CPU features.
    #[inline(always)]
    fn at(&self, ox: u32, oy: u32) -> Option<(Point, i64)> {
        let q = self.turn.source_of(ox, oy);
        let (w, h) = self.size;
        // All four taps off the source (the turned box's corners): transparent.
        if q.x < -0.5 || q.y < -0.5 || q.x > w + 0.5 || q.y > h + 0.5 {
            return None;
        }
        let (x0, y0) = ((q.x - 0.5).floor() as i64, (q.y - 0.5).floor() as i64);
        // Whether source row `y` has an opaque pixel in columns `x0`, `x0 + 1`.
        let opaque = |y: i64| y >= 0 && self.spans.get(y as usize).is_some_and(|&[a, b]| x0 + 1 >= a as i64 && x0 < b as i64);
        (!self.skip || opaque(y0) || opaque(y0 + 1)).then_some((q, y0))
    }
}

crate::vision::simd::avx2_build! {
    /// [`transformed`]; with `skip`, output pixels whose four source taps are
    /// all transparent are left so without sampling (the same result, tested).
    /// Built for AVX2 with SSE4.1 (one instruction per `floor`; every value the same).
    fn transformed_skipping(src: &RgbaImage, pivot_src: Point, pivot_frame: Point, angle_rad: f64, scale: f64, skip: bool) -> Sprite = transformed_body, features = "avx2,sse4.1"
}

#[inline(always)]
fn transformed_body(src: &RgbaImage, pivot_src: Point, pivot_frame: Point, angle_rad: f64, scale: f64, skip: bool) -> Sprite {
    let turn = Turn::new(src, pivot_src, pivot_frame, angle_rad, scale);
    let sampled = Sampled::new(&turn, src, skip);
    let mut out = RgbaImage::new(turn.size.0, turn.size.1);
    for (ox, oy, px) in out.enumerate_pixels_mut() {
        let Some((q, _)) = sampled.at(ox, oy) else { continue };
        if let Some(v) = unpremultiplied(sample(src, q.x, q.y, src.height())) {
            px.0 = v;
        }
    }
    turn.sprite(out)
}

/// Writes pixel `px` at `(ox, oy)`, its row's span widened to it where it
/// has alpha (pixels come row by row, left to right).
#[inline(always)]
fn put_noted(image: &mut RgbaImage, spans: &mut [[usize; 2]], ox: u32, oy: u32, px: [u8; 4]) {
    image.put_pixel(ox, oy, image::Rgba(px));
    if px[3] != 0 {
        let span = &mut spans[oy as usize];
        *span = [span[0].min(ox as usize), ox as usize + 1];
    }
}

/// A turned sprite with its [`alpha_spans`], noted while it was made.
pub type Turned = (Sprite, Vec<[usize; 2]>);

crate::vision::simd::avx2_build! {
    /// [`transformed`] of `src` and, in the same pass, of its copies whose
    /// rows from `cuts[i]` on are transparent (a finger cut back towards
    /// the knuckles), in the order of `cuts`, then `src`'s own, each with
    /// its spans. They share the turned box, and a copy's pixel differs
    /// from the whole sprite's only where a bilinear tap reaches its cut:
    /// that band, one source row high, is sampled again; past it the copy
    /// is transparent. The same bytes as turning each copy (tested), at
    /// about the cost of one turn, and no scan for the spans.
    pub fn transformed_with_cuts(src: &RgbaImage, pivot_src: Point, pivot_frame: Point, angle_rad: f64, scale: f64, cuts: &[u32]) -> Vec<Turned> = with_cuts_body, features = "avx2,sse4.1"
}

#[inline(always)]
fn with_cuts_body(src: &RgbaImage, pivot_src: Point, pivot_frame: Point, angle_rad: f64, scale: f64, cuts: &[u32]) -> Vec<Turned> {
    let turn = Turn::new(src, pivot_src, pivot_frame, angle_rad, scale);
    let (ow, oh) = turn.size;
    let mut images: Vec<RgbaImage> = (0..=cuts.len()).map(|_| RgbaImage::new(ow, oh)).collect();
    // Per image and row, the first and last-plus-one column with alpha.
    let mut spans: Vec<Vec<[usize; 2]>> = (0..=cuts.len()).map(|_| vec![[usize::MAX, 0]; oh as usize]).collect();
    let (copies, whole) = images.split_at_mut(cuts.len());
    let (copy_spans, whole_spans) = spans.split_at_mut(cuts.len());
    let sampled = Sampled::new(&turn, src, true);
    for (oy, ox) in (0..oh).flat_map(|oy| (0..ow).map(move |ox| (oy, ox))) {
        let Some((q, y0)) = sampled.at(ox, oy) else { continue };
        // Transparent in the whole sprite: in every copy too (fewer opaque taps).
        let Some(px) = unpremultiplied(sample(src, q.x, q.y, src.height())) else { continue };
        put_noted(&mut whole[0], &mut whole_spans[0], ox, oy, px);
        for ((copy, spans), &cut) in copies.iter_mut().zip(copy_spans.iter_mut()).zip(cuts) {
            let px = match y0 + 1 < cut as i64 {
                // Both tap rows above the cut: the whole sprite's sample.
                true => Some(px),
                false if y0 < cut as i64 => unpremultiplied(sample(src, q.x, q.y, cut)),
                false => None,
            };
            if let Some(px) = px {
                put_noted(copy, spans, ox, oy, px);
            }
        }
    }
    let empty_as_zero = |s: Vec<[usize; 2]>| s.into_iter().map(|[a, b]| if b == 0 { [0, 0] } else { [a, b] }).collect();
    images.into_iter().zip(spans).map(|(image, s)| (turn.sprite(image), empty_as_zero(s))).collect()
}

/// Frame pixels a sprite placed at `offset` covers: `(x range, y range)`
/// in frame and the matching sprite start.
fn overlap(frame: (u32, u32), s: &Sprite, offset: [i32; 2]) -> Option<([usize; 2], [usize; 2], [usize; 2])> {
    let (ox, oy) = (s.origin_px[0] + offset[0], s.origin_px[1] + offset[1]);
    let x1 = ox.max(0);
    let y1 = oy.max(0);
    let x2 = (ox + s.image.width() as i32).min(frame.0 as i32);
    let y2 = (oy + s.image.height() as i32).min(frame.1 as i32);
    (x1 < x2 && y1 < y2).then(|| ([x1 as usize, x2 as usize], [y1 as usize, y2 as usize], [(x1 - ox) as usize, (y1 - oy) as usize]))
}

/// The columns `[first, end)` of each row of `s` where its alpha is not
/// zero (`[0, 0]` for an empty row): a turned sprite carries wide
/// transparent corners, which blits then skip without looking at them.
pub fn alpha_spans(s: &Sprite) -> Vec<[usize; 2]> {
    image_alpha_spans(&s.image)
}

fn image_alpha_spans(image: &RgbaImage) -> Vec<[usize; 2]> {
    let w = image.width() as usize;
    image.as_raw().chunks_exact(4 * w.max(1)).map(row_alpha_span).collect()
}

/// Pixels per block of [`row_alpha_span`]'s scan.
const SPAN_BLOCK: usize = 16;

/// `[first, end)` of the pixels of an RGBA row whose alpha is not zero,
/// `[0, 0]` when none: blocks of 16 pixels tested at once (their bytes
/// ORed as words, the alpha bytes masked) from each end, then the pixels of
/// the first block that holds one (most of a turned sprite's rows are long
/// transparent margins).
fn row_alpha_span(row: &[u8]) -> [usize; 2] {
    const ALPHA: u64 = 0xFF00_0000_FF00_0000;
    let any = |block: &[u8]| {
        let words = block.chunks_exact(8);
        let tail = words.remainder().get(3).copied().unwrap_or(0);
        words.fold(0, |a, w| a | u64::from_le_bytes(w.try_into().unwrap_or([0; 8]))) & ALPHA != 0 || tail != 0
    };
    let px = row.len() / 4;
    let blocks = px.div_ceil(SPAN_BLOCK);
    let block = |b: usize| &row[4 * b * SPAN_BLOCK..4 * ((b + 1) * SPAN_BLOCK).min(px)];
    let Some(first_block) = (0..blocks).find(|&b| any(block(b))) else { return [0, 0] };
    let last_block = (first_block..blocks).rev().find(|&b| any(block(b))).unwrap_or(first_block);
    let first = block(first_block).chunks_exact(4).position(|p| p[3] != 0).unwrap_or(0);
    let last = block(last_block).chunks_exact(4).rposition(|p| p[3] != 0).unwrap_or(0);
    [first_block * SPAN_BLOCK + first, last_block * SPAN_BLOCK + last + 1]
}

/// The frame columns of row `row` of the overlap whose sprite pixels may
/// be opaque: `xs` clipped to the row's span (`start_x` is the sprite
/// column at `xs[0]`).
fn row_columns(xs: [usize; 2], start_x: usize, span: [usize; 2]) -> [usize; 2] {
    let lo = xs[0] + span[0].saturating_sub(start_x);
    let hi = (xs[0] + span[1].saturating_sub(start_x)).min(xs[1]);
    [lo.min(hi), hi]
}

/// Lays `s` over `frame`, moved by `offset`, at `opacity` (0–1), its
/// colours times `gain` / 256; `spans` are its [`alpha_spans`].
pub fn blit_over(frame: &mut RgbImage, s: &Sprite, spans: &[[usize; 2]], offset: [i32; 2], opacity: f32, gain: u16) {
    let Some((xs, ys, start)) = overlap(frame.dimensions(), s, offset) else { return };
    let fw = frame.width() as usize;
    let sw = s.image.width() as usize;
    let k = (opacity.clamp(0.0, 1.0) * 256.0) as u32;
    let (dst, src) = (frame.as_mut(), s.image.as_raw());
    for (row, y) in (ys[0]..ys[1]).enumerate() {
        let [x1, x2] = row_columns(xs, start[0], spans[start[1] + row]);
        let d = &mut dst[3 * (y * fw + x1)..3 * (y * fw + x2)];
        let si = 4 * ((start[1] + row) * sw + start[0] + x1 - xs[0]);
        blend_row(d, &src[si..si + 4 * (x2 - x1)], k, gain);
    }
}

/// RGB pixels `d` under RGBA pixels `s` (as many), alpha times `k` / 256 (k ≤ 256),
/// colours times `gain` / 256: `(d·(255 − a) + v·a + 127) / 255` per channel.
fn blend_row(d: &mut [u8], s: &[u8], k: u32, gain: u16) {
    #[cfg(target_arch = "x86_64")]
    if crate::vision::simd::has_avx512_vbmi() {
        // SAFETY: the CPU supports AVX-512 F, BW, VL and VBMI, checked just above.
        return unsafe { blend_row_avx512_vbmi(d, s, k, gain) };
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { blend_row_avx2(d, s, k, gain) };
    }
    blend_row_scalar(d, s, k, gain)
}

fn blend_row_scalar(d: &mut [u8], s: &[u8], k: u32, gain: u16) {
    for (dp, sp) in d.chunks_exact_mut(3).zip(s.chunks_exact(4)) {
        let a = (sp[3] as u32 * k) >> 8;
        if a == 0 {
            continue;
        }
        for c in 0..3 {
            let v = ((sp[c] as u32 * gain as u32) >> 8).min(255);
            dp[c] = ((dp[c] as u32 * (255 - a) + v * a + 127) / 255) as u8;
        }
    }
}

/// Byte j of the 4-byte layout from byte 3(j/4) + j%4 of the RGB pixels
/// (alpha slots: any), and back; the alpha byte to every byte of its pixel
/// (within 16-byte lanes).
const BLEND_SPREAD: [u8; 64] = blend_table(0);
const BLEND_GATHER: [u8; 64] = blend_table(1);
const BLEND_ALPHA: [u8; 64] = blend_table(2);

const fn blend_table(which: u8) -> [u8; 64] {
    let mut t = [0u8; 64];
    let mut j = 0;
    while j < 64 {
        t[j] = match which {
            0 => 3 * (j / 4) + if j % 4 < 3 { j % 4 } else { 2 },
            1 if j < 48 => 4 * (j / 3) + j % 3,
            1 => 0,
            _ => j % 16 / 4 * 4 + 3,
        } as u8;
        j += 1;
    }
    t
}

/// [`blend_row_scalar`] 16 pixels at a time in 16-bit lanes: the RGB
/// pixels spread to the sprite's 4-byte layout by a byte permute, blended
/// there (a pixel of alpha 0 keeps its value, as the scalar skip does) and
/// gathered back; x / 255 as `(x + 1 + (x >> 8)) >> 8`, exact below 65 536.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vl,avx512vbmi")]
fn blend_row_avx512_vbmi(d: &mut [u8], s: &[u8], k: u32, gain: u16) {
    use std::arch::x86_64::*;
    const RGB: u64 = (1 << 48) - 1;
    let n = (d.len() / 3).min(s.len() / 4);
    let full = n / 16;
    // SAFETY: 64-byte loads of 64-byte arrays.
    let [spread, gather, alpha] = [&BLEND_SPREAD, &BLEND_GATHER, &BLEND_ALPHA].map(|a| unsafe { _mm512_loadu_si512(a.as_ptr().cast()) });
    let (kv, gv) = (_mm512_set1_epi16(k as i16), _mm512_set1_epi16(gain as i16));
    let (c255, c127, one) = (_mm512_set1_epi16(255), _mm512_set1_epi16(127), _mm512_set1_epi16(1));
    for i in 0..full {
        // SAFETY: pixels 16i..16i+16 are inside both rows (i < n / 16): 64
        // bytes of `s` and the first 48 of 64 bytes of `d` (the others are
        // masked off, read as zero and not written).
        unsafe {
            let (sp, dp) = (s.as_ptr().add(64 * i), d.as_mut_ptr().add(48 * i));
            let src = _mm512_loadu_si512(sp.cast());
            let dst = _mm512_permutexvar_epi8(spread, _mm512_maskz_loadu_epi8(RGB, dp.cast()));
            let a8 = _mm512_shuffle_epi8(src, alpha);
            let half = |v: __m512i, h: usize| _mm512_cvtepu8_epi16(crate::vision::simd::halves_avx512(v)[h]);
            let blend = |h: usize| {
                let a = _mm512_srli_epi16::<8>(_mm512_mullo_epi16(half(a8, h), kv));
                let v = _mm512_min_epu16(_mm512_mulhi_epu16(_mm512_slli_epi16::<8>(half(src, h)), gv), c255);
                let x = _mm512_add_epi16(
                    _mm512_add_epi16(_mm512_mullo_epi16(half(dst, h), _mm512_sub_epi16(c255, a)), _mm512_mullo_epi16(v, a)),
                    c127,
                );
                _mm512_cvtepi16_epi8(_mm512_srli_epi16::<8>(_mm512_add_epi16(_mm512_add_epi16(x, one), _mm512_srli_epi16::<8>(x))))
            };
            let out = _mm512_inserti64x4::<1>(_mm512_castsi256_si512(blend(0)), blend(1));
            _mm512_mask_storeu_epi8(dp.cast(), RGB, _mm512_permutexvar_epi8(gather, out));
        }
    }
    blend_row_scalar(&mut d[48 * full..], &s[64 * full..], k, gain);
}

/// [`blend_row_avx512_vbmi`] on AVX2, 8 pixels at a time: byte shuffles
/// work within 16-byte lanes, so each lane holds 4 pixels, its RGB bytes
/// loaded from where they start (12 bytes apart, 16 read) and stored back
/// with the 4 bytes after them as they were. Pixel by pixel the blend was a
/// tenth of extraction on an AVX2-only CPU.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn blend_row_avx2(d: &mut [u8], s: &[u8], k: u32, gain: u16) {
    use std::arch::x86_64::*;
    let n = (d.len() / 3).min(s.len() / 4);
    // 8 pixels a step, while the second lane's 16-byte load and store (24
    // bytes of pixels, 4 after) stay inside `d`.
    let steps = if n >= 10 { (n - 2) / 8 } else { 0 };
    // SAFETY: 16-byte loads of the first 16 bytes of 64-byte arrays.
    let [spread, gather, alpha] =
        [&BLEND_SPREAD, &BLEND_GATHER, &BLEND_ALPHA].map(|a| _mm256_broadcastsi128_si256(unsafe { _mm_loadu_si128(a.as_ptr().cast()) }));
    let (kv, gv) = (_mm256_set1_epi16(k as i16), _mm256_set1_epi16(gain as i16));
    let (c255, c127, one) = (_mm256_set1_epi16(255), _mm256_set1_epi16(127), _mm256_set1_epi16(1));
    // The first 12 bytes of each lane are the result's; the rest stay.
    let ours = _mm256_broadcastsi128_si256(_mm_setr_epi8(-1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, 0, 0, 0, 0));
    for i in 0..steps {
        // SAFETY: pixels 8i..8i+8 are inside both rows; the loads and stores
        // of `d` cover bytes 24i..24i+28 < 3n (8i + 10 ≤ n), those of `s`
        // bytes 32i..32i+32 ≤ 4n.
        unsafe {
            let (sp, dp) = (s.as_ptr().add(32 * i), d.as_mut_ptr().add(24 * i));
            let src = _mm256_loadu_si256(sp.cast());
            let was = _mm256_inserti128_si256::<1>(_mm256_castsi128_si256(_mm_loadu_si128(dp.cast())), _mm_loadu_si128(dp.add(12).cast()));
            let dst = _mm256_shuffle_epi8(was, spread);
            let a8 = _mm256_shuffle_epi8(src, alpha);
            let half = |v: __m256i, h: usize| {
                _mm256_cvtepu8_epi16(if h == 0 { _mm256_castsi256_si128(v) } else { _mm256_extracti128_si256::<1>(v) })
            };
            let blend = |h: usize| {
                let a = _mm256_srli_epi16::<8>(_mm256_mullo_epi16(half(a8, h), kv));
                let v = _mm256_min_epu16(_mm256_mulhi_epu16(_mm256_slli_epi16::<8>(half(src, h)), gv), c255);
                let x = _mm256_add_epi16(
                    _mm256_add_epi16(_mm256_mullo_epi16(half(dst, h), _mm256_sub_epi16(c255, a)), _mm256_mullo_epi16(v, a)),
                    c127,
                );
                _mm256_srli_epi16::<8>(_mm256_add_epi16(_mm256_add_epi16(x, one), _mm256_srli_epi16::<8>(x)))
            };
            // Packing interleaves the halves' lanes; the permute puts pixels 0–3 low, 4–7 high.
            let out = _mm256_permute4x64_epi64::<0b11_01_10_00>(_mm256_packus_epi16(blend(0), blend(1)));
            let rgb = _mm256_blendv_epi8(was, _mm256_shuffle_epi8(out, gather), ours);
            _mm_storeu_si128(dp.cast(), _mm256_castsi256_si128(rgb));
            _mm_storeu_si128(dp.add(12).cast(), _mm256_extracti128_si256::<1>(rgb));
        }
    }
    blend_row_scalar(&mut d[24 * steps..], &s[32 * steps..], k, gain);
}

/// Darkens `frame` under the alpha of `s` moved by `offset`, by up to
/// `strength` (0–1), where `receives` says a pixel can take a shadow;
/// `spans` are the sprite's [`alpha_spans`].
pub fn shade_under(frame: &mut RgbImage, s: &Sprite, spans: &[[usize; 2]], offset: [i32; 2], strength: f32, receives: &[bool]) {
    let Some((xs, ys, start)) = overlap(frame.dimensions(), s, offset) else { return };
    let fw = frame.width() as usize;
    let sw = s.image.width() as usize;
    let k = (strength.clamp(0.0, 1.0) * 256.0) as u32;
    let src = s.image.as_raw();
    let dst = frame.as_mut();
    for (row, y) in (ys[0]..ys[1]).enumerate() {
        let [x1, x2] = row_columns(xs, start[0], spans[start[1] + row]);
        for x in x1..x2 {
            if !receives[y * fw + x] {
                continue;
            }
            let a = (src[4 * ((start[1] + row) * sw + start[0] + x - xs[0]) + 3] as u32 * k) >> 8;
            for c in 0..3 {
                let v = &mut dst[3 * (y * fw + x) + c];
                *v = ((*v as u32 * (255 - a)) / 255) as u8;
            }
        }
    }
}

/// The alpha of `s` box-blurred by `radius_px`, as a sprite of its own
/// (colour black), one pixel of margin per blur pixel: a running sum along
/// each row, divided by the box side, then one down each column, likewise
/// (outside the sprite counts as 0).
pub fn blurred_alpha(s: &Sprite, radius_px: u32) -> Sprite {
    let r = radius_px as usize;
    let (sw, sh) = (s.image.width() as usize, s.image.height() as usize);
    let (w, h, n) = (sw + 2 * r, sh + 2 * r, (2 * r + 1) as u32);
    // Row sums: each output row's window reads `line`, the sprite row
    // between 2r zeros on each side (output x is line index x … x + 2r).
    let mut horiz = vec![0u32; w * h];
    let mut line = vec![0u32; w + 2 * r];
    for (sy, src) in s.image.as_raw().chunks_exact(4 * sw.max(1)).enumerate().take(sh) {
        line[2 * r..2 * r + sw].iter_mut().zip(src.chunks_exact(4)).for_each(|(l, p)| *l = p[3] as u32);
        let out = &mut horiz[(sy + r) * w..(sy + r + 1) * w];
        let mut sum: u32 = line[..=2 * r].iter().sum();
        for (x, o) in out.iter_mut().enumerate() {
            *o = sum / n;
            sum = sum + line.get(x + 2 * r + 1).copied().unwrap_or(0) - line[x];
        }
    }
    // Column sums, a row at a time: `sums` holds rows y − r … y + r.
    let row = |y: isize| (0..h as isize).contains(&y).then(|| &horiz[y as usize * w..(y as usize + 1) * w]);
    let mut sums = vec![0u32; w];
    for y in -(r as isize)..=r as isize {
        if let Some(hr) = row(y) {
            sums.iter_mut().zip(hr).for_each(|(a, &v)| *a += v);
        }
    }
    let mut out = RgbaImage::new(w as u32, h as u32);
    for (y, dst) in out.chunks_exact_mut(4 * w.max(1)).enumerate().take(h) {
        dst.chunks_exact_mut(4).zip(&sums).for_each(|(p, &a)| p[3] = (a / n) as u8);
        let y = y as isize;
        if let Some(add) = row(y + r as isize + 1) {
            sums.iter_mut().zip(add).for_each(|(a, &v)| *a += v);
        }
        if let Some(sub) = row(y - r as isize) {
            sums.iter_mut().zip(sub).for_each(|(a, &v)| *a -= v);
        }
    }
    Sprite { image: out, origin_px: [s.origin_px[0] - r as i32, s.origin_px[1] - r as i32] }
}

#[cfg(test)]
mod blend_tests {
    use super::*;

    /// The vector blend equals the scalar one byte for byte: rows of every
    /// length up to 70 pixels, any pixels, opacities 0 to 1, gains to 383.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn vector_blend_equals_scalar_blend() {
        let (vbmi, avx2) = (crate::vision::simd::has_avx512_vbmi(), std::arch::is_x86_feature_detected!("avx2"));
        let mut rng = crate::rng::Rng::new(17);
        for n in 0..70 {
            for (k, gain) in [(256, 256), (0, 300), (1, 129), (128, 383), (255, 256), (256, 383)] {
                let d: Vec<u8> = (0..3 * n).map(|_| rng.below(256) as u8).collect();
                let s: Vec<u8> = (0..4 * n).map(|i| if i % 4 == 3 && i % 3 == 0 { 0 } else { rng.below(256) as u8 }).collect();
                let (mut a, mut b) = (d.clone(), d.clone());
                blend_row_scalar(&mut a, &s, k, gain);
                if vbmi {
                    // SAFETY: AVX-512 F, BW, VL and VBMI are present, checked above.
                    unsafe { blend_row_avx512_vbmi(&mut b, &s, k, gain) };
                    assert_eq!(a, b, "{n} pixels, k {k}, gain {gain}");
                }
                if avx2 {
                    let mut c = d.clone();
                    // SAFETY: AVX2 is present, checked above.
                    unsafe { blend_row_avx2(&mut c, &s, k, gain) };
                    assert_eq!(a, c, "{n} pixels, k {k}, gain {gain}, AVX2");
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(size: u32, a: u8) -> RgbaImage {
        RgbaImage::from_pixel(size, size, image::Rgba([200, 100, 50, a]))
    }

    #[test]
    fn identity_transform_keeps_the_sprite() {
        let src = square(6, 255);
        let s = transformed(&src, Point::new(3.0, 3.0), Point::new(13.0, 23.0), 0.0, 1.0);
        assert_eq!(s.origin_px, [10, 20]);
        assert_eq!(s.image, src);
    }

    #[test]
    fn quarter_turn_moves_a_corner_about_the_pivot() {
        let mut src = RgbaImage::new(4, 2);
        src.put_pixel(3, 0, image::Rgba([255, 0, 0, 255]));
        // Pivot at the sprite's top-left corner; +90° maps (3.5, 0.5) to (-0.5, 3.5).
        let s = transformed(&src, Point::new(0.0, 0.0), Point::new(10.0, 10.0), std::f64::consts::FRAC_PI_2, 1.0);
        let at = |x: i32, y: i32| s.image.get_pixel((x - s.origin_px[0]) as u32, (y - s.origin_px[1]) as u32).0;
        assert_eq!(at(9, 13), [255, 0, 0, 255]);
        assert_eq!(at(9, 10)[3], 0);
    }

    #[test]
    fn blit_blends_by_alpha_and_clips_at_the_border() {
        let mut frame = RgbImage::from_pixel(4, 4, image::Rgb([0, 0, 0]));
        let s = Sprite { image: square(3, 128), origin_px: [2, 2] };
        blit_over(&mut frame, &s, &alpha_spans(&s), [0, 0], 1.0, 256);
        assert_eq!(frame.get_pixel(3, 3).0, [100, 50, 25]);
        assert_eq!(frame.get_pixel(1, 1).0, [0, 0, 0]);
        let mut f2 = RgbImage::from_pixel(4, 4, image::Rgb([0, 0, 0]));
        blit_over(&mut f2, &s, &alpha_spans(&s), [-10, 0], 1.0, 256);
        assert_eq!(f2, RgbImage::from_pixel(4, 4, image::Rgb([0, 0, 0])));
    }

    #[test]
    fn shadow_darkens_only_receiving_pixels() {
        let mut frame = RgbImage::from_pixel(2, 1, image::Rgb([200, 200, 200]));
        let s = Sprite { image: square(2, 255), origin_px: [0, 0] };
        shade_under(&mut frame, &s, &alpha_spans(&s), [0, 0], 0.5, &[true, false]);
        assert_eq!(frame.get_pixel(0, 0).0, [100, 100, 100]);
        assert_eq!(frame.get_pixel(1, 0).0, [200, 200, 200]);
    }

    #[test]
    fn blur_spreads_alpha_and_keeps_its_mass() {
        let mut img = RgbaImage::new(5, 5);
        img.put_pixel(2, 2, image::Rgba([0, 0, 0, 225]));
        let b = blurred_alpha(&Sprite { image: img, origin_px: [0, 0] }, 1);
        assert_eq!(b.origin_px, [-1, -1]);
        let total: u32 = b.image.pixels().map(|p| p.0[3] as u32).sum();
        assert_eq!(total, 225);
        assert_eq!(b.image.get_pixel(3, 3).0[3], 25);
    }

    mod span_props {
        use super::super::*;
        use proptest::prelude::*;

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(80))]
            /// Skipping samples whose taps are all transparent changes no pixel.
            #[test]
            fn skipping_transparent_taps_changes_no_pixel(
                (w, h, alpha) in (1u32..24, 1u32..20).prop_flat_map(|(w, h)| (Just(w), Just(h), proptest::collection::vec(prop_oneof![3 => Just(0u8), 1 => any::<u8>()], (w * h) as usize))),
                angle in -3.2f64..3.2,
                scale in 0.4f64..2.5,
                pivot in (-3.0f64..27.0, -3.0f64..23.0),
            ) {
                let src = RgbaImage::from_fn(w, h, |x, y| image::Rgba([(x * 37) as u8, (y * 53) as u8, 90, alpha[(y * w + x) as usize]]));
                let (p, at) = (Point::new(pivot.0, pivot.1), Point::new(40.0, 30.0));
                prop_assert_eq!(
                    transformed_skipping(&src, p, at, angle, scale, true),
                    transformed_skipping(&src, p, at, angle, scale, false)
                );
            }
        }

        /// The blur as first written: each pixel's window read through
        /// bounds-checked lookups.
        fn blurred_alpha_reference(s: &Sprite, radius_px: u32) -> Sprite {
            let r = radius_px as i64;
            let (w, h) = (s.image.width() as i64 + 2 * r, s.image.height() as i64 + 2 * r);
            let alpha = |x: i64, y: i64| -> u32 {
                let (sx, sy) = (x - r, y - r);
                if sx < 0 || sy < 0 || sx >= s.image.width() as i64 || sy >= s.image.height() as i64 {
                    0
                } else {
                    s.image.get_pixel(sx as u32, sy as u32).0[3] as u32
                }
            };
            let n = (2 * r + 1) as u32;
            let mut horiz = vec![0u32; (w * h) as usize];
            for y in 0..h {
                let mut sum: u32 = (-r..=r).map(|x| alpha(x, y)).sum();
                for x in 0..w {
                    horiz[(y * w + x) as usize] = sum / n;
                    sum = sum + alpha(x + r + 1, y) - alpha(x - r, y);
                }
            }
            let at = |x: i64, y: i64| if y < 0 || y >= h { 0 } else { horiz[(y * w + x) as usize] };
            let mut out = RgbaImage::new(w as u32, h as u32);
            for x in 0..w {
                let mut sum: u32 = (-r..=r).map(|y| at(x, y)).sum();
                for y in 0..h {
                    out.get_pixel_mut(x as u32, y as u32).0 = [0, 0, 0, (sum / n) as u8];
                    sum = sum + at(x, y + r + 1) - at(x, y - r);
                }
            }
            Sprite { image: out, origin_px: [s.origin_px[0] - r as i32, s.origin_px[1] - r as i32] }
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(80))]
            /// The blur on slices equals the per-pixel one, and the spans
            /// scanned by blocks equal a pixel-by-pixel scan.
            #[test]
            fn blur_and_spans_equal_their_per_pixel_forms(
                (w, h, alpha) in (1u32..40, 0u32..20).prop_flat_map(|(w, h)| (Just(w), Just(h), proptest::collection::vec(prop_oneof![3 => Just(0u8), 1 => any::<u8>()], (w * h) as usize))),
                radius in 0u32..9,
            ) {
                let image = RgbaImage::from_fn(w, h, |x, y| image::Rgba([9, 8, 7, alpha[(y * w + x) as usize]]));
                let s = Sprite { image, origin_px: [3, -2] };
                prop_assert_eq!(blurred_alpha(&s, radius), blurred_alpha_reference(&s, radius));
                let by_pixel: Vec<[usize; 2]> = (0..h).map(|y| {
                    let on: Vec<u32> = (0..w).filter(|&x| s.image.get_pixel(x, y).0[3] != 0).collect();
                    on.first().zip(on.last()).map_or([0, 0], |(&a, &b)| [a as usize, b as usize + 1])
                }).collect();
                prop_assert_eq!(alpha_spans(&s), by_pixel);
            }
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(80))]
            /// Turning a sprite with cuts gives, byte for byte, the turns of
            /// its copies cut (rows from the cut on transparent), then its
            /// own, each with its spans.
            #[test]
            fn turns_with_cuts_equal_the_turns_of_cut_copies(
                (w, h, alpha) in (1u32..24, 1u32..20).prop_flat_map(|(w, h)| (Just(w), Just(h), proptest::collection::vec(prop_oneof![1 => Just(0u8), 3 => any::<u8>()], (w * h) as usize))),
                cuts in proptest::collection::vec(0u32..24, 0..4),
                angle in -3.2f64..3.2,
                scale in 0.4f64..2.5,
                pivot in (-3.0f64..27.0, -3.0f64..23.0),
            ) {
                let src = RgbaImage::from_fn(w, h, |x, y| image::Rgba([(x * 37) as u8, (y * 53) as u8, 90, alpha[(y * w + x) as usize]]));
                let (p, at) = (Point::new(pivot.0, pivot.1), Point::new(40.0, 30.0));
                let cut_copy = |cut: u32| {
                    let mut c = src.clone();
                    c.enumerate_pixels_mut().filter(|(_, y, _)| *y >= cut).for_each(|(_, _, px)| px.0[3] = 0);
                    transformed(&c, p, at, angle, scale)
                };
                let mut want: Vec<Sprite> = cuts.iter().map(|&c| cut_copy(c)).collect();
                want.push(transformed(&src, p, at, angle, scale));
                let want: Vec<Turned> = want.into_iter().map(|s| { let spans = alpha_spans(&s); (s, spans) }).collect();
                prop_assert_eq!(transformed_with_cuts(&src, p, at, angle, scale, &cuts), want);
            }
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(80))]
            /// Blits that skip each row's transparent margin equal blits
            /// over whole rows, at any offset, clipped at the frame.
            #[test]
            fn blits_over_the_spans_equal_blits_over_whole_rows(
                (w, h, alpha) in (1u32..24, 1u32..20).prop_flat_map(|(w, h)| (Just(w), Just(h), proptest::collection::vec(prop_oneof![Just(0u8), any::<u8>()], (w * h) as usize))),
                offset in (-30i32..30, -25i32..25),
                origin in (-5i32..5, -5i32..5),
                opacity in 0.0f32..1.0,
            ) {
                let image = RgbaImage::from_fn(w, h, |x, y| {
                    let a = alpha[(y * w + x) as usize];
                    image::Rgba([(x * 37) as u8, (y * 53) as u8, 90, a])
                });
                let s = Sprite { image, origin_px: [origin.0, origin.1] };
                let whole = vec![[0, w as usize]; h as usize];
                let frame = RgbImage::from_fn(20, 16, |x, y| image::Rgb([(x * 11) as u8, (y * 13) as u8, 200]));
                let receives: Vec<bool> = (0..20 * 16).map(|i| i % 3 != 0).collect();
                let offset = [offset.0, offset.1];
                let (mut a, mut b) = (frame.clone(), frame);
                blit_over(&mut a, &s, &alpha_spans(&s), offset, opacity, 300);
                blit_over(&mut b, &s, &whole, offset, opacity, 300);
                prop_assert_eq!(&a, &b);
                shade_under(&mut a, &s, &alpha_spans(&s), offset, opacity, &receives);
                shade_under(&mut b, &s, &whole, offset, opacity, &receives);
                prop_assert_eq!(a, b);
            }
        }
    }
}
