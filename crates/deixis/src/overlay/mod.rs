//! What is drawn over a frame, shared by the viewer and `deixis render`:
//! the layers and their order, draw primitives in image coordinates made
//! from a frame's analysis (the present step), the GWR topology, label
//! placement and a rasteriser that draws it all onto the frame.

pub mod build;
pub mod composite;
pub mod labels;
pub mod layers;
pub mod masks;
pub mod primitives;
pub mod raster;
pub mod stroke;
pub mod topology;

pub use build::{ground_truth, overlay_for};
pub use layers::{Layer, LayerSettings, LayerStyle};
pub use primitives::{color_for, ImagePos, Overlay, Primitive, Rgba};
