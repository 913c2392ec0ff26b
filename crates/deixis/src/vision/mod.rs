//! The computer-vision stages of the paper's Section 4 and 5.1, each a pure
//! function over image buffers.

pub mod color;
pub mod contour;
pub mod features;
pub mod fingertip;
pub mod hand;
pub mod hsv_pass;
pub mod hsv_recheck;
pub mod hsv_screen;
pub mod hsv_thresholds;
pub mod hull;
pub mod illuminant;
pub mod landmarks;
pub mod mask;
pub mod objects;
pub mod pointing_array;
pub mod regions;
pub mod rows;
pub mod simd;
pub mod skin;
pub mod skin_adapt;
pub mod skin_file;
pub mod skin_train;
