//! Video decoded in-process by FFmpeg's libraries (feature `libav`).
//!
//! Opening demuxes every video packet once (no decoding) into an index of
//! presentation timestamps and keyframes, which gives the exact frame count.
//! One decoder stays open between calls: frame N is decoded on from where
//! the decoder stands when no keyframe lies between, else the demuxer seeks
//! to the keyframe at or before N and decodes forward to it. Frames are
//! named by their timestamp in the index, so a seek is frame-accurate
//! whatever the container reports. Only the wanted frame is converted to RGB.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, Once};

use ffmpeg_next as ff;
use image::RgbImage;

use super::{Backend, FrameCache, FrameResult, Recording, RecordingError, RecordingInfo};

/// Decoding on costs one frame each; a seek restarts at the keyframe. Going
/// on is kept while the keyframe is no more than this ahead of the decoder.
const FORWARD_SLACK_FRAMES: usize = 2;

pub struct LibavVideo {
    path: PathBuf,
    info: RecordingInfo,
    index: Arc<FrameIndex>,
    cache: FrameCache,
    state: Mutex<Option<Decoding>>,
}

/// Every frame's presentation timestamp (ascending: frame n is the n-th)
/// and the numbers of the keyframes among them (ascending, frame 0 first).
#[derive(Debug)]
struct FrameIndex {
    pts: Vec<i64>,
    keyframes: Vec<usize>,
}

impl FrameIndex {
    fn frame_of(&self, pts: i64) -> Option<usize> {
        self.pts.binary_search(&pts).ok()
    }

    /// The last keyframe at or before frame `n` (frame 0 when none).
    fn keyframe_before(&self, n: usize) -> usize {
        let after = self.keyframes.partition_point(|&k| k <= n);
        after.checked_sub(1).map_or(0, |i| self.keyframes[i])
    }
}

/// `SwsContext` is not `Send` in ffmpeg-next because it must not be used
/// from two threads at once.
struct Scaler(ff::software::scaling::Context);

// SAFETY: a swscale context has no thread affinity; it only must not be used
// concurrently. Each `Scaler` lives inside one `Decoding`, which is reached
// only through `&mut` (behind the recording's mutex or owned by one iterator).
unsafe impl Send for Scaler {}

/// An open demuxer and decoder, and the frame it gave last.
struct Decoding {
    input: ff::format::context::Input,
    stream: usize,
    decoder: ff::decoder::Video,
    scaler: Scaler,
    index: Arc<FrameIndex>,
    last: Option<usize>,
    at_end: bool,
    /// Whether frames nothing refers to are being skipped (on the way to a
    /// later frame they cannot matter).
    skipping: bool,
}

fn init() {
    static INIT: Once = Once::new();
    INIT.call_once(|| {
        // Errors reach the user through RecordingError; libav's own log
        // would repeat every damaged macroblock on stderr.
        let _ = ff::init();
        ff::util::log::set_level(ff::util::log::Level::Fatal);
    });
}

impl LibavVideo {
    /// Opens the file and indexes its video packets.
    pub fn open(path: &Path) -> Result<Self, RecordingError> {
        init();
        let not_video = |reason: String| RecordingError::NotAVideo { path: path.display().to_string(), reason };
        let mut input = ff::format::input(&path).map_err(|e| not_video(e.to_string()))?;
        let stream = input.streams().best(ff::media::Type::Video).ok_or_else(|| not_video("no video stream".into()))?;
        let (stream_index, rate) = (stream.index(), stream.avg_frame_rate());
        let rate = if rate.numerator() > 0 && rate.denominator() > 0 { rate } else { stream.rate() };
        let params = stream.parameters();
        let decoder = ff::codec::context::Context::from_parameters(params)
            .and_then(|c| c.decoder().video())
            .map_err(|e| not_video(format!("no decoder for the video stream: {e}")))?;
        let (width, height) = (decoder.width(), decoder.height());
        if width == 0 || height == 0 {
            return Err(not_video("the video stream has no frame size".into()));
        }
        if width > super::video::MAX_SIDE_PX || height > super::video::MAX_SIDE_PX {
            return Err(not_video(format!("frame size {width}×{height} is over {} px a side", super::video::MAX_SIDE_PX)));
        }
        let index = index_packets(&mut input, stream_index).map_err(|e| not_video(format!("cannot read the packets: {e}")))?;
        if index.pts.is_empty() {
            return Err(not_video("no frames".into()));
        }
        let fps = if rate.numerator() > 0 && rate.denominator() > 0 { f64::from(rate) } else { 30.0 };
        let info = RecordingInfo { frames: index.pts.len(), fps, width, height, backend: Backend::Video };
        Ok(Self { path: path.to_path_buf(), info, index: Arc::new(index), cache: FrameCache::new(32), state: Mutex::new(None) })
    }

    fn decoding(&self) -> Result<Decoding, RecordingError> {
        let other = |reason: String| RecordingError::Other { path: self.path.display().to_string(), reason };
        let input = ff::format::input(&self.path).map_err(|e| other(e.to_string()))?;
        let stream = input.streams().best(ff::media::Type::Video).ok_or_else(|| other("no video stream".into()))?;
        let stream_index = stream.index();
        let mut ctx = ff::codec::context::Context::from_parameters(stream.parameters()).map_err(|e| other(e.to_string()))?;
        // One thread: frame threading delays each frame by a frame per
        // thread, and the analysis already keeps the cores busy.
        ctx.set_threading(ff::threading::Config { kind: ff::threading::Type::Slice, count: 1, ..Default::default() });
        let decoder = ctx.decoder().video().map_err(|e| other(e.to_string()))?;
        let (w, h) = (self.info.width, self.info.height);
        let scaler = ff::software::scaling::Context::get(
            decoder.format(),
            w,
            h,
            ff::format::Pixel::RGB24,
            w,
            h,
            ff::software::scaling::Flags::BICUBIC,
        )
        .map_err(|e| other(format!("cannot convert {:?} to RGB: {e}", decoder.format())))?;
        Ok(Decoding {
            input,
            stream: stream_index,
            decoder,
            scaler: Scaler(scaler),
            index: self.index.clone(),
            last: None,
            at_end: false,
            skipping: false,
        })
    }

    fn ends_early(&self, frame: usize, reason: impl Into<String>) -> RecordingError {
        RecordingError::EndsEarly { path: self.path.display().to_string(), frame, reason: reason.into() }
    }
}

/// Reads every packet of the stream (headers and data, no decoding).
fn index_packets(input: &mut ff::format::context::Input, stream: usize) -> Result<FrameIndex, ff::Error> {
    let mut frames: Vec<(i64, bool)> = Vec::new();
    for (s, packet) in input.packets() {
        if s.index() != stream {
            continue;
        }
        if let Some(t) = packet.pts().or(packet.dts()) {
            frames.push((t, packet.is_key()));
        }
    }
    frames.sort_unstable_by_key(|f| f.0);
    frames.dedup_by_key(|f| f.0);
    // Frame 0 is where decoding starts whatever its flag says.
    let keyframes = frames.iter().enumerate().filter(|&(i, f)| i == 0 || f.1).map(|(i, _)| i).collect();
    Ok(FrameIndex { pts: frames.into_iter().map(|f| f.0).collect(), keyframes })
}

impl Decoding {
    /// Moves the demuxer to the keyframe at or before frame `n`.
    fn seek_to_keyframe_of(&mut self, n: usize) -> Result<(), ff::Error> {
        let k = self.index.keyframe_before(n);
        let ts = self.index.pts[k];
        // SAFETY: `as_mut_ptr` is the live format context this `Input` owns,
        // borrowed mutably for the call. libav indexes its streams with the
        // stream index unchecked; `self.stream` came from `streams().best()`
        // of this same input (see `decoding`), so it is in range. Any
        // timestamp is accepted (a failed seek returns a negative code).
        let r = unsafe { ff::ffi::av_seek_frame(self.input.as_mut_ptr(), self.stream as i32, ts, ff::ffi::AVSEEK_FLAG_BACKWARD) };
        if r < 0 {
            return Err(ff::Error::from(r));
        }
        self.decoder.flush();
        self.last = None;
        self.at_end = false;
        Ok(())
    }

    /// Whether frame `n` is reached sooner by decoding on than by seeking.
    fn can_go_on_to(&self, n: usize) -> bool {
        self.last.is_some_and(|l| l < n && l + FORWARD_SLACK_FRAMES >= self.index.keyframe_before(n))
    }

    /// The next decoded frame and its number (`None` at the end). Packets
    /// shown before `target` skip their decoding when no frame refers to them.
    fn next_frame(&mut self, target: usize) -> Result<Option<(usize, ff::frame::Video)>, ff::Error> {
        let target_pts = self.index.pts[target];
        let mut frame = ff::frame::Video::empty();
        loop {
            if self.decoder.receive_frame(&mut frame).is_ok() {
                let Some(n) = frame.timestamp().and_then(|t| self.index.frame_of(t)) else { continue };
                self.last = Some(n);
                return Ok(Some((n, frame)));
            }
            if self.at_end {
                return Ok(None);
            }
            match self.input.packets().next() {
                Some((s, packet)) if s.index() == self.stream => {
                    let skip = packet.pts().is_some_and(|p| p < target_pts);
                    if skip != self.skipping {
                        self.decoder.skip_frame(if skip { ff::Discard::NonReference } else { ff::Discard::Default });
                        self.skipping = skip;
                    }
                    // A damaged packet is skipped as ffmpeg does; the frame
                    // it held is then missing and reported by its caller.
                    let _ = self.decoder.send_packet(&packet);
                }
                Some(_) => {}
                None => {
                    self.at_end = true;
                    self.decoder.send_eof()?;
                }
            }
        }
    }

    fn convert_to_rgb(&mut self, frame: &ff::frame::Video, width: u32, height: u32) -> Result<RgbImage, String> {
        if (frame.width(), frame.height()) != (width, height) {
            return Err(format!("frame size changes to {}×{} in the stream", frame.width(), frame.height()));
        }
        let mut rgb = ff::frame::Video::new(ff::format::Pixel::RGB24, width, height);
        self.scaler.0.run(frame, &mut rgb).map_err(|e| e.to_string())?;
        let (row, stride) = (width as usize * 3, rgb.stride(0));
        let data = rgb.data(0);
        let mut out = Vec::with_capacity(row * height as usize);
        for y in 0..height as usize {
            out.extend_from_slice(&data[y * stride..y * stride + row]);
        }
        RgbImage::from_raw(width, height, out).ok_or_else(|| "frame buffer size".to_string())
    }

    /// Decodes up to frame `n` and converts it.
    fn decode(&mut self, n: usize, info: &RecordingInfo) -> Result<RgbImage, String> {
        if !self.can_go_on_to(n) {
            self.seek_to_keyframe_of(n).map_err(|e| format!("seek failed: {e}"))?;
        }
        while let Some((k, frame)) = self.next_frame(n).map_err(|e| e.to_string())? {
            if k == n {
                return self.convert_to_rgb(&frame, info.width, info.height);
            }
            if k > n {
                return Err("the frame is missing from the stream".into());
            }
        }
        Err("the stream ends before it".into())
    }
}

impl Recording for LibavVideo {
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
        let mut state = self.state.lock().unwrap_or_else(|e| e.into_inner());
        if state.is_none() {
            *state = Some(self.decoding()?);
        }
        let Some(d) = state.as_mut() else { unreachable!("a decoder was just opened") };
        match d.decode(n, &self.info) {
            Ok(img) => {
                let img = Arc::new(img);
                self.cache.put(n, img.clone());
                Ok(img)
            }
            Err(reason) => {
                *state = None;
                Err(self.ends_early(n, reason))
            }
        }
    }

    fn frames(&self, range: Range<usize>) -> Box<dyn Iterator<Item = (usize, FrameResult)> + Send + '_> {
        let end = range.end.min(self.info.frames);
        if range.start >= end {
            return Box::new(std::iter::empty());
        }
        match self.decoding() {
            Ok(d) => Box::new(Sequential { video: self, decoding: Some(d), next: range.start, end }),
            Err(e) => Box::new(std::iter::once((range.start, Err(e)))),
        }
    }
}

/// Frames in order from a decoder of its own (the viewer's random access
/// keeps its position meanwhile).
struct Sequential<'a> {
    video: &'a LibavVideo,
    decoding: Option<Decoding>,
    next: usize,
    end: usize,
}

impl Iterator for Sequential<'_> {
    type Item = (usize, FrameResult);

    fn next(&mut self) -> Option<Self::Item> {
        if self.next >= self.end {
            return None;
        }
        let n = self.next;
        self.next += 1;
        let d = self.decoding.as_mut()?;
        let result = match d.decode(n, &self.video.info) {
            Ok(img) => Ok(Arc::new(img)),
            Err(reason) => {
                self.decoding = None;
                self.next = self.end;
                Err(self.video.ends_early(n, reason))
            }
        };
        Some((n, result))
    }
}
