//! The SSD anchors of MediaPipe's palm detector, as its `SsdAnchorsCalculator`
//! makes them for `palm_detection_cpu.pbtxt`: 192×192 input, four layers with
//! strides 8, 16, 16, 16, aspect ratio 1 plus the interpolated scale, fixed
//! anchor size. Layers of equal stride share one grid.

/// Side of the palm detector's square input tensor.
pub const PALM_INPUT_PX: usize = 192;
/// Feature-map strides of the four anchor layers.
const STRIDES: [usize; 4] = [8, 16, 16, 16];
/// Anchors per grid cell and layer: aspect ratio 1 and the interpolated scale.
const ANCHORS_PER_LAYER: usize = 2;
/// How many anchors (and detector outputs) there are: 24²·2 + 12²·6.
pub const PALM_ANCHORS: usize = 2016;

/// An anchor centre in the detector's normalised input coordinates; the
/// anchor's size is fixed at 1, so offsets are in input units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Anchor {
    pub x: f32,
    pub y: f32,
}

/// The 2016 anchors in the order of the detector's outputs.
pub fn palm_anchors() -> Vec<Anchor> {
    let mut anchors = Vec::with_capacity(PALM_ANCHORS);
    let mut layer = 0;
    while layer < STRIDES.len() {
        let stride = STRIDES[layer];
        let same = STRIDES[layer..].iter().take_while(|&&s| s == stride).count();
        let side = PALM_INPUT_PX.div_ceil(stride);
        for y in 0..side {
            for x in 0..side {
                let a = Anchor { x: (x as f32 + 0.5) / side as f32, y: (y as f32 + 0.5) / side as f32 };
                anchors.extend(std::iter::repeat_n(a, same * ANCHORS_PER_LAYER));
            }
        }
        layer += same;
    }
    anchors
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anchors_match_the_detector_layout() {
        let a = palm_anchors();
        assert_eq!(a.len(), PALM_ANCHORS);
        // The stride-8 grid first, two anchors per cell.
        assert_eq!(a[0], Anchor { x: 0.5 / 24.0, y: 0.5 / 24.0 });
        assert_eq!(a[1], a[0]);
        assert_eq!(a[2].x, 1.5 / 24.0);
        // Then the 12×12 grid, six anchors per cell.
        let b = &a[24 * 24 * 2..];
        assert!(b[..6].iter().all(|&x| x == Anchor { x: 0.5 / 12.0, y: 0.5 / 12.0 }));
        assert_eq!(b[6].x, 1.5 / 12.0);
        assert_eq!(*a.last().unwrap(), Anchor { x: 11.5 / 12.0, y: 11.5 / 12.0 });
    }
}
