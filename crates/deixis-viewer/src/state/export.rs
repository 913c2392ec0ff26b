//! File › Export frame… and Export clip…: the running export job (the core's
//! `jobs::export`), what it writes, and its progress for the menu bar.

use deixis::jobs::export::ExportEvent;
use deixis::jobs::Job;

pub struct Export {
    pub job: Job<ExportEvent>,
    /// What is being written, for the menu bar ("clip 120–180 to out.mp4").
    pub what: String,
}

impl Export {
    /// Frames written and to write.
    pub fn progress(&self) -> (usize, usize) {
        self.job.progress()
    }

    /// The job's last word once it has one: a message for the user and
    /// whether it is an error.
    pub fn finished(&self) -> Option<(String, bool)> {
        self.job.poll().into_iter().last().map(|e| match e {
            ExportEvent::Done { path, frames, codec } => {
                let with = codec.map_or(String::new(), |c| format!(" with {c}"));
                (format!("exported {frames} frame{} to {}{with}", if frames == 1 { "" } else { "s" }, path.display()), false)
            }
            ExportEvent::Failed(why) => (format!("export failed: {why}"), true),
            ExportEvent::Cancelled { frames_written } => (format!("export cancelled ({frames_written} frames kept)"), false),
        })
    }
}
