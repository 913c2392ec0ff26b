//! The timeline scan: every frame of the recording analysed in order (with
//! tracking, as playback would) on a background thread, keeping only what
//! the timeline bands show. Restarted when parameters change. It yields to
//! the frame on screen: while the viewer waits for a frame or plays, the
//! scan waits between frames, so on two cores it does not halve playback
//! or delay a parameter change.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use deixis::jobs::background::at_low_priority;
use deixis::jobs::{Job, JobContext};
use deixis::pipeline::{Analyzer, Tracker};
use deixis::recording::Recording;

enum ScanMsg {
    Frame(usize, Result<FrameVerdict, String>),
    /// The recording gave this many frames.
    End(usize),
}

/// What the timeline shows of one frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameVerdict {
    pub pointing: bool,
    pub array_target: Option<String>,
    pub gwr_target: Option<String>,
    /// With a landmark hand source: whether the skin source (the paper's)
    /// disagrees on pointing or on the array's target in this frame.
    pub sources_disagree: Option<bool>,
}

pub struct Scan {
    pub generation: u64,
    pub verdicts: Vec<Option<FrameVerdict>>,
    pub done: bool,
    pub error: Option<String>,
    /// Frames that could not be read (image folders go on past them).
    pub unreadable: Vec<usize>,
    /// Stopped by the user before the end.
    pub cancelled: bool,
    images: bool,
    /// `None` when no thread could be made (`error` says so).
    job: Option<Job<ScanMsg>>,
    /// Set while the viewer waits for a frame or plays: the scan waits.
    paused: Arc<AtomicBool>,
}

/// How often a paused scan looks whether it may go on.
const PAUSE_POLL: Duration = Duration::from_millis(1);

impl Scan {
    pub fn start(recording: Arc<dyn Recording>, analyzer: Analyzer, generation: u64, wake: deixis::worker::Wake) -> Self {
        let frames = recording.info().frames;
        // In an image folder each frame is its own file: one that cannot be
        // read is marked and the scan goes on. A video that fails has ended.
        let images = recording.info().backend == deixis::recording::Backend::Images;
        let paused = Arc::new(AtomicBool::new(false));
        let wait_while_paused = paused.clone();
        let spawned = Job::try_spawn("deixis-scan", frames, wake, move |cx| {
            at_low_priority("deixis-scan-work", || scan_frames(recording.as_ref(), analyzer, images, &wait_while_paused, &cx))
        });
        let (job, error) = match spawned {
            Ok(job) => (Some(job), None),
            Err(e) => (None, Some(format!("cannot start the timeline scan: {e}"))),
        };
        Self {
            generation,
            verdicts: vec![None; frames],
            done: error.is_some(),
            error,
            unreadable: Vec::new(),
            cancelled: false,
            images,
            job,
            paused,
        }
    }

    /// Holds the scan between frames (`true`) or lets it go on.
    pub fn set_paused(&self, paused: bool) {
        self.paused.store(paused, Ordering::Relaxed);
    }

    /// Takes in what arrived; true when something did.
    pub fn update(&mut self) -> bool {
        let mut any = false;
        for msg in self.job.as_ref().map(Job::poll).unwrap_or_default() {
            any = true;
            match msg {
                ScanMsg::Frame(n, Ok(v)) => {
                    if let Some(slot) = self.verdicts.get_mut(n) {
                        *slot = Some(v);
                    }
                }
                ScanMsg::Frame(n, Err(e)) if self.images => {
                    self.unreadable.push(n);
                    if self.error.is_none() {
                        self.error = Some(format!("frame {n} cannot be read (marked on the timeline; the other frames go on): {e}"));
                    }
                }
                ScanMsg::Frame(n, Err(e)) => {
                    self.error = Some(format!("timeline stopped at frame {n}: {e}"));
                    self.done = true;
                }
                ScanMsg::End(seen) => {
                    if seen < self.verdicts.len() {
                        self.error = Some(format!("the recording ends after {seen} of its {} frames", self.verdicts.len()));
                    }
                    self.done = true;
                }
            }
        }
        any
    }

    /// Stops the scan where it is; the frames scanned so far stay shown.
    pub fn cancel(&mut self) {
        if let Some(j) = &self.job {
            j.cancel();
        }
        self.update();
        if !self.done {
            self.done = true;
            self.cancelled = true;
        }
    }

    pub fn scanned(&self) -> usize {
        self.verdicts.iter().filter(|v| v.is_some()).count()
    }
}

/// The scan's body: every frame analysed in turn and reported, waiting
/// while `paused` and ending when cancelled.
fn scan_frames(recording: &dyn Recording, mut analyzer: Analyzer, images: bool, paused: &AtomicBool, cx: &JobContext<ScanMsg>) {
    let frames = recording.info().frames;
    // A failure shows on every frame (`landmark_error`).
    let _ = analyzer.ensure_hand_models();
    // The paper's skin source beside a landmark one, for the disagreement band.
    let mut skin_only = analyzer.params().hand.source.uses_landmarks().then(|| {
        let mut p = analyzer.params().clone();
        p.hand.source = deixis::vision::landmarks::HandSource::Skin;
        let mut a = analyzer.clone();
        a.set_params(p);
        (a, Tracker::new())
    });
    let mut tracker = Tracker::new();
    let mut seen = 0;
    for (n, img) in recording.frames(0..frames) {
        seen = n + 1;
        while paused.load(Ordering::Relaxed) && !cx.cancel.load(Ordering::Relaxed) {
            std::thread::sleep(PAUSE_POLL);
        }
        if cx.cancel.load(Ordering::Relaxed) {
            return;
        }
        let v = img.map_err(|e| e.to_string()).map(|img| {
            let fa = tracker.step(&analyzer, &img);
            let pointing = fa.hand.as_ref().is_some_and(|h| h.pointing);
            let array_target = fa.array.and_then(|a| a.target);
            let sources_disagree = skin_only.as_mut().map(|(a, t)| {
                let other = t.step(a, &img);
                other.hand.as_ref().is_some_and(|h| h.pointing) != pointing || other.array.and_then(|a| a.target) != array_target
            });
            FrameVerdict { pointing, array_target, gwr_target: fa.gwr.and_then(|g| g.target), sources_disagree }
        });
        let failed = v.is_err() && !images;
        cx.frames_done.store(seen, Ordering::Relaxed);
        if !(cx.send_quiet)(ScanMsg::Frame(n, v)) || failed {
            (cx.wake)();
            return;
        }
        if n % 16 == 15 {
            (cx.wake)();
        }
    }
    (cx.send)(ScanMsg::End(seen));
}

#[cfg(test)]
mod tests {
    use super::*;
    use deixis::params::Params;
    use deixis::recording::synthetic::SyntheticRecording;
    use deixis::synth::reenact::paper_dataset;
    use std::time::{Duration, Instant};

    fn scan_of(rec: Arc<dyn Recording>) -> Scan {
        Scan::start(rec, Analyzer::new(Params::default(), deixis::vision::skin::builtin_model()), 0, Arc::new(|| {}))
    }

    /// Recording 60 of the re-enactment, as it is.
    fn recording() -> Arc<dyn Recording> {
        Arc::new(SyntheticRecording::new(paper_dataset(1).remove(60).scenario, "t"))
    }

    /// Takes in results until the scan is done (at most two minutes).
    fn until_done(scan: &mut Scan) {
        let t = Instant::now();
        while !scan.done && t.elapsed() < Duration::from_secs(120) {
            scan.update();
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    #[test]
    fn scans_every_frame_and_marks_targets_inside_the_annotated_intervals() {
        let r = paper_dataset(1).remove(60);
        let mut scenario = r.scenario;
        let iv = r.annotation.intervals[0].clone();
        scenario.frames = iv.last + 20;
        let rec: Arc<dyn Recording> = Arc::new(SyntheticRecording::new(scenario, "t"));
        let mut scan = scan_of(rec);
        until_done(&mut scan);
        assert!(scan.done && scan.error.is_none(), "{:?}", scan.error);
        assert_eq!(scan.scanned(), iv.last + 20);
        let mid = scan.verdicts[(iv.first + iv.last) / 2].clone().unwrap();
        assert_eq!(mid.array_target.as_deref(), Some(iv.object.as_str()));
        assert!(scan.verdicts[0].as_ref().unwrap().array_target.is_none());
    }

    #[test]
    fn a_paused_scan_waits_between_frames_and_goes_on_when_let() {
        let rec = recording();
        let frames = rec.info().frames;
        let mut scan = scan_of(rec);
        scan.set_paused(true);
        std::thread::sleep(Duration::from_millis(300));
        scan.update();
        let held = scan.scanned();
        assert!(held <= 1, "{held} frames scanned while paused");
        scan.set_paused(false);
        until_done(&mut scan);
        assert_eq!(scan.scanned(), frames, "the scan went on when let");
        // A paused scan can still be cancelled.
        let mut scan = scan_of(recording());
        scan.set_paused(true);
        scan.cancel();
        assert!(scan.done && scan.cancelled);
    }

    #[test]
    fn a_cancelled_scan_stops_and_keeps_what_it_has() {
        let rec = recording();
        let frames = rec.info().frames;
        let mut scan = scan_of(rec);
        let t = Instant::now();
        while scan.scanned() < 5 && t.elapsed() < Duration::from_secs(60) {
            scan.update();
            std::thread::sleep(Duration::from_millis(5));
        }
        scan.cancel();
        let at = scan.scanned();
        assert!(scan.done && scan.cancelled && at >= 5 && at < frames, "{at} of {frames}");
        std::thread::sleep(Duration::from_millis(300));
        scan.update();
        assert!(scan.scanned() <= at + 1, "the scan went on after cancel: {} after {at}", scan.scanned());
        assert!(scan.error.is_none());
    }
}
