//! The viewer's work off the UI thread, each a [`deixis::jobs::Job`]:
//! opening, the file dialog, the timeline scan and skin teaching; and the
//! analysis worker's present step (`present`), which turns analysed frames
//! into draw data. The training and evaluation jobs are the core's.

pub mod dialog;
pub mod open;
pub mod present;
pub mod scan;
pub mod skin_teach;
