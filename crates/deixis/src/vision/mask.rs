//! Bit-packed binary masks and their morphology.
//!
//! A mask holds one bit per pixel, 64 pixels a word, so that morphology on a
//! 700×950 frame touches ~10 k words instead of 665 k bytes. Bit `k` of word
//! `w` in a row is pixel `x = 64·w + k`; bits past the width stay zero.

pub(crate) mod scratch;

use image::GrayImage;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct BitMask {
    width: u32,
    height: u32,
    words_per_row: usize,
    words: Vec<u64>,
}

impl BitMask {
    /// An all-zero mask.
    pub fn new(width: u32, height: u32) -> Self {
        let words_per_row = (width as usize).div_ceil(64);
        Self { width, height, words_per_row, words: vec![0; words_per_row * height as usize] }
    }

    pub fn width(&self) -> u32 {
        self.width
    }
    pub fn height(&self) -> u32 {
        self.height
    }
    pub fn words_per_row(&self) -> usize {
        self.words_per_row
    }
    pub fn row(&self, y: u32) -> &[u64] {
        let s = y as usize * self.words_per_row;
        &self.words[s..s + self.words_per_row]
    }
    pub fn row_mut(&mut self, y: u32) -> &mut [u64] {
        let s = y as usize * self.words_per_row;
        &mut self.words[s..s + self.words_per_row]
    }
    /// All words, row after row (`words_per_row` each), for parallel filling.
    pub fn words_mut(&mut self) -> &mut [u64] {
        &mut self.words
    }

    pub fn get(&self, x: u32, y: u32) -> bool {
        if x >= self.width || y >= self.height {
            return false;
        }
        self.row(y)[x as usize / 64] >> (x % 64) & 1 == 1
    }

    pub fn set(&mut self, x: u32, y: u32, on: bool) {
        if x >= self.width || y >= self.height {
            return;
        }
        let w = &mut self.row_mut(y)[x as usize / 64];
        let bit = 1u64 << (x % 64);
        if on {
            *w |= bit;
        } else {
            *w &= !bit;
        }
    }

    /// The words of row `y` that pixels `x1..x2` (clamped to the mask)
    /// touch, as (index into the mask's words, bits of the span in it).
    fn span_words(&self, y: u32, x1: u32, x2: u32) -> impl Iterator<Item = (usize, u64)> + use<> {
        let x2 = x2.min(self.width);
        let (first, last) = if y >= self.height || x1 >= x2 { (1, 0) } else { (x1 as usize / 64, (x2 as usize - 1) / 64) };
        let row0 = y as usize * self.words_per_row;
        (first..=last).map(move |wi| {
            let lo = if wi == first { x1 as usize % 64 } else { 0 };
            let hi = if wi == last { (x2 as usize - 1) % 64 + 1 } else { 64 };
            (row0 + wi, if hi - lo == 64 { u64::MAX } else { ((1u64 << (hi - lo)) - 1) << lo })
        })
    }

    /// Sets pixels `x1..x2` of row `y` (clamped to the mask).
    pub fn set_span(&mut self, y: u32, x1: u32, x2: u32) {
        for (i, bits) in self.span_words(y, x1, x2) {
            self.words[i] |= bits;
        }
    }

    /// Clears pixels `x1..x2` of row `y` (clamped to the mask).
    pub fn clear_span(&mut self, y: u32, x1: u32, x2: u32) {
        for (i, bits) in self.span_words(y, x1, x2) {
            self.words[i] &= !bits;
        }
    }

    /// How many of pixels `x1..x2` of row `y` (clamped to the mask) are set.
    pub fn count_span(&self, y: u32, x1: u32, x2: u32) -> u64 {
        self.span_words(y, x1, x2).map(|(i, bits)| (self.words[i] & bits).count_ones() as u64).sum()
    }

    /// Sets every pixel whose centre lies inside the convex polygon `poly`
    /// (any winding); parts outside the mask are ignored.
    pub fn fill_convex_polygon(&mut self, poly: &[crate::geometry::Point]) {
        if poly.len() < 3 || poly.iter().any(|p| !p.x.is_finite() || !p.y.is_finite()) {
            return;
        }
        let (lo, hi) = poly.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.y), b.max(p.y)));
        let (y0, y1) = (lo.ceil().max(0.0), hi.floor().min(self.height() as f64 - 1.0));
        let mut y = y0;
        while y <= y1 {
            let (mut x0, mut x1) = (f64::MAX, f64::MIN);
            for (a, b) in poly.iter().zip(poly.iter().cycle().skip(1)) {
                let (ya, yb) = (a.y.min(b.y), a.y.max(b.y));
                if y < ya || y > yb {
                    continue;
                }
                let x = if yb > ya { a.x + (y - a.y) / (b.y - a.y) * (b.x - a.x) } else { a.x.min(b.x) };
                let xe = if yb > ya { x } else { a.x.max(b.x) };
                x0 = x0.min(x.min(xe));
                x1 = x1.max(x.max(xe));
            }
            let (xa, xb) = (x0.ceil().max(0.0), (x1.floor() + 1.0).min(self.width() as f64));
            if xa < xb {
                self.set_span(y as u32, xa as u32, xb as u32);
            }
            y += 1.0;
        }
    }

    pub fn count_ones(&self) -> u64 {
        self.words.iter().map(|w| w.count_ones() as u64).sum()
    }

    /// Bits of the last word of a row that lie inside the image.
    fn last_word_mask(&self) -> u64 {
        match self.width % 64 {
            0 => u64::MAX,
            r => (1u64 << r) - 1,
        }
    }

    /// Clears all pixels inside `[x1, x2) × [y1, y2)` (clamped to the mask).
    pub fn clear_rect(&mut self, x1: u32, y1: u32, x2: u32, y2: u32) {
        let (x2, y2) = (x2.min(self.width), y2.min(self.height));
        if x1 >= x2 || y1 >= y2 {
            return;
        }
        (y1..y2).for_each(|y| self.clear_span(y, x1, x2));
    }

    /// Pixel-wise OR with a mask of the same size.
    pub fn or_assign(&mut self, o: &BitMask) {
        debug_assert_eq!((self.width, self.height), (o.width, o.height));
        self.words.iter_mut().zip(&o.words).for_each(|(a, b)| *a |= b);
    }

    /// Pixel-wise AND with a mask of the same size.
    pub fn and_assign(&mut self, o: &BitMask) {
        debug_assert_eq!((self.width, self.height), (o.width, o.height));
        self.words.iter_mut().zip(&o.words).for_each(|(a, b)| *a &= b);
    }

    /// Clears every pixel that is set in `o` (a mask of the same size).
    pub fn and_not_assign(&mut self, o: &BitMask) {
        debug_assert_eq!((self.width, self.height), (o.width, o.height));
        self.words.iter_mut().zip(&o.words).for_each(|(a, b)| *a &= !b);
    }

    /// The complement inside the image (bits past the width stay zero).
    pub fn inverted(&self) -> BitMask {
        let mut m = self.clone();
        let (wpr, last) = (self.words_per_row.max(1), self.last_word_mask());
        m.words.iter_mut().for_each(|w| *w = !*w);
        m.words.chunks_exact_mut(wpr).for_each(|r| r[wpr - 1] &= last);
        m
    }

    /// Number of pixels set in both masks.
    pub fn and_count(&self, o: &BitMask) -> u64 {
        self.words.iter().zip(&o.words).map(|(a, b)| (a & b).count_ones() as u64).sum()
    }

    /// From an 8-bit image: a pixel is on where it is over `threshold`.
    pub fn from_gray(img: &GrayImage, threshold: u8) -> Self {
        let mut m = BitMask::new(img.width(), img.height());
        for (x, y, p) in img.enumerate_pixels() {
            if p.0[0] > threshold {
                m.set(x, y, true);
            }
        }
        m
    }

    /// To an 8-bit image with 0 and 255.
    pub fn to_gray(&self) -> GrayImage {
        GrayImage::from_fn(self.width, self.height, |x, y| image::Luma([if self.get(x, y) { 255 } else { 0 }]))
    }

    /// Erosion by a `kw × kh` rectangle, anchored at its centre as OpenCV
    /// (`(kw/2, kh/2)`); pixels outside the image do not erode.
    pub fn erode(&self, kw: u32, kh: u32) -> BitMask {
        self.morph(kw, kh, true)
    }

    /// Dilation by a `kw × kh` rectangle with OpenCV's centre anchor.
    pub fn dilate(&self, kw: u32, kh: u32) -> BitMask {
        self.morph(kw, kh, false)
    }

    /// Erosion followed by dilation with the same rectangle.
    pub fn open(&self, kw: u32, kh: u32) -> BitMask {
        self.erode(kw, kh).dilate(kw, kh)
    }

    /// Repeated dilation or erosion, as OpenCV's `iterations`. With odd
    /// sides, n passes are one pass by the rectangle n·(k − 1) + 1: centred
    /// boxes add up, and a pixel a pass would set beyond the image (then
    /// dropped) is no loss, as the image pixel nearest it lies within both
    /// boxes of the chain too (pixels beyond the image are neutral).
    pub fn iterate(&self, kw: u32, kh: u32, erode: bool, times: u32) -> BitMask {
        let composed = |k: u32| times.checked_mul(k.saturating_sub(1)).map(|s| s + 1).filter(|&c| c <= 64);
        if times > 1 && kw % 2 == 1 && kh % 2 == 1 {
            if let (Some(cw), Some(ch)) = (composed(kw), composed(kh)) {
                return self.morph(cw, ch, erode);
            }
        }
        if times == 0 {
            return self.clone();
        }
        let mut m = self.morph(kw, kh, erode);
        for _ in 1..times {
            m = m.morph(kw, kh, erode);
        }
        m
    }

    /// Pixels `[x1, x2) × [y1, y2)` (within the mask) as a mask of their own.
    pub fn cropped(&self, x1: u32, y1: u32, x2: u32, y2: u32) -> BitMask {
        let (x2, y2) = (x2.min(self.width), y2.min(self.height));
        let mut out = BitMask::new(x2.saturating_sub(x1), y2.saturating_sub(y1));
        let (q, r) = (x1 as usize / 64, x1 % 64);
        let last = out.last_word_mask();
        for (dst, y) in out.words.chunks_exact_mut(out.words_per_row.max(1)).zip(y1..y2) {
            let src = self.row(y);
            let word = |i: usize| src.get(i).copied().unwrap_or(0);
            for (k, d) in dst.iter_mut().enumerate() {
                *d = if r == 0 { word(q + k) } else { (word(q + k) >> r) | (word(q + k + 1) << (64 - r)) };
            }
            if let Some(d) = dst.last_mut() {
                *d &= last;
            }
        }
        out
    }

    /// `[x1, y1, x2, y2)` of the set pixels, `None` when there are none.
    pub fn bounding_box(&self) -> Option<[u32; 4]> {
        let (first, last) = self.occupied_rows()?;
        let (mut lo, mut hi) = (u32::MAX, 0);
        for y in first..=last {
            let row = self.row(y);
            if let Some(i) = row.iter().position(|&w| w != 0) {
                lo = lo.min(i as u32 * 64 + row[i].trailing_zeros());
            }
            if let Some(i) = row.iter().rposition(|&w| w != 0) {
                hi = hi.max(i as u32 * 64 + 64 - row[i].leading_zeros());
            }
        }
        Some([lo, first, hi, last + 1])
    }

    /// First and last row holding any set pixel: the first and last set
    /// word of the whole mask, looked for eight words per step (the OR of
    /// eight vectorises: an empty 700×950 mask 3.2 → 2.1 µs against rows
    /// one at a time).
    pub(crate) fn occupied_rows(&self) -> Option<(u32, u32)> {
        const STEP: usize = 8;
        let any = |c: &[u64]| c.iter().fold(0, |a, &w| a | w) != 0;
        let w = &self.words;
        let first_chunk = w.chunks(STEP).position(any)?;
        let first = first_chunk * STEP + w[first_chunk * STEP..].iter().position(|&x| x != 0).unwrap_or(0);
        // From the end in steps that line up with the end, so one test covers a tail.
        let tail = w.len() % STEP;
        let last = if w[w.len() - tail..].iter().any(|&x| x != 0) {
            w.len() - tail + w[w.len() - tail..].iter().rposition(|&x| x != 0).unwrap_or(0)
        } else {
            let body = &w[..w.len() - tail];
            let c = body.chunks_exact(STEP).rposition(any).unwrap_or(first_chunk);
            c * STEP + body[c * STEP..(c + 1) * STEP].iter().rposition(|&x| x != 0).unwrap_or(0)
        };
        let wpr = self.words_per_row.max(1);
        Some(((first / wpr) as u32, (last / wpr) as u32))
    }

    /// The rows a kernel `kh` high can make non-empty: `None` for an empty mask.
    fn result_band(&self, kh: u32) -> Option<Band> {
        let (first, last) = self.occupied_rows()?;
        let (height, kh) = (self.height as i64, kh as i64);
        let above = kh / 2;
        // Result rows y0..=y1 read source rows y0 − above … y1 + kh − 1 − above.
        let (y0, y1) = ((first as i64 - (kh - 1 - above)).max(0), (last as i64 + above).min(height - 1));
        Some(Band { first, last, y0, y1, above })
    }

    /// Rectangle erosion or dilation: a horizontal pass over the occupied
    /// rows (masks of cubes and hands are mostly empty rows), then a
    /// vertical one by doubling windows over the rows the occupied band can
    /// reach (every other row of the result is empty).
    fn morph(&self, kw: u32, kh: u32, erode: bool) -> BitMask {
        if kw == 0 || kh == 0 || self.words.is_empty() {
            return self.clone();
        }
        if kw <= 3 && kh <= 3 {
            return self.morph_small(kw, kh, erode);
        }
        let mut out = BitMask::new(self.width, self.height);
        let Some(Band { first, last, y0, y1, above }) = self.result_band(kh) else {
            return out;
        };
        let (wpr, height, kh) = (self.words_per_row, self.height as i64, kh as i64);
        let src0 = y0 - above;
        let (from, to) = (first as usize * wpr, (last as usize + 1) * wpr);
        let last_word = self.last_word_mask();
        if kh == 1 {
            // Result rows are the occupied ones: straight into the result.
            horizontal_pass(&self.words[from..to], wpr, kw, erode, last_word, &mut out.words[from..to]);
            return out;
        }
        let mut rows = scratch::words((y1 - y0 + kh) as usize * wpr);
        for (j, dst) in rows.chunks_exact_mut(wpr).enumerate() {
            let y = src0 + j as i64;
            // Rows beyond the image are neutral; empty rows stay empty (the band is written below).
            if !(first as i64..=last as i64).contains(&y) {
                dst.fill(if erode && !(0..height).contains(&y) { u64::MAX } else { 0 });
            }
        }
        // The occupied rows, one flat run of words in both.
        let at = (first as i64 - src0) as usize * wpr;
        let dst = &mut rows[at..at + (to - from)];
        if kw <= 64 {
            horizontal_pass(&self.words[from..to], wpr, kw, erode, last_word, dst);
        } else {
            let mut padded = vec![0u64; wpr + 2];
            for (y, d) in (first..=last).zip(dst.chunks_exact_mut(wpr)) {
                self.wide_row(y, kw, erode, &mut padded, d);
            }
        }
        let band = &mut out.words[y0 as usize * wpr..(y1 as usize + 1) * wpr];
        if erode {
            sliding_rows(&mut rows, wpr, kh as usize, |a, b| a & b, band);
        } else {
            sliding_rows(&mut rows, wpr, kh as usize, |a, b| a | b, band);
        }
        band.chunks_exact_mut(wpr).for_each(|r| r[wpr - 1] &= last_word);
        out
    }

    /// [`Self::morph`] for kernels of at most 3×3 (the cubes' and the
    /// refit's cleaning, the skin's opening): each word's horizontal window
    /// from its neighbours in one flat pass over the occupied rows (row ends
    /// mended after), then each result row from at most three of those.
    /// Against the doubling passes, a 3×3 dilation of frame1's green mask
    /// 17 → 10 µs.
    fn morph_small(&self, kw: u32, kh: u32, erode: bool) -> BitMask {
        let Some(Band { y0, y1, above, .. }) = self.result_band(kh) else {
            return BitMask::new(self.width, self.height);
        };
        let (wpr, height, kh) = (self.words_per_row, self.height as i64, kh as i64);
        let (s0, s1) = ((y0 - above).max(0), (y1 + kh - 1 - above).min(height - 1));
        let src = &self.words[s0 as usize * wpr..(s1 as usize + 1) * wpr];
        let mut across = scratch::words(src.len());
        let last_word = self.last_word_mask();
        if erode {
            small_windows::<true>(src, wpr, kw, last_word, &mut across);
        } else {
            small_windows::<false>(src, wpr, kw, last_word, &mut across);
        }
        // The result is written row after row, never zeroed first: the rows
        // outside the band are zeros, those whose source rows are all in the
        // image one flat run of words, the (at most two) others row by row,
        // the rows beyond the image left out (neutral).
        let (yi0, yi1) = (y0.max(s0 + above), y1.min(s1 - (kh - 1 - above)));
        let at = |y: i64| y as usize * wpr;
        let mut words = Vec::with_capacity(wpr * height as usize);
        words.resize(at(y0), 0);
        let edge_row = |y: i64, words: &mut Vec<u64>| {
            let start = words.len();
            for (k, r) in (y - above..y - above + kh).filter(|r| (0..height).contains(r)).enumerate() {
                let row = &across[at(r - s0)..at(r - s0 + 1)];
                match (k, erode) {
                    (0, _) => words.extend_from_slice(row),
                    (_, true) => words[start..].iter_mut().zip(row).for_each(|(d, &a)| *d &= a),
                    (_, false) => words[start..].iter_mut().zip(row).for_each(|(d, &a)| *d |= a),
                }
            }
        };
        (y0..yi0.min(y1 + 1)).for_each(|y| edge_row(y, &mut words));
        if yi0 <= yi1 {
            let len = at(yi1 + 1) - at(yi0);
            let from = |k: i64| &across[at(yi0 - above - s0 + k)..][..len];
            match (kh, erode) {
                (1, _) => words.extend_from_slice(from(0)),
                (2, true) => words.extend(from(0).iter().zip(from(1)).map(|(&a, &b)| a & b)),
                (2, false) => words.extend(from(0).iter().zip(from(1)).map(|(&a, &b)| a | b)),
                (_, true) => words.extend(from(0).iter().zip(from(1)).zip(from(2)).map(|((&a, &b), &c)| a & b & c)),
                (_, false) => words.extend(from(0).iter().zip(from(1)).zip(from(2)).map(|((&a, &b), &c)| a | b | c)),
            }
        }
        (yi1.max(yi0 - 1) + 1..=y1).for_each(|y| edge_row(y, &mut words));
        words[at(y0)..at(y1 + 1)].chunks_exact_mut(wpr).for_each(|r| r[wpr - 1] &= last_word);
        words.resize(wpr * height as usize, 0);
        BitMask { width: self.width, height: self.height, words_per_row: wpr, words }
    }

    /// Horizontal pass of one row for kernels wider than a word: each pixel
    /// becomes the AND (erode) or OR (dilate) of pixels `x - kw/2 .. x - kw/2 + kw`,
    /// tap by tap. `padded` is scratch of `words_per_row + 2` words.
    fn wide_row(&self, y: u32, kw: u32, erode: bool, padded: &mut [u64], dst: &mut [u64]) {
        let n = self.words_per_row;
        let fill = if erode { u64::MAX } else { 0 };
        padded[0] = fill;
        padded[n + 1] = fill;
        padded[1..=n].copy_from_slice(self.row(y));
        if erode {
            padded[n] |= !self.last_word_mask();
        }
        let anchor = (kw / 2) as i32;
        for (i, d) in dst.iter_mut().enumerate() {
            let mut acc = fill;
            for k in 0..kw as i32 {
                let v = shifted_word(padded, i + 1, k - anchor);
                acc = if erode { acc & v } else { acc | v };
            }
            *d = acc;
        }
        dst[n - 1] &= self.last_word_mask();
    }
}

crate::vision::simd::avx2_build! {
    /// The horizontal pass of rows of `wpr` words (`src`, bits past the width
    /// `last` of each row's last word zero) into `dst`, for kernels of at most
    /// 64: each pixel becomes the AND (erode) or OR (dilate) of pixels
    /// `x - kw/2 .. x - kw/2 + kw`, pixels beyond a row neutral. That is the op
    /// of the window from x up to its right end and the one from its left end
    /// up to x, each made by doubling windows. The rows are worked as one flat
    /// run of words (so the loops vectorise; a mask row is a dozen words), the
    /// words at row ends mended after each shift.
    /// Built for AVX2 where the CPU has it (four words per operation).
    fn horizontal_pass(src: &[u64], wpr: usize, kw: u32, erode: bool, last: u64, dst: &mut [u64]) = horizontal_pass_body, features = "avx2"
}

#[inline(always)]
fn horizontal_pass_body(src: &[u64], wpr: usize, kw: u32, erode: bool, last: u64, dst: &mut [u64]) {
    if erode {
        horizontal_pass_op::<true>(src, wpr, kw, last, dst)
    } else {
        horizontal_pass_op::<false>(src, wpr, kw, last, dst)
    }
}

/// The occupied rows `first..=last` of a mask and the result rows
/// `y0..=y1` a kernel with `above` rows above its anchor reaches from them.
struct Band {
    first: u32,
    last: u32,
    y0: i64,
    y1: i64,
    above: i64,
}

/// Each pixel of `src` (rows of `wpr` words) made the AND (`ERODE`) or OR
/// of pixels x − kw/2 … x − kw/2 + kw − 1 of its row, for `kw` ≤ 3, into
/// `out`: one flat pass reading each word's neighbours, then every row's
/// first and last word again with the pixels beyond the row neutral (for
/// erosion the bits past the width too, via `last`).
fn small_windows<const ERODE: bool>(src: &[u64], wpr: usize, kw: u32, last: u64, out: &mut [u64]) {
    debug_assert!((1..=3).contains(&kw) && src.len() == out.len() && src.len().is_multiple_of(wpr));
    if kw == 1 || src.is_empty() {
        out.copy_from_slice(src);
        return;
    }
    let neutral = if ERODE { u64::MAX } else { 0 };
    // Pixel x − 1 and x + 1 at bit x, from the words either side.
    let window = |prev: u64, w: u64, next: u64| {
        let left = (w << 1) | (prev >> 63);
        let both = morph_op::<ERODE>(w, left);
        if kw == 2 {
            both
        } else {
            morph_op::<ERODE>(both, (w >> 1) | (next << 63))
        }
    };
    let n = src.len();
    if n > 2 {
        out[1..n - 1].iter_mut().zip(src.windows(3)).for_each(|(o, w)| *o = window(w[0], w[1], w[2]));
    }
    for (row, dst) in src.chunks_exact(wpr).zip(out.chunks_exact_mut(wpr)) {
        let at = |i: usize| if ERODE && i == wpr - 1 { row[i] | !last } else { row[i] };
        let word = |i: usize| {
            let prev = if i == 0 { neutral } else { at(i - 1) };
            let next = if i + 1 == wpr { neutral } else { at(i + 1) };
            window(prev, at(i), next)
        };
        // (The word before the last reads only the last's bit 0, a pixel of the row.)
        dst[0] = word(0);
        dst[wpr - 1] = word(wpr - 1);
    }
}

/// AND (`ERODE`) or OR: a constant, so the word loops have no branch.
#[inline(always)]
fn morph_op<const ERODE: bool>(a: u64, b: u64) -> u64 {
    if ERODE {
        a & b
    } else {
        a | b
    }
}

/// Bit j of `out` is op(bit j, bit j + s) of `cur` (`UP`), else
/// op(bit j, bit j − s), for rows of `wpr` words and 1 ≤ s < 64.
#[inline(always)]
fn shifted_op<const ERODE: bool, const UP: bool>(cur: &[u64], out: &mut [u64], wpr: usize, s: u32) {
    let neutral = if ERODE { u64::MAX } else { 0 };
    let n = cur.len();
    if UP {
        for i in 0..n - 1 {
            out[i] = morph_op::<ERODE>(cur[i], (cur[i] >> s) | (cur[i + 1] << (64 - s)));
        }
        // A row's last word reads the neutral pixels past it, not the next row.
        for (o, c) in out.chunks_exact_mut(wpr).zip(cur.chunks_exact(wpr)) {
            o[wpr - 1] = morph_op::<ERODE>(c[wpr - 1], (c[wpr - 1] >> s) | (neutral << (64 - s)));
        }
    } else {
        for i in 1..n {
            out[i] = morph_op::<ERODE>(cur[i], (cur[i] << s) | (cur[i - 1] >> (64 - s)));
        }
        // A row's first word reads the neutral pixels before it.
        for (o, c) in out.chunks_exact_mut(wpr).zip(cur.chunks_exact(wpr)) {
            o[0] = morph_op::<ERODE>(c[0], (c[0] << s) | (neutral >> (64 - s)));
        }
    }
}

/// Windows of `len` pixels of `src` from each bit up (`UP`) or down, by
/// doubling, into `out`; `scratch` becomes a buffer of the same length
/// when more than one pass is needed.
#[inline(always)]
fn windows_op<const ERODE: bool, const UP: bool>(src: &[u64], wpr: usize, len: u32, out: &mut [u64], scratch: &mut [u64]) {
    let (spans, count) = doubling_spans(len as usize);
    let spans = &spans[..count];
    if spans.is_empty() {
        out.copy_from_slice(src);
        return;
    }
    // Alternate so that the last pass writes `out`.
    let (mut a, mut b) = if spans.len() % 2 == 1 { (out, scratch) } else { (scratch, out) };
    shifted_op::<ERODE, UP>(src, a, wpr, spans[0] as u32);
    for &s in &spans[1..] {
        shifted_op::<ERODE, UP>(a, b, wpr, s as u32);
        std::mem::swap(&mut a, &mut b);
    }
}

#[inline(always)]
fn horizontal_pass_op<const ERODE: bool>(src: &[u64], wpr: usize, kw: u32, last: u64, dst: &mut [u64]) {
    debug_assert!((1..=64).contains(&kw) && src.len() == dst.len() && src.len().is_multiple_of(wpr));
    if kw == 1 {
        dst.copy_from_slice(src);
        return;
    }
    // Erosion reads the bits past the width as set (neutral).
    let mut padded = None;
    if ERODE {
        let mut v = scratch::words(src.len());
        v.copy_from_slice(src);
        v.chunks_exact_mut(wpr).for_each(|r| r[wpr - 1] |= !last);
        padded = Some(v);
    }
    let src = padded.as_deref().unwrap_or(src);
    let anchor = kw / 2;
    let (mut up, mut scratch) = (scratch::words(src.len()), scratch::words(src.len()));
    windows_op::<ERODE, true>(src, wpr, kw - anchor, &mut up, &mut scratch);
    windows_op::<ERODE, false>(src, wpr, anchor + 1, dst, &mut scratch);
    dst.iter_mut().zip(up.iter()).for_each(|(d, &u)| *d = morph_op::<ERODE>(*d, u));
    dst.chunks_exact_mut(wpr).for_each(|r| r[wpr - 1] &= last);
}

/// Row y of `out` is `op` of rows y … y+len−1 of `rows` (rows of `wpr`
/// words; `out` has at most `rows` − len + 1 rows): windows of 1, 2, 4 …
/// rows by doubling, then two overlapping ones into `out`, each pass one
/// flat loop over the words.
fn sliding_rows(rows: &mut [u64], wpr: usize, len: usize, op: impl Fn(u64, u64) -> u64 + Copy, out: &mut [u64]) {
    let combine = |v: &[u64], rows_apart: usize, into: &mut [u64]| {
        into.iter_mut().zip(v.iter().zip(&v[rows_apart * wpr..])).for_each(|(d, (&a, &b))| *d = op(a, b));
    };
    let (spans, count) = doubling_spans(len);
    let Some((&last, doubling)) = spans[..count].split_last() else {
        out.copy_from_slice(&rows[..out.len()]);
        return;
    };
    let mut next_words = scratch::words(rows.len());
    let (mut rows, mut next) = (rows, &mut next_words[..]);
    // A window of `span` rows leaves `rows − span + 1` valid rows.
    let mut valid = rows.len();
    for &span in doubling {
        valid -= span * wpr;
        combine(rows, span, &mut next[..valid]);
        std::mem::swap(&mut rows, &mut next);
    }
    combine(&rows[..valid], last, out);
}

/// The shifts that make windows of `len` (≥ 1) from windows of 1: 1, 2, 4 …
/// while doubling fits, then the rest (overlapping); none for `len` 1. At
/// most one per bit of `len`, plus one.
fn doubling_spans(len: usize) -> ([usize; usize::BITS as usize + 1], usize) {
    let (mut spans, mut count, mut span) = ([0; usize::BITS as usize + 1], 0, 1);
    while 2 * span <= len {
        spans[count] = span;
        (count, span) = (count + 1, span * 2);
    }
    if len > span {
        spans[count] = len - span;
        count += 1;
    }
    (spans, count)
}

/// Word `i` of `row` read as if every pixel moved by `dx`: bit k holds pixel
/// `64·i + k + dx`. `row` has one padding word on each side.
#[inline(always)]
fn shifted_word(row: &[u64], i: usize, dx: i32) -> u64 {
    let (q, r) = (dx.div_euclid(64), dx.rem_euclid(64) as u32);
    let base = (i as i64 + q as i64) as usize;
    let lo = row.get(base).copied().unwrap_or(row[0]);
    if r == 0 {
        return lo;
    }
    let hi = row.get(base + 1).copied().unwrap_or(row[row.len() - 1]);
    (lo >> r) | (hi << (64 - r))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn from_rows(rows: &[&str]) -> BitMask {
        let mut m = BitMask::new(rows[0].len() as u32, rows.len() as u32);
        for (y, r) in rows.iter().enumerate() {
            for (x, c) in r.chars().enumerate() {
                m.set(x as u32, y as u32, c == '#');
            }
        }
        m
    }

    fn to_rows(m: &BitMask) -> Vec<String> {
        (0..m.height()).map(|y| (0..m.width()).map(|x| if m.get(x, y) { '#' } else { '.' }).collect()).collect()
    }

    #[test]
    fn doubling_spans_grow_a_window_to_its_length() {
        for len in (1..300).chain([1 << 20, usize::MAX / 2]) {
            let (spans, n) = doubling_spans(len);
            let mut window = 1usize;
            for &s in &spans[..n] {
                assert!(s <= window, "{len}: a shift past the window leaves a gap");
                window += s;
            }
            assert_eq!(window, len, "{len}: {:?}", &spans[..n]);
        }
    }

    #[test]
    fn inverting_flips_every_pixel_and_no_bit_past_the_width() {
        for width in [1u32, 63, 64, 65, 130] {
            let mut m = BitMask::new(width, 3);
            m.set(0, 0, true);
            m.set(width - 1, 2, true);
            let inv = m.inverted();
            for y in 0..3 {
                for x in 0..width {
                    assert_eq!(inv.get(x, y), !m.get(x, y), "width {width}, ({x}, {y})");
                }
            }
            assert_eq!(inv.count_ones(), 3 * width as u64 - 2, "width {width}: a bit past the width is set");
        }
    }

    #[test]
    fn dilate_3x3_grows_a_pixel_to_a_square() {
        let m = from_rows(&[".....", ".....", "..#..", ".....", "....."]);
        assert_eq!(to_rows(&m.dilate(3, 3)), [".....", ".###.", ".###.", ".###.", "....."]);
    }

    #[test]
    fn erode_keeps_border_touching_blocks() {
        // Outside the image does not erode (OpenCV's default border).
        let m = from_rows(&["###.", "###.", "###.", "...."]);
        assert_eq!(to_rows(&m.erode(3, 3)), ["##..", "##..", "....", "...."]);
    }

    #[test]
    fn opening_2x2_matches_opencv() {
        // cv2.morphologyEx(m, MORPH_OPEN, ones((2, 2))): an even kernel's
        // anchor shifts the result by one pixel, and pixels at the border
        // survive erosion; a lone pixel inside is removed.
        let m = from_rows(&["#.....", "......", "...##.", "...##.", "......", ".#...."]);
        assert_eq!(to_rows(&m.open(2, 2)), ["##....", "##....", "......", "....##", "....##", "......"]);
    }

    #[test]
    fn morphology_crosses_word_boundaries() {
        let mut m = BitMask::new(130, 3);
        m.set(64, 1, true);
        let d = m.dilate(5, 1);
        let on: Vec<u32> = (0..130).filter(|&x| d.get(x, 1)).collect();
        assert_eq!(on, vec![62, 63, 64, 65, 66]);
        assert_eq!(d.erode(5, 1).count_ones(), 1);
    }

    #[test]
    fn the_bounding_box_spans_the_set_pixels() {
        let mut m = BitMask::new(130, 9);
        assert_eq!(m.bounding_box(), None);
        m.set(70, 2, true);
        assert_eq!(m.bounding_box(), Some([70, 2, 71, 3]));
        m.set(3, 6, true);
        m.set(129, 4, true);
        assert_eq!(m.bounding_box(), Some([3, 2, 130, 7]));
    }

    #[test]
    fn clear_span_clears_only_its_span() {
        let mut m = BitMask::new(200, 2);
        (0..2).for_each(|y| m.set_span(y, 0, 200));
        m.clear_span(1, 60, 130);
        m.clear_rect(190, 0, 400, 1);
        for (x, y) in (0..2).flat_map(|y| (0..200).map(move |x| (x, y))) {
            assert_eq!(m.get(x, y), !((y == 1 && (60..130).contains(&x)) || (y == 0 && x >= 190)), "({x}, {y})");
        }
    }

    #[test]
    fn count_span_counts_the_set_pixels_of_a_span() {
        let mut m = BitMask::new(200, 3);
        [0u32, 5, 63, 64, 65, 127, 128, 199].iter().for_each(|&x| m.set(x, 1, true));
        for (x1, x2) in [(0, 200), (0, 1), (5, 64), (63, 129), (66, 127), (128, 300), (150, 100), (199, 200)] {
            let want = (x1..x2.min(200)).filter(|&x| m.get(x, 1)).count() as u64;
            assert_eq!(m.count_span(1, x1, x2), want, "{x1}..{x2}");
        }
        assert_eq!(m.count_span(0, 0, 200) + m.count_span(7, 0, 200), 0);
    }

    #[test]
    fn a_crop_holds_the_pixels_of_its_rectangle() {
        let mut m = BitMask::new(200, 4);
        let on = |x: u32, y: u32| (x * 7 + y * 3).is_multiple_of(5);
        (0..4).for_each(|y| (0..200).for_each(|x| m.set(x, y, on(x, y))));
        for (x1, y1, x2, y2) in [(0, 0, 200, 4), (1, 1, 3, 3), (63, 0, 130, 4), (64, 2, 200, 3), (70, 0, 250, 9), (150, 3, 100, 2)] {
            let c = m.cropped(x1, y1, x2, y2);
            assert_eq!((c.width(), c.height()), (x2.min(200).saturating_sub(x1), y2.min(4).saturating_sub(y1)));
            for (x, y) in (0..c.height()).flat_map(|y| (0..c.width()).map(move |x| (x, y))) {
                assert_eq!(c.get(x, y), on(x + x1, y + y1), "({x}, {y}) of the crop at ({x1}, {y1})");
            }
            assert_eq!(c.count_ones(), (0..c.height()).map(|y| c.count_span(y, 0, c.width())).sum::<u64>());
        }
    }

    #[test]
    fn set_span_matches_set() {
        let mut a = BitMask::new(200, 2);
        let mut b = BitMask::new(200, 2);
        a.set_span(1, 5, 190);
        a.set_span(0, 64, 128);
        (5..190).for_each(|x| b.set(x, 1, true));
        (64..128).for_each(|x| b.set(x, 0, true));
        assert_eq!(a, b);
    }

    #[test]
    fn gray_round_trip() {
        let m = from_rows(&["#..#", ".##."]);
        assert_eq!(BitMask::from_gray(&m.to_gray(), 127), m);
    }

    #[test]
    fn convex_polygons_fill_their_inside() {
        use crate::geometry::Point;
        let mut m = BitMask::new(10, 10);
        m.fill_convex_polygon(&[Point::new(2.0, 2.0), Point::new(6.0, 2.0), Point::new(6.0, 5.0), Point::new(2.0, 5.0)]);
        assert_eq!(m.count_ones(), 5 * 4);
        assert!(m.get(2, 2) && m.get(6, 5) && !m.get(7, 5) && !m.get(2, 6));
        let mut t = BitMask::new(4, 4);
        t.fill_convex_polygon(&[Point::new(-5.0, -5.0), Point::new(20.0, -5.0), Point::new(20.0, 20.0)]);
        assert!(t.get(3, 0) && t.get(3, 3) && !t.get(0, 3));
        t.fill_convex_polygon(&[Point::new(f64::NAN, 0.0), Point::new(1.0, 1.0), Point::new(0.0, 1.0)]);
    }

    mod props {
        use super::*;
        use imageproc::morphology::{grayscale_dilate, grayscale_erode, Mask};
        use proptest::prelude::*;

        /// A mask of any size up to 140×40 (several words a row, ragged last
        /// word) with any density.
        fn arbitrary_mask() -> impl Strategy<Value = BitMask> {
            (1u32..140, 1u32..40, 0u32..=100, any::<u64>()).prop_map(|(w, h, density, seed)| {
                let mut rng = crate::rng::Rng::new(seed);
                let mut m = BitMask::new(w, h);
                for y in 0..h {
                    for x in 0..w {
                        m.set(x, y, rng.below(100) < density as usize);
                    }
                }
                m
            })
        }

        /// [`arbitrary_mask`] with set pixels in one band of rows only (the
        /// morphology's vertical pass covers just the rows the band reaches).
        fn banded_mask() -> impl Strategy<Value = BitMask> {
            (arbitrary_mask(), any::<u32>(), any::<u32>()).prop_map(|(mut m, a, b)| {
                let (a, b) = (a % m.height(), b % m.height());
                for y in (0..m.height()).filter(|&y| y < a.min(b) || y > a.max(b)) {
                    m.row_mut(y).fill(0);
                }
                m
            })
        }

        /// imageproc's morphology with OpenCV's rectangle: `kw × kh`
        /// anchored at `(kw/2, kh/2)`.
        fn theirs(m: &BitMask, kw: u32, kh: u32, erode: bool) -> BitMask {
            let rect = GrayImage::from_pixel(kw, kh, image::Luma([255]));
            let kernel = Mask::from_image(&rect, (kw / 2) as u8, (kh / 2) as u8);
            let gray = m.to_gray();
            let out = if erode { grayscale_erode(&gray, &kernel) } else { grayscale_dilate(&gray, &kernel) };
            BitMask::from_gray(&out, 128)
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(300))]
            #[test]
            fn erosion_and_dilation_equal_imageproc(m in arbitrary_mask(), kw in 1u32..70, kh in 1u32..45) {
                prop_assert_eq!(m.erode(kw, kh).to_gray(), theirs(&m, kw, kh, true).to_gray(), "erode {}×{}", kw, kh);
                prop_assert_eq!(m.dilate(kw, kh).to_gray(), theirs(&m, kw, kh, false).to_gray(), "dilate {}×{}", kw, kh);
            }

            /// The occupied rows are the first and last rows with a set pixel.
            #[test]
            fn occupied_rows_are_those_read_row_by_row(m in banded_mask()) {
                let set = |y: &u32| (0..m.width()).any(|x| m.get(x, *y));
                let want = (0..m.height()).find(set).map(|a| (a, (0..m.height()).rev().find(set).unwrap_or(a)));
                prop_assert_eq!(m.occupied_rows(), want);
            }

            /// One pass by the composed rectangle equals the passes one by one.
            #[test]
            fn iterations_equal_passes_one_by_one(m in arbitrary_mask(), kw in 1u32..8, kh in 1u32..8, times in 0u32..6, erode in any::<bool>()) {
                let mut want = m.clone();
                for _ in 0..times {
                    want = want.morph(kw, kh, erode);
                }
                prop_assert_eq!(m.iterate(kw, kh, erode, times).to_gray(), want.to_gray(), "{}×{} ×{} erode {}", kw, kh, times, erode);
            }

            /// Kernels up to 3×3 take their own path: every one of them.
            #[test]
            fn small_kernels_equal_imageproc(m in prop_oneof![arbitrary_mask(), banded_mask()], kw in 1u32..=3, kh in 1u32..=3) {
                prop_assert_eq!(m.erode(kw, kh).to_gray(), theirs(&m, kw, kh, true).to_gray(), "erode {}×{}", kw, kh);
                prop_assert_eq!(m.dilate(kw, kh).to_gray(), theirs(&m, kw, kh, false).to_gray(), "dilate {}×{}", kw, kh);
            }

            #[test]
            fn banded_erosion_and_dilation_equal_imageproc(m in banded_mask(), kw in 1u32..12, kh in 1u32..45) {
                prop_assert_eq!(m.erode(kw, kh).to_gray(), theirs(&m, kw, kh, true).to_gray(), "erode {}×{}", kw, kh);
                prop_assert_eq!(m.dilate(kw, kh).to_gray(), theirs(&m, kw, kh, false).to_gray(), "dilate {}×{}", kw, kh);
            }
        }
    }
}
