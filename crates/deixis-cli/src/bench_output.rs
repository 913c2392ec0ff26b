//! `deixis bench render` and `deixis bench live`: rendering a recording
//! with every layer to video, and analysing a live 30 frames/s source.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use clap::Args;
use serde_json::json;

use deixis::live::{analyse_live, CaptureOptions, LiveCapture, LiveSpec};
use deixis::overlay::LayerSettings;
use deixis::params::Params;
use deixis::pipeline::{Analyzer, Tracker};
use deixis::recording::synthetic::SyntheticRecording;
use deixis::recording::Recording;
use deixis::render::{FrameRenderer, VideoWriter};
use deixis::stats::median;

#[derive(Args, Debug)]
pub struct RenderBenchArgs {
    /// A recording (default: the built-in sample, a re-enacted a4 configuration).
    pub(crate) recording: Option<PathBuf>,
    /// Frames rendered.
    #[arg(long, default_value_t = 150)]
    pub(crate) frames: usize,
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args, Debug)]
pub struct LiveBenchArgs {
    /// A live source (default: the built-in sample as a 700×950 MPEG-4
    /// video, streamed in real time at 30 frames/s by an ffmpeg child).
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) live: Option<String>,
    /// Frames analysed.
    #[arg(long, default_value_t = 300)]
    pub(crate) frames: usize,
    #[arg(long)]
    pub(crate) json: bool,
}

fn sample_recording() -> Arc<dyn Recording> {
    Arc::new(SyntheticRecording::new(deixis::synth::reenact::sample().scenario, "built-in sample"))
}

fn open(path: Option<&Path>) -> anyhow::Result<Arc<dyn Recording>> {
    Ok(match path {
        Some(p) => Arc::from(deixis::recording::open(p)?),
        None => sample_recording(),
    })
}

/// Frames of the recording decoded first, so the timed loop is analysis,
/// drawing every layer and encoding (H.264 or MPEG-4 through ffmpeg).
pub fn bench_render(a: &RenderBenchArgs) -> anyhow::Result<serde_json::Value> {
    anyhow::ensure!(a.frames >= 2, "--frames must be at least 2");
    deixis::render::video::warm_up();
    let rec = open(a.recording.as_deref())?;
    let n = a.frames.min(rec.info().frames);
    let images = rec.frames(0..n).map(|(_, f)| f).collect::<Result<Vec<_>, _>>()?;
    let analyzer = Analyzer::new(Params::default(), deixis::vision::skin::builtin_model());
    let renderer = FrameRenderer { layers: LayerSettings::all_on(), scale: 1.0, annotation: None, gwr: None };
    let scratch = super::bench::bench_dir("render")?;
    let out = scratch.path().join("render.mp4");
    let mut writer: Option<VideoWriter> = None;
    let mut tracker = Tracker::new();
    let (mut analysis_ms, mut draw_ms, mut encode_ms) = (Vec::new(), Vec::new(), Vec::new());
    let start = Instant::now();
    // As `deixis render` does it: analysis on its own thread, ahead of drawing and encoding.
    let frames = images.iter().enumerate().map(|(i, img)| (i, Ok::<_, anyhow::Error>(img.clone())));
    deixis::render::ahead::with_analysis_ahead(
        frames,
        |_, img| {
            let t = Instant::now();
            let fa = tracker.step(&analyzer, img);
            (fa, t.elapsed().as_secs_f64() * 1e3)
        },
        |i, img, (fa, ms)| {
            analysis_ms.push(ms);
            let t = Instant::now();
            let frame = renderer.render(i, img, &fa, &analyzer);
            draw_ms.push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            let w = match writer.as_mut() {
                Some(w) => w,
                None => writer.insert(VideoWriter::create(&out, frame.dimensions(), rec.info().fps)?),
            };
            w.write(&frame)?;
            encode_ms.push(t.elapsed().as_secs_f64() * 1e3);
            Ok(())
        },
    )?;
    let codec = writer.as_ref().map_or("none", |w| w.codec.name());
    let written = writer.map(VideoWriter::finish).transpose()?;
    let secs = start.elapsed().as_secs_f64();
    let size = written.as_ref().and_then(|p| std::fs::metadata(p).ok()).map_or(0, |m| m.len());
    if let Some(p) = &written {
        let _ = std::fs::remove_file(p);
    }
    let (w, h) = (rec.info().width, rec.info().height);
    Ok(json!({
        "frames_per_s": n as f64 / secs,
        "frames": n,
        "size": [w, h],
        "codec": codec,
        "layers": "all",
        "split_ms_median": { "analysis": median(analysis_ms), "draw": median(draw_ms), "encode_wait": median(encode_ms) },
        "video_bytes": size,
        "cores": std::thread::available_parallelism().map_or(1, |n| n.get()),
    }))
}

/// Writes the sample as a 700×950 MPEG-4 video once per run.
fn sample_video(dir: &Path) -> anyhow::Result<PathBuf> {
    let path = dir.join("sample.mp4");
    let rec = sample_recording();
    let info = rec.info().clone();
    let mut w = VideoWriter::create(&path, (info.width, info.height), 30.0)?;
    for (_, f) in rec.frames(0..info.frames) {
        w.write(&*f?)?;
    }
    Ok(w.finish()?)
}

/// A live source analysed for `--frames` frames: frames/s analysed, frames
/// dropped, and the latency from a frame's arrival to its analysis.
pub fn bench_live(a: &LiveBenchArgs) -> anyhow::Result<serde_json::Value> {
    anyhow::ensure!(a.frames >= 2, "--frames must be at least 2");
    let scratch = super::bench::bench_dir("live")?;
    let spec = match &a.live {
        Some(s) => LiveSpec::parse(s)?,
        None => {
            let video = sample_video(scratch.path())?;
            LiveSpec::parse(&format!("-re -stream_loop -1 -i '{}'", video.display()))?
        }
    };
    let capture = LiveCapture::start(&spec, CaptureOptions::default())?;
    let analyzer = Analyzer::new(Params::default(), deixis::vision::skin::builtin_model());
    let summary = analyse_live(&capture, &analyzer, Some(a.frames), Duration::from_secs(10), |_| true);
    let info = capture.info().clone();
    drop(capture);
    Ok(json!({
        "analysed_fps": summary.analysed_fps,
        "dropped": summary.dropped,
        "captured": summary.captured,
        "analysed": summary.analysed,
        "latency_ms_median": summary.latency_ms_median,
        "latency_ms_max": summary.latency_ms_max,
        "source": spec.text,
        "size": [info.width, info.height],
        "source_fps": info.fps,
        "ended": summary.ended,
        "cores": std::thread::available_parallelism().map_or(1, |n| n.get()),
    }))
}
