//! Timing the viewer end to end without a window: the app's own UI pass
//! (layout, commands, texture hand-over, tessellation) driven by a headless
//! egui context, with analysis and draw data made by the background threads
//! as in the app. GPU upload and rasterisation are not included. `long_run`
//! is the same on a long video, for memory and the longest UI pass.

pub mod long_run;

use std::path::Path;
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use egui::{Context, RawInput, Rect, Vec2};

use crate::command::{DocumentCommand, SettingsCommand};
use crate::jobs::open::{open_path, sample, Opened};
use crate::state::settings::Settings;
use crate::DeixisApp;
use deixis::overlay::layers::LayerSettings;
use deixis::stats::median;

/// What `deixis bench viewer` reports.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ViewerBench {
    pub recording: String,
    pub width: u32,
    pub height: u32,
    /// Median time from a parameter change to the end of the UI pass that
    /// draws its result on the current frame.
    pub param_change_ms_median: f64,
    pub param_change_ms_max: f64,
    /// Where a parameter change's time goes (medians of each part).
    pub param_change_split_ms_median: ChangeSplit,
    /// The parts of the slowest parameter change.
    pub param_change_split_ms_slowest: ChangeSplit,
    /// Playback with every layer on, every frame in turn, UI included.
    pub playback_fps: f64,
    pub playback_frames: usize,
    /// Where a played frame's time goes (medians of each part).
    pub playback_split_ms_median: ChangeSplit,
    /// One UI pass (all panels, all layers) with nothing new to show.
    pub ui_pass_ms_median: f64,
    /// Median time from releasing a skin-label stroke (Skin mode) to the end
    /// of the UI pass that draws the frame analysed with the taught model.
    pub stroke_to_redrawn_ms_median: f64,
    pub stroke_to_redrawn_ms_max: f64,
}

/// A parameter change from command to redrawn frame, in parts that add up
/// to the whole: the command reaching the worker and the worker taking in
/// the new parameters (tables made for them), the worker fetching the frame
/// (a synthetic recording renders it), the pipeline, the present step
/// (overlay primitives, mask images), the result waiting for the UI pass
/// that takes it (the wake-up, or the end of a pass that was running), that
/// UI pass (texture upload, drawing), and the rest (what none of these
/// covers). In playback the worker makes the next frame while one is drawn,
/// so there the worker's parts overlap the others: the wait counts from the
/// command, and the rest is often nothing.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct ChangeSplit {
    pub to_worker: f64,
    pub frame_fetch: f64,
    pub pipeline: f64,
    pub present: f64,
    pub wake_up: f64,
    pub ui_pass_drawing_it: f64,
    pub rest: f64,
}

impl ChangeSplit {
    /// The parts of one change sent at `sent` that took `total_ms`, from
    /// what was shown and the start and length of the pass that drew it.
    fn of(sent: Instant, total_ms: f64, shown: &crate::jobs::present::Presented, last_pass: (Instant, f64)) -> Self {
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        let pipeline = shown.analysis.times.total_ms();
        let frame_fetch = (shown.analysis_ms - pipeline).max(0.0);
        let worker_ms = shown.analysis_ms + shown.present_ms;
        let to_worker = (ms(shown.made_at.saturating_duration_since(sent)) - worker_ms).max(0.0);
        let wake_up = ms(last_pass.0.saturating_duration_since(shown.made_at.max(sent)));
        let known = to_worker + worker_ms + wake_up + last_pass.1;
        Self {
            to_worker,
            frame_fetch,
            pipeline,
            present: shown.present_ms,
            wake_up,
            ui_pass_drawing_it: last_pass.1,
            rest: (total_ms - known).max(0.0),
        }
    }

    /// The median of each part.
    fn medians(all: &[ChangeSplit]) -> Self {
        let m = |f: fn(&ChangeSplit) -> f64| median(all.iter().map(f).collect());
        Self {
            to_worker: m(|s| s.to_worker),
            frame_fetch: m(|s| s.frame_fetch),
            pipeline: m(|s| s.pipeline),
            present: m(|s| s.present),
            wake_up: m(|s| s.wake_up),
            ui_pass_drawing_it: m(|s| s.ui_pass_drawing_it),
            rest: m(|s| s.rest),
        }
    }
}

pub(super) struct Headless {
    ctx: Context,
    /// Set when something asked for an immediate repaint (the worker's
    /// wake-up), as eframe's event loop is woken.
    repaint: Arc<(Mutex<bool>, Condvar)>,
}

impl Headless {
    pub(super) fn new() -> Self {
        let ctx = Context::default();
        crate::install_fonts(&ctx);
        let repaint: Arc<(Mutex<bool>, Condvar)> = Arc::default();
        let woken = repaint.clone();
        ctx.set_request_repaint_callback(move |info| {
            if info.delay.is_zero() {
                let (flag, cv) = &*woken;
                if let Ok(mut f) = flag.lock() {
                    *f = true;
                    cv.notify_all();
                }
            }
        });
        Self { ctx, repaint }
    }

    /// Waits until an immediate repaint is asked for, at most `max`.
    fn wait_for_repaint(&self, max: Duration) {
        let (flag, cv) = &*self.repaint;
        let Ok(guard) = flag.lock() else { return };
        if let Ok((mut woken, _)) = cv.wait_timeout_while(guard, max, |woken| !*woken) {
            *woken = false;
        }
    }

    /// One UI pass and its tessellation, as eframe does per frame.
    pub(super) fn pass(&self, app: &mut DeixisApp) {
        let input = RawInput { screen_rect: Some(Rect::from_min_size(egui::Pos2::ZERO, Vec2::new(1400.0, 900.0))), ..Default::default() };
        let out = self.ctx.run_ui(input, |ui| app.ui_root(ui));
        let _ = self.ctx.tessellate(out.shapes, out.pixels_per_point);
    }

    /// Passes until the teach job is done and its model's frame is drawn.
    fn until_taught(&self, app: &mut DeixisApp, timeout: Duration) -> bool {
        let end = Instant::now() + timeout;
        while app.doc.as_ref().is_some_and(|d| d.teach.busy()) {
            self.pass(app);
            if Instant::now() > end {
                return false;
            }
            std::thread::sleep(Duration::from_micros(200));
        }
        self.until_fresh(app, end.saturating_duration_since(Instant::now()))
    }

    /// Passes until the requested frame with the current parameters is drawn.
    fn until_fresh(&self, app: &mut DeixisApp, timeout: Duration) -> bool {
        self.until_fresh_with(app, timeout, |h, app| h.pass(app))
    }

    /// [`Self::until_fresh`] after a command sent at `sent`: the time until
    /// the frame was drawn and where it went, or `None` when it was not in time.
    fn timed_until_fresh(&self, app: &mut DeixisApp, timeout: Duration, sent: Instant) -> Option<(f64, Option<ChangeSplit>)> {
        let mut last_pass = (sent, 0.0);
        let timed = |h: &Self, app: &mut DeixisApp| {
            let t = Instant::now();
            h.pass(app);
            last_pass = (t, t.elapsed().as_secs_f64() * 1e3);
        };
        if !self.until_fresh_with(app, timeout, timed) {
            return None;
        }
        let total = sent.elapsed().as_secs_f64() * 1e3;
        let split = app.doc.as_ref().and_then(|d| d.shown.as_ref()).map(|shown| ChangeSplit::of(sent, total, shown, last_pass));
        Some((total, split))
    }

    /// As [`Self::until_fresh`], each pass made by `pass` (which may time it).
    pub(super) fn until_fresh_with(&self, app: &mut DeixisApp, timeout: Duration, mut pass: impl FnMut(&Self, &mut DeixisApp)) -> bool {
        let end = Instant::now() + timeout;
        loop {
            pass(self, app);
            let fresh = app.doc.as_ref().is_some_and(|d| d.is_fresh() && d.shown.as_ref().is_some_and(|s| s.images.is_none()));
            if fresh {
                return true;
            }
            if Instant::now() > end {
                return false;
            }
            // As eframe: the next pass when the worker wakes the UI (or
            // after a while, for results that came without a wake-up).
            self.wait_for_repaint(Duration::from_millis(2));
        }
    }
}

/// The split of the change that took longest.
fn slowest(change_ms: &[f64], splits: &[ChangeSplit]) -> ChangeSplit {
    let i = (0..change_ms.len()).max_by(|&a, &b| change_ms[a].total_cmp(&change_ms[b]));
    i.and_then(|i| splits.get(i)).cloned().unwrap_or_default()
}

/// Runs the benchmark on `path` (default: the built-in sample) from frame
/// `start` (default: the first annotated pointing frame + 10).
pub fn viewer_bench(path: Option<&Path>, playback_frames: usize, changes: usize) -> Result<ViewerBench, String> {
    let settings = Settings { layers: LayerSettings::all_on(), ..Settings::default() };
    let (mut app, start) = match path {
        None => {
            let s = sample();
            let start = s.annotation.as_ref().and_then(|a| a.intervals.first()).map_or(0, |i| i.first + 10);
            (DeixisApp::on_sample(settings, start), start)
        }
        Some(p) => {
            let opened = open_path(p)?;
            let start = match &opened {
                Opened::Recording(r) => r.annotation.as_ref().and_then(|a| a.intervals.first()).map_or(0, |i| i.first + 10),
                Opened::Dataset { .. } | Opened::Live(_) => 0,
            };
            let mut app = DeixisApp::on_sample(settings, 0);
            app.opened(opened, start);
            (app, start)
        }
    };
    let h = Headless::new();
    let timeout = Duration::from_secs(60);
    if !h.until_fresh(&mut app, timeout) {
        return Err("the first frame did not arrive".into());
    }
    let doc = app.doc.as_ref().ok_or("no recording")?;
    let (recording, width, height, frames) = (doc.title.clone(), doc.info.width, doc.info.height, doc.frames());
    // Nothing new: the cost of drawing everything.
    let mut ui_ms = Vec::new();
    for _ in 0..30 {
        let t = Instant::now();
        h.pass(&mut app);
        ui_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    // Θ nudged back and forth: a re-run of the whole frame each time.
    let (mut change_ms, mut splits) = (Vec::new(), Vec::new());
    for k in 0..changes {
        let mut params = app.settings.params.clone();
        params.skin.theta = if k % 2 == 0 { 5.5 } else { 5.0 };
        let t = Instant::now();
        app.apply(SettingsCommand::SetParams(Box::new(params)));
        let (total, split) = h.timed_until_fresh(&mut app, timeout, t).ok_or("a parameter change was not drawn in time")?;
        change_ms.push(total);
        splits.push(split.unwrap_or_default());
    }
    // Skin mode: a not-skin stroke in a corner, then erased, alternately;
    // each is taught and the frame analysed again.
    app.view.annotate.skin_mode = true;
    let mut stroke_ms = Vec::new();
    for k in 0..changes {
        use crate::command::{DocumentCommand, StrokeStep};
        use deixis::annotation::skin_labels::Brush;
        app.view.annotate.brush = if k % 2 == 0 { Brush::NotSkin } else { Brush::Erase };
        app.view.annotate.brush_radius_px = 20.0;
        let at = deixis::geometry::Point::new(40.0, 40.0);
        app.apply(DocumentCommand::SkinStroke(StrokeStep::Begin));
        app.apply(DocumentCommand::SkinStroke(StrokeStep::Paint(at)));
        let t = Instant::now();
        app.apply(DocumentCommand::SkinStroke(StrokeStep::End));
        if !h.until_taught(&mut app, timeout) {
            return Err("a stroke was not taught and drawn in time".into());
        }
        stroke_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    app.view.annotate.skin_mode = false;
    // Playback, every frame in turn, from the start frame.
    let n = playback_frames.min(frames.saturating_sub(start + 1)).max(1);
    let t = Instant::now();
    let mut play_splits = Vec::new();
    for f in start + 1..=start + n {
        let t = Instant::now();
        app.apply(DocumentCommand::GoTo(f));
        let (_, split) = h.timed_until_fresh(&mut app, timeout, t).ok_or_else(|| format!("frame {f} was not drawn in time"))?;
        play_splits.extend(split);
    }
    let playback_fps = n as f64 / t.elapsed().as_secs_f64();
    Ok(ViewerBench {
        recording,
        width,
        height,
        param_change_ms_median: median(change_ms.clone()),
        param_change_ms_max: change_ms.iter().copied().fold(0.0, f64::max),
        param_change_split_ms_median: ChangeSplit::medians(&splits),
        param_change_split_ms_slowest: slowest(&change_ms, &splits),
        playback_fps,
        playback_frames: n,
        playback_split_ms_median: ChangeSplit::medians(&play_splits),
        ui_pass_ms_median: median(ui_ms),
        stroke_to_redrawn_ms_median: median(stroke_ms.clone()),
        stroke_to_redrawn_ms_max: stroke_ms.iter().copied().fold(0.0, f64::max),
    })
}
