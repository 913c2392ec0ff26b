//! Colour conversions with OpenCV's 8-bit integer arithmetic, so that
//! thresholds taken from the authors' OpenCV code mean the same here.

/// BT.601 luma and chroma as OpenCV's `COLOR_RGB2YCrCb` on 8-bit input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct YCbCr {
    pub y: u8,
    pub cb: u8,
    pub cr: u8,
}

const YUV_SHIFT: i32 = 14;
const HALF: i32 = 1 << (YUV_SHIFT - 1);
const DELTA: i32 = 128 << YUV_SHIFT;
const C_R: i32 = 4899; // 0.299 · 2^14
const C_G: i32 = 9617; // 0.587 · 2^14
const C_B: i32 = 1868; // 0.114 · 2^14
const C_CR: i32 = 11682; // 0.713 · 2^14
const C_CB: i32 = 9241; // 0.564 · 2^14

/// Luma in OpenCV's fixed point.
#[inline(always)]
pub fn luma(r: u8, g: u8, b: u8) -> i32 {
    (r as i32 * C_R + g as i32 * C_G + b as i32 * C_B + HALF) >> YUV_SHIFT
}

/// (Cb, Cr) in OpenCV's fixed point, saturated to 0..=255.
#[inline(always)]
pub fn chroma(r: u8, g: u8, b: u8) -> (u8, u8) {
    let y = luma(r, g, b);
    let cr = ((r as i32 - y) * C_CR + DELTA + HALF) >> YUV_SHIFT;
    let cb = ((b as i32 - y) * C_CB + DELTA + HALF) >> YUV_SHIFT;
    (cb.clamp(0, 255) as u8, cr.clamp(0, 255) as u8)
}

/// Full conversion of one RGB pixel.
pub fn rgb_to_ycbcr(r: u8, g: u8, b: u8) -> YCbCr {
    let (cb, cr) = chroma(r, g, b);
    YCbCr { y: luma(r, g, b).clamp(0, 255) as u8, cb, cr }
}

/// HSV in OpenCV's 8-bit convention: H in 0..=180 (degrees / 2), S and V in 0..=255.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Hsv {
    pub h: u8,
    pub s: u8,
    pub v: u8,
}

pub(crate) const HSV_SHIFT: i32 = 12;

/// OpenCV's division tables: `sdiv[i] = round(255·2^12 / i)`, `hdiv[i] = round(180·2^12 / 6i)`.
pub(crate) struct DivTables {
    pub(crate) sdiv: [i32; 256],
    pub(crate) hdiv: [i32; 256],
}

const fn div_tables() -> DivTables {
    let mut sdiv = [0i32; 256];
    let mut hdiv = [0i32; 256];
    let mut i = 1;
    while i < 256 {
        // Rounded integer division, as cvRound of the double quotient.
        let sn = 255i64 << HSV_SHIFT;
        sdiv[i] = ((2 * sn + i as i64) / (2 * i as i64)) as i32;
        let hn = 180i64 << HSV_SHIFT;
        let hd = 6 * i as i64;
        hdiv[i] = ((2 * hn + hd) / (2 * hd)) as i32;
        i += 1;
    }
    DivTables { sdiv, hdiv }
}

pub(crate) static TABLES: DivTables = div_tables();

/// RGB → HSV exactly as OpenCV's `COLOR_RGB2HSV` on 8-bit pixels.
#[inline(always)]
pub fn rgb_to_hsv(r: u8, g: u8, b: u8) -> Hsv {
    let (r, g, b) = (r as i32, g as i32, b as i32);
    let v = r.max(g).max(b);
    let diff = v - r.min(g).min(b);
    let s = (diff * TABLES.sdiv[v as usize] + (1 << (HSV_SHIFT - 1))) >> HSV_SHIFT;
    let h_num = if v == r {
        g - b
    } else if v == g {
        b - r + 2 * diff
    } else {
        r - g + 4 * diff
    };
    let mut h = (h_num * TABLES.hdiv[diff as usize] + (1 << (HSV_SHIFT - 1))) >> HSV_SHIFT;
    if h < 0 {
        h += 180;
    }
    Hsv { h: h as u8, s: s as u8, v: v as u8 }
}

/// OpenCV's HSV sextant of a pixel: V, its spread diff (V less the least
/// channel), the sextant k (0, 1, 2 where V is R, G, B, in that priority)
/// and the channels whose difference is the hue numerator (`plus − minus`).
/// The byte screens' scalar references share it.
#[cfg(test)]
pub(crate) fn sextant_of(r: u8, g: u8, b: u8) -> (u8, u8, usize, u8, u8) {
    let v = r.max(g).max(b);
    let diff = v - r.min(g).min(b);
    let (k, plus, minus) = if v == r {
        (0, g, b)
    } else if v == g {
        (1, b, r)
    } else {
        (2, r, g)
    };
    (v, diff, k, plus, minus)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ycbcr_of_grey_is_neutral() {
        for v in [0u8, 77, 128, 255] {
            let c = rgb_to_ycbcr(v, v, v);
            assert_eq!((c.y, c.cb, c.cr), (v, 128, 128));
        }
    }

    #[test]
    fn ycbcr_matches_opencv_values() {
        // cv2.cvtColor(np.uint8([[[255,0,0]]]), cv2.COLOR_RGB2YCrCb) == [76, 255, 85]
        assert_eq!(rgb_to_ycbcr(255, 0, 0), YCbCr { y: 76, cr: 255, cb: 85 });
        // pure blue -> [29, 107, 255]
        assert_eq!(rgb_to_ycbcr(0, 0, 255), YCbCr { y: 29, cr: 107, cb: 255 });
    }

    #[test]
    fn hsv_primaries_match_opencv() {
        assert_eq!(rgb_to_hsv(255, 0, 0), Hsv { h: 0, s: 255, v: 255 });
        assert_eq!(rgb_to_hsv(0, 255, 0), Hsv { h: 60, s: 255, v: 255 });
        assert_eq!(rgb_to_hsv(0, 0, 255), Hsv { h: 120, s: 255, v: 255 });
        assert_eq!(rgb_to_hsv(255, 255, 0), Hsv { h: 30, s: 255, v: 255 });
        assert_eq!(rgb_to_hsv(10, 10, 10), Hsv { h: 0, s: 0, v: 10 });
        assert_eq!(rgb_to_hsv(0, 0, 0), Hsv { h: 0, s: 0, v: 0 });
        // magenta (255, 0, 255) -> H 150
        assert_eq!(rgb_to_hsv(255, 0, 255).h, 150);
    }
}
