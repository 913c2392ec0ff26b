//! The photographic style of the re-enactment: scenes composited from
//! plates and sprites cut out of the authors' real frames.

pub mod assets;
pub mod build;
pub mod compose;
pub mod sprite;

pub use assets::{AssetsError, PhotoAssets, PLATES};
pub use sprite::Sprite;
