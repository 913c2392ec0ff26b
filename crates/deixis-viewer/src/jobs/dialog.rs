//! A native file dialog on a thread of its own, so the UI keeps drawing.
//! Where no dialog can show (no desktop portal), it answers "no file" at
//! once and the root opens the typed-path field instead.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use crate::command::PathPurpose;
use deixis::jobs::Job;
use deixis::worker::Wake;

/// A dialog that answers "no file" faster than this never showed.
const NO_DIALOG: Duration = Duration::from_millis(400);

pub struct DialogJob {
    pub purpose: PathPurpose,
    started: Instant,
    job: Job<Option<PathBuf>>,
}

/// What a dialog answered.
pub enum DialogAnswer {
    Path(PathBuf),
    /// Dismissed by the user.
    Cancelled,
    /// No dialog could show: ask for a typed path.
    Unavailable,
}

impl DialogJob {
    /// Shows the dialog for `purpose`; `None` when no thread can be made.
    pub fn start(purpose: PathPurpose, wake: Wake) -> Option<Self> {
        let save = purpose.saves();
        let job = Job::try_spawn("deixis-dialog", 0, wake, move |cx| {
            let dialog = rfd::FileDialog::new().set_title(purpose.title());
            let dialog = match purpose {
                PathPurpose::LoadParams | PathPurpose::SaveParams => dialog.add_filter("parameters", &["json"]),
                PathPurpose::ImportAnnotationCsv | PathPurpose::ExportAnnotationCsv => dialog.add_filter("CSV", &["csv"]),
                PathPurpose::ImportAnnotationJson | PathPurpose::ExportAnnotationJson | PathPurpose::SaveAnnotationAs => {
                    dialog.add_filter("deixis JSON", &["json"])
                }
                PathPurpose::ExportFrame => dialog.add_filter("PNG", &["png"]),
                PathPurpose::ExportClip => dialog.add_filter("video", &["mp4", "mkv", "webm"]),
                _ => dialog,
            };
            (cx.send)(if save { dialog.save_file() } else { dialog.pick_file() });
        })
        .ok()?;
        Some(Self { purpose, started: Instant::now(), job })
    }

    /// The answer, once the dialog closed.
    pub fn poll(&self) -> Option<DialogAnswer> {
        let choice = self.job.try_next()?;
        Some(match choice {
            Some(path) => DialogAnswer::Path(path),
            None if self.started.elapsed() < NO_DIALOG => DialogAnswer::Unavailable,
            None => DialogAnswer::Cancelled,
        })
    }
}
