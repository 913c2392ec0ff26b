//! The analysis worker of a live source, for the viewer: it analyses each
//! frame as it arrives (tracking the hand), hands it to the receiver's
//! present step with the frame's arrival time (the receiver measures the
//! latency up to its display), and keeps a status the UI reads (frames per
//! second analysed, dropped, recording). Paused, it keeps the last frame
//! and re-analyses it when parameters change; capture runs on.

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::capture::lock;
use super::{LiveCapture, LiveCounts, LiveInfo, Next};
use crate::gwr::model_file::GwrModel;
use crate::params::Params;
use crate::pipeline::{Analyzer, Tracker};
use crate::vision::skin::SkinModel;
use crate::worker::{Analysed, Event, Present, Wake};

pub enum LiveCommand {
    SetParams(Box<Params>),
    SetSkin(SkinModel),
    SetGwr(Option<Arc<GwrModel>>),
    /// Freezes the view on the last frame (capture goes on, dropping).
    Pause(bool),
    StartRecording(PathBuf),
    StopRecording,
    /// Opens the source again after it ended.
    Reconnect,
}

/// One frame's result, with when its last byte arrived (`None` for the
/// frozen frame analysed again), so the receiver can measure capture to
/// display.
pub struct LiveOut<T> {
    pub value: T,
    pub captured_at: Option<Instant>,
}

/// What the UI shows of a live session.
#[derive(Clone, Debug, Default)]
pub struct LiveStatus {
    pub info: Option<LiveInfo>,
    pub counts: LiveCounts,
    /// Frames analysed per second, over the last second or so.
    pub analysed_fps: f64,
    pub paused: bool,
    /// Why the source ended, while it is gone.
    pub ended: Option<String>,
    /// Frames analysed but never taken by the receiver, because a newer one
    /// was ready first (a display slower than the analysis).
    pub superseded: usize,
    /// The file being recorded.
    pub recording: Option<PathBuf>,
    /// A recording that stopped: its file, or why it failed. Taken by the UI.
    pub recorded: Option<Result<PathBuf, String>>,
}

/// What the worker hands over: failures in order, and only the newest
/// frame (a receiver that shows the newest frame has no use for older ones,
/// and an unbounded queue would lag and grow behind a slow display).
struct Mailbox<T> {
    events: Mutex<VecDeque<Event<LiveOut<T>>>>,
    arrived: Condvar,
}

impl<T> Mailbox<T> {
    /// Posts `e`; whether it replaced a frame not yet taken.
    fn post(&self, e: Event<LiveOut<T>>) -> bool {
        let mut q = lock(&self.events);
        let before = q.len();
        if matches!(e, Event::Ready(_)) {
            q.retain(|old| !matches!(old, Event::Ready(_)));
        }
        let replaced = q.len() < before;
        q.push_back(e);
        self.arrived.notify_all();
        replaced
    }

    fn take_all(&self) -> Vec<Event<LiveOut<T>>> {
        lock(&self.events).drain(..).collect()
    }

    fn wait(&self, timeout: Duration) -> Option<Event<LiveOut<T>>> {
        let q = lock(&self.events);
        let (mut q, _) = self.arrived.wait_timeout_while(q, timeout, |q| q.is_empty()).unwrap_or_else(|e| e.into_inner());
        q.pop_front()
    }
}

pub struct LiveWorker<T> {
    commands: Option<Sender<LiveCommand>>,
    mailbox: Arc<Mailbox<T>>,
    status: Arc<Mutex<LiveStatus>>,
    thread: Option<JoinHandle<()>>,
}

impl<T: Send + 'static> LiveWorker<T> {
    pub fn spawn(capture: LiveCapture, analyzer: Analyzer, present: Present<T>, wake: Wake) -> Self {
        let (commands, inbox) = channel();
        let mailbox = Arc::new(Mailbox { events: Mutex::default(), arrived: Condvar::new() });
        let status = Arc::new(Mutex::new(LiveStatus { info: Some(capture.info().clone()), ..Default::default() }));
        let s = status.clone();
        let w = Worker {
            capture,
            analyzer,
            present,
            wake,
            mailbox: mailbox.clone(),
            status: s,
            generation: 0,
            tracker: Tracker::new(),
            last: None,
        };
        let thread = std::thread::Builder::new().name("deixis-live".into()).spawn(move || w.run(inbox)).ok();
        LiveWorker { commands: Some(commands), mailbox, status, thread }
    }

    pub fn send(&self, c: LiveCommand) -> bool {
        self.commands.as_ref().is_some_and(|s| s.send(c).is_ok())
    }

    pub fn poll(&self) -> Vec<Event<LiveOut<T>>> {
        self.mailbox.take_all()
    }

    pub fn wait(&self, timeout: Duration) -> Option<Event<LiveOut<T>>> {
        self.mailbox.wait(timeout)
    }

    pub fn status(&self) -> LiveStatus {
        lock(&self.status).clone()
    }

    /// The stopped recording's file or error, once.
    pub fn take_recorded(&self) -> Option<Result<PathBuf, String>> {
        lock(&self.status).recorded.take()
    }
}

impl<T> Drop for LiveWorker<T> {
    fn drop(&mut self) {
        self.commands.take();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

struct Worker<T> {
    capture: LiveCapture,
    analyzer: Analyzer,
    present: Present<T>,
    wake: Wake,
    mailbox: Arc<Mailbox<T>>,
    status: Arc<Mutex<LiveStatus>>,
    generation: u64,
    tracker: Tracker,
    /// The last frame analysed: its index, image and analysis (a parameter
    /// change that leaves the objects alone reuses its objects stage).
    last: Option<(usize, Arc<image::RgbImage>, Arc<crate::pipeline::FrameAnalysis>)>,
}

/// How long the loop waits for a frame before it looks at commands again.
const TICK: Duration = Duration::from_millis(20);

impl<T> Worker<T> {
    fn run(mut self, inbox: Receiver<LiveCommand>) {
        let mut recent: std::collections::VecDeque<Instant> = Default::default();
        loop {
            let mut changed = false;
            loop {
                match inbox.try_recv() {
                    Ok(c) => changed |= self.apply(c),
                    Err(std::sync::mpsc::TryRecvError::Empty) => break,
                    Err(std::sync::mpsc::TryRecvError::Disconnected) => return,
                }
            }
            let (paused, ended) = {
                let s = lock(&self.status);
                (s.paused, s.ended.is_some())
            };
            if paused || ended {
                // Capture goes on (and drops) while the view is frozen.
                lock(&self.status).counts = self.capture.counts();
                if changed {
                    self.reanalyse_last();
                }
                match inbox.recv_timeout(TICK) {
                    Ok(c) => {
                        if self.apply(c) {
                            self.reanalyse_last();
                        }
                    }
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => return,
                }
                continue;
            }
            // The receiver going away shows as the command channel closing.
            match self.capture.next(TICK) {
                Next::Frame(f) => {
                    let now = Instant::now();
                    recent.push_back(now);
                    while recent.front().is_some_and(|t| now.duration_since(*t) > Duration::from_secs(1)) {
                        recent.pop_front();
                    }
                    let fps = if recent.len() > 1 {
                        (recent.len() - 1) as f64 / now.duration_since(recent[0]).as_secs_f64().max(1e-3)
                    } else {
                        0.0
                    };
                    let analysed = self.analyse(f.index, f.image);
                    let mut s = lock(&self.status);
                    s.analysed_fps = fps;
                    s.counts = self.capture.counts();
                    drop(s);
                    let value = (self.present)(analysed, &self.analyzer);
                    self.emit(Event::Ready(LiveOut { value, captured_at: Some(f.captured_at) }));
                }
                Next::Ended(why) => {
                    // A recording of a source that is gone is finished and kept.
                    let recorded = self.capture.stop_recording().map(|r| r.map_err(|e| e.to_string()));
                    let mut s = lock(&self.status);
                    s.ended = Some(why.clone());
                    if recorded.is_some() {
                        (s.recording, s.recorded) = (None, recorded);
                    }
                    drop(s);
                    let frame = self.last.as_ref().map_or(0, |l| l.0);
                    self.emit(Event::Failed { frame, message: format!("{}: {why}", self.capture.spec().text) });
                }
                Next::Waiting => {}
            }
        }
    }

    /// Applies one command; whether the analysis changed.
    fn apply(&mut self, c: LiveCommand) -> bool {
        match c {
            LiveCommand::SetParams(p) => {
                self.analyzer.set_params(*p);
                let _ = self.analyzer.ensure_hand_models();
            }
            LiveCommand::SetSkin(m) => self.analyzer.set_skin_model(m),
            LiveCommand::SetGwr(g) => self.analyzer = self.analyzer.clone().with_gwr(g),
            LiveCommand::Pause(p) => {
                lock(&self.status).paused = p;
                return false;
            }
            LiveCommand::StartRecording(path) => {
                let r = self.capture.start_recording(&path);
                let mut s = lock(&self.status);
                match r {
                    Ok(()) => s.recording = Some(path),
                    Err(e) => s.recorded = Some(Err(e.to_string())),
                }
                return false;
            }
            LiveCommand::StopRecording => {
                let done = self.capture.stop_recording().map(|r| r.map_err(|e| e.to_string()));
                let mut s = lock(&self.status);
                s.recording = None;
                s.recorded = done;
                return false;
            }
            LiveCommand::Reconnect => {
                // The old capture's recording ends here, and is kept.
                if let Some(r) = self.capture.stop_recording() {
                    let mut s = lock(&self.status);
                    (s.recording, s.recorded) = (None, Some(r.map_err(|e| e.to_string())));
                }
                match LiveCapture::start(self.capture.spec(), self.capture.options().clone()) {
                    Ok(c) => {
                        self.capture = c;
                        self.tracker = Tracker::new();
                        let mut s = lock(&self.status);
                        s.ended = None;
                        s.info = Some(self.capture.info().clone());
                    }
                    Err(e) => {
                        let frame = self.last.as_ref().map_or(0, |l| l.0);
                        self.emit(Event::Failed { frame, message: e.to_string() });
                    }
                }
                return false;
            }
        }
        self.generation += 1;
        true
    }

    fn analyse(&mut self, index: usize, image: Arc<image::RgbImage>) -> Analysed {
        let t = Instant::now();
        let analysis = Arc::new(self.tracker.step(&self.analyzer, &image));
        self.last = Some((index, image.clone(), analysis.clone()));
        Analysed { frame: index, generation: self.generation, image, analysis, elapsed_ms: t.elapsed().as_secs_f64() * 1e3 }
    }

    /// The frozen frame analysed with the current parameters.
    fn reanalyse_last(&mut self) {
        let Some((index, image, earlier)) = self.last.clone() else { return };
        let t = Instant::now();
        let ctx = crate::pipeline::FrameContext { same_frame: Some(&earlier), ..Default::default() };
        let analysis = Arc::new(self.analyzer.analyze_in(&image, &ctx));
        self.last = Some((index, image.clone(), analysis.clone()));
        let a = Analysed { frame: index, generation: self.generation, image, analysis, elapsed_ms: t.elapsed().as_secs_f64() * 1e3 };
        let value = (self.present)(a, &self.analyzer);
        self.emit(Event::Ready(LiveOut { value, captured_at: None }));
    }

    fn emit(&self, e: Event<LiveOut<T>>) {
        if self.mailbox.post(e) {
            lock(&self.status).superseded += 1;
        }
        (self.wake)();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::live::{CaptureOptions, LiveSpec};

    fn worker(spec: &str) -> LiveWorker<Analysed> {
        let cap = LiveCapture::start(&LiveSpec::parse(spec).unwrap(), CaptureOptions::default()).expect("ffmpeg runs");
        let analyzer = Analyzer::new(Params::default(), crate::vision::skin::builtin_model());
        LiveWorker::spawn(cap, analyzer, Box::new(|a, _| a), Arc::new(|| {}))
    }

    fn ready(w: &LiveWorker<Analysed>) -> Analysed {
        match w.wait(Duration::from_secs(10)) {
            Some(Event::Ready(a)) => a.value,
            Some(Event::Failed { message, .. }) => panic!("{message}"),
            None => panic!("no frame"),
        }
    }

    #[test]
    fn frames_arrive_pause_freezes_and_a_change_reanalyses_the_frozen_frame() {
        let w = worker("lavfi:testsrc2=size=160x120:rate=30");
        let first = ready(&w).frame;
        let mut later = first;
        for _ in 0..5 {
            later = ready(&w).frame;
        }
        assert!(later > first);
        w.send(LiveCommand::Pause(true));
        std::thread::sleep(Duration::from_millis(100));
        while w.wait(Duration::from_millis(50)).is_some() {}
        assert!(w.wait(Duration::from_millis(300)).is_none(), "paused: no new frames");
        let mut p = Params::default();
        p.skin.theta = 1e6;
        w.send(LiveCommand::SetParams(Box::new(p)));
        let frozen = ready(&w);
        assert_eq!(frozen.generation, 1, "the frozen frame with the new parameters");
        w.send(LiveCommand::Pause(false));
        assert!(ready(&w).frame > frozen.frame, "live again");
        let s = w.status();
        assert!(s.counts.captured > 5 && s.analysed_fps > 0.0, "{s:?}");
    }

    #[test]
    fn a_receiver_slower_than_the_analysis_is_handed_the_newest_frame_only() {
        let w = worker("lavfi:testsrc2=size=64x48:rate=30");
        // Nobody takes frames: wait (however loaded the machine) until
        // several were replaced by newer ones.
        let end = Instant::now() + Duration::from_secs(30);
        while w.status().superseded < 5 {
            assert!(Instant::now() < end, "frames are analysed: {:?}", w.status());
            std::thread::sleep(Duration::from_millis(20));
        }
        let events = w.poll();
        assert_eq!(events.len(), 1, "one frame waits: the newest");
        let Some(Event::Ready(newest)) = events.first() else { panic!("a frame") };
        assert!(newest.value.frame >= 5, "frame {}", newest.value.frame);
    }

    #[test]
    fn a_source_that_ends_is_a_message_and_reconnect_opens_it_again() {
        let w = worker("lavfi:testsrc2=size=64x48:rate=30:duration=0.3");
        let why = loop {
            match w.wait(Duration::from_secs(10)) {
                Some(Event::Ready(_)) => continue,
                Some(Event::Failed { message, .. }) => break message,
                None => panic!("the source should end"),
            }
        };
        assert!(why.contains("the source ended"), "{why}");
        assert!(w.status().ended.is_some());
        w.send(LiveCommand::Reconnect);
        assert_eq!(ready(&w).frame, 0, "counting starts again");
    }
}
