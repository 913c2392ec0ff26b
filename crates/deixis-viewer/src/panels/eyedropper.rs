//! The eyedropper: HSV ranges for an object colour from pixels picked in the
//! frame. Robust to a few stray pixels (2nd–98th percentile) and to red's hue
//! wrapping around 0/180 (then two ranges, as the paper's red).

use image::RgbImage;

use deixis::vision::color::rgb_to_hsv;
use deixis::vision::objects::HsvRange;

/// Margins added around the picked pixels (OpenCV units).
pub const MARGIN_H: u8 = 4;
pub const MARGIN_SV: u8 = 25;

fn percentile_range(mut v: Vec<u8>) -> [u8; 2] {
    v.sort_unstable();
    let lo = v[(v.len() - 1) * 2 / 100];
    let hi = v[(v.len() - 1) * 98 / 100];
    [lo, hi]
}

/// Ranges covering the pixels of `img` inside `[x1, y1, x2, y2)`; `None`
/// when the rectangle holds no pixel.
pub fn ranges_from_pixels(img: &RgbImage, rect_in_image: [u32; 4]) -> Option<Vec<HsvRange>> {
    let [x1, y1, x2, y2] = rect_in_image;
    let (x2, y2) = (x2.min(img.width()), y2.min(img.height()));
    let hsv: Vec<_> = (y1..y2)
        .flat_map(|y| (x1..x2).map(move |x| (x, y)))
        .map(|(x, y)| img.get_pixel(x, y).0)
        .map(|[r, g, b]| rgb_to_hsv(r, g, b))
        .collect();
    if hsv.is_empty() {
        return None;
    }
    let s = percentile_range(hsv.iter().map(|p| p.s).collect());
    let v = percentile_range(hsv.iter().map(|p| p.v).collect());
    let widen = |[lo, hi]: [u8; 2], m: u8, max: u8| [lo.saturating_sub(m), hi.saturating_add(m).min(max)];
    let (s, v) = (widen(s, MARGIN_SV, 255), widen(v, MARGIN_SV, 255));
    // Hues near both ends of the circle: measure them shifted by 90 so the
    // cluster is contiguous, then split the range back at 0/180.
    let hues: Vec<u8> = hsv.iter().map(|p| p.h).collect();
    let wraps = hues.iter().any(|&h| h < 20) && hues.iter().any(|&h| h > 160);
    if !wraps {
        let h = widen(percentile_range(hues), MARGIN_H, 180);
        return Some(vec![HsvRange::new(h, s, v)]);
    }
    let shifted: Vec<u8> = hues.iter().map(|&h| ((h as u16 + 90) % 180) as u8).collect();
    let [lo, hi] = percentile_range(shifted);
    let (lo, hi) = (lo as i32 - 90 - MARGIN_H as i32, hi as i32 - 90 + MARGIN_H as i32);
    let mut out = Vec::new();
    if lo < 0 {
        out.push(HsvRange::new([(180 + lo).max(0) as u8, 180], s, v));
    }
    out.push(HsvRange::new([lo.max(0) as u8, hi.clamp(0, 180) as u8], s, v));
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    fn patch(colors: &[[u8; 3]]) -> RgbImage {
        RgbImage::from_fn(colors.len() as u32, 4, |x, _| Rgb(colors[x as usize]))
    }

    #[test]
    fn a_green_patch_gives_one_range_around_its_pixels() {
        let img = patch(&[[40, 180, 60], [50, 200, 70], [30, 160, 50]]);
        let r = ranges_from_pixels(&img, [0, 0, 3, 4]).unwrap();
        assert_eq!(r.len(), 1);
        for [red, g, b] in [[40, 180, 60], [50, 200, 70], [30, 160, 50]] {
            let p = rgb_to_hsv(red, g, b);
            assert!(r[0].contains(p.h, p.s, p.v));
        }
        let blue = rgb_to_hsv(40, 60, 200);
        assert!(!r[0].contains(blue.h, blue.s, blue.v));
    }

    #[test]
    fn reds_on_both_sides_of_zero_give_two_ranges() {
        // Hue just above 0 and just below 180.
        let img = patch(&[[220, 30, 20], [220, 20, 35]]);
        let r = ranges_from_pixels(&img, [0, 0, 2, 4]).unwrap();
        assert_eq!(r.len(), 2, "{r:?}");
        for [red, g, b] in [[220, 30, 20], [220, 20, 35]] {
            let p = rgb_to_hsv(red, g, b);
            assert!(r.iter().any(|x| x.contains(p.h, p.s, p.v)), "{p:?} {r:?}");
        }
        let green = rgb_to_hsv(40, 200, 50);
        assert!(!r.iter().any(|x| x.contains(green.h, green.s, green.v)));
    }

    #[test]
    fn an_empty_rectangle_gives_nothing() {
        assert!(ranges_from_pixels(&patch(&[[1, 2, 3]]), [5, 5, 9, 9]).is_none());
    }
}
