//! deixis: pointing-gesture analysis after Jirak, Biertimpel, Kerzel and
//! Wermter (2020), "Solving visual object ambiguities when pointing: an
//! unsupervised learning approach".
//!
//! This is the core: vision stages, the per-frame pipeline, the GWR, file
//! formats, recordings, annotation, synthesis and evaluation. It depends on no
//! GUI or CLI crate; the viewer (`deixis-viewer`) and the `deixis` binary
//! (`deixis-cli`) sit on top of it.

pub mod annotation;
pub mod dataset;
pub mod eval;
pub mod fsutil;
pub mod geometry;
pub mod gwr;
pub mod imageio;
pub mod jobs;
pub mod live;
pub mod npy;
pub mod overlay;
pub mod params;
pub mod pipeline;
pub mod recording;
pub mod render;
pub mod rng;
pub mod stats;
pub mod synth;
pub mod values;
pub mod versioned;
pub mod vision;
pub mod worker;
