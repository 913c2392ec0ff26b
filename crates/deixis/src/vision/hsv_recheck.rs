//! The objects stage's colour masks on a recording: the cubes stand still
//! while the hand moves, so a frame's masks are the last frame's except
//! where its pixels changed. Each 64-pixel block whose bytes equal the
//! remembered frame's keeps its mask words; only the others are decided
//! again. A block's words depend on its own pixels alone, so the masks are
//! exactly those of the whole-frame pass ([`ColorPass::masks`]).
//!
//! Decoded video repeats most blocks byte for byte (an MPEG-4 encoder skips
//! unchanged macroblocks); rendered or live frames with sensor noise repeat
//! few, and there comparing and copying would cost more than it saves. So a
//! memory starts with plain passes, keeping only every
//! [`SAMPLE_EVERY_ROWS`]th row of each frame; when those rows show most
//! blocks repeated, it copies the whole frame and re-checks the next ones,
//! until two frames running (one may be a video's keyframe) changed most
//! blocks, and then goes back to plain passes.

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

use image::RgbImage;

use super::hsv_pass::{row, ColorPass};
use super::illuminant::{apply_luts, correction_luts};
use super::mask::{scratch, BitMask};
use super::objects::ObjectColor;
use super::simd::BLOCK;
use super::skin::ChromaGains;

/// A plain pass keeps every this-many-th row to tell whether frames repeat.
pub const SAMPLE_EVERY_ROWS: usize = 16;

/// What the remembered words were decided with.
#[derive(Clone, Debug, PartialEq)]
struct Key {
    colors: Vec<ObjectColor>,
    gains: Option<ChromaGains>,
    size_px: (u32, u32),
}

/// Whether `key` was made with these (compared in place: no copy of the
/// colours per frame).
fn fits(key: &Option<Key>, colors: &[ObjectColor], gains: Option<ChromaGains>, size_px: (u32, u32)) -> bool {
    key.as_ref().is_some_and(|k| k.colors == colors && k.gains == gains && k.size_px == size_px)
}

/// The last frame the pass saw and its raw masks.
#[derive(Clone, Debug, Default)]
pub struct HsvMemory {
    /// What `pixels` and `raw` were made with; `None` while plain passes run.
    key: Option<Key>,
    /// The frame's bytes as given (before any gains), each row padded to
    /// whole words so that it sits beside the mask rows in one row pass.
    pixels: Vec<u64>,
    /// One raw mask per colour, of the frame last given.
    raw: Vec<BitMask>,
    /// Frames running in which most blocks changed.
    busy_frames: u32,
    /// Every [`SAMPLE_EVERY_ROWS`]th row of the last plain pass's frame, and what it was made with.
    sample: Vec<u8>,
    sample_key: Option<Key>,
}

/// What [`ColorPass::masks_rechecked`] did on a frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Recheck {
    pub blocks: usize,
    /// Blocks decided again: those whose bytes changed, or all when `fresh`.
    pub blocks_changed: usize,
    /// Bit c set: colour c's raw mask differs from the last frame's (bit
    /// 63 stands for every colour from 63 on).
    pub colors_changed: u64,
    /// Nothing was compared: the first frame, other colours, gains or
    /// size, or a plain pass.
    pub fresh: bool,
}

impl Recheck {
    /// Whether colour `c`'s raw mask may differ from the last frame's.
    pub fn color_changed(&self, c: usize) -> bool {
        self.fresh || self.colors_changed & color_bit(c) != 0
    }
}

fn color_bit(c: usize) -> u64 {
    1 << c.min(63)
}

impl HsvMemory {
    /// The raw masks of the frame last given, one per colour.
    pub fn masks(&self) -> &[BitMask] {
        &self.raw
    }

    /// Whether the next frame will be compared with a remembered one.
    pub fn remembers(&self) -> bool {
        self.key.is_some()
    }

    /// Keeps the sampled rows of `img`; whether most of their blocks equal
    /// those of the rows kept before, when those are `comparable` (made
    /// with the same colours, gains and size).
    fn sample_repeats(&mut self, img: &RgbImage, comparable: bool) -> bool {
        let row_bytes = img.width() as usize * 3;
        let rows = img.as_raw().chunks_exact(row_bytes).step_by(SAMPLE_EVERY_ROWS);
        let (mut changed, mut blocks) = (0, 0);
        if comparable {
            for (new, old) in rows.clone().zip(self.sample.chunks_exact(row_bytes)) {
                let pairs = new.chunks(BLOCK * 3).zip(old.chunks(BLOCK * 3));
                blocks += pairs.clone().count();
                changed += pairs.filter(|(a, b)| a != b).count();
            }
        }
        self.sample.clear();
        rows.for_each(|r| self.sample.extend_from_slice(r));
        comparable && 2 * changed <= blocks
    }

    fn row_words(width_px: u32) -> usize {
        (width_px as usize * 3).div_ceil(8)
    }

    /// Keeps a copy of `img`'s bytes.
    fn remember(&mut self, img: &RgbImage) {
        let (w, h) = img.dimensions();
        let (row_words, row_bytes) = (Self::row_words(w), w as usize * 3);
        self.pixels.resize(row_words * h as usize, 0);
        for (words, px) in self.pixels.chunks_exact_mut(row_words).zip(img.as_raw().chunks_exact(row_bytes)) {
            bytemuck::cast_slice_mut::<u64, u8>(words)[..row_bytes].copy_from_slice(px);
        }
    }
}

/// What one re-checked row found.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct RowChange {
    blocks: usize,
    colors: u64,
}

impl ColorPass {
    /// The raw masks of `img` (corrected by `gains` first when given, as
    /// [`ColorPass::masks_corrected`] does) into `memory`, deciding again
    /// only the blocks whose bytes differ from the frame it holds; it then
    /// holds this frame. The masks are those of the plain pass.
    pub fn masks_rechecked(&self, img: &RgbImage, gains: Option<ChromaGains>, memory: &mut HsvMemory) -> Recheck {
        let (w, h) = img.dimensions();
        let blocks = (w as usize).div_ceil(BLOCK) * h as usize;
        let whole = Recheck { blocks, blocks_changed: blocks, colors_changed: u64::MAX, fresh: true };
        if self.colors().is_empty() || blocks == 0 {
            (memory.key, memory.sample_key) = (None, None);
            memory.raw = self.plain(img, gains);
            return whole;
        }
        if !fits(&memory.key, self.colors(), gains, (w, h)) {
            memory.key = None;
            memory.raw = self.plain(img, gains);
            let comparable = fits(&memory.sample_key, self.colors(), gains, (w, h));
            if !comparable {
                memory.sample_key = Some(Key { colors: self.colors().to_vec(), gains, size_px: (w, h) });
            }
            if memory.sample_repeats(img, comparable) {
                memory.remember(img);
                (memory.key, memory.busy_frames) = (memory.sample_key.clone(), 0);
            }
            return whole;
        }
        let change = self.recheck(img, gains, memory);
        memory.busy_frames = if 2 * change.blocks > blocks { memory.busy_frames + 1 } else { 0 };
        if memory.busy_frames >= 2 {
            // Plain passes from the next frame on, sampled against this one.
            memory.sample_key = memory.key.take();
            memory.sample_repeats(img, false);
        }
        Recheck { blocks, blocks_changed: change.blocks, colors_changed: change.colors, fresh: false }
    }

    fn plain(&self, img: &RgbImage, gains: Option<ChromaGains>) -> Vec<BitMask> {
        match gains {
            Some(g) => self.masks_corrected(img, g),
            None => self.masks(img),
        }
    }

    /// Every row of `img` against the remembered one (same size and colours).
    fn recheck(&self, img: &RgbImage, gains: Option<ChromaGains>, memory: &mut HsvMemory) -> RowChange {
        let (w, h) = img.dimensions();
        let (k, row_words) = (self.colors().len(), HsvMemory::row_words(w));
        let luts = gains.map(correction_luts);
        let wpr = memory.raw[0].words_per_row();
        // Per image row: its remembered bytes, then its words of each colour.
        let mut pixels = memory.pixels.chunks_exact_mut(row_words);
        let mut by_mask: Vec<_> = memory.raw.iter_mut().map(|m| m.words_mut().chunks_exact_mut(wpr)).collect();
        let mut rows: Vec<&mut [u64]> = Vec::with_capacity(h as usize * (k + 1));
        for _ in 0..h {
            rows.extend(pixels.next());
            rows.extend(by_mask.iter_mut().filter_map(|m| m.next()));
        }
        let (blocks, colors) = (AtomicUsize::new(0), AtomicU64::new(0));
        super::rows::zip_rows(&mut rows, k + 1, img.as_raw(), w as usize * 3, 16, |out, px| {
            let Some((old, words)) = out.split_first_mut() else { return };
            let old = &mut bytemuck::cast_slice_mut::<u64, u8>(old)[..px.len()];
            let c = recheck_row(self, luts.as_ref(), px, old, words);
            if c.blocks > 0 {
                blocks.fetch_add(c.blocks, Ordering::Relaxed);
                colors.fetch_or(c.colors, Ordering::Relaxed);
            }
        });
        RowChange { blocks: blocks.into_inner(), colors: colors.into_inner() }
    }
}

/// One row: the blocks of `new` whose bytes differ from `old` are copied
/// into `old` and their words in `out` (one row per colour, holding the
/// words of `old`) decided again, corrected by `luts` first when given.
fn recheck_row(pass: &ColorPass, luts: Option<&[[u8; 256]; 3]>, new: &[u8], old: &mut [u8], out: &mut [&mut [u64]]) -> RowChange {
    #[cfg(target_arch = "x86_64")]
    if super::simd::has_avx512_vbmi() {
        // SAFETY: the CPU supports AVX-512 F, BW, VL and VBMI, checked just above.
        return unsafe { recheck_row_avx512_vbmi(pass, luts, new, old, out) };
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { recheck_row_avx2(pass, luts, new, old, out) };
    }
    recheck_row_whole(pass, luts, new, old, out)
}

/// [`recheck_row`] block by block on AVX2: a changed block (compared as
/// bytes) decided as the AVX2 rows decide it. Deciding whole rows, as
/// before, cost more than the plain pass on video, whose noise changes
/// some block of nearly every row (1.04 → 1.10 ms a frame on the sample
/// as MPEG-4, AMD EPYC Zen 3).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn recheck_row_avx2(pass: &ColorPass, luts: Option<&[[u8; 256]; 3]>, new: &[u8], old: &mut [u8], out: &mut [&mut [u64]]) -> RowChange {
    let mut change = RowChange::default();
    for (wi, (px, was)) in new.chunks(BLOCK * 3).zip(old.chunks_mut(BLOCK * 3)).enumerate() {
        if px == was {
            continue;
        }
        was.copy_from_slice(px);
        change.blocks += 1;
        let mut corrected = [0u8; BLOCK * 3];
        let px = match luts {
            Some(luts) => {
                let c = &mut corrected[..px.len()];
                c.copy_from_slice(px);
                apply_luts(c, luts);
                &*c
            }
            None => px,
        };
        super::hsv_pass::block_avx2(pass, px, |c, bits| {
            if out[c][wi] != bits {
                change.colors |= color_bit(c);
            }
            out[c][wi] = bits;
        });
    }
    change
}

/// [`recheck_row`] a row at a time: a row with any changed byte is decided
/// whole (unchanged blocks get their words back, as a block's words depend
/// on its pixels alone).
fn recheck_row_whole(pass: &ColorPass, luts: Option<&[[u8; 256]; 3]>, new: &[u8], old: &mut [u8], out: &mut [&mut [u64]]) -> RowChange {
    if new == old {
        return RowChange::default();
    }
    let blocks = new.chunks(BLOCK * 3).zip(old.chunks(BLOCK * 3)).filter(|(a, b)| a != b).count();
    old.copy_from_slice(new);
    // The row's words before, colour after colour, in a reused buffer.
    let wpr = out.first().map_or(0, |r| r.len());
    let mut before = scratch::words(out.len() * wpr);
    for (b, r) in before.chunks_exact_mut(wpr.max(1)).zip(out.iter_mut()) {
        b.copy_from_slice(r);
        r.fill(0);
    }
    match luts {
        Some(luts) => {
            let mut words = scratch::words(new.len().div_ceil(8));
            let px = &mut bytemuck::cast_slice_mut::<u64, u8>(&mut words)[..new.len()];
            px.copy_from_slice(new);
            apply_luts(px, luts);
            row(pass, None, px, out);
        }
        None => row(pass, None, new, out),
    }
    let changed = |(c, r): (usize, &&mut [u64])| before[c * wpr..(c + 1) * wpr] != r[..];
    let colors = out.iter().enumerate().filter(|&p| changed(p)).fold(0, |m, (c, _)| m | color_bit(c));
    RowChange { blocks, colors }
}

/// [`recheck_row`] block by block: two blocks compared in registers, and
/// a changed one decided by byte thresholds as the plain pass does.
///
/// # Safety
/// The CPU must support AVX-512 F, BW, VL and VBMI.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vl,avx512vbmi,avx2")]
fn recheck_row_avx512_vbmi(
    pass: &ColorPass,
    luts: Option<&[[u8; 256]; 3]>,
    new: &[u8],
    old: &mut [u8],
    out: &mut [&mut [u64]],
) -> RowChange {
    use super::simd::{load_block_avx512, lookup_bytes_avx512_vbmi, split_block_avx512_vbmi};
    use std::arch::x86_64::_mm512_cmpneq_epi8_mask;
    let mut change = RowChange::default();
    for (wi, (px, was)) in new.chunks(BLOCK * 3).zip(old.chunks_mut(BLOCK * 3)).enumerate() {
        // Short (last) blocks load padded with zeros on both sides alike.
        let (block, before_px) = (load_block_avx512(px), load_block_avx512(was));
        if (0..3).fold(0, |m, i| m | _mm512_cmpneq_epi8_mask(block[i], before_px[i])) == 0 {
            continue;
        }
        was.copy_from_slice(px);
        change.blocks += 1;
        let mut rgb = split_block_avx512_vbmi(block);
        if let Some(luts) = luts {
            rgb = [0, 1, 2].map(|k| lookup_bytes_avx512_vbmi(rgb[k], &luts[k]));
        }
        // The first colours' words before, to tell which colours changed.
        let mut before = [0u64; 8];
        for (c, words) in out.iter_mut().enumerate() {
            if let Some(b) = before.get_mut(c) {
                *b = words[wi];
            }
            words[wi] = 0;
        }
        pass.thresholds().block_avx512_vbmi(rgb, px.len() / 3, |c, bits| out[c][wi] |= bits);
        for (c, words) in out.iter().enumerate() {
            if before.get(c) != Some(&words[wi]) {
                change.colors |= color_bit(c);
            }
        }
    }
    change
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::objects::default_colors;

    /// A still scene of cube colours and a gradient, 150 wide (a ragged
    /// last block), and a skin-coloured "hand" square moved by `t`; `noisy`
    /// frames also change a few pixels at random.
    fn frame(t: u32, noisy: bool) -> RgbImage {
        let mut x = 77u64 + if noisy { t as u64 * 1000 } else { 0 };
        let mut rnd = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let cubes = [[220u8, 30, 30], [230, 200, 40], [40, 160, 60], [60, 90, 200]];
        RgbImage::from_fn(150, 40, |px, py| {
            let cell = px / 20 + py / 10;
            let still = if cell % 5 < 4 { cubes[(cell % 4) as usize] } else { [(px * 3) as u8, (py * 5) as u8, 90] };
            let hand = (t * 7..t * 7 + 30).contains(&px) && (5..25).contains(&py);
            let mut p = if hand { [200, 150, 120] } else { still };
            if noisy && rnd() % 997 == 0 {
                p[0] = p[0].wrapping_add(3);
            }
            image::Rgb(p)
        })
    }

    fn plain(pass: &ColorPass, img: &RgbImage, gains: Option<ChromaGains>) -> Vec<BitMask> {
        pass.plain(img, gains)
    }

    #[test]
    fn rechecked_masks_equal_the_plain_pass_frame_by_frame() {
        let pass = ColorPass::new(&default_colors());
        for gains in [None, Some(ChromaGains { rgb: [1.2, 0.9, 0.8] })] {
            let mut memory = HsvMemory::default();
            for (t, noisy) in (0..12).map(|t| (t, t % 3 == 2)) {
                let img = frame(t, noisy);
                let report = pass.masks_rechecked(&img, gains, &mut memory);
                assert_eq!(memory.masks(), plain(&pass, &img, gains), "frame {t}, gains {gains:?}");
                assert_eq!(report.blocks, 3 * 40);
                if t <= 1 {
                    assert!(report.fresh && report.blocks_changed == report.blocks, "the first two frames are decided whole");
                    assert_eq!(memory.remembers(), t == 1, "frame 1 repeats most of frame 0's sampled blocks");
                } else if !noisy && (t - 1) % 3 != 2 {
                    // Two clean frames in a row differ only where the hand moved.
                    assert!(!report.fresh && report.blocks_changed < report.blocks / 2, "frame {t}: {report:?}");
                }
            }
        }
    }

    /// Which colours changed is told right: the hand over a red cell
    /// changes red, never green (no green pixel appears or goes).
    #[test]
    fn changed_colours_are_those_whose_masks_changed() {
        let pass = ColorPass::new(&default_colors());
        let mut memory = HsvMemory::default();
        let mut previous = None;
        for t in 0..10 {
            let img = frame(t, false);
            let report = pass.masks_rechecked(&img, None, &mut memory);
            if let Some(prev) = previous.replace(memory.masks().to_vec()) {
                let prev: Vec<BitMask> = prev;
                for (c, (a, b)) in prev.iter().zip(memory.masks()).enumerate() {
                    assert_eq!(report.color_changed(c), a != b, "frame {t}, colour {c}");
                }
            }
        }
    }

    /// The row-at-a-time form (CPUs without AVX2) gives the words and
    /// changes of the block-by-block one (AVX-512 VBMI or AVX2), with and
    /// without gains.
    #[test]
    fn whole_row_recheck_equals_block_recheck() {
        let pass = ColorPass::new(&default_colors());
        let luts = correction_luts(ChromaGains { rgb: [1.1, 0.95, 0.7] });
        for luts in [None, Some(&luts)] {
            let (a, b) = (frame(2, false), frame(5, true));
            let (row_a, row_b) = (&a.as_raw()[15 * 450..16 * 450], &b.as_raw()[15 * 450..16 * 450]);
            let start = |luts: Option<&[[u8; 256]; 3]>| {
                let mut words = vec![vec![0u64; 3]; 3];
                let mut rows: Vec<&mut [u64]> = words.iter_mut().map(|w| w.as_mut_slice()).collect();
                row(&pass, None, &luts.map_or_else(|| row_a.to_vec(), |l| lut_row(row_a, l)), &mut rows);
                words
            };
            let (mut wa, mut wb) = (start(luts), start(luts));
            let (mut oa, mut ob) = (row_a.to_vec(), row_a.to_vec());
            let ca = recheck_row_whole(&pass, luts, row_b, &mut oa, &mut wa.iter_mut().map(|w| w.as_mut_slice()).collect::<Vec<_>>());
            let cb = recheck_row(&pass, luts, row_b, &mut ob, &mut wb.iter_mut().map(|w| w.as_mut_slice()).collect::<Vec<_>>());
            assert_eq!((ca, &wa, &oa), (cb, &wb, &ob));
            assert!(ca.blocks > 0 && oa == row_b);
        }
    }

    fn lut_row(px: &[u8], luts: &[[u8; 256]; 3]) -> Vec<u8> {
        let mut px = px.to_vec();
        apply_luts(&mut px, luts);
        px
    }

    /// Frames that change everywhere are never remembered, still ones
    /// are from their second frame on, and a recording that turns noisy
    /// goes back to plain passes after two frames; the masks are the plain
    /// pass's throughout.
    #[test]
    fn only_frames_that_repeat_are_remembered() {
        let pass = ColorPass::new(&default_colors());
        let mut memory = HsvMemory::default();
        // Every pixel moves by one level each frame, or none does.
        let moving = |t: u32| RgbImage::from_fn(130, 40, |x, y| image::Rgb([(x + t) as u8, (y * 9) as u8, 200 - t as u8]));
        let (mut remembered, mut fresh) = (Vec::new(), Vec::new());
        for t in 0..16u32 {
            let img = if (5..10).contains(&t) { moving(5) } else { moving(t) };
            let report = pass.masks_rechecked(&img, None, &mut memory);
            assert_eq!(memory.masks(), plain(&pass, &img, None), "frame {t}");
            remembered.push(memory.remembers());
            fresh.push(report.fresh);
        }
        let (f, t) = (false, true);
        assert_eq!(remembered, [f, f, f, f, f, f, t, t, t, t, t, f, f, f, f, f], "frames 5–9 are one still image");
        assert_eq!(fresh, [t, t, t, t, t, t, t, f, f, f, f, f, t, t, t, t]);
    }

    #[test]
    fn an_unchanged_frame_changes_nothing_and_other_colours_or_sizes_start_over() {
        let colors = default_colors();
        let (pass, one) = (ColorPass::new(&colors), ColorPass::new(&colors[..1]));
        let mut memory = HsvMemory::default();
        let img = frame(3, false);
        // Plain, then plain and remembered (its sampled rows repeat).
        let (one_pass, two) = (pass.masks_rechecked(&img, None, &mut memory), pass.masks_rechecked(&img, None, &mut memory));
        assert!(one_pass.fresh && two.fresh && memory.remembers());
        let first = memory.masks().to_vec();
        let again = pass.masks_rechecked(&img, None, &mut memory);
        assert_eq!((memory.masks(), again.blocks_changed, again.colors_changed, again.fresh), (&first[..], 0, 0, false));
        let other = one.masks_rechecked(&img, None, &mut memory);
        assert!(other.fresh && other.blocks_changed == other.blocks && memory.masks().len() == 1);
        let lit = one.masks_rechecked(&img, Some(ChromaGains { rgb: [1.0, 1.0, 1.3] }), &mut memory);
        assert!(lit.fresh);
        let small = RgbImage::from_pixel(70, 10, image::Rgb([220, 30, 30]));
        let sized = pass.masks_rechecked(&small, None, &mut memory);
        assert!(sized.fresh && sized.blocks_changed == 20);
        assert_eq!(memory.masks(), plain(&pass, &small, None));
        let empty = RgbImage::new(0, 4);
        assert_eq!(pass.masks_rechecked(&empty, None, &mut memory).blocks, 0);
        assert_eq!(memory.masks(), plain(&pass, &empty, None));
    }
}
