//! The viewer's work off the UI thread: opening, presenting analysed frames, the timeline scan and skin teaching.

pub mod open;
pub mod present;
pub mod scan;
pub mod skin_teach;
