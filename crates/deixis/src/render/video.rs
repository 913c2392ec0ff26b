//! Video out through the system ffmpeg: raw RGB frames on its stdin, H.264
//! where this ffmpeg has libx264, else MPEG-4. The file is written under a
//! temporary name and renamed when ffmpeg has finished, so a render that is
//! interrupted or fails leaves nothing under the final name.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};

use image::RgbImage;

use super::RenderError;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VideoCodec {
    H264,
    Mpeg4,
    /// For `.webm`: VP9 (libvpx-vp9).
    Vp9,
}

impl VideoCodec {
    pub fn name(self) -> &'static str {
        match self {
            VideoCodec::H264 => "H.264 (libx264)",
            VideoCodec::Mpeg4 => "MPEG-4 Part 2 (mpeg4)",
            VideoCodec::Vp9 => "VP9 (libvpx-vp9)",
        }
    }

    fn args(self) -> &'static [&'static str] {
        match self {
            VideoCodec::H264 => &["-c:v", "libx264", "-preset", "veryfast", "-crf", "18", "-pix_fmt", "yuv420p"],
            VideoCodec::Mpeg4 => &["-c:v", "mpeg4", "-q:v", "3", "-pix_fmt", "yuv420p"],
            VideoCodec::Vp9 => &["-c:v", "libvpx-vp9", "-b:v", "0", "-crf", "32", "-deadline", "realtime", "-pix_fmt", "yuv420p"],
        }
    }
}

/// The encoders this ffmpeg has (`ffmpeg -encoders`).
fn encoders() -> Result<String, RenderError> {
    let out = Command::new("ffmpeg").args(["-hide_banner", "-encoders"]).stderr(Stdio::null()).output().map_err(no_ffmpeg)?;
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

fn no_ffmpeg(e: std::io::Error) -> RenderError {
    match e.kind() {
        std::io::ErrorKind::NotFound => RenderError::NoFfmpeg,
        _ => RenderError::Ffmpeg { path: "ffmpeg".into(), reason: e.to_string() },
    }
}

/// The codec for `path`: VP9 for `.webm`; else H.264 when this ffmpeg has
/// libx264, MPEG-4 otherwise.
pub fn codec_for(path: &Path) -> Result<VideoCodec, RenderError> {
    let list = encoders()?;
    let has = |name: &str| list.lines().any(|l| l.split_whitespace().nth(1) == Some(name));
    let webm = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("webm"));
    Ok(match () {
        _ if webm && has("libvpx-vp9") => VideoCodec::Vp9,
        _ if webm => {
            return Err(RenderError::Ffmpeg {
                path: path.display().to_string(),
                reason: "this ffmpeg has no VP9 encoder for .webm; use .mp4 or .mkv".into(),
            })
        }
        _ if has("libx264") => VideoCodec::H264,
        _ => VideoCodec::Mpeg4,
    })
}

/// An ffmpeg child encoding frames of one size into a temporary file.
pub struct VideoWriter {
    child: Option<Child>,
    stdin: Option<ChildStdin>,
    tmp: PathBuf,
    path: PathBuf,
    size: (u32, u32),
    pub codec: VideoCodec,
}

impl VideoWriter {
    /// Starts ffmpeg for frames of `size` at `fps`.
    pub fn create(path: &Path, size: (u32, u32), fps: f64) -> Result<VideoWriter, RenderError> {
        let codec = codec_for(path)?;
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let tmp = path.with_file_name(format!(".{name}.partial-{}.{}", std::process::id(), extension(path)));
        // H.264 and yuv420p need even sizes: pad by one pixel when odd.
        let pad = "pad=ceil(iw/2)*2:ceil(ih/2)*2";
        let mut child = Command::new("ffmpeg")
            .args(["-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24"])
            .args(["-s", &format!("{}x{}", size.0, size.1), "-r", &format!("{fps}"), "-i", "-", "-vf", pad])
            .args(codec.args())
            .arg(&tmp)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(no_ffmpeg)?;
        let stdin = child.stdin.take();
        Ok(VideoWriter { child: Some(child), stdin, tmp, path: path.to_path_buf(), size, codec })
    }

    fn failed(&mut self, reason: String) -> RenderError {
        let stderr =
            self.child.take().and_then(|c| c.wait_with_output().ok()).map(|o| String::from_utf8_lossy(&o.stderr).trim().to_string());
        let _ = std::fs::remove_file(&self.tmp);
        let reason = match stderr.filter(|s| !s.is_empty()) {
            Some(s) => format!("{reason}: {s}"),
            None => reason,
        };
        RenderError::Ffmpeg { path: self.path.display().to_string(), reason }
    }

    pub fn write(&mut self, frame: &RgbImage) -> Result<(), RenderError> {
        if frame.dimensions() != self.size {
            let (w, h) = self.size;
            return Err(self.failed(format!("frame of {}×{} in a {w}×{h} video", frame.width(), frame.height())));
        }
        let r = self.stdin.as_mut().map_or(Ok(()), |s| s.write_all(frame.as_raw()));
        r.map_err(|e| self.failed(format!("the encoder stopped: {e}")))
    }

    /// Closes the stream, waits for ffmpeg and moves the file to its name.
    pub fn finish(mut self) -> Result<PathBuf, RenderError> {
        drop(self.stdin.take());
        let Some(child) = self.child.take() else { return Err(self.failed("the encoder is gone".into())) };
        let out =
            child.wait_with_output().map_err(|e| RenderError::Ffmpeg { path: self.path.display().to_string(), reason: e.to_string() })?;
        if !out.status.success() {
            let _ = std::fs::remove_file(&self.tmp);
            let reason = format!("{} ({})", String::from_utf8_lossy(&out.stderr).trim(), out.status);
            return Err(RenderError::Ffmpeg { path: self.path.display().to_string(), reason });
        }
        std::fs::rename(&self.tmp, &self.path).map_err(|source| RenderError::Write { path: self.path.display().to_string(), source })?;
        Ok(self.path.clone())
    }
}

impl Drop for VideoWriter {
    /// An unfinished video is abandoned: ffmpeg is stopped, its file removed.
    fn drop(&mut self) {
        drop(self.stdin.take());
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

fn extension(path: &Path) -> String {
    path.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_else(|| "mp4".into())
}

/// The temporary files of unfinished renders of `path` (for tests and for
/// cleaning up after a killed process).
pub fn partial_files(path: &Path) -> Vec<PathBuf> {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let prefix = format!(".{name}.partial-");
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|r| {
            r.flatten().map(|e| e.path()).filter(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with(&prefix))).collect()
        })
        .unwrap_or_default();
    out.sort();
    out
}
