//! Editing a ground-truth box with the mouse: eight resize handles and a
//! move, in image pixels, always normalised and kept inside the frame.

use crate::geometry::{BoxPx, Point};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Handle {
    Move,
    N,
    S,
    E,
    W,
    NE,
    NW,
    SE,
    SW,
}

/// The eight resize handles, corners first (they win where handles overlap).
pub const RESIZE_HANDLES: [Handle; 8] = [Handle::NW, Handle::NE, Handle::SE, Handle::SW, Handle::N, Handle::E, Handle::S, Handle::W];

/// Where a handle sits on the box.
pub fn handle_point(b: &BoxPx, h: Handle) -> Point {
    let (cx, cy) = ((b.x1 + b.x2) / 2.0, (b.y1 + b.y2) / 2.0);
    match h {
        Handle::Move => Point::new(cx, cy),
        Handle::N => Point::new(cx, b.y1),
        Handle::S => Point::new(cx, b.y2),
        Handle::E => Point::new(b.x2, cy),
        Handle::W => Point::new(b.x1, cy),
        Handle::NE => Point::new(b.x2, b.y1),
        Handle::NW => Point::new(b.x1, b.y1),
        Handle::SE => Point::new(b.x2, b.y2),
        Handle::SW => Point::new(b.x1, b.y2),
    }
}

/// The handle within `radius_px` of `p`, else `Move` when `p` is inside.
pub fn hit_handle(b: &BoxPx, p: Point, radius_px: f64) -> Option<Handle> {
    RESIZE_HANDLES.into_iter().find(|&h| handle_point(b, h).dist(p) <= radius_px).or_else(|| b.contains(p).then_some(Handle::Move))
}

/// `b` dragged by `delta` at handle `h`, inside `[0, w] × [0, h]`, at least
/// one pixel wide and high; a handle dragged past the opposite side flips.
pub fn drag_box(b: &BoxPx, h: Handle, delta: Point, frame_size: [u32; 2]) -> BoxPx {
    let (w, hgt) = (frame_size[0] as f64, frame_size[1] as f64);
    if h == Handle::Move {
        // Whole pixels: boxes stay on the pixel grid.
        let dx = delta.x.round().clamp(-b.x1, w - b.x2);
        let dy = delta.y.round().clamp(-b.y1, hgt - b.y2);
        return BoxPx::new(b.x1 + dx, b.y1 + dy, b.x2 + dx, b.y2 + dy);
    }
    let (mut x1, mut y1, mut x2, mut y2) = (b.x1, b.y1, b.x2, b.y2);
    match h {
        Handle::N | Handle::NE | Handle::NW => y1 += delta.y,
        Handle::S | Handle::SE | Handle::SW => y2 += delta.y,
        _ => {}
    }
    match h {
        Handle::W | Handle::NW | Handle::SW => x1 += delta.x,
        Handle::E | Handle::NE | Handle::SE => x2 += delta.x,
        _ => {}
    }
    normalised(x1, y1, x2, y2, frame_size)
}

/// The box spanned by two corners, normalised and clamped (drawing a box).
pub fn box_from_corners(a: Point, b: Point, frame_size: [u32; 2]) -> BoxPx {
    normalised(a.x, a.y, b.x, b.y, frame_size)
}

fn normalised(x1: f64, y1: f64, x2: f64, y2: f64, frame_size: [u32; 2]) -> BoxPx {
    let (w, h) = (frame_size[0] as f64, frame_size[1] as f64);
    let (lo_x, hi_x) = (x1.min(x2).clamp(0.0, w - 1.0), x1.max(x2).clamp(0.0, w));
    let (lo_y, hi_y) = (y1.min(y2).clamp(0.0, h - 1.0), y1.max(y2).clamp(0.0, h));
    BoxPx::new(lo_x.round(), lo_y.round(), hi_x.round().max(lo_x.round() + 1.0).min(w), hi_y.round().max(lo_y.round() + 1.0).min(h))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const FRAME: [u32; 2] = [700, 950];

    #[test]
    fn corners_resize_edges_resize_and_inside_moves() {
        let b = BoxPx::new(100.0, 100.0, 200.0, 180.0);
        assert_eq!(hit_handle(&b, Point::new(101.0, 99.0), 6.0), Some(Handle::NW));
        assert_eq!(hit_handle(&b, Point::new(150.0, 181.0), 6.0), Some(Handle::S));
        assert_eq!(hit_handle(&b, Point::new(150.0, 140.0), 6.0), Some(Handle::Move));
        assert_eq!(hit_handle(&b, Point::new(10.0, 10.0), 6.0), None);
        assert_eq!(drag_box(&b, Handle::SE, Point::new(10.0, 5.0), FRAME), BoxPx::new(100.0, 100.0, 210.0, 185.0));
        assert_eq!(drag_box(&b, Handle::W, Point::new(-20.0, 99.0), FRAME), BoxPx::new(80.0, 100.0, 200.0, 180.0));
        assert_eq!(drag_box(&b, Handle::Move, Point::new(-500.0, 0.0), FRAME), BoxPx::new(0.0, 100.0, 100.0, 180.0), "stops at the border");
        assert_eq!(
            drag_box(&b, Handle::E, Point::new(-150.0, 0.0), FRAME),
            BoxPx::new(50.0, 100.0, 100.0, 180.0),
            "flips past the other side"
        );
    }

    proptest! {
        #[test]
        fn drags_always_give_a_box_inside_the_frame(
            x1 in 0.0f64..690.0, y1 in 0.0f64..940.0, w in 1.0f64..300.0, h in 1.0f64..300.0,
            dx in -2000.0f64..2000.0, dy in -2000.0f64..2000.0, k in 0usize..9,
        ) {
            let b = BoxPx::new(x1, y1, (x1 + w).min(700.0), (y1 + h).min(950.0));
            let handle = if k == 8 { Handle::Move } else { RESIZE_HANDLES[k] };
            let r = drag_box(&b, handle, Point::new(dx, dy), FRAME);
            prop_assert!(r.x1 >= 0.0 && r.y1 >= 0.0 && r.x2 <= 700.0 && r.y2 <= 950.0, "{r:?}");
            prop_assert!(r.x2 - r.x1 >= 1.0 - 1e-9 && r.y2 - r.y1 >= 1.0 - 1e-9, "{r:?}");
            if handle == Handle::Move {
                prop_assert!(((r.x2 - r.x1) - (b.x2 - b.x1)).abs() < 1e-9, "a move keeps the size");
            }
        }
    }
}
