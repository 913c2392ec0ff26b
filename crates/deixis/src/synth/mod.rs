//! Synthetic frames of the paper's scene, rendered from a few numbers, and
//! the re-enactment of its experiment.

pub mod gesture;
pub mod layout;
pub mod light;
pub mod photo;
pub mod realism;
pub mod reenact;
pub mod render;
pub mod scene;
