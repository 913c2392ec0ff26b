//! Video out through the system ffmpeg: frames converted here to YUV 4:2:0
//! (BT.601, tagged so players decode it so) on its stdin, H.264 where this
//! ffmpeg has libx264, else MPEG-4. The file is written under a
//! temporary name and renamed when ffmpeg has finished, so a render that is
//! interrupted or fails leaves nothing under the final name.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{channel, sync_channel, Receiver, SyncSender};
use std::sync::OnceLock;
use std::thread::JoinHandle;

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
            // ultrafast: 10 ms of CPU a 700×950 frame here against 18 ms
            // for veryfast, at about four times the bytes (≈1.7 Mbit/s).
            VideoCodec::H264 => &["-c:v", "libx264", "-preset", "ultrafast", "-crf", "18", "-pix_fmt", "yuv420p"],
            VideoCodec::Mpeg4 => &["-c:v", "mpeg4", "-q:v", "3", "-pix_fmt", "yuv420p"],
            VideoCodec::Vp9 => &["-c:v", "libvpx-vp9", "-b:v", "0", "-crf", "32", "-deadline", "realtime", "-pix_fmt", "yuv420p"],
        }
    }
}

/// The encoders this ffmpeg has (`ffmpeg -encoders`), asked once a process:
/// starting ffmpeg costs about 0.2 s here.
fn encoders() -> Result<String, RenderError> {
    static LIST: OnceLock<Result<String, std::io::ErrorKind>> = OnceLock::new();
    let list = LIST.get_or_init(|| {
        let out = Command::new("ffmpeg").args(["-hide_banner", "-encoders"]).stderr(Stdio::null()).output();
        out.map(|o| String::from_utf8_lossy(&o.stdout).into_owned()).map_err(|e| e.kind())
    });
    list.clone().map_err(|kind| no_ffmpeg(kind.into()))
}

/// Asks ffmpeg for its encoders on a background thread, so a render that
/// calls this first does not wait for it when its first frame is drawn.
pub fn warm_up() {
    std::thread::spawn(|| {
        let _ = encoders();
    });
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

/// Frames queued for ffmpeg at most (about 1 MB each at 700×950): the
/// caller goes on drawing while ffmpeg starts (0.2 s) or stalls.
const QUEUED_FRAMES: usize = 16;

/// The thread that pipes queued frames into ffmpeg's stdin; its buffers
/// come back for reuse.
struct Feed {
    frames: Option<SyncSender<Vec<u8>>>,
    spare: Receiver<Vec<u8>>,
    thread: Option<JoinHandle<std::io::Result<()>>>,
}

impl Feed {
    fn start(mut stdin: ChildStdin) -> Feed {
        let (tx, rx) = sync_channel::<Vec<u8>>(QUEUED_FRAMES);
        let (spare_tx, spare) = channel();
        let thread = std::thread::spawn(move || {
            for buf in rx {
                stdin.write_all(&buf)?;
                let _ = spare_tx.send(buf);
            }
            Ok(())
        });
        Feed { frames: Some(tx), spare, thread: Some(thread) }
    }

    /// Ends the stream (ffmpeg sees its input close once the queue is
    /// written) and gives the feed's error, if it had one.
    fn close(&mut self) -> std::io::Result<()> {
        drop(self.frames.take());
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(std::io::Error::other("the thread feeding ffmpeg panicked")),
            None => Ok(()),
        }
    }
}

/// An ffmpeg child encoding frames of one size into a temporary file.
pub struct VideoWriter {
    child: Option<Child>,
    feed: Feed,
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
        // H.264 and 4:2:0 need even sizes: an odd last column or row is
        // repeated (`yuv::even_size`).
        let (pw, ph) = super::yuv::even_size(size);
        let mut child = Command::new("ffmpeg")
            .args(["-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "yuv420p"])
            .args(["-s", &format!("{pw}x{ph}"), "-r", &format!("{fps}"), "-i", "-"])
            .args(codec.args())
            .args(["-colorspace", "smpte170m", "-color_primaries", "smpte170m", "-color_trc", "smpte170m", "-color_range", "tv"])
            .arg(&tmp)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(no_ffmpeg)?;
        let Some(stdin) = child.stdin.take() else {
            let _ = child.kill();
            return Err(RenderError::Ffmpeg { path: path.display().to_string(), reason: "no pipe to ffmpeg".into() });
        };
        Ok(VideoWriter { child: Some(child), feed: Feed::start(stdin), tmp, path: path.to_path_buf(), size, codec })
    }

    fn failed(&mut self, reason: String) -> RenderError {
        // Input closed first, or ffmpeg would wait for more frames forever.
        let _ = self.feed.close();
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
        let mut buf = self.feed.spare.try_recv().unwrap_or_default();
        super::yuv::rgb_to_yuv420(frame, &mut buf);
        let sent = self.feed.frames.as_ref().is_some_and(|tx| tx.send(buf).is_ok());
        if sent {
            return Ok(());
        }
        let why = match self.feed.close() {
            Err(e) => e.to_string(),
            Ok(()) => "its input is closed".into(),
        };
        Err(self.failed(format!("the encoder stopped: {why}")))
    }

    /// Closes the stream, waits for ffmpeg and moves the file to its name.
    pub fn finish(mut self) -> Result<PathBuf, RenderError> {
        if let Err(e) = self.feed.close() {
            return Err(self.failed(format!("the encoder stopped: {e}")));
        }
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
        if let Some(mut c) = self.child.take() {
            // Killed first, so the feed's pending write fails and it ends.
            let _ = c.kill();
            let _ = self.feed.close();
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
