//! The viewer's state: saved settings, view state, the open document, playback, and the training and evaluation windows.

pub mod document;
pub mod evaluation_window;
pub mod export;
pub mod live;
pub mod playback;
pub mod settings;
pub mod training_window;
pub mod view;
