//! `deixis bench long`: the viewer on a long video without a window. It
//! plays, scans the whole timeline (with a parameter change midway, which
//! must restart the scan), seeks at random, and trains a GWR, while it
//! samples the process's resident memory and times every UI pass.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::bench::Headless;
use crate::command::{DocumentCommand, JobCommand, SettingsCommand};
use crate::jobs::open::open_path;
use crate::state::settings::Settings;
use crate::DeixisApp;
use deixis::overlay::layers::LayerSettings;
use deixis::stats::{median, quantile};

/// What `deixis bench long` reports.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct LongRunBench {
    pub video: String,
    pub frames: usize,
    pub fps: f64,
    pub width: u32,
    pub height: u32,
    pub video_bytes: u64,
    pub decoder: deixis::recording::video::Decoder,
    /// The largest resident set sampled after every UI pass, and the
    /// kernel's high-water mark at the end (`VmHWM`).
    pub rss_peak_mib: f64,
    pub rss_high_water_mib: f64,
    pub play: Phase,
    pub scan: ScanPhase,
    pub seeks: SeekPhase,
    pub training: Phase,
    /// The longest UI pass over all phases.
    pub ui_ms_max: f64,
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Phase {
    pub frames: usize,
    pub seconds: f64,
    pub ui_passes: usize,
    pub ui_ms_max: f64,
    pub ui_ms_p99: f64,
    pub rss_peak_mib: f64,
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct ScanPhase {
    #[serde(flatten)]
    pub phase: Phase,
    pub frames_per_s: f64,
    /// UI passes that saw the scanned count grow (the bands fill as it goes).
    pub progressive_updates: usize,
    /// A parameter change after `restart_after_frames` started a new scan.
    pub restarted_on_param_change: bool,
    pub restart_after_frames: usize,
    pub completed: bool,
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct SeekPhase {
    #[serde(flatten)]
    pub phase: Phase,
    pub seek_ms_median: f64,
    pub seek_ms_p90: f64,
    pub seek_ms_max: f64,
}

/// The process's resident set and its high-water mark, in MiB (Linux).
pub fn resident_mib() -> (f64, f64) {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.split_whitespace().next()?.parse::<f64>().ok())
            .map_or(f64::NAN, |kb| kb / 1024.0)
    };
    (field("VmRSS:"), field("VmHWM:"))
}

/// Times UI passes and samples memory within one phase.
struct Meter {
    start: Instant,
    passes: Vec<f64>,
    rss_peak: f64,
}

impl Meter {
    fn new() -> Self {
        Self { start: Instant::now(), passes: Vec::new(), rss_peak: 0.0 }
    }

    fn pass(&mut self, h: &Headless, app: &mut DeixisApp) {
        let t = Instant::now();
        h.pass(app);
        self.passes.push(t.elapsed().as_secs_f64() * 1e3);
        self.rss_peak = self.rss_peak.max(resident_mib().0);
    }

    fn finish(self, frames: usize) -> Phase {
        let v = self.passes;
        Phase {
            frames,
            seconds: self.start.elapsed().as_secs_f64(),
            ui_passes: v.len(),
            ui_ms_max: v.iter().copied().fold(0.0, f64::max),
            ui_ms_p99: if v.is_empty() { 0.0 } else { quantile(&v, 0.99) },
            rss_peak_mib: self.rss_peak,
        }
    }
}

/// Passes, each timed, until the requested frame is drawn with the current parameters.
fn until_fresh(h: &Headless, app: &mut DeixisApp, m: &mut Meter, timeout: Duration) -> Result<(), String> {
    h.until_fresh_with(app, timeout, |h, app| m.pass(h, app)).then_some(()).ok_or_else(|| "a frame was not drawn in time".to_string())
}

/// Writes the long test video: 72,000 frames of 700×950 at 10 frames/s (two
/// hours), MPEG-4 with a keyframe every 12 frames as the re-enactment's.
pub fn write_long_video(dir: &Path, frames: usize) -> Result<PathBuf, String> {
    let p = dir.join(format!("long-{frames}.avi"));
    if !p.exists() {
        let spec =
            deixis::recording::video::TestVideo { frames, fps: 10, gop: 12, codec: deixis::recording::video::TestCodec::Mpeg4, noise: 0 };
        let partial = dir.join(format!(".long-{frames}.partial.avi"));
        spec.write(&partial).map_err(|e| e.to_string())?;
        std::fs::rename(&partial, &p).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    Ok(p)
}

/// A re-enactment recording with its annotation, for the training phase.
fn training_recording(dir: &Path) -> Result<PathBuf, String> {
    let r = deixis::synth::reenact::paper_dataset(1).swap_remove(60);
    let p = dir.join(format!("{}.scenario.json", r.scenario.name));
    deixis::fsutil::write_atomic(&p, r.scenario.to_json_pretty().as_bytes()).map_err(|e| format!("{}: {e}", p.display()))?;
    r.annotation.save(&deixis::annotation::doc::sidecar_path(&p)).map_err(|e| e.to_string())?;
    Ok(p)
}

/// Runs the benchmark on `video` (`seeks` random jumps, `play` frames).
pub fn long_run_bench(video: &Path, play: usize, seeks: usize, scratch: &Path) -> Result<LongRunBench, String> {
    let settings = Settings { layers: LayerSettings::all_on(), ..Settings::default() };
    let mut app = DeixisApp::on_sample(settings, 0);
    app.opened(open_path(video)?, 0);
    let h = Headless::new();
    let timeout = Duration::from_secs(120);
    let mut out = LongRunBench {
        video: video.display().to_string(),
        decoder: deixis::recording::video::Decoder::from_env().map_err(|e| e.to_string())?,
        ..Default::default()
    };
    out.video_bytes = std::fs::metadata(video).map(|m| m.len()).unwrap_or(0);
    let mut m = Meter::new();
    until_fresh(&h, &mut app, &mut m, timeout)?;
    let doc = app.doc.as_ref().ok_or("no recording")?;
    (out.frames, out.fps, out.width, out.height) = (doc.frames(), doc.info.fps, doc.info.width, doc.info.height);
    // Play: every frame in turn from the start.
    let n = play.min(out.frames.saturating_sub(1));
    for f in 1..=n {
        app.apply(DocumentCommand::GoTo(f));
        until_fresh(&h, &mut app, &mut m, timeout)?;
    }
    out.play = m.finish(n);
    out.scan = scan_phase(&h, &mut app, out.frames)?;
    out.seeks = seek_phase(&h, &mut app, out.frames, seeks, timeout)?;
    out.training = training_phase(&h, &mut app, scratch, timeout)?;
    let (rss, hwm) = resident_mib();
    out.rss_high_water_mib = hwm;
    out.rss_peak_mib = [out.play.rss_peak_mib, out.scan.phase.rss_peak_mib, out.seeks.phase.rss_peak_mib, out.training.rss_peak_mib, rss]
        .into_iter()
        .fold(0.0, f64::max);
    out.ui_ms_max =
        [out.play.ui_ms_max, out.scan.phase.ui_ms_max, out.seeks.phase.ui_ms_max, out.training.ui_ms_max].into_iter().fold(0.0, f64::max);
    Ok(out)
}

/// The whole timeline, restarted once by a parameter change.
fn scan_phase(h: &Headless, app: &mut DeixisApp, frames: usize) -> Result<ScanPhase, String> {
    let mut m = Meter::new();
    let restart_after = (frames / 20).clamp(1, 2000);
    let (mut last, mut progressive) = (0, 0);
    let mut before_change: Option<u64> = None;
    let mut restarted: Option<bool> = None;
    let mut final_start: Option<Instant> = None;
    let deadline = Instant::now() + Duration::from_secs(3 * 3600);
    loop {
        m.pass(h, app);
        let doc = app.doc.as_ref().ok_or("no recording")?;
        if let Some(scan) = doc.scan.as_ref() {
            if let Some(e) = &scan.error {
                return Err(format!("the timeline scan failed: {e}"));
            }
            let scanned = scan.scanned();
            progressive += usize::from(scanned > last);
            last = scanned;
            match before_change {
                None if scanned >= restart_after => {
                    before_change = Some(scan.generation);
                    let mut params = app.settings.params.clone();
                    params.skin.theta += 0.5;
                    app.apply(SettingsCommand::SetParams(Box::new(params)));
                    last = 0;
                }
                Some(g) if scan.generation > g => {
                    if restarted.is_none() {
                        restarted = Some(scanned < restart_after);
                        final_start = Some(Instant::now());
                    }
                    if scan.done {
                        break;
                    }
                }
                _ => {}
            }
        }
        if Instant::now() > deadline {
            break;
        }
        std::thread::sleep(Duration::from_millis(4));
    }
    let completed = app.doc.as_ref().and_then(|d| d.scan.as_ref()).is_some_and(|s| s.done && s.scanned() == frames);
    let seconds = final_start.map_or(0.0, |t| t.elapsed().as_secs_f64());
    Ok(ScanPhase {
        phase: m.finish(frames),
        frames_per_s: frames as f64 / seconds.max(1e-9),
        progressive_updates: progressive,
        restarted_on_param_change: restarted.unwrap_or(false),
        restart_after_frames: restart_after,
        completed,
    })
}

fn seek_phase(h: &Headless, app: &mut DeixisApp, frames: usize, seeks: usize, timeout: Duration) -> Result<SeekPhase, String> {
    let mut m = Meter::new();
    let mut rng = deixis::rng::Rng::new(11);
    let mut times = Vec::with_capacity(seeks);
    for _ in 0..seeks {
        let f = rng.below(frames);
        let t = Instant::now();
        app.apply(DocumentCommand::GoTo(f));
        until_fresh(h, app, &mut m, timeout)?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    Ok(SeekPhase {
        seek_ms_median: median(times.clone()),
        seek_ms_p90: quantile(&times, 0.9),
        seek_ms_max: quantile(&times, 1.0),
        phase: m.finish(seeks),
    })
}

/// Trains a GWR on an annotated re-enactment recording (30 epochs).
fn training_phase(h: &Headless, app: &mut DeixisApp, scratch: &Path, timeout: Duration) -> Result<Phase, String> {
    app.opened(open_path(&training_recording(scratch)?)?, 0);
    let mut m = Meter::new();
    until_fresh(h, app, &mut m, timeout)?;
    app.training.params.epochs = 30;
    app.apply(JobCommand::StartTraining);
    let end = Instant::now() + Duration::from_secs(1800);
    while app.training.running() {
        m.pass(h, app);
        if Instant::now() > end {
            return Err("the training did not end within 30 minutes".into());
        }
        std::thread::sleep(Duration::from_millis(4));
    }
    if app.training.model.is_none() {
        return Err(format!("the training gave no model: {}", app.training.status));
    }
    Ok(m.finish(app.training.history.len()))
}
