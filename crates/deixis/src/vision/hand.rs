//! Hand detection: cleaning the skin mask and taking its largest region.

use serde::{Deserialize, Serialize};

use super::contour::{contour_centroid, outer_contour_approx, ContourApprox};
use super::mask::BitMask;
use super::regions::{largest_region, regions};
use crate::geometry::{BoxPx, Point};

/// Tunables of hand detection, with the authors' values as defaults.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HandParams {
    /// Side of the square kernel of the opening (0 = no opening).
    pub open_kernel_px: u32,
    /// The largest region is a hand only when its contour has more points.
    pub min_contour_points: usize,
    /// Contour representation (the authors: OpenCV's `CHAIN_APPROX_SIMPLE`;
    /// deixis: resampled at equal arc length, see [`ContourApprox`]).
    pub contour_approx: ContourApprox,
    /// Arc length between points of a resampled contour.
    pub contour_spacing_px: f64,
    /// Padding around the last hand box that bounds the search in recordings.
    pub track_padding_px: u32,
    /// Gaussian kernel side (odd) of the blur inside the search window.
    pub track_blur_px: u32,
    /// Threshold (0–255) applied to the blurred window.
    pub track_threshold: u8,
    /// Up to this many hands are found (the authors track two).
    pub max_hands: usize,
    /// A second region is a hand when its area is at least this share of the first's.
    pub second_hand_min_share: f64,
    /// A pointing finger is at most this wide, measured across it
    /// [`FINGER_WIDTH_BEHIND_TIP_PX`] behind the fingertip; wider is an
    /// open hand with its fingers together.
    pub max_finger_width_px: f64,
    /// Where hands come from: `skin` (the paper), `landmarks` (MediaPipe's
    /// models) or `fused` (landmarks seed the skin; contour from skin).
    pub source: crate::vision::landmarks::HandSource,
}

/// Where the finger's width is measured, behind the fingertip.
pub const FINGER_WIDTH_BEHIND_TIP_PX: f64 = 25.0;

impl Default for HandParams {
    fn default() -> Self {
        Self {
            open_kernel_px: 2,
            min_contour_points: 40,
            contour_approx: ContourApprox::Resampled,
            contour_spacing_px: 5.5,
            track_padding_px: 30,
            track_blur_px: 11,
            track_threshold: 100,
            max_hands: 2,
            second_hand_min_share: 0.25,
            max_finger_width_px: 42.0,
            source: crate::vision::landmarks::HandSource::Skin,
        }
    }
}

/// The hand region that was found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hand {
    /// Outer contour in tracing order (see [`HandParams::contour_approx`]).
    pub contour: Vec<Point>,
    /// Pixel bounds `[x, y, w, h]`, as OpenCV's `boundingRect`.
    pub bbox: [u32; 4],
    pub area_px: u64,
    /// Centroid from the contour's moments.
    pub centroid: Point,
}

impl Hand {
    pub fn bbox_px(&self) -> BoxPx {
        let [x, y, w, h] = self.bbox.map(f64::from);
        BoxPx::new(x, y, x + w, y + h)
    }
}

/// The skin mask after the opening.
pub fn clean_skin(skin_raw: &BitMask, params: &HandParams) -> BitMask {
    match params.open_kernel_px {
        0 => skin_raw.clone(),
        k => skin_raw.open(k, k),
    }
}

/// The hand in a cleaned mask: its largest region, if that region's contour
/// is long enough.
pub fn find_hand(cleaned: &BitMask, params: &HandParams) -> Option<Hand> {
    hand_from_region(largest_region(cleaned)?, params)
}

/// Up to `max_hands` hands, largest first: the largest region, and the next
/// when it has at least `second_hand_min_share` of the largest's area.
pub fn find_hands(cleaned: &BitMask, params: &HandParams) -> Vec<Hand> {
    let mut all = regions(cleaned);
    all.sort_by(|a, b| b.area.cmp(&a.area).then((a.min_y, a.min_x).cmp(&(b.min_y, b.min_x))));
    let largest = all.first().map_or(0, |r| r.area) as f64;
    all.into_iter()
        .take(params.max_hands.max(1))
        .enumerate()
        .take_while(|(i, r)| *i == 0 || r.area as f64 >= params.second_hand_min_share * largest)
        .filter_map(|(_, r)| hand_from_region(r, params))
        .collect()
}

/// Fills the holes of every region (background enclosed by skin): clipped
/// highlights and nails inside a hand are skin.
///
/// Holes lie inside the box of the set pixels (a pixel outside it reaches
/// the border along its row or column), and background touching the box's
/// edge reaches the border the same way: so the box alone is searched.
pub fn fill_holes(mask: &mut BitMask) {
    let Some(bbox) = mask.bounding_box() else { return };
    for r in super::regions::enclosed_gaps(mask, bbox) {
        mask.set_span(r.y, r.x1, r.x2);
    }
}

/// The mask's width across the finger: the run of set pixels through the
/// point `behind_px` behind `tip` (towards `from`), perpendicular to the
/// finger. 0 when that point is not in the mask.
pub fn finger_width_px(mask: &BitMask, tip: Point, from: Point, behind_px: f64) -> f64 {
    let d = tip.minus(from);
    let n = d.norm();
    if n < 1e-9 {
        return 0.0;
    }
    let d = d.scale(1.0 / n);
    let q = tip.minus(d.scale(behind_px));
    let side = Point::new(-d.y, d.x);
    let on = |p: Point| p.x >= 0.0 && p.y >= 0.0 && mask.get(p.x.round() as u32, p.y.round() as u32);
    if !on(q) {
        return 0.0;
    }
    let reach = |sign: f64| (1..1000).take_while(|&k| on(q.plus(side.scale(sign * k as f64)))).count() as f64;
    1.0 + reach(1.0) + reach(-1.0)
}

fn hand_from_region(region: super::regions::Region, params: &HandParams) -> Option<Hand> {
    let contour = outer_contour_approx(&region, params.contour_approx, params.contour_spacing_px);
    if contour.len() <= params.min_contour_points {
        return None;
    }
    let centroid = match contour_centroid(&contour) {
        Some((_, c)) => c,
        None => region_mean(&region),
    };
    let bbox = [region.min_x, region.min_y, region.max_x - region.min_x + 1, region.max_y - region.min_y + 1];
    Some(Hand { contour, bbox, area_px: region.area, centroid })
}

fn region_mean(region: &super::regions::Region) -> Point {
    let (mut sx, mut sy) = (0.0, 0.0);
    for r in &region.runs {
        let n = (r.x2 - r.x1) as f64;
        sx += (r.x1 + r.x2 - 1) as f64 / 2.0 * n;
        sy += r.y as f64 * n;
    }
    Point::new(sx / region.area as f64, sy / region.area as f64)
}

/// The search window `[x1, y1, x2, y2)` around a previous hand box.
pub fn search_window(last_bbox: [u32; 4], padding: u32, width: u32, height: u32) -> [u32; 4] {
    let [x, y, w, h] = last_bbox;
    [x.saturating_sub(padding), y.saturating_sub(padding), (x + w + padding).min(width), (y + h + padding).min(height)]
}

/// The mask inside `window` blurred and re-thresholded, as the authors track
/// the hand in recordings; zero outside the window.
pub fn window_mask(skin_raw: &BitMask, window: [u32; 4], params: &HandParams) -> BitMask {
    let [x1, y1, x2, y2] = window;
    let mut out = BitMask::new(skin_raw.width(), skin_raw.height());
    if x1 >= x2 || y1 >= y2 {
        return out;
    }
    let (w, h) = ((x2 - x1) as usize, (y2 - y1) as usize);
    // A window reaching past the mask reads zeros there (and writes nothing).
    let (mw, mh) = (skin_raw.width(), skin_raw.height());
    let (xa, xb) = (x1.min(mw) as usize, x2.min(mw) as usize);
    // The columns of each row's set bits: the blur skips what they do not reach.
    let extents: Vec<_> = (y1..y2).map(|y| (y < mh).then(|| set_extent(skin_raw.row(y), xa, xb, x1 as usize)).flatten()).collect();
    // Row by row from the bits to the bits: no plane of the window is made.
    // Every column on the mask is written; those past it (and rows below it) read 0.
    let unpacked = |y: usize, row: &mut [f32]| {
        let y = y1 + y as u32;
        row[if y < mh { xb.saturating_sub(x1 as usize) } else { 0 }..].fill(0.0);
        if y < mh {
            let words = skin_raw.row(y);
            for (wi, bits) in word_pieces(xa, xb) {
                let at = wi * 64 + bits.start - x1 as usize;
                let (piece, values) = (words[wi] >> bits.start, &mut row[at..at + bits.len()]);
                // Most of a window's words are empty: zeros are a plain fill.
                match piece & (u64::MAX >> (64 - bits.len())) {
                    0 => values.fill(0.0),
                    _ => unpack_bits(piece, values),
                }
            }
        }
    };
    // The authors blur 8-bit images: the rounded value must exceed the
    // threshold. The blur of 0s and 255s is ≥ 0, where round(v) > t for a
    // whole t ⇔ v ≥ t + 0.5 (without a call to `round` per pixel); the
    // zeros outside what the blur reached stay below it.
    let at_least = params.track_threshold as f32 + 0.5;
    let packed = |y: usize, row: &[f32], (lo, hi): (usize, usize)| {
        if y1 + (y as u32) < mh {
            let words = out.row_mut(y1 + y as u32);
            for (wi, bits) in word_pieces(x1 as usize + lo, (x1 as usize + hi).min(xb)) {
                let values = &row[wi * 64 + bits.start - x1 as usize..wi * 64 + bits.end - x1 as usize];
                words[wi] |= pack_at_least(values, at_least) << bits.start;
            }
        }
    };
    // Sizes 0 and 1 are the kernel [1]: the values themselves.
    blur_rows(w, h, &gaussian_kernel(params.track_blur_px), &extents, unpacked, packed);
    out
}

/// The first and one past the last set column of `words` in `xa..xb`,
/// counted from `x1`.
fn set_extent(words: &[u64], xa: usize, xb: usize, x1: usize) -> Option<(usize, usize)> {
    let mut found: Option<(usize, usize)> = None;
    for (wi, bits) in word_pieces(xa, xb) {
        let piece = words[wi] >> bits.start & (u64::MAX >> (64 - bits.len()));
        if piece != 0 {
            let at = wi * 64 + bits.start - x1;
            let (a, b) = (at + piece.trailing_zeros() as usize, at + 64 - piece.leading_zeros() as usize);
            found = Some(found.map_or((a, b), |(first, _)| (first, b)));
        }
    }
    found
}

/// `out[i]` = 255 where bit i of `bits` is set, else 0 (`out` ≤ 64 long).
fn unpack_bits(bits: u64, out: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU supports AVX-512 F, checked just above.
        return unsafe { unpack_bits_avx512(bits, out) };
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { unpack_bits_avx2(bits, out) };
    }
    unpack_bits_scalar(bits, out)
}

/// [`unpack_bits`] pixel by pixel.
fn unpack_bits_scalar(bits: u64, out: &mut [f32]) {
    out.iter_mut().enumerate().for_each(|(i, v)| *v = (bits >> i & 1) as f32 * 255.0);
}

/// Bit i set where `values[i] ≥ at_least` (`values` ≤ 64 long).
fn pack_at_least(values: &[f32], at_least: f32) -> u64 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU supports AVX-512 F, checked just above.
        return unsafe { pack_at_least_avx512(values, at_least) };
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { pack_at_least_avx2(values, at_least) };
    }
    pack_at_least_scalar(values, at_least)
}

/// [`pack_at_least`] value by value.
fn pack_at_least_scalar(values: &[f32], at_least: f32) -> u64 {
    values.iter().enumerate().fold(0u64, |b, (i, &v)| b | ((v >= at_least) as u64) << i)
}

/// [`unpack_bits`] 8 pixels per compare and masked store (pixel by pixel
/// they were a twentieth of extraction on an AVX2-only CPU).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn unpack_bits_avx2(bits: u64, out: &mut [f32]) {
    use std::arch::x86_64::*;
    assert!(out.len() <= 64, "a word's pixels");
    let lane_bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    for (q, chunk) in out.chunks_mut(8).enumerate() {
        let byte = _mm256_set1_epi32((bits >> (8 * q)) as u8 as i32);
        let on = _mm256_cmpeq_epi32(_mm256_and_si256(byte, lane_bits), lane_bits);
        let v = _mm256_and_ps(_mm256_castsi256_ps(on), _mm256_set1_ps(255.0));
        let keep = _mm256_cmpgt_epi32(_mm256_set1_epi32(chunk.len() as i32), lanes);
        // SAFETY: a store of the chunk's chunk.len() ≤ 8 floats (the other lanes masked off).
        unsafe { _mm256_maskstore_ps(chunk.as_mut_ptr(), keep, v) };
    }
}

/// [`pack_at_least`] 8 values per compare (NaN is not ≥, as in the scalar test).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn pack_at_least_avx2(values: &[f32], at_least: f32) -> u64 {
    use std::arch::x86_64::*;
    assert!(values.len() <= 64, "a word's values");
    let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let mut word = 0u64;
    for (q, chunk) in values.chunks(8).enumerate() {
        let keep = _mm256_cmpgt_epi32(_mm256_set1_epi32(chunk.len() as i32), lanes);
        // SAFETY: a load of the chunk's chunk.len() ≤ 8 floats (the other lanes masked off, read as 0).
        let v = unsafe { _mm256_maskload_ps(chunk.as_ptr(), keep) };
        let on = _mm256_and_ps(_mm256_cmp_ps::<_CMP_GE_OQ>(v, _mm256_set1_ps(at_least)), _mm256_castsi256_ps(keep));
        word |= (_mm256_movemask_ps(on) as u32 as u64) << (8 * q);
    }
    word
}

/// [`unpack_bits`] 16 pixels per masked move.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn unpack_bits_avx512(bits: u64, out: &mut [f32]) {
    use std::arch::x86_64::*;
    for (q, chunk) in out.chunks_mut(16).enumerate() {
        let v = _mm512_maskz_mov_ps((bits >> (16 * q)) as u16, _mm512_set1_ps(255.0));
        // SAFETY: a store of chunk.len() ≤ 16 floats (the others masked off) into the chunk.
        unsafe { _mm512_mask_storeu_ps(chunk.as_mut_ptr(), ((1u32 << chunk.len()) - 1) as u16, v) };
    }
}

/// [`pack_at_least`] 16 values per compare (NaN is not ≥, as in the scalar test).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn pack_at_least_avx512(values: &[f32], at_least: f32) -> u64 {
    use std::arch::x86_64::*;
    let mut word = 0u64;
    for (q, chunk) in values.chunks(16).enumerate() {
        // SAFETY: a load of chunk.len() ≤ 16 floats (the others masked off, read as 0) from the chunk.
        let v = unsafe { _mm512_maskz_loadu_ps(((1u32 << chunk.len()) - 1) as u16, chunk.as_ptr()) };
        let on = _mm512_mask_cmp_ps_mask::<_CMP_GE_OQ>(((1u32 << chunk.len()) - 1) as u16, v, _mm512_set1_ps(at_least));
        word |= (on as u64) << (16 * q);
    }
    word
}

/// Columns `xa..xb` cut at 64-bit word boundaries: each word's index and
/// the bit positions within it.
fn word_pieces(xa: usize, xb: usize) -> impl Iterator<Item = (usize, std::ops::Range<usize>)> {
    let words = if xa < xb { xa / 64..(xb - 1) / 64 + 1 } else { 0..0 };
    words.map(move |wi| (wi, xa.max(wi * 64) - wi * 64..xb.min(wi * 64 + 64) - wi * 64))
}

/// In-place separable convolution with `kernel` (odd length), edges
/// replicated (as imageproc's `separable_filter`). Each output is the sum
/// over the kernel in kernel order starting from −0 (as `Iterator::sum`),
/// rows first, then columns.
pub fn blur_separable(plane: &mut [f32], w: usize, h: usize, kernel: &[f32]) {
    let nonzero = |v: &f32| v.to_bits() != 0;
    let extent = |row: &[f32]| Some((row.iter().position(nonzero)?, row.iter().rposition(nonzero)? + 1));
    let extents: Vec<_> = plane.chunks_exact(w.max(1)).take(h).map(extent).collect();
    let input = plane.to_vec();
    let read = |y: usize, row: &mut [f32]| row.copy_from_slice(&input[y * w..(y + 1) * w]);
    let write = |y: usize, row: &[f32], (lo, hi): (usize, usize)| plane[y * w + lo..y * w + hi].copy_from_slice(&row[lo..hi]);
    blur_rows(w, h, kernel, &extents, read, write);
}

super::simd::avx2_build! {
    /// [`blur_separable`] row by row: `read(y, row)` fills input row y,
    /// whose extent `extents[y]` is the columns `[a, b)` outside which it
    /// holds only +0 (`None`: only +0, and it is not read), and
    /// `write(y, row, [lo, hi))` takes output row y over the columns it was
    /// convolved over (+0 outside them; rows of only +0 are not written).
    /// With finite, sign-positive taps an output whose window holds only +0
    /// is +0, so each row is convolved only over the columns its extent
    /// reaches (a search window is mostly empty around the hand). The rows'
    /// results sit in a ring of the kernel's height, each made just before
    /// the column pass needs it, and output row y is written once the rows
    /// up to y + r are read. The loops run across pixels so they
    /// vectorise. Built for AVX2: separate multiplies and adds, as on every
    /// path (Rust never fuses them), so the sums are the same bit for bit.
    /// Not on AVX-512: extraction ran 837 against 857 frames/s over seven
    /// interleaved pairs with it.
    fn blur_rows(
        w: usize,
        h: usize,
        kernel: &[f32],
        extents: &[Option<(usize, usize)>],
        read: impl FnMut(usize, &mut [f32]),
        write: impl FnMut(usize, &[f32], (usize, usize)),
    ) = blur_body, features = "avx2"
}

#[inline(always)]
fn blur_body(
    w: usize,
    h: usize,
    kernel: &[f32],
    extents: &[Option<(usize, usize)>],
    mut read: impl FnMut(usize, &mut [f32]),
    mut write: impl FnMut(usize, &[f32], (usize, usize)),
) {
    if w == 0 || h == 0 {
        return;
    }
    let r = kernel.len() / 2;
    let skips = kernel.iter().all(|k| k.is_finite() && k.is_sign_positive());
    let reach = |y: usize| match skips {
        true => extents.get(y).copied().flatten().map(|(a, b)| (a.saturating_sub(r), (b + r).min(w))),
        false => Some((0, w)),
    };
    let spans: Vec<_> = (0..h).map(reach).collect();
    // Row-pass results of rows y − r ..= y + r, row k in slot k mod n.
    let n = kernel.len().min(h);
    let mut ring = vec![0f32; n * w];
    let (mut input, mut line, mut out) = (vec![0f32; w], vec![0f32; w + 2 * r], vec![0f32; w]);
    let source = |y: usize, k: usize| (y + k).saturating_sub(r).min(h - 1);
    let mut made = 0;
    for y in 0..h {
        for row in made..(y + r + 1).min(h) {
            let slot = &mut ring[(row % n) * w..(row % n + 1) * w];
            match spans[row] {
                Some(span) => {
                    read(row, &mut input);
                    row_pass(&input, span, kernel, &mut line, slot);
                }
                None => slot.fill(0.0),
            }
        }
        made = made.max((y + r + 1).min(h));
        // The columns any of the rows under the kernel reaches.
        let span = (0..kernel.len()).filter_map(|k| spans[source(y, k)]).reduce(|(a, b), (c, d)| (a.min(c), b.max(d)));
        let Some((lo, hi)) = span else { continue };
        let acc = &mut out[lo..hi];
        acc.fill(-0.0);
        for (k, &kv) in kernel.iter().enumerate() {
            let slot = source(y, k) % n;
            acc.iter_mut().zip(&ring[slot * w + lo..slot * w + hi]).for_each(|(a, &v)| *a += kv * v);
        }
        write(y, &out, (lo, hi));
    }
}

/// The row pass of [`blur_body`] for one row into `out` (its width): the
/// convolution over `(lo, hi)`, the row's own values elsewhere (+0 there).
#[inline(always)]
fn row_pass(row: &[f32], (lo, hi): (usize, usize), kernel: &[f32], line: &mut [f32], out: &mut [f32]) {
    let (w, r) = (row.len(), kernel.len() / 2);
    // The row with its edge pixels replicated r times on each side.
    line[..r].fill(row[0]);
    line[r..r + w].copy_from_slice(row);
    line[r + w..].fill(row[w - 1]);
    out[..lo].copy_from_slice(&row[..lo]);
    out[hi..].copy_from_slice(&row[hi..]);
    let acc = &mut out[lo..hi];
    acc.fill(-0.0);
    for (k, &kv) in kernel.iter().enumerate() {
        acc.iter_mut().zip(&line[k + lo..k + hi]).for_each(|(a, &v)| *a += kv * v);
    }
}

/// OpenCV's Gaussian kernel for an odd size with σ derived from it.
pub fn gaussian_kernel(size: u32) -> Vec<f32> {
    let size = size | 1;
    let sigma = 0.3 * ((size as f32 - 1.0) * 0.5 - 1.0) + 0.8;
    let half = (size / 2) as i32;
    let k: Vec<f32> = (-half..=half).map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp()).collect();
    let sum: f32 = k.iter().sum();
    k.into_iter().map(|v| v / sum).collect()
}

#[cfg(test)]
mod tests {
    /// The vector unpacking and thresholding equal the scalar forms at
    /// every length of a word's piece.
    #[test]
    fn vector_bits_and_thresholds_equal_scalar() {
        use super::{pack_at_least, pack_at_least_scalar, unpack_bits, unpack_bits_scalar};
        let bits = 0xA5F0_0FF1_8001_7E3Cu64;
        let values: Vec<f32> = (0..64).map(|k| [0.0, 127.4, 127.5, 255.0, f32::NAN, 200.0][k % 6]).collect();
        for len in 0..=64 {
            let (mut a, mut b) = (vec![-1.0f32; len], vec![-1.0f32; len]);
            unpack_bits_scalar(bits, &mut a);
            unpack_bits(bits, &mut b);
            assert_eq!(a, b, "{len} pixels");
            let want = pack_at_least_scalar(&values[..len], 127.5);
            assert_eq!(pack_at_least(&values[..len], 127.5), want, "{len} values");
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                let mut c = vec![-1.0f32; len];
                // SAFETY: AVX2 is present, checked just above.
                unsafe { super::unpack_bits_avx2(bits, &mut c) };
                assert_eq!(a, c, "{len} pixels, AVX2");
                // SAFETY: as above.
                assert_eq!(unsafe { super::pack_at_least_avx2(&values[..len], 127.5) }, want, "{len} values, AVX2");
            }
        }
    }

    /// The blur as it was written first: one column at a time, through
    /// closures; the vectorised one must equal it bit for bit.
    fn blur_reference(plane: &mut [f32], w: usize, h: usize, kernel: &[f32]) {
        let r = kernel.len() / 2;
        let mut line = vec![0f32; w.max(h) + 2 * r];
        let mut convolve = |get: &mut dyn FnMut(usize) -> f32, n: usize, put: &mut dyn FnMut(usize, f32)| {
            for (i, v) in line.iter_mut().enumerate().take(n + 2 * r) {
                *v = get(i.saturating_sub(r).min(n - 1));
            }
            for i in 0..n {
                put(i, kernel.iter().zip(&line[i..i + kernel.len()]).map(|(k, v)| k * v).sum());
            }
        };
        let mut row = vec![0f32; w];
        for y in 0..h {
            row.copy_from_slice(&plane[y * w..(y + 1) * w]);
            convolve(&mut |i| row[i], w, &mut |i, v| plane[y * w + i] = v);
        }
        let mut col = vec![0f32; h];
        for x in 0..w {
            (0..h).for_each(|y| col[y] = plane[y * w + x]);
            convolve(&mut |i| col[i], h, &mut |i, v| plane[i * w + x] = v);
        }
    }

    mod blur_props {
        use super::super::{blur_separable, gaussian_kernel, window_mask, HandParams};
        use crate::vision::mask::BitMask;
        use proptest::prelude::*;

        /// The window mask as first written: pixel by pixel through
        /// `get` and `set`, which read zeros and write nothing off the mask.
        fn window_reference(m: &BitMask, [x1, y1, x2, y2]: [u32; 4], p: &HandParams) -> BitMask {
            let mut out = BitMask::new(m.width(), m.height());
            if x1 >= x2 || y1 >= y2 {
                return out;
            }
            let (w, h) = ((x2 - x1) as usize, (y2 - y1) as usize);
            let mut plane: Vec<f32> =
                (y1..y2).flat_map(|y| (x1..x2).map(move |x| (y, x))).map(|(y, x)| if m.get(x, y) { 255.0 } else { 0.0 }).collect();
            super::blur_reference(&mut plane, w, h, &gaussian_kernel(p.track_blur_px));
            for (i, v) in plane.iter().enumerate() {
                out.set(x1 + (i % w) as u32, y1 + (i / w) as u32, v.round() > p.track_threshold as f32);
            }
            out
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(60))]
            #[test]
            fn the_window_mask_equals_the_pixel_by_pixel_one(
                (w, h, bits) in (1u32..150, 1u32..40).prop_flat_map(|(w, h)| (Just(w), Just(h), proptest::collection::vec(any::<bool>(), (w * h) as usize))),
                window in (0u32..170, 0u32..50, 0u32..170, 0u32..50),
                threshold in 0u8..255,
            ) {
                let mut m = BitMask::new(w, h);
                bits.iter().enumerate().for_each(|(i, &b)| m.set(i as u32 % w, i as u32 / w, b));
                let p = HandParams { track_threshold: threshold as _, ..HandParams::default() };
                let window = [window.0, window.1, window.0 + window.2, window.1 + window.3];
                prop_assert_eq!(window_mask(&m, window, &p), window_reference(&m, window, &p));
            }

            /// The same on mostly empty masks (boxes and single pixels, some
            /// at the mask's and window's edges), where the blur skips what
            /// no set pixel reaches; blur sizes 0 to 21.
            #[test]
            fn sparse_window_masks_equal_the_pixel_by_pixel_one(
                (w, h) in (1u32..200, 1u32..60),
                boxes in proptest::collection::vec((0u32..200, 0u32..60, 1u32..40, 1u32..20), 0..4),
                window in (0u32..210, 0u32..70, 0u32..210, 0u32..70),
                blur in prop::sample::select(vec![0u32, 1, 3, 11, 21]),
                threshold in 0u8..255,
            ) {
                let mut m = BitMask::new(w, h);
                for (x, y, bw, bh) in boxes {
                    (y..(y + bh).min(h)).for_each(|yy| (x..(x + bw).min(w)).for_each(|xx| m.set(xx, yy, true)));
                }
                let p = HandParams { track_threshold: threshold as _, track_blur_px: blur, ..HandParams::default() };
                let window = [window.0, window.1, window.0 + window.2, window.1 + window.3];
                prop_assert_eq!(window_mask(&m, window, &p), window_reference(&m, window, &p));
            }
        }

        /// Holes as first found: background regions of the whole frame
        /// that do not touch its border.
        fn holes_filled_over_the_whole_frame(m: &BitMask) -> BitMask {
            let (w, h) = (m.width(), m.height());
            let mut out = m.clone();
            for hole in crate::vision::regions::regions(&m.inverted()) {
                if !(hole.min_x == 0 || hole.min_y == 0 || hole.max_x + 1 == w || hole.max_y + 1 == h) {
                    hole.runs.iter().for_each(|r| out.set_span(r.y, r.x1, r.x2));
                }
            }
            out
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(300))]
            /// Searching the set pixels' box fills what the whole frame does:
            /// rings, blobs and noise placed anywhere, borders included.
            #[test]
            fn filling_within_the_box_equals_filling_the_whole_frame(
                (w, h) in (1u32..140, 1u32..40),
                shapes in proptest::collection::vec((0u32..140, 0u32..40, 1u32..30, 1u32..20, any::<bool>()), 0..6),
                noise in proptest::collection::vec((0u32..140, 0u32..40), 0..40),
            ) {
                let mut m = BitMask::new(w, h);
                for &(x, y, sw, sh, ring) in &shapes {
                    (y..y + sh).for_each(|yy| m.set_span(yy, x, x + sw));
                    if ring && sw > 2 && sh > 2 {
                        m.clear_rect(x + 1, y + 1, x + sw - 1, y + sh - 1);
                        m.set_span(y + sh / 2, x + sw / 2, x + sw / 2 + 1);
                    }
                }
                noise.iter().filter(|&&(x, y)| x < w && y < h).for_each(|&(x, y)| m.set(x, y, !m.get(x, y)));
                let mut filled = m.clone();
                super::super::fill_holes(&mut filled);
                prop_assert_eq!(filled, holes_filled_over_the_whole_frame(&m));
            }
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(120))]
            #[test]
            fn the_vector_blur_equals_the_reference_bit_for_bit(
                (w, h, bits) in (1usize..40, 1usize..30).prop_flat_map(|(w, h)| (Just(w), Just(h), proptest::collection::vec(any::<bool>(), w * h))),
                size in prop::sample::select(vec![1u32, 3, 5, 11, 21]),
                wide in any::<bool>(),
            ) {
                let values: Vec<f32> = bits.iter().enumerate().map(|(i, &b)| if wide { (i % 7) as f32 * 36.5 - 20.0 } else if b { 255.0 } else { 0.0 }).collect();
                let kernel = gaussian_kernel(size);
                let (mut a, mut b) = (values.clone(), values);
                blur_separable(&mut a, w, h, &kernel);
                super::blur_reference(&mut b, w, h, &kernel);
                prop_assert_eq!(a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), b.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
            }

            /// Mostly empty planes (the spans the blur skips): a few boxes
            /// of one value (255, −0, a negative, NaN) on +0, with Gaussian
            /// kernels and with taps that forbid skipping (negative, −0).
            #[test]
            fn sparse_planes_blur_as_the_reference(
                (w, h) in (1usize..60, 1usize..40),
                boxes in proptest::collection::vec((0usize..60, 0usize..40, 1usize..12, 1usize..9, 0usize..4), 0..4),
                kernel in prop::sample::select(vec![
                    gaussian_kernel(3), gaussian_kernel(11), gaussian_kernel(21),
                    vec![0.25, -0.0, 0.5], vec![-0.1, 1.2, -0.1], vec![1.0],
                ]),
            ) {
                let mut values = vec![0f32; w * h];
                for (x, y, bw, bh, kind) in boxes {
                    let v = [255.0, -0.0, -3.5, f32::NAN][kind];
                    for yy in (y..y + bh).filter(|&yy| yy < h) {
                        values[yy * w..(yy + 1) * w].iter_mut().skip(x).take(bw).for_each(|p| *p = v);
                    }
                }
                let (mut a, mut b) = (values.clone(), values);
                blur_separable(&mut a, w, h, &kernel);
                super::blur_reference(&mut b, w, h, &kernel);
                prop_assert_eq!(a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), b.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
            }
        }
    }

    #[test]
    fn finger_width_is_the_chord_behind_the_tip() {
        // A 20 px wide finger pointing down from a 90 px wide palm.
        let mut m = BitMask::new(200, 200);
        (20..80).for_each(|y| m.set_span(y, 50, 140));
        (80..150).for_each(|y| m.set_span(y, 85, 105));
        let tip = Point::new(95.0, 149.0);
        assert_eq!(finger_width_px(&m, tip, Point::new(95.0, 100.0), 25.0), 20.0);
        assert_eq!(finger_width_px(&m, tip, Point::new(95.0, 100.0), 90.0), 90.0);
        assert_eq!(finger_width_px(&m, Point::new(10.0, 10.0), Point::new(10.0, 0.0), 5.0), 0.0);
    }

    #[test]
    fn holes_are_filled_but_bays_are_not() {
        let mut m = BitMask::new(30, 30);
        (5..25).for_each(|y| m.set_span(y, 5, 25));
        m.clear_rect(10, 10, 15, 15); // a hole
        m.clear_rect(20, 0, 30, 12); // a bay open to the border
        fill_holes(&mut m);
        assert!(m.get(12, 12));
        assert!(!m.get(22, 8));
    }

    use super::*;

    fn blob(m: &mut BitMask, x0: u32, y0: u32, w: u32, h: u32) {
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                m.set(x, y, true);
            }
        }
    }

    #[test]
    fn largest_blob_is_the_hand() {
        let mut m = BitMask::new(100, 100);
        blob(&mut m, 10, 10, 60, 80);
        blob(&mut m, 90, 90, 5, 5);
        let hand = find_hand(&m, &HandParams::default()).unwrap();
        assert_eq!(hand.bbox, [10, 10, 60, 80]);
        assert_eq!(hand.area_px, 4800);
        assert!((hand.centroid.x - 39.5).abs() < 0.1 && (hand.centroid.y - 49.5).abs() < 0.1, "{:?}", hand.centroid);
    }

    #[test]
    fn small_or_missing_regions_are_no_hand() {
        let mut m = BitMask::new(50, 50);
        assert!(find_hand(&m, &HandParams::default()).is_none());
        blob(&mut m, 5, 5, 6, 6);
        assert!(find_hand(&m, &HandParams::default()).is_none());
    }

    #[test]
    fn window_keeps_only_inside_and_fills_small_holes() {
        let mut m = BitMask::new(100, 100);
        blob(&mut m, 30, 30, 20, 20);
        m.set(40, 40, false);
        blob(&mut m, 0, 0, 5, 5);
        let w = search_window([30, 30, 20, 20], 10, 100, 100);
        assert_eq!(w, [20, 20, 60, 60]);
        let out = window_mask(&m, w, &HandParams::default());
        assert!(out.get(40, 40));
        assert!(!out.get(2, 2));
        // The blur agrees with imageproc's separable filter (edges replicated)
        // to within its rounding to 8 bits between the two passes.
        let img = image::GrayImage::from_fn(23, 17, |x, y| image::Luma([((x * 37 + y * 11) % 256) as u8]));
        let theirs = imageproc::filter::separable_filter_equal(&img, &gaussian_kernel(11));
        let mut plane: Vec<f32> = img.pixels().map(|p| p.0[0] as f32).collect();
        blur_separable(&mut plane, 23, 17, &gaussian_kernel(11));
        for (a, b) in plane.iter().zip(theirs.pixels()) {
            assert!((a - b.0[0] as f32).abs() <= 2.5, "{a} vs {}", b.0[0]);
        }
        let k = gaussian_kernel(11);
        assert!((k.iter().sum::<f32>() - 1.0).abs() < 1e-6 && k.len() == 11);
    }
}
