//! The growing-when-required network (Marsland, Shapiro and Nehmzow 2002)
//! with the paper's label function (Section 5): nodes carry the box of the
//! object pointed at, and prediction finds the box, the union area of the
//! best nodes, ambiguity and noise.

pub mod authors_code;
pub mod features_file;
pub mod model_file;
pub mod network;
pub mod npy_io;
pub mod params;
pub mod predict;
pub mod synthetic;
pub mod train;
