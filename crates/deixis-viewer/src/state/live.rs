//! A live session in the viewer: the core's live worker feeding the
//! document, the status the live bar shows (frames per second analysed,
//! dropped frames, capture-to-display latency, recording), and the last
//! frames kept so that exporting the frame shown works as on a recording.

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use image::RgbImage;

use crate::jobs::present::{Presentation, Presented};
use deixis::live::worker::{LiveCommand, LiveOut, LiveStatus, LiveWorker};
use deixis::live::{LiveCapture, LiveInfo};
use deixis::recording::{Backend, FrameResult, Recording, RecordingError, RecordingInfo};
use deixis::worker::Event;

/// Frames of the session kept for export (the one shown and a few before).
const KEPT_FRAMES: usize = 8;
/// Latencies the shown median is taken over.
const LATENCY_WINDOW: usize = 30;

/// A live source opened in the background, and where to record it.
pub struct OpenedLive {
    pub capture: LiveCapture,
    pub record: Option<PathBuf>,
}

/// The live session of a document.
pub struct LiveFeed {
    worker: LiveWorker<Box<Presented>>,
    frames: Arc<LiveFrames>,
    /// The worker's status as of the last poll.
    pub status: LiveStatus,
    /// Capture to display, median over the last frames shown (ms).
    pub display_latency_ms: Option<f64>,
    latencies: VecDeque<f64>,
    /// A recording that stopped and should open as a recording now.
    pub open_when_stopped: bool,
    /// The last recording that finished, to open from the live bar.
    pub recorded: Option<PathBuf>,
}

impl LiveFeed {
    pub fn new(worker: LiveWorker<Box<Presented>>, frames: Arc<LiveFrames>) -> Self {
        let status = worker.status();
        Self { worker, frames, status, display_latency_ms: None, latencies: VecDeque::new(), open_when_stopped: false, recorded: None }
    }

    pub fn send(&self, c: LiveCommand) {
        self.worker.send(c);
    }

    /// What arrived, as presentations; the frames are kept and the
    /// latency measured as they reach the UI.
    pub fn poll(&mut self) -> Vec<Presentation> {
        let out = self.worker.poll().into_iter().map(|e| self.receive(e)).collect();
        self.status = self.worker.status();
        out
    }

    pub fn wait(&mut self, timeout: std::time::Duration) -> Option<Presentation> {
        let e = self.worker.wait(timeout).map(|e| self.receive(e));
        self.status = self.worker.status();
        e
    }

    fn receive(&mut self, e: Event<LiveOut<Box<Presented>>>) -> Presentation {
        match e {
            Event::Ready(LiveOut { value, captured_at }) => {
                if let Some(t) = captured_at {
                    self.latencies.push_back(t.elapsed().as_secs_f64() * 1e3);
                    while self.latencies.len() > LATENCY_WINDOW {
                        self.latencies.pop_front();
                    }
                    self.display_latency_ms = Some(deixis::stats::median(self.latencies.iter().copied().collect()));
                }
                self.frames.keep(value.frame, value.image.clone());
                Event::Ready(value)
            }
            Event::Failed { frame, message } => Event::Failed { frame, message },
        }
    }

    /// The recording that stopped, once: its file or why it failed.
    pub fn take_recorded(&mut self) -> Option<Result<PathBuf, String>> {
        let r = self.worker.take_recorded();
        self.status.recorded = None;
        if let Some(Ok(p)) = &r {
            self.recorded = Some(p.clone());
        }
        r
    }
}

/// The live session as a recording: its size and rate, and the last few
/// frames (older ones are gone, and say so).
pub struct LiveFrames {
    info: RecordingInfo,
    source: String,
    kept: Mutex<VecDeque<(usize, Arc<RgbImage>)>>,
}

impl LiveFrames {
    pub fn new(source: &str, info: &LiveInfo) -> Self {
        let info =
            RecordingInfo { width: info.width, height: info.height, frames: 0, fps: info.fps.unwrap_or(30.0), backend: Backend::Live };
        Self { info, source: source.to_string(), kept: Mutex::default() }
    }

    fn keep(&self, n: usize, image: Arc<RgbImage>) {
        let mut k = self.kept.lock().unwrap_or_else(|e| e.into_inner());
        if k.back().is_some_and(|(m, _)| *m == n) {
            k.pop_back();
        }
        k.push_back((n, image));
        while k.len() > KEPT_FRAMES {
            k.pop_front();
        }
    }
}

impl Recording for LiveFrames {
    fn info(&self) -> &RecordingInfo {
        &self.info
    }

    fn source(&self) -> String {
        self.source.clone()
    }

    fn frame(&self, n: usize) -> FrameResult {
        let k = self.kept.lock().unwrap_or_else(|e| e.into_inner());
        match k.iter().rev().find(|(m, _)| *m == n) {
            Some((_, image)) => Ok(image.clone()),
            None => Err(RecordingError::Other {
                path: self.source.clone(),
                reason: format!("frame {n} of the live session is no longer kept (record the session to keep every frame)"),
            }),
        }
    }
}
