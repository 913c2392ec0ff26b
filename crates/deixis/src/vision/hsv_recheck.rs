//! The objects stage on a recording: the cubes stand still while the hand
//! moves, so a frame's colour masks are the last frame's except where its
//! pixels changed. Each 64-pixel block whose bytes equal the remembered
//! frame's keeps its mask words; only the others go through the HSV pass.
//! The masks are exactly those of [`color_masks`](super::hsv_pass::color_masks)
//! on the frame (a block's words depend on its pixels alone).
//!
//! Decoded video repeats most blocks byte for byte (an MPEG-4 encoder skips
//! unchanged macroblocks: 88 % of the blocks of the re-enactment written as
//! video); rendered or live frames with sensor noise repeat few. When most
//! blocks changed in two frames running (one is a video's keyframe), the
//! next [`PLAIN_FRAMES`] frames take the plain pass (no comparison, no
//! copy), and then the re-check is tried again.

use image::RgbImage;
use rayon::prelude::*;

use super::hsv_pass::{color_masks, row, split_words, Pass};
use super::illuminant::{corrected, correction_lut};
use super::mask::BitMask;
use super::objects::ObjectColor;
use super::simd::BLOCK;
use super::skin::ChromaGains;

/// Frames of plain passes after a frame whose blocks mostly changed.
pub const PLAIN_FRAMES: u32 = 8;

/// The last frame the HSV pass saw, and its raw mask words.
#[derive(Clone, Debug, Default)]
pub struct HsvMemory {
    /// Plain passes still to run before the re-check is tried again.
    plain_frames: u32,
    /// Frames running in which most blocks changed.
    busy_frames: u32,
    /// What the words were made with: colours, light gains, frame size.
    key: Option<(Vec<ObjectColor>, ChromaGains, u32, u32)>,
    /// The frame's bytes as given (before the gains).
    pixels: Vec<u8>,
    /// Rows of `k·wpr` words, as the pass lays them out.
    words: Vec<u64>,
}

/// What [`color_masks_rechecked`] did on a frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Recheck {
    /// Blocks whose bytes differed from the remembered frame's (all of them
    /// when the memory was empty or made with other colours or gains).
    pub blocks_changed: usize,
    pub blocks: usize,
    /// Whether any mask word differs from the last frame's.
    pub masks_changed: bool,
}

/// The raw colour masks of `img` under `gains` (applied per pixel first, as
/// [`illuminant::corrected`](super::illuminant::corrected) does; the default gains leave it as is),
/// recomputing only blocks that differ from the frame `memory` holds, which
/// then holds this one.
pub fn color_masks_rechecked(
    img: &RgbImage,
    colors: &[ObjectColor],
    gains: ChromaGains,
    memory: &mut HsvMemory,
) -> (Vec<BitMask>, Recheck) {
    let (w, h) = img.dimensions();
    let k = colors.len();
    let (wpr, row_bytes) = ((w as usize).div_ceil(BLOCK), w as usize * 3);
    let blocks = wpr * h as usize;
    if w == 0 || h == 0 || k == 0 {
        *memory = HsvMemory::default();
        return (colors.iter().map(|_| BitMask::new(w, h)).collect(), Recheck { blocks, blocks_changed: blocks, masks_changed: true });
    }
    if memory.plain_frames > 0 {
        let plain_frames = memory.plain_frames - 1;
        *memory = HsvMemory { plain_frames, ..HsvMemory::default() };
        let masks = if gains == ChromaGains::default() { color_masks(img, colors) } else { color_masks(&corrected(img, gains), colors) };
        return (masks, Recheck { blocks, blocks_changed: blocks, masks_changed: true });
    }
    let key = Some((colors.to_vec(), gains, w, h));
    let fresh = memory.key != key;
    if fresh {
        *memory =
            HsvMemory { plain_frames: 0, busy_frames: 0, key, pixels: vec![0; img.as_raw().len()], words: vec![0; h as usize * k * wpr] };
    }
    let block_pass = Pass::new(colors, 1);
    let lut = (gains != ChromaGains::default()).then(|| correction_lut(gains));
    let (changed, masks_changed) = memory
        .pixels
        .par_chunks_exact_mut(row_bytes)
        .zip(memory.words.par_chunks_exact_mut(k * wpr))
        .zip(img.as_raw().par_chunks_exact(row_bytes))
        .with_min_len(16)
        .map(|((old, words), new)| recheck_row(&block_pass, lut.as_ref(), fresh, new, old, words, wpr))
        .reduce(|| (0, false), |a, b| (a.0 + b.0, a.1 | b.1));
    memory.busy_frames = if !fresh && 2 * changed > blocks { memory.busy_frames + 1 } else { 0 };
    if memory.busy_frames >= 2 {
        memory.plain_frames = PLAIN_FRAMES;
    }
    let masks = split_words(&memory.words, k, w, h);
    (masks, Recheck { blocks, blocks_changed: changed, masks_changed: masks_changed || fresh })
}

/// One row: blocks of `new` that differ from `old` (all when `fresh`) are
/// copied into `old` and their words recomputed into `words`. Returns how
/// many blocks differed and whether a word changed.
fn recheck_row(
    pass: &Pass,
    lut: Option<&[[u8; 256]; 3]>,
    fresh: bool,
    new: &[u8],
    old: &mut [u8],
    words: &mut [u64],
    wpr: usize,
) -> (usize, bool) {
    let k = words.len() / wpr;
    let (mut changed, mut masks_changed) = (0, false);
    let mut corrected = [0u8; BLOCK * 3];
    let mut block_words = vec![0u64; k];
    for (wi, (new, old)) in new.chunks(BLOCK * 3).zip(old.chunks_mut(BLOCK * 3)).enumerate() {
        if !fresh && new == old {
            continue;
        }
        changed += 1;
        old.copy_from_slice(new);
        let px = match lut {
            Some(lut) => {
                let out = &mut corrected[..new.len()];
                for (o, i) in out.chunks_exact_mut(3).zip(new.chunks_exact(3)) {
                    o.copy_from_slice(&[lut[0][i[0] as usize], lut[1][i[1] as usize], lut[2][i[2] as usize]]);
                }
                &*out
            }
            None => new,
        };
        block_words.fill(0);
        row(pass, px, &mut block_words);
        for (c, &word) in block_words.iter().enumerate() {
            let slot = &mut words[c * wpr + wi];
            masks_changed |= *slot != word;
            *slot = word;
        }
    }
    (changed, masks_changed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::hsv_pass::color_masks;
    use crate::vision::illuminant::corrected;
    use crate::vision::objects::default_colors;

    /// A still scene of cube colours and noise, 150 wide (a ragged last
    /// block), and a "hand" square that moves by `t`; `noisy` frames also
    /// change a few pixels at random.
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
            let still =
                if (px / 20 + py / 10) % 5 < 4 { cubes[((px / 20 + py / 10) % 4) as usize] } else { [(px * 3) as u8, (py * 5) as u8, 90] };
            let hand = (t * 7..t * 7 + 30).contains(&px) && (5..25).contains(&py);
            let v = rnd();
            let mut p = if hand { [200, 150, 120] } else { still };
            if noisy && v % 997 == 0 {
                p[0] = p[0].wrapping_add(3);
            }
            image::Rgb(p)
        })
    }

    #[test]
    fn rechecked_masks_equal_the_full_pass_frame_by_frame() {
        let colors = default_colors();
        for gains in [ChromaGains::default(), ChromaGains { rgb: [1.2, 0.9, 0.8] }] {
            let mut memory = HsvMemory::default();
            for (t, noisy) in (0..12).map(|t| (t, t % 3 == 2)) {
                let img = frame(t, noisy);
                let (masks, report) = color_masks_rechecked(&img, &colors, gains, &mut memory);
                let want = if gains == ChromaGains::default() {
                    color_masks(&img, &colors)
                } else {
                    color_masks(&corrected(&img, gains), &colors)
                };
                assert_eq!(masks, want, "frame {t}, gains {gains:?}");
                assert_eq!(report.blocks, 3 * 40);
                if t == 0 {
                    assert_eq!(report.blocks_changed, report.blocks, "the first frame is computed whole");
                } else if !noisy && (t - 1) % 3 != 2 {
                    // Two clean frames in a row differ only where the hand moved.
                    assert!(report.blocks_changed < report.blocks / 2, "frame {t}: {report:?}");
                }
            }
        }
    }

    /// Frames that change everywhere: plain passes for a while, then the
    /// re-check again; the masks are the full pass's throughout.
    #[test]
    fn mostly_changed_frames_fall_back_to_the_plain_pass() {
        let colors = default_colors();
        let mut memory = HsvMemory::default();
        let mut compared = Vec::new();
        for t in 0..3 + PLAIN_FRAMES as usize + 3 {
            // Every pixel moves by one level each frame.
            let img = RgbImage::from_fn(130, 20, |x, y| image::Rgb([(x + t as u32) as u8, (y * 9) as u8, 200 - t as u8]));
            let (masks, report) = color_masks_rechecked(&img, &colors, ChromaGains::default(), &mut memory);
            assert_eq!(masks, color_masks(&img, &colors), "frame {t}");
            compared.push(memory.key.is_some());
            assert_eq!(report.blocks_changed, report.blocks);
        }
        // Frame 0 fills the memory, frames 1 and 2 find every block changed,
        // the plain passes keep none, the next frame refills it and two compare again.
        let plain = PLAIN_FRAMES as usize;
        assert!(compared[..3].iter().all(|&c| c) && compared[3..3 + plain].iter().all(|&c| !c) && compared[3 + plain..].iter().all(|&c| c));
    }

    #[test]
    fn an_unchanged_frame_changes_no_mask_and_other_colours_start_over() {
        let colors = default_colors();
        let mut memory = HsvMemory::default();
        let img = frame(3, false);
        let (first, _) = color_masks_rechecked(&img, &colors, ChromaGains::default(), &mut memory);
        let (again, report) = color_masks_rechecked(&img, &colors, ChromaGains::default(), &mut memory);
        assert_eq!((first, report.blocks_changed, report.masks_changed), (again, 0, false));
        let (_, other) = color_masks_rechecked(&img, &colors[..1], ChromaGains::default(), &mut memory);
        assert!(other.masks_changed && other.blocks_changed == other.blocks);
        let small = RgbImage::from_pixel(70, 10, image::Rgb([220, 30, 30]));
        let (masks, sized) = color_masks_rechecked(&small, &colors, ChromaGains::default(), &mut memory);
        assert!(sized.masks_changed && sized.blocks_changed == 20);
        assert_eq!(masks, color_masks(&small, &colors));
    }
}
