//! Frames of a live source, as they arrive: the system ffmpeg opens the
//! source and writes raw RGB frames to a pipe; a reader thread keeps the
//! newest few. When the consumer falls behind, the oldest waiting frames are
//! dropped (and counted), so what it takes next is always recent.

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::sync::mpsc::{channel, RecvTimeoutError, Sender};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use image::RgbImage;

use super::{LiveError, LiveSpec};
use crate::render::video::VideoWriter;
use crate::render::RenderError;

/// How a capture runs.
#[derive(Clone, Debug)]
pub struct CaptureOptions {
    /// Frames kept waiting for the consumer; older ones are dropped.
    pub queue: usize,
    /// How long to wait for ffmpeg to report the first video stream.
    pub open_timeout: Duration,
}

impl Default for CaptureOptions {
    fn default() -> Self {
        // Two absorb the jitter of an analyser that keeps up on average,
        // and add at most one frame of latency.
        CaptureOptions { queue: 2, open_timeout: Duration::from_secs(20) }
    }
}

/// What ffmpeg's probe found.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveInfo {
    pub width: u32,
    pub height: u32,
    /// The stream's frame rate, when ffmpeg reports one.
    pub fps: Option<f64>,
}

/// One captured frame.
#[derive(Clone)]
pub struct LiveFrame {
    /// Counts every frame captured, dropped ones included.
    pub index: usize,
    pub image: Arc<RgbImage>,
    /// When the frame's last byte arrived.
    pub captured_at: Instant,
}

/// Frames captured so far, and how many of them were dropped unseen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LiveCounts {
    pub captured: usize,
    pub dropped: usize,
}

/// What [`LiveCapture::next`] gives.
pub enum Next {
    Frame(LiveFrame),
    /// The source is gone; the message says why (and ffmpeg's last words).
    Ended(String),
    /// Nothing arrived within the timeout.
    Waiting,
}

#[derive(Default)]
struct State {
    waiting: VecDeque<LiveFrame>,
    counts: LiveCounts,
    ended: Option<String>,
    last_frame_at: Option<Instant>,
}

struct Shared {
    state: Mutex<State>,
    arrived: Condvar,
    /// The last lines ffmpeg wrote to stderr, for messages.
    stderr_tail: Mutex<VecDeque<String>>,
    recorder: Mutex<Option<VideoWriter>>,
    /// Why the recording stopped by itself, taken by `stop_recording`.
    record_error: Mutex<Option<RenderError>>,
}

pub(super) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panicking holder leaves plain data behind; go on with it.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// A running live source.
pub struct LiveCapture {
    spec: LiveSpec,
    info: LiveInfo,
    options: CaptureOptions,
    shared: Arc<Shared>,
    child: Child,
    threads: Vec<JoinHandle<()>>,
    started: Instant,
}

impl LiveCapture {
    /// Starts ffmpeg on `spec` and waits until it has found a video stream.
    pub fn start(spec: &LiveSpec, options: CaptureOptions) -> Result<LiveCapture, LiveError> {
        let mut child = Command::new("ffmpeg")
            .args(["-hide_banner", "-nostdin", "-nostats", "-loglevel", "info"])
            .args(&spec.input_args)
            .args(["-map", "0:v:0", "-an", "-f", "rawvideo", "-pix_fmt", "rgb24", "pipe:1"])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| match e.kind() {
                std::io::ErrorKind::NotFound => LiveError::FfmpegMissing,
                _ => LiveError::Open { spec: spec.text.clone(), reason: format!("cannot run ffmpeg: {e}") },
            })?;
        let shared = Arc::new(Shared {
            state: Mutex::new(State::default()),
            arrived: Condvar::new(),
            stderr_tail: Mutex::new(VecDeque::new()),
            recorder: Mutex::new(None),
            record_error: Mutex::new(None),
        });
        let (probed, probe) = channel();
        let mut threads = Vec::new();
        if let Some(stderr) = child.stderr.take() {
            let s = shared.clone();
            threads.extend(spawn("deixis-live-log", move || read_log(stderr, &s, probed)));
        }
        let info = match probe.recv_timeout(options.open_timeout) {
            Ok(info) => info,
            Err(e) => {
                let _ = child.kill();
                let _ = child.wait();
                threads.drain(..).for_each(|t| drop(t.join()));
                let reason = match e {
                    RecvTimeoutError::Timeout => format!("no video stream within {:.0} s", options.open_timeout.as_secs_f64()),
                    RecvTimeoutError::Disconnected => "ffmpeg found no video stream".to_string(),
                };
                return Err(LiveError::Open { spec: spec.text.clone(), reason: with_tail(reason, &shared) });
            }
        };
        if let Some(stdout) = child.stdout.take() {
            let (s, i, queue) = (shared.clone(), info.clone(), options.queue.max(1));
            threads.extend(spawn("deixis-live-capture", move || read_frames(stdout, &i, queue, &s)));
        }
        Ok(LiveCapture { spec: spec.clone(), info, options, shared, child, threads, started: Instant::now() })
    }

    pub fn spec(&self) -> &LiveSpec {
        &self.spec
    }

    pub fn info(&self) -> &LiveInfo {
        &self.info
    }

    pub fn options(&self) -> &CaptureOptions {
        &self.options
    }

    /// The oldest waiting frame (recent, since older ones are dropped),
    /// waiting up to `timeout` for one.
    pub fn next(&self, timeout: Duration) -> Next {
        let deadline = Instant::now() + timeout;
        let mut st = lock(&self.shared.state);
        loop {
            if let Some(f) = st.waiting.pop_front() {
                return Next::Frame(f);
            }
            if let Some(why) = &st.ended {
                return Next::Ended(why.clone());
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Next::Waiting;
            }
            st = self.shared.arrived.wait_timeout(st, left).map_or_else(|e| e.into_inner().0, |r| r.0);
        }
    }

    /// Frames captured and dropped so far.
    pub fn counts(&self) -> LiveCounts {
        lock(&self.shared.state).counts
    }

    /// Why the source ended, once it has.
    pub fn ended(&self) -> Option<String> {
        lock(&self.shared.state).ended.clone()
    }

    /// How long no frame has arrived (since the start before the first).
    pub fn silent_for(&self) -> Duration {
        lock(&self.shared.state).last_frame_at.unwrap_or(self.started).elapsed()
    }

    /// Starts writing every captured frame to the video `path` (through
    /// ffmpeg, under a temporary name until the recording stops).
    pub fn start_recording(&self, path: &Path) -> Result<(), LiveError> {
        let mut rec = lock(&self.shared.recorder);
        if rec.is_some() {
            return Err(LiveError::Record { path: path.display().to_string(), reason: "a recording is already running".into() });
        }
        let fps = self.info.fps.unwrap_or(30.0);
        let writer = VideoWriter::create(path, (self.info.width, self.info.height), fps)?;
        *rec = Some(writer);
        *lock(&self.shared.record_error) = None;
        Ok(())
    }

    pub fn is_recording(&self) -> bool {
        lock(&self.shared.recorder).is_some()
    }

    /// Stops the recording and gives the file it wrote; `None` when none ran.
    pub fn stop_recording(&self) -> Option<Result<PathBuf, LiveError>> {
        let writer = lock(&self.shared.recorder).take();
        if let Some(e) = lock(&self.shared.record_error).take() {
            return Some(Err(e.into()));
        }
        writer.map(|w| w.finish().map_err(LiveError::from))
    }

    /// Stops ffmpeg and the threads; a running recording is finished.
    pub fn stop(mut self) -> Option<Result<PathBuf, LiveError>> {
        self.shutdown()
    }

    fn shutdown(&mut self) -> Option<Result<PathBuf, LiveError>> {
        let _ = self.child.kill();
        let _ = self.child.wait();
        self.threads.drain(..).for_each(|t| drop(t.join()));
        self.stop_recording()
    }
}

impl Drop for LiveCapture {
    fn drop(&mut self) {
        // A recording is kept, not abandoned: it is the user's data.
        let _ = self.shutdown();
    }
}

fn spawn(name: &str, f: impl FnOnce() + Send + 'static) -> Option<JoinHandle<()>> {
    std::thread::Builder::new().name(name.into()).spawn(f).ok()
}

fn with_tail(reason: String, shared: &Shared) -> String {
    let tail = lock(&shared.stderr_tail);
    let last: Vec<&str> = tail.iter().rev().take(3).rev().map(String::as_str).collect();
    if last.is_empty() {
        reason
    } else {
        format!("{reason} (ffmpeg: {})", last.join(" / "))
    }
}

/// Keeps ffmpeg's last log lines and sends the output stream's size and
/// rate once the `Output #0` section names them.
fn read_log(stderr: impl Read, shared: &Shared, probed: Sender<LiveInfo>) {
    let mut in_output = false;
    let mut sent = false;
    for line in BufReader::new(stderr).lines() {
        let Ok(line) = line else { break };
        in_output |= line.starts_with("Output #0");
        if in_output && !sent {
            if let Some(info) = parse_stream_line(&line) {
                sent = probed.send(info).is_ok();
            }
        }
        let mut tail = lock(&shared.stderr_tail);
        tail.push_back(line.trim().to_string());
        if tail.len() > 8 {
            tail.pop_front();
        }
    }
}

/// Size and rate from a line like `Stream #0:0: Video: rawvideo (…),
/// rgb24(…), 700x950 [SAR 1:1 DAR 14:19], q=2-31, 478800 kb/s, 30 fps, 30 tbn`.
fn parse_stream_line(line: &str) -> Option<LiveInfo> {
    let (_, rest) = line.trim().split_once("Video:")?;
    let parts: Vec<&str> = rest.split(", ").map(str::trim).collect();
    let (width, height) = parts.iter().find_map(|p| {
        let (w, h) = p.split_whitespace().next()?.split_once('x')?;
        let (w, h) = (w.parse::<u32>().ok()?, h.parse::<u32>().ok()?);
        (w > 0 && h > 0).then_some((w, h))
    })?;
    let rate = |unit: &str| parts.iter().find_map(|p| p.strip_suffix(unit)?.trim().parse::<f64>().ok());
    let fps = rate(" fps").or_else(|| rate(" tbr")).filter(|f| f.is_finite() && *f > 0.0);
    Some(LiveInfo { width, height, fps })
}

fn read_frames(mut stdout: ChildStdout, info: &LiveInfo, queue: usize, shared: &Shared) {
    let bytes = info.width as usize * info.height as usize * 3;
    let mut index = 0;
    loop {
        let mut buf = vec![0u8; bytes];
        if let Err(e) = stdout.read_exact(&mut buf) {
            let why = match e.kind() {
                std::io::ErrorKind::UnexpectedEof => "the source ended".to_string(),
                _ => format!("reading the source failed: {e}"),
            };
            // ffmpeg's last words arrive on stderr just before it exits.
            std::thread::sleep(Duration::from_millis(50));
            let why = with_tail(why, shared);
            lock(&shared.state).ended = Some(why);
            shared.arrived.notify_all();
            return;
        }
        let Some(image) = RgbImage::from_raw(info.width, info.height, buf) else { return };
        record(shared, &image);
        let frame = LiveFrame { index, image: Arc::new(image), captured_at: Instant::now() };
        index += 1;
        let mut st = lock(&shared.state);
        st.counts.captured += 1;
        st.last_frame_at = Some(frame.captured_at);
        if st.waiting.len() >= queue {
            st.waiting.pop_front();
            st.counts.dropped += 1;
        }
        st.waiting.push_back(frame);
        drop(st);
        shared.arrived.notify_all();
    }
}

/// Writes `image` to the running recording; a failing encoder ends the
/// recording and keeps why.
fn record(shared: &Shared, image: &RgbImage) {
    let mut rec = lock(&shared.recorder);
    let Some(w) = rec.as_mut() else { return };
    if let Err(e) = w.write(image) {
        *rec = None;
        *lock(&shared.record_error) = Some(e);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_size_and_rate_from_ffmpegs_output_stream_line() {
        let line = "  Stream #0:0: Video: rawvideo (RGB[24] / 0x18424752), rgb24(pc, gbr/unknown/unknown, progressive), 700x950 [SAR 1:1 DAR 14:19], q=2-31, 478800 kb/s, 30 fps, 30 tbn";
        assert_eq!(parse_stream_line(line), Some(LiveInfo { width: 700, height: 950, fps: Some(30.0) }));
        let no_rate = "Stream #0:0: Video: rawvideo (RGB[24] / 0x18424752), rgb24, 64x48, q=2-31";
        assert_eq!(parse_stream_line(no_rate), Some(LiveInfo { width: 64, height: 48, fps: None }));
        assert_eq!(parse_stream_line("Stream #0:1: Audio: pcm_s16le, 44100 Hz"), None);
    }
}
