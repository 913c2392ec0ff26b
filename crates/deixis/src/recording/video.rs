//! Video files decoded by the system's `ffmpeg` executable through a pipe
//! of raw RGB frames (no binary is ever downloaded).
//!
//! Random access seeks before the input (`-ss` as an input option, which
//! ffmpeg makes frame-accurate by decoding from the previous keyframe) to a
//! quarter frame before frame N's timestamp, and takes the first frame out.
//! Sequential reading keeps one ffmpeg process streaming, and so does
//! stepping forward frame by frame (playback): `frame(n)` goes on reading
//! the stream it started when `n` is just ahead of it.

use std::io::Read;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;

use image::RgbImage;
use serde::Deserialize;

use super::{Backend, FrameCache, FrameResult, Recording, RecordingError, RecordingInfo};

/// Which decoder reads video files.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Decoder {
    /// FFmpeg's libraries in-process (feature `libav`); the default where built.
    #[cfg_attr(feature = "libav", default)]
    Libav,
    /// The `ffmpeg` executable through a pipe; the default without `libav`.
    #[cfg_attr(not(feature = "libav"), default)]
    Executable,
}

impl Decoder {
    /// The decoders this build has, the default first.
    pub fn available() -> &'static [Decoder] {
        if cfg!(feature = "libav") {
            &[Decoder::Libav, Decoder::Executable]
        } else {
            &[Decoder::Executable]
        }
    }
}

impl Decoder {
    /// The decoder `DEIXIS_VIDEO_DECODER` names (`libav` or `executable`),
    /// else the build's default.
    pub fn from_env() -> Result<Decoder, RecordingError> {
        match std::env::var("DEIXIS_VIDEO_DECODER").ok().as_deref().map(str::trim) {
            None | Some("") => Ok(Decoder::default()),
            Some("libav") => Ok(Decoder::Libav),
            Some("executable") => Ok(Decoder::Executable),
            Some(other) => Err(RecordingError::Other {
                path: "DEIXIS_VIDEO_DECODER".into(),
                reason: format!("{other:?} is no video decoder (libav or executable)"),
            }),
        }
    }
}

/// Opens a video file with `decoder`.
pub fn open(path: &Path, decoder: Decoder) -> Result<Box<dyn Recording>, RecordingError> {
    match decoder {
        #[cfg(feature = "libav")]
        Decoder::Libav => Ok(Box::new(super::libav::LibavVideo::open(path)?)),
        #[cfg(not(feature = "libav"))]
        Decoder::Libav => Err(RecordingError::Other {
            path: path.display().to_string(),
            reason: "this build has no libav decoder (build with --features libav)".into(),
        }),
        Decoder::Executable => Ok(Box::new(VideoFile::open(path)?)),
    }
}

pub struct VideoFile {
    path: PathBuf,
    info: RecordingInfo,
    start_time_s: f64,
    cache: FrameCache,
    /// The decoder of the last `frame` call and the frame it gives next.
    stream: std::sync::Mutex<Option<(Child, usize)>>,
}

/// `frame(n)` reads on from the open stream when `n` is at most this far
/// ahead of it (cheaper than a new process and seek, ~70 ms).
const STREAM_SKIP_MAX: usize = 24;

#[derive(Deserialize)]
struct Probe {
    #[serde(default)]
    streams: Vec<ProbeStream>,
}

#[derive(Deserialize)]
struct ProbeStream {
    width: Option<u32>,
    height: Option<u32>,
    r_frame_rate: Option<String>,
    avg_frame_rate: Option<String>,
    nb_read_packets: Option<String>,
    nb_frames: Option<String>,
    start_time: Option<String>,
}

fn spawn_error(e: std::io::Error, path: &Path) -> RecordingError {
    if e.kind() == std::io::ErrorKind::NotFound {
        RecordingError::FfmpegMissing
    } else {
        RecordingError::Other { path: path.display().to_string(), reason: format!("cannot run ffmpeg: {e}") }
    }
}

fn parse_rate(s: &str) -> Option<f64> {
    let (n, d) = s.split_once('/').unwrap_or((s, "1"));
    let (n, d) = (n.parse::<f64>().ok()?, d.parse::<f64>().ok()?);
    let fps = n / d;
    (d > 0.0 && n > 0.0 && fps.is_finite() && fps <= 10_000.0).then_some(fps)
}

/// Reads `ffprobe -of json` output for the first video stream: the
/// recording's size, rate and frame count, and its start time in seconds.
pub fn parse_ffprobe(json: &[u8], path: &Path) -> Result<(RecordingInfo, f64), RecordingError> {
    let not_video = |reason: String| RecordingError::NotAVideo { path: path.display().to_string(), reason };
    let probe: Probe = serde_json::from_slice(json).map_err(|e| not_video(format!("unreadable ffprobe output: {e}")))?;
    let s = probe.streams.first().ok_or_else(|| not_video("no video stream".into()))?;
    let (width, height) = match (s.width, s.height) {
        (Some(w), Some(h)) if w > 0 && h > 0 && w <= MAX_SIDE_PX && h <= MAX_SIDE_PX => (w, h),
        (Some(w), Some(h)) if w > 0 && h > 0 => return Err(not_video(format!("frame size {w}×{h} is over {MAX_SIDE_PX} px a side"))),
        _ => return Err(not_video("the video stream has no frame size".into())),
    };
    let fps = [&s.avg_frame_rate, &s.r_frame_rate].iter().find_map(|r| r.as_deref().and_then(parse_rate)).unwrap_or(30.0);
    let count = |v: &Option<String>| v.as_deref().and_then(|v| v.parse::<usize>().ok()).filter(|&n| n > 0);
    let frames = count(&s.nb_read_packets).or(count(&s.nb_frames)).ok_or_else(|| not_video("no frames".into()))?;
    if frames > MAX_FRAMES {
        return Err(not_video(format!("{frames} frames is over the {MAX_FRAMES} deixis reads")));
    }
    let start_time_s = s.start_time.as_deref().and_then(|t| t.parse::<f64>().ok()).filter(|t| t.is_finite()).unwrap_or(0.0);
    Ok((RecordingInfo { frames, fps, width, height, backend: Backend::Video }, start_time_s))
}

/// Larger frames than this are refused before a buffer is made for them.
pub const MAX_SIDE_PX: u32 = 16_384;
/// More frames than this (about 19 days at 60 frames/s) are refused.
pub const MAX_FRAMES: usize = 100_000_000;

impl VideoFile {
    /// Probes the file with `ffprobe` (frame count from demuxed packets).
    pub fn open(path: &Path) -> Result<Self, RecordingError> {
        let not_video = |reason: String| RecordingError::NotAVideo { path: path.display().to_string(), reason };
        let out = Command::new("ffprobe")
            .args(["-v", "error", "-select_streams", "v:0", "-count_packets", "-show_entries"])
            .arg("stream=width,height,r_frame_rate,avg_frame_rate,nb_read_packets,nb_frames,start_time")
            .args(["-of", "json"])
            .arg(path)
            .stdin(Stdio::null())
            .output()
            .map_err(|e| spawn_error(e, path))?;
        if !out.status.success() {
            return Err(not_video(String::from_utf8_lossy(&out.stderr).trim().lines().last().unwrap_or("ffprobe failed").to_string()));
        }
        let (info, start_time_s) = parse_ffprobe(&out.stdout, path)?;
        Ok(Self { path: path.to_path_buf(), info, start_time_s, cache: FrameCache::new(32), stream: Default::default() })
    }

    /// An ffmpeg process writing raw RGB frames from frame `n` on.
    fn decoder(&self, n: usize, count: Option<usize>) -> Result<Child, RecordingError> {
        let mut cmd = Command::new("ffmpeg");
        cmd.args(["-v", "error", "-nostdin"]);
        if n > 0 {
            let t = self.start_time_s + (n as f64 - 0.25) / self.info.fps;
            cmd.args(["-ss", &format!("{t:.6}")]);
        }
        cmd.arg("-i").arg(&self.path);
        if let Some(c) = count {
            cmd.args(["-frames:v", &c.to_string()]);
        }
        cmd.args(["-an", "-sn", "-f", "rawvideo", "-pix_fmt", "rgb24", "-"]);
        cmd.stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped());
        cmd.spawn().map_err(|e| spawn_error(e, &self.path))
    }

    fn frame_bytes(&self) -> usize {
        self.info.width as usize * self.info.height as usize * 3
    }

    fn read_frame(&self, child: &mut Child, n: usize) -> FrameResult {
        let mut buf = vec![0u8; self.frame_bytes()];
        let ok = child.stdout.as_mut().map(|o| o.read_exact(&mut buf).is_ok()).unwrap_or(false);
        if !ok {
            let mut err = String::new();
            if let Some(e) = child.stderr.as_mut() {
                let _ = e.read_to_string(&mut err);
            }
            let reason = err.trim().lines().last().unwrap_or("ffmpeg produced no frame").to_string();
            return Err(RecordingError::EndsEarly { path: self.path.display().to_string(), frame: n, reason });
        }
        let img = RgbImage::from_raw(self.info.width, self.info.height, buf)
            .ok_or_else(|| RecordingError::Other { path: self.path.display().to_string(), reason: "frame buffer size".into() })?;
        Ok(Arc::new(img))
    }
}

/// How a generated test video is encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TestCodec {
    /// MPEG-4 part 2 at `-q:v 4`, no B-frames, as the authors' recordings.
    Mpeg4,
    /// H.264 (libx264, `-crf 23`, B-frames reordered in an MP4).
    H264,
}

/// A generated test video: 700×950 frames of ffmpeg's `testsrc` (a frame
/// counter in every frame), a keyframe every `gop` frames, and optional
/// temporal noise of strength `noise` (0–100) so that every frame differs
/// as camera frames do.
#[derive(Clone, Copy, Debug)]
pub struct TestVideo {
    pub frames: usize,
    pub fps: u32,
    pub gop: usize,
    pub codec: TestCodec,
    pub noise: u8,
}

impl TestVideo {
    pub fn write(&self, path: &Path) -> Result<(), RecordingError> {
        let mut graph = format!("testsrc=size=700x950:rate={}", self.fps);
        if self.noise > 0 {
            graph += &format!(",noise=alls={}:allf=t", self.noise.min(100));
        }
        let codec: &[&str] = match self.codec {
            TestCodec::Mpeg4 => &["-c:v", "mpeg4", "-q:v", "4"],
            TestCodec::H264 => &["-c:v", "libx264", "-preset", "veryfast", "-crf", "23", "-pix_fmt", "yuv420p"],
        };
        let status = Command::new("ffmpeg")
            .args(["-v", "error", "-y", "-f", "lavfi", "-i", &graph, "-frames:v", &self.frames.to_string()])
            .args(codec)
            .args(["-g", &self.gop.to_string()])
            .arg(path)
            .stdin(Stdio::null())
            .status()
            .map_err(|e| spawn_error(e, path))?;
        if !status.success() {
            return Err(RecordingError::Other { path: path.display().to_string(), reason: "ffmpeg could not write the test video".into() });
        }
        Ok(())
    }
}

/// Writes an MPEG-4 test video without noise (see [`TestVideo`]).
pub fn write_test_video(path: &Path, frames: usize, fps: u32, gop: usize) -> Result<(), RecordingError> {
    TestVideo { frames, fps, gop, codec: TestCodec::Mpeg4, noise: 0 }.write(path)
}

fn stop(stream: Option<(Child, usize)>) {
    if let Some((mut c, _)) = stream {
        let _ = c.kill();
        let _ = c.wait();
    }
}

impl Drop for VideoFile {
    fn drop(&mut self) {
        stop(self.stream.get_mut().ok().and_then(Option::take));
    }
}

/// Ends the decoder when the reader is done with it.
struct PipeReader<'a> {
    video: &'a VideoFile,
    child: Option<Child>,
    next: usize,
    end: usize,
}

impl Iterator for PipeReader<'_> {
    type Item = (usize, FrameResult);

    fn next(&mut self) -> Option<Self::Item> {
        if self.next >= self.end {
            return None;
        }
        let n = self.next;
        self.next += 1;
        let result = match self.child.as_mut() {
            Some(c) => self.video.read_frame(c, n),
            None => Err(RecordingError::FfmpegMissing),
        };
        match &result {
            Ok(img) => self.video.cache.put(n, img.clone()),
            Err(_) => self.next = self.end,
        }
        Some((n, result))
    }
}

impl Drop for PipeReader<'_> {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

impl Recording for VideoFile {
    fn info(&self) -> &RecordingInfo {
        &self.info
    }

    fn source(&self) -> String {
        self.path.display().to_string()
    }

    fn frame(&self, n: usize) -> FrameResult {
        if n >= self.info.frames {
            return Err(self.out_of_range(n));
        }
        if let Some(img) = self.cache.get(n) {
            return Ok(img);
        }
        let mut stream = self.stream.lock().unwrap_or_else(|e| e.into_inner());
        let reusable = stream.as_ref().is_some_and(|(_, next)| (*next..*next + STREAM_SKIP_MAX).contains(&n));
        if !reusable {
            stop(stream.take());
            *stream = Some((self.decoder(n, None)?, n));
        }
        let Some((child, next)) = stream.as_mut() else { unreachable!("a stream was just opened") };
        loop {
            let k = *next;
            let img = self.read_frame(child, k);
            *next += 1;
            match img {
                Ok(img) => {
                    self.cache.put(k, img.clone());
                    if k == n {
                        return Ok(img);
                    }
                }
                Err(e) => {
                    stop(stream.take());
                    return Err(e);
                }
            }
        }
    }

    fn frames(&self, range: Range<usize>) -> Box<dyn Iterator<Item = (usize, FrameResult)> + Send + '_> {
        let end = range.end.min(self.info.frames);
        let child = if range.start < end { self.decoder(range.start, Some(end - range.start)) } else { Err(RecordingError::FfmpegMissing) };
        match child {
            Ok(c) => Box::new(PipeReader { video: self, child: Some(c), next: range.start, end }),
            Err(e) if range.start < end => Box::new(std::iter::once((range.start, Err(e)))),
            Err(_) => Box::new(std::iter::empty()),
        }
    }
}
