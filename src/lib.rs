//! deixis: pointing-gesture analysis after Jirak, Biertimpel, Kerzel and
//! Wermter (2020), "Solving visual object ambiguities when pointing: an
//! unsupervised learning approach".
//!
//! The core (this library without the `app` feature) never depends on GUI
//! crates: vision stages, the per-frame pipeline, file formats and the CLI.

pub mod annotation;
#[cfg(feature = "app")]
pub mod app;
pub mod cli;
pub mod dataset;
pub mod eval;
pub mod fsutil;
pub mod geometry;
pub mod gwr;
pub mod imageio;
pub mod npy;
pub mod params;
pub mod pipeline;
pub mod recording;
pub mod rng;
pub mod stats;
pub mod synth;
pub mod versioned;
pub mod vision;
pub mod worker;
