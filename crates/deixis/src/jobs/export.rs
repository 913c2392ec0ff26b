//! Exporting frames with their layers drawn in, as a background job: one
//! PNG, a folder of PNGs or a video, as `deixis render` writes them. The
//! viewer's File › Export frame… and Export clip… run it.

use std::ops::Range;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::sync::Arc;

use super::{Job, Wake};
use crate::pipeline::{Analyzer, Tracker};
use crate::recording::{Backend, Recording};
use crate::render::ahead::with_analysis_ahead;
use crate::render::{FrameRenderer, Output, RenderError, Sink};

/// What to export.
pub struct ExportRequest {
    pub recording: Arc<dyn Recording>,
    pub frames: Range<usize>,
    pub analyzer: Analyzer,
    pub renderer: FrameRenderer,
    /// `.png` (one frame), an existing folder (one PNG per frame) or a
    /// `.mp4`/`.mkv`/`.webm` video.
    pub output: PathBuf,
}

#[derive(Debug, PartialEq)]
pub enum ExportEvent {
    /// Everything was written; `codec` names the video encoder used.
    Done { path: PathBuf, frames: usize, codec: Option<&'static str> },
    /// Nothing more is written; the message names the file at fault.
    Failed(String),
    /// Stopped on request: a video is removed, PNGs already written stay.
    Cancelled { frames_written: usize },
}

/// Why the loop stopped early.
enum Stop {
    Cancelled,
    Failed(String),
}

impl From<RenderError> for Stop {
    fn from(e: RenderError) -> Self {
        Stop::Failed(e.to_string())
    }
}

/// Starts the export on a thread of its own.
pub fn spawn_export(req: ExportRequest, wake: Wake) -> Job<ExportEvent> {
    let total = req.frames.len();
    Job::spawn("deixis-export", total, wake, ExportEvent::Failed, move |cx| {
        let event = export(&req, &|| cx.cancel.load(Ordering::Relaxed), &|| {
            cx.frames_done.fetch_add(1, Ordering::Relaxed);
            (cx.wake)();
        });
        (cx.send)(event);
    })
}

/// Writes the frames of `req`, checking `cancelled` before each and calling
/// `progress` after each.
pub fn export(req: &ExportRequest, cancelled: &(dyn Fn() -> bool + Sync), progress: &dyn Fn()) -> ExportEvent {
    let output = match Output::for_path(&req.output) {
        Ok(o) => o,
        Err(e) => return ExportEvent::Failed(e.to_string()),
    };
    if let Output::Png(p) = &output {
        if req.frames.len() != 1 {
            return ExportEvent::Failed(RenderError::OnePng { path: p.display().to_string(), frames: req.frames.len() }.to_string());
        }
    }
    if matches!(output, Output::Video(_)) {
        crate::render::video::warm_up();
    }
    let info = req.recording.info().clone();
    let track = info.backend != Backend::Images;
    let mut tracker = Tracker::new();
    let mut sink = Sink::new(output, info.fps);
    let mut written = 0;
    let frames = req.recording.frames(req.frames.clone()).map(|(n, f)| (n, f.map_err(|e| Stop::Failed(e.to_string()))));
    let result = with_analysis_ahead(
        frames,
        |_, img| if track { tracker.step(&req.analyzer, img) } else { req.analyzer.analyze(img, &[]) },
        |n, img, fa| {
            if cancelled() {
                return Err(Stop::Cancelled);
            }
            sink.write(n, &req.renderer.render(n, img, &fa, &req.analyzer))?;
            written += 1;
            progress();
            Ok(())
        },
    );
    match result {
        // Dropping an unfinished video removes its temporary file.
        Err(Stop::Cancelled) => ExportEvent::Cancelled { frames_written: if sink.codec().is_some() { 0 } else { written } },
        Err(Stop::Failed(why)) => ExportEvent::Failed(why),
        Ok(()) => {
            let codec = sink.codec().map(|c| c.name());
            match sink.finish() {
                Ok(path) => ExportEvent::Done { path: path.unwrap_or_else(|| req.output.clone()), frames: written, codec },
                Err(e) => ExportEvent::Failed(e.to_string()),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::overlay::LayerSettings;
    use crate::params::Params;
    use crate::recording::synthetic::SyntheticRecording;
    use crate::render::folder_frame_path;
    use std::time::Duration;

    fn request(output: PathBuf, frames: Range<usize>) -> ExportRequest {
        let r = crate::synth::reenact::sample();
        ExportRequest {
            recording: Arc::new(SyntheticRecording::new(r.scenario, "sample")),
            frames,
            analyzer: Analyzer::new(Params::default(), crate::vision::skin::builtin_model()),
            renderer: FrameRenderer { layers: LayerSettings::default(), scale: 0.5, annotation: None, gwr: None },
            output,
        }
    }

    fn temp(name: &str) -> crate::fsutil::ScratchDir {
        crate::fsutil::ScratchDir::new(&format!("unit-export-{name}")).unwrap()
    }

    #[test]
    fn exports_a_frame_and_a_clip_of_pngs_with_progress() {
        let dir = temp("png");
        let job = spawn_export(request(dir.join("one.png"), 40..41), Arc::new(|| {}));
        assert!(matches!(job.wait(Duration::from_secs(60)), Some(ExportEvent::Done { frames: 1, .. })));
        assert_eq!(image::open(dir.join("one.png")).unwrap().width(), 350, "at scale 0.5");
        let job = spawn_export(request(dir.to_path_buf(), 40..44), Arc::new(|| {}));
        assert!(matches!(job.wait(Duration::from_secs(60)), Some(ExportEvent::Done { frames: 4, .. })));
        assert_eq!(job.progress(), (4, 4));
        assert!(folder_frame_path(&dir, 43).exists());
        let e = export(&request(dir.join("two.png"), 1..3), &|| false, &|| {});
        assert!(matches!(&e, ExportEvent::Failed(m) if m.contains("two.png") && m.contains("one frame")), "{e:?}");
    }

    #[test]
    fn a_cancelled_video_leaves_no_file() {
        let dir = temp("cancel");
        let path = dir.join("clip.mp4");
        let done = std::sync::atomic::AtomicUsize::new(0);
        let e = export(&request(path.clone(), 0..60), &|| done.load(Ordering::Relaxed) >= 3, &|| {
            done.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(e, ExportEvent::Cancelled { frames_written: 0 });
        assert!(!path.exists() && crate::render::video::partial_files(&path).is_empty());
    }
}
