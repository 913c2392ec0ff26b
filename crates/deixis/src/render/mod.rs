//! Rendering a recording with its layers drawn in, to one PNG, a folder of
//! PNGs or a video, through the core rasteriser the viewer agrees with.
//! `deixis render` drives it; the viewer's exports use the same parts.

pub mod ahead;
pub mod frame;
pub mod video;
pub mod yuv;

use std::path::{Path, PathBuf};

pub use frame::FrameRenderer;
pub use video::{VideoCodec, VideoWriter};

/// Where a render goes, from the name given.
#[derive(Clone, Debug, PartialEq)]
pub enum Output {
    /// One frame.
    Png(PathBuf),
    /// One PNG per frame (`frame000123.png`) in an existing folder.
    Folder(PathBuf),
    /// A video through the system ffmpeg.
    Video(PathBuf),
}

/// Why a render could not be written; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("{path}: not a render output: name a .png, a .mp4/.mkv/.webm video, or an existing folder")]
    UnknownOutput { path: String },
    #[error("{path}: a .png holds one frame, but {frames} frames were asked for (give --frames N, or a folder or video)")]
    OnePng { path: String, frames: usize },
    #[error("{path}: cannot write: {source}")]
    Write { path: String, source: std::io::Error },
    #[error("{path}: cannot encode PNG: {reason}")]
    Encode { path: String, reason: String },
    #[error("ffmpeg is not installed: install ffmpeg to render video (Debian/Ubuntu: apt-get install ffmpeg), or render PNGs")]
    NoFfmpeg,
    #[error("{path}: ffmpeg failed: {reason}")]
    Ffmpeg { path: String, reason: String },
}

pub const VIDEO_EXTENSIONS: [&str; 3] = ["mp4", "mkv", "webm"];

impl Output {
    pub fn for_path(path: &Path) -> Result<Output, RenderError> {
        if path.is_dir() {
            return Ok(Output::Folder(path.to_path_buf()));
        }
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("png") => Ok(Output::Png(path.to_path_buf())),
            Some(e) if VIDEO_EXTENSIONS.contains(&e) => Ok(Output::Video(path.to_path_buf())),
            _ => Err(RenderError::UnknownOutput { path: path.display().to_string() }),
        }
    }
}

/// Writes `img` as a PNG at `path` atomically (a temporary file renamed),
/// so an interrupted render leaves no half-written file under its name.
pub fn write_png(img: &image::RgbImage, path: &Path) -> Result<(), RenderError> {
    let p = || path.display().to_string();
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .map_err(|e| RenderError::Encode { path: p(), reason: e.to_string() })?;
    crate::fsutil::write_atomic(path, &bytes).map_err(|source| RenderError::Write { path: p(), source })
}

/// Writes rendered frames to an [`Output`]; a video starts with the first
/// frame (its size) and is only under its name after [`Sink::finish`].
pub struct Sink {
    pub output: Output,
    fps: f64,
    video: Option<VideoWriter>,
}

impl Sink {
    /// A sink for `output`; `fps` is the video's rate.
    pub fn new(output: Output, fps: f64) -> Sink {
        Sink { output, fps, video: None }
    }

    /// Writes frame `n`; the video's encoder when this frame started it.
    pub fn write(&mut self, n: usize, img: &image::RgbImage) -> Result<Option<VideoCodec>, RenderError> {
        match &self.output {
            Output::Png(p) => write_png(img, p).map(|_| None),
            Output::Folder(d) => write_png(img, &folder_frame_path(d, n)).map(|_| None),
            Output::Video(p) => {
                let started = self.video.is_none();
                let w = match self.video.as_mut() {
                    Some(w) => w,
                    None => self.video.insert(VideoWriter::create(p, img.dimensions(), self.fps)?),
                };
                w.write(img)?;
                Ok(started.then_some(w.codec))
            }
        }
    }

    /// The encoder of a video begun, if any.
    pub fn codec(&self) -> Option<VideoCodec> {
        self.video.as_ref().map(|v| v.codec)
    }

    /// Finishes a video (moving it to its name); the video's path, if any.
    /// Dropping an unfinished sink removes a video's temporary file.
    pub fn finish(self) -> Result<Option<PathBuf>, RenderError> {
        self.video.map(VideoWriter::finish).transpose()
    }
}

/// The file of frame `n` in a folder render.
pub fn folder_frame_path(dir: &Path, n: usize) -> PathBuf {
    dir.join(format!("frame{n:06}.png"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_follow_the_name() {
        let dir = std::env::temp_dir();
        assert_eq!(Output::for_path(&dir).unwrap(), Output::Folder(dir.clone()));
        assert_eq!(Output::for_path(Path::new("a/b.PNG")).unwrap(), Output::Png("a/b.PNG".into()));
        assert_eq!(Output::for_path(Path::new("x.mkv")).unwrap(), Output::Video("x.mkv".into()));
        let e = Output::for_path(Path::new("x.gif")).unwrap_err();
        assert!(e.to_string().starts_with("x.gif: not a render output"), "{e}");
    }
}
