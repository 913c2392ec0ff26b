//! Live input: a camera (`/dev/videoN`), a stream URL, an ffmpeg filter
//! graph or raw ffmpeg input arguments, read through the system ffmpeg and
//! analysed as frames arrive. An analyser that falls behind drops the oldest
//! waiting frames instead of lagging ever further behind.

pub mod capture;
pub mod spec;
pub mod worker;

use std::time::{Duration, Instant};

pub use capture::{CaptureOptions, LiveCapture, LiveCounts, LiveFrame, LiveInfo, Next};
pub use spec::LiveSpec;

use crate::pipeline::{Analyzer, FrameAnalysis, Tracker};
use crate::render::RenderError;

#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    #[error("{spec}: {reason}")]
    NotASource { spec: String, reason: String },
    #[error("ffmpeg is not installed (needed for live input): install ffmpeg (Debian/Ubuntu: apt-get install ffmpeg)")]
    FfmpegMissing,
    #[error("{spec}: cannot open the live source: {reason}")]
    Open { spec: String, reason: String },
    #[error("{path}: cannot record: {reason}")]
    Record { path: String, reason: String },
    #[error(transparent)]
    Encoder(#[from] RenderError),
}

/// One live frame analysed.
pub struct LiveResult {
    pub frame: LiveFrame,
    pub analysis: FrameAnalysis,
    /// From the frame's arrival to the end of its analysis.
    pub latency_ms: f64,
    pub counts: LiveCounts,
}

/// How a live analysis went.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct LiveSummary {
    pub analysed: usize,
    pub captured: usize,
    pub dropped: usize,
    /// Frames analysed per second of wall time, from the first analysed frame.
    pub analysed_fps: f64,
    pub latency_ms_median: f64,
    pub latency_ms_max: f64,
    /// Why the source ended, when it did before the frames asked for.
    pub ended: Option<String>,
}

/// Analyses frames of `capture` as they arrive, tracking the hand from one
/// to the next, until `limit` frames are analysed, the source ends, no frame
/// comes for `silence`, or `each` returns false.
pub fn analyse_live(
    capture: &LiveCapture,
    analyzer: &Analyzer,
    limit: Option<usize>,
    silence: Duration,
    mut each: impl FnMut(LiveResult) -> bool,
) -> LiveSummary {
    let mut tracker = Tracker::new();
    let mut latencies = Vec::new();
    let mut first: Option<Instant> = None;
    let mut ended = None;
    while limit.is_none_or(|n| latencies.len() < n) {
        let frame = match capture.next(silence) {
            Next::Frame(f) => f,
            Next::Ended(why) => {
                ended = Some(why);
                break;
            }
            Next::Waiting => {
                ended = Some(format!("no frame for {:.0} s", silence.as_secs_f64()));
                break;
            }
        };
        first.get_or_insert_with(Instant::now);
        let analysis = tracker.step(analyzer, &frame.image);
        let latency_ms = frame.captured_at.elapsed().as_secs_f64() * 1e3;
        latencies.push(latency_ms);
        if !each(LiveResult { frame, analysis, latency_ms, counts: capture.counts() }) {
            break;
        }
    }
    let counts = capture.counts();
    let secs = first.map_or(0.0, |t| t.elapsed().as_secs_f64());
    let analysed = latencies.len();
    let max = latencies.iter().copied().fold(0.0, f64::max);
    let median = if latencies.is_empty() { 0.0 } else { crate::stats::median(latencies) };
    LiveSummary {
        analysed,
        captured: counts.captured,
        dropped: counts.dropped,
        analysed_fps: if secs > 0.0 { analysed.saturating_sub(1) as f64 / secs } else { 0.0 },
        latency_ms_median: median,
        latency_ms_max: max,
        ended,
    }
}
