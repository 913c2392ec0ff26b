//! Synthetic frames of the paper's scene, rendered from a few numbers.

pub mod scene;
