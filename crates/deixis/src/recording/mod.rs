//! Recordings: numbered frames with a rate and a size, from a folder of
//! images, a video decoded by the system's ffmpeg, or a synthetic scenario
//! rendered on demand. All backends share one [`Recording`] trait, take
//! `&self` (so workers can share one behind an `Arc`) and keep a bounded cache.

mod cache;
pub mod images;
#[cfg(feature = "libav")]
pub mod libav;
pub mod synthetic;
pub mod video;

use std::ops::Range;
use std::path::Path;
use std::sync::Arc;

use image::RgbImage;
use serde::{Deserialize, Serialize};

use crate::values::ValueError;

pub use cache::FrameCache;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    Video,
    Images,
    Synthetic,
    /// The frames of a live session kept so far.
    Live,
}

/// What a recording holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordingInfo {
    pub frames: usize,
    pub fps: f64,
    pub width: u32,
    pub height: u32,
    pub backend: Backend,
}

#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    #[error("ffmpeg is not installed (needed for video files): install ffmpeg (Debian/Ubuntu: apt-get install ffmpeg)")]
    FfmpegMissing,
    #[error("{path}: not a video: {reason}")]
    NotAVideo { path: String, reason: String },
    #[error("{path}: frame {frame} could not be decoded: the recording ends early or is damaged ({reason})")]
    EndsEarly { path: String, frame: usize, reason: String },
    #[error("{path}: frame {frame} is out of range (the recording has {frames} frames)")]
    OutOfRange { path: String, frame: usize, frames: usize },
    #[error("{path}: frame size {w}×{h} differs from the first frame's {first_w}×{first_h}")]
    MixedSizes { path: String, w: u32, h: u32, first_w: u32, first_h: u32 },
    #[error(transparent)]
    Image(#[from] crate::imageio::ImageIoError),
    #[error("{path}: {reason}")]
    Other { path: String, reason: String },
    #[error(transparent)]
    Scenario(#[from] crate::synth::gesture::ScenarioError),
}

pub type FrameResult = Result<Arc<RgbImage>, RecordingError>;

/// A sequence of frames with random access and sequential iteration.
pub trait Recording: Send + Sync {
    fn info(&self) -> &RecordingInfo;

    /// Where it came from, for messages.
    fn source(&self) -> String;

    /// Frame `n` (0-based).
    fn frame(&self, n: usize) -> FrameResult;

    /// How frame `n` is named in reports: the file's name where frames are
    /// files, else `<recording>#<n>`.
    fn frame_name(&self, n: usize) -> String {
        let src = self.source();
        let name = Path::new(&src).file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or(src);
        format!("{name}#{n}")
    }

    /// Frames in `range`, in order. Backends with cheaper sequential decoding
    /// override this.
    fn frames(&self, range: Range<usize>) -> Box<dyn Iterator<Item = (usize, FrameResult)> + Send + '_> {
        Box::new(range.map(move |n| (n, self.frame(n))))
    }

    /// The error for a frame past the end.
    fn out_of_range(&self, frame: usize) -> RecordingError {
        RecordingError::OutOfRange { path: self.source(), frame, frames: self.info().frames }
    }
}

/// Video file endings read through ffmpeg.
pub const VIDEO_EXTENSIONS: [&str; 8] = ["webm", "avi", "mp4", "mkv", "mov", "m4v", "mpg", "ogv"];

pub fn is_video_path(p: &Path) -> bool {
    p.extension().and_then(|e| e.to_str()).is_some_and(|e| VIDEO_EXTENSIONS.iter().any(|v| v.eq_ignore_ascii_case(e)))
}

/// Opens a folder of images, a single image, a video, or a synthetic
/// scenario file (`*.scenario.json`).
pub fn open(path: &Path) -> Result<Box<dyn Recording>, RecordingError> {
    let p = path.display().to_string();
    if path.is_dir() {
        return Ok(Box::new(images::ImageFolder::open(path)?));
    }
    if !path.exists() {
        return Err(RecordingError::Other { path: p, reason: "no such file or folder".into() });
    }
    if synthetic::is_scenario_path(path) {
        return Ok(Box::new(synthetic::SyntheticRecording::open(path)?));
    }
    if crate::imageio::is_image_path(path) {
        return Ok(Box::new(images::ImageFolder::from_files(vec![path.to_path_buf()], &p)?));
    }
    if is_video_path(path) {
        return video::open(path, video::Decoder::from_env()?);
    }
    Err(RecordingError::Other { path: p, reason: "not a recording (a folder of images, an image, a video or a *.scenario.json)".into() })
}

/// Parses `A..B` (end exclusive), `A..=B`, `A..` or a single `N`.
pub fn parse_frame_range(s: &str, frames: usize) -> Result<Range<usize>, ValueError> {
    let fail = |problem: String| ValueError::new("frame range", s, problem);
    let num = |v: &str| v.trim().parse::<usize>().map_err(|_| fail(format!("{v:?} is not a frame number")));
    let r = if let Some((a, b)) = s.split_once("..=") {
        num(a)?..num(b)?.saturating_add(1)
    } else if let Some((a, b)) = s.split_once("..") {
        num(a)?..if b.trim().is_empty() { frames } else { num(b)? }
    } else {
        let n = num(s)?;
        n..n.saturating_add(1)
    };
    if r.start >= r.end || r.end > frames {
        return Err(fail(format!("empty or past the last frame ({frames} frames)")));
    }
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_ranges() {
        assert_eq!(parse_frame_range("2..5", 10).unwrap(), 2..5);
        assert_eq!(parse_frame_range("2..=5", 10).unwrap(), 2..6);
        assert_eq!(parse_frame_range("7..", 10).unwrap(), 7..10);
        assert_eq!(parse_frame_range("3", 10).unwrap(), 3..4);
        assert!(parse_frame_range("5..20", 10).is_err());
        let e = parse_frame_range("a..b", 10).unwrap_err();
        assert_eq!((e.kind, e.value.as_str()), ("frame range", "a..b"));
        assert_eq!(e.to_string(), r#"frame range "a..b": "a" is not a frame number"#);
    }
}
