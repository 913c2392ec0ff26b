//! What the frame view draws over the frame: primitives in image coordinates, the layers and their order, mask images, textures and the GWR topology.

pub mod layers;
pub mod masks;
pub mod primitives;
pub mod textures;
pub mod topology;
