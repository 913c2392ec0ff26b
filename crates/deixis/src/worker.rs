//! Analysis off the UI thread: a worker that owns a recording and an
//! analyser, answers "show frame N" with the frame and its analysis, keeps a
//! bounded cache of results, and decodes the next frames while idle. While
//! frames are asked for in turn (playback), it analyses and presents the
//! next one as soon as it has sent one, so the receiver draws a frame while
//! the next is made. The viewer sends commands and draws whatever results
//! arrive; it never waits.
//!
//! Results carry the parameter generation they were computed with, so a
//! result for parameters that changed since is recognisable as stale.

use std::collections::VecDeque;
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError, Sender, TryRecvError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use image::RgbImage;

use crate::gwr::model_file::GwrModel;
use crate::params::Params;
use crate::pipeline::{Analyzer, FrameAnalysis, FrameContext, ObjectsMemory};
use crate::recording::Recording;
use crate::vision::skin::SkinModel;

/// What the worker is asked to do.
pub enum Command {
    /// Analyse frame N (a newer `Show` replaces an older one not yet started).
    Show(usize),
    SetParams(Box<Params>),
    SetSkin(SkinModel),
    SetGwr(Option<Arc<GwrModel>>),
}

/// One analysed frame.
#[derive(Clone)]
pub struct Analysed {
    pub frame: usize,
    /// Parameter generation: increases with every parameter or model change.
    pub generation: u64,
    pub image: Arc<RgbImage>,
    pub analysis: Arc<FrameAnalysis>,
    pub elapsed_ms: f64,
}

/// What the worker reports: `T` is an analysed frame, or what the
/// worker's [`Present`] step made of it.
pub enum Event<T = Analysed> {
    Ready(T),
    /// The frame could not be read; the message names the file and frame.
    Failed {
        frame: usize,
        message: String,
    },
}

/// Frames decoded ahead of the last one shown, while nothing else is asked.
const PREFETCH: usize = 8;
/// Results kept for quick stepping back and forth.
const RESULT_CACHE: usize = 32;

/// Called after every event (a viewer's repaint request).
pub type Wake = Arc<dyn Fn() + Send + Sync>;

/// Turns each analysed frame into what the receiver wants, on the worker's
/// thread with its current analyser (the viewer builds its draw data here).
pub type Present<T> = Box<dyn FnMut(Analysed, &Analyzer) -> T + Send>;

/// Threads the worker analyses a frame on: all cores but one, which the
/// receiver (the viewer's UI thread) keeps. With one thread the stages'
/// row passes run on it directly ([`crate::vision::rows::zip_rows`]): on a
/// 2-core machine the global pool's hand-offs between the worker and two
/// pool threads made a frame slower than one core alone (1.2–1.7 against
/// 0.9–1.1 ms) and put more thread wake-ups in each parameter change.
pub fn analysis_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().saturating_sub(1).max(1))
}

pub struct AnalysisWorker<T = Analysed> {
    commands: Option<Sender<Command>>,
    events: Receiver<Event<T>>,
    thread: Option<JoinHandle<()>>,
}

impl AnalysisWorker {
    /// A worker reporting the analysed frames themselves.
    pub fn spawn(recording: Arc<dyn Recording>, analyzer: Analyzer) -> Self {
        Self::spawn_with(recording, analyzer, Box::new(|a, _| a), Arc::new(|| {}))
    }
}

impl<T: Send + 'static> AnalysisWorker<T> {
    /// A worker reporting `present(frame)` for every analysed frame, calling
    /// `wake` after each event.
    pub fn spawn_with(recording: Arc<dyn Recording>, mut analyzer: Analyzer, present: Present<T>, wake: Wake) -> Self {
        // A failure is reported on every frame (`landmark_error`).
        let _ = analyzer.ensure_hand_models();
        let (commands, inbox) = channel();
        let (outbox, events) = channel();
        let worker = Worker {
            recording,
            analyzer,
            generation: 0,
            results: VecDeque::new(),
            outbox,
            present,
            wake,
            last_analysed: None,
            objects: ObjectsMemory::default(),
        };
        let threads = analysis_threads();
        let run = move || match rayon::ThreadPoolBuilder::new().num_threads(threads).thread_name(|i| format!("deixis-analysis-{i}")).build()
        {
            Ok(pool) => pool.install(|| worker.run(inbox)),
            Err(_) => worker.run(inbox),
        };
        let thread = std::thread::Builder::new().name("deixis-analysis".into()).spawn(run).ok();
        Self { commands: Some(commands), events, thread }
    }

    /// Sends a command; false when the worker has stopped.
    pub fn send(&self, c: Command) -> bool {
        self.commands.as_ref().is_some_and(|s| s.send(c).is_ok())
    }

    /// Every event that has arrived, without waiting.
    pub fn poll(&self) -> Vec<Event<T>> {
        self.events.try_iter().collect()
    }

    /// Waits up to `timeout` for the next event (for tests and scripts).
    pub fn wait(&self, timeout: Duration) -> Option<Event<T>> {
        self.events.recv_timeout(timeout).ok()
    }
}

impl<T> Drop for AnalysisWorker<T> {
    fn drop(&mut self) {
        // Closing the channel ends the worker's loop.
        self.commands.take();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

struct Worker<T> {
    recording: Arc<dyn Recording>,
    analyzer: Analyzer,
    generation: u64,
    results: VecDeque<Analysed>,
    outbox: Sender<Event<T>>,
    present: Present<T>,
    wake: Wake,
    /// The last frame analysed, its image and analysis: a parameter change
    /// analyses that image again (the recording's cache, shared with the
    /// timeline scan, may have let it go) and, when the objects' parameters
    /// stayed, reuses its objects stage.
    last_analysed: Option<LastAnalysed>,
    /// The objects stage's memory of the last frame analysed (any frame:
    /// only what differs from it is remade).
    objects: ObjectsMemory,
}

struct LastAnalysed {
    frame: usize,
    image: Arc<RgbImage>,
    analysis: Arc<FrameAnalysis>,
}

/// The next frame of a playback, presented before it was asked for.
struct Ahead<T> {
    frame: usize,
    generation: u64,
    event: Event<T>,
}

impl<T> Worker<T> {
    fn run(mut self, inbox: Receiver<Command>) {
        let mut prefetch_from: Option<usize> = None;
        let (mut last_shown, mut ahead, mut pending): (Option<usize>, Option<Ahead<T>>, Option<Command>) = (None, None, None);
        loop {
            let first = match pending.take().map_or_else(|| inbox.recv_timeout(Duration::from_millis(20)), Ok) {
                Ok(c) => c,
                Err(RecvTimeoutError::Timeout) => {
                    prefetch_from = prefetch_from.and_then(|n| self.prefetch_one(n));
                    continue;
                }
                Err(RecvTimeoutError::Disconnected) => return,
            };
            // Apply everything queued; only the newest Show counts.
            let mut show = None;
            for c in std::iter::once(first).chain(inbox.try_iter()) {
                match c {
                    Command::Show(n) => show = Some(n),
                    Command::SetParams(p) => self.changed(|a| {
                        a.set_params(*p);
                        // A failure is reported on every frame (`landmark_error`).
                        let _ = a.ensure_hand_models();
                    }),
                    Command::SetSkin(s) => self.changed(|a| a.set_skin_model(s)),
                    Command::SetGwr(g) => self.changed(|a| *a = a.clone().with_gwr(g)),
                }
            }
            let Some(n) = show else { continue };
            let event = match ahead.take() {
                Some(a) if a.frame == n && a.generation == self.generation => a.event,
                _ => self.presented(n),
            };
            prefetch_from = matches!(event, Event::Ready(_)).then_some(n + 1);
            if self.outbox.send(event).is_err() {
                return;
            }
            (self.wake)();
            // Frames asked in turn: make the next one now, unless a command waits.
            let playing = last_shown.is_some_and(|l| l + 1 == n) && n + 1 < self.recording.info().frames;
            last_shown = Some(n);
            if playing {
                match inbox.try_recv() {
                    Ok(c) => pending = Some(c),
                    Err(TryRecvError::Empty) => {
                        ahead = Some(Ahead { frame: n + 1, generation: self.generation, event: self.presented(n + 1) })
                    }
                    Err(TryRecvError::Disconnected) => return,
                }
            }
        }
    }

    /// Frame `n` analysed and presented.
    fn presented(&mut self, n: usize) -> Event<T> {
        match self.analyse(n) {
            Event::Ready(a) => Event::Ready((self.present)(a, &self.analyzer)),
            Event::Failed { frame, message } => Event::Failed { frame, message },
        }
    }

    fn changed(&mut self, f: impl FnOnce(&mut Analyzer)) {
        f(&mut self.analyzer);
        self.generation += 1;
        self.results.clear();
    }

    fn cached(&self, n: usize) -> Option<&Analysed> {
        self.results.iter().find(|r| r.frame == n && r.generation == self.generation)
    }

    /// Frame `n` analysed, tracking from frame n − 1 when that is known.
    fn analyse(&mut self, n: usize) -> Event {
        if let Some(r) = self.cached(n) {
            return Event::Ready(r.clone());
        }
        let t = Instant::now();
        let same = self.last_analysed.as_ref().filter(|l| l.frame == n);
        let image = match same.map_or_else(|| self.recording.frame(n), |l| Ok(l.image.clone())) {
            Ok(img) => img,
            Err(e) => return Event::Failed { frame: n, message: e.to_string() },
        };
        let previous = n.checked_sub(1).and_then(|p| self.cached(p)).map(|r| r.analysis.clone());
        let last_boxes: Vec<[u32; 4]> = previous.as_ref().map_or_else(Vec::new, |a| a.hands.iter().map(|h| h.hand.bbox).collect());
        let ctx = FrameContext {
            last_hand_boxes: &last_boxes,
            previous_skin: previous.as_ref().and_then(|a| a.adapted_skin.as_deref()),
            previous_landmarks: previous.as_ref().map_or(&[], |a| a.landmarks.as_slice()),
            frame_index: n,
            same_frame: same.map(|l| l.analysis.as_ref()),
            ..Default::default()
        };
        let analysis = Arc::new(self.analyzer.analyze_remembering(&image, &ctx, Some(&mut self.objects)));
        self.last_analysed = Some(LastAnalysed { frame: n, image: image.clone(), analysis: analysis.clone() });
        let r = Analysed { frame: n, generation: self.generation, image, analysis, elapsed_ms: t.elapsed().as_secs_f64() * 1e3 };
        self.results.push_front(r.clone());
        self.results.truncate(RESULT_CACHE);
        Event::Ready(r)
    }

    /// Decodes frame `n` into the recording's cache; the next frame to
    /// prefetch, or `None` when done.
    fn prefetch_one(&self, n: usize) -> Option<usize> {
        let shown = self.results.front().map_or(0, |r| r.frame);
        if n >= self.recording.info().frames || n > shown + PREFETCH {
            return None;
        }
        self.recording.frame(n).ok().map(|_| n + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recording::synthetic::SyntheticRecording;
    use crate::synth::reenact::paper_dataset;

    fn worker() -> AnalysisWorker {
        let r = paper_dataset(1).remove(20);
        let rec: Arc<dyn Recording> = Arc::new(SyntheticRecording::new(r.scenario, "test"));
        AnalysisWorker::spawn(rec, Analyzer::new(Params::default(), crate::vision::skin::builtin_model()))
    }

    fn ready(w: &AnalysisWorker) -> Analysed {
        match w.wait(Duration::from_secs(30)) {
            Some(Event::Ready(a)) => a,
            Some(Event::Failed { message, .. }) => panic!("{message}"),
            None => panic!("no answer"),
        }
    }

    #[test]
    fn answers_frames_and_marks_parameter_generations() {
        let w = worker();
        let frame = paper_dataset(1)[20].annotation.intervals[0].first + 5;
        assert!(w.send(Command::Show(frame)));
        let a = ready(&w);
        assert_eq!((a.frame, a.generation), (frame, 0));
        assert!(a.analysis.hand.is_some());
        // A Θ no colour reaches: no skin, no hand, a new generation.
        let mut p = Params::default();
        p.skin.theta = 1e6;
        w.send(Command::SetParams(Box::new(p)));
        w.send(Command::Show(frame));
        let b = ready(&w);
        assert_eq!(b.generation, 1);
        assert!(b.analysis.hand.is_none());
        // Θ is not an object parameter: the frame's objects stage was reused.
        let (before, after) = (a.analysis.object_candidates.as_ref(), b.analysis.object_candidates.as_ref());
        assert!(before.zip(after).is_some_and(|(x, y)| Arc::ptr_eq(x, y)), "objects stage reused");
    }

    /// A recording that logs the frames read and caches nothing.
    struct Counted {
        inner: SyntheticRecording,
        reads: Arc<std::sync::Mutex<Vec<usize>>>,
    }

    impl Recording for Counted {
        fn info(&self) -> &crate::recording::RecordingInfo {
            self.inner.info()
        }
        fn source(&self) -> String {
            self.inner.source()
        }
        fn frame(&self, n: usize) -> crate::recording::FrameResult {
            self.reads.lock().expect("log").push(n);
            self.inner.frame(n).map(|img| Arc::new((*img).clone()))
        }
    }

    #[test]
    fn a_parameter_change_analyses_the_image_it_has_again() {
        let r = paper_dataset(1).remove(20);
        let reads = Arc::new(std::sync::Mutex::new(Vec::new()));
        let rec: Arc<dyn Recording> = Arc::new(Counted { inner: SyntheticRecording::new(r.scenario, "test"), reads: reads.clone() });
        let w = AnalysisWorker::spawn(rec, Analyzer::new(Params::default(), crate::vision::skin::builtin_model()));
        w.send(Command::Show(7));
        let a = ready(&w);
        let mut p = Params::default();
        p.skin.theta = 6.0;
        w.send(Command::SetParams(Box::new(p)));
        w.send(Command::Show(7));
        let b = ready(&w);
        assert_eq!(b.generation, 1);
        assert!(Arc::ptr_eq(&a.image, &b.image), "the same image analysed again");
        // Prefetching may read the next frames meanwhile, never frame 7 again.
        let log = reads.lock().expect("log").clone();
        assert_eq!(log.iter().filter(|&&n| n == 7).count(), 1, "{log:?}");
    }

    /// The analysis with a reused objects stage equals a fresh one: after a
    /// Θ change it is reused, after an HSV range change it is made anew.
    #[test]
    fn a_reused_objects_stage_gives_the_fresh_analysis() {
        use crate::pipeline::StageTimes;
        let r = paper_dataset(1).remove(20);
        let frame = r.annotation.intervals[0].first + 5;
        let rec = SyntheticRecording::new(r.scenario, "test");
        let img = rec.frame(frame).expect("frame");
        let model = crate::vision::skin::builtin_model();
        let first = Analyzer::new(Params::default(), model.clone()).analyze_in(&img, &FrameContext::default());
        let earlier = first.object_candidates.clone().expect("objects stage");
        let earlier_frame = first.clone();
        assert!(!first.objects.is_empty(), "the frame shows cubes");
        let mut theta = Params::default();
        theta.skin.theta = 7.0;
        let mut hsv = Params::default();
        hsv.objects.colors[0].ranges[0].s[0] += 20;
        for (params, reused) in [(theta, true), (hsv, false)] {
            let a = Analyzer::new(params, model.clone());
            let mut again = a.analyze_in(&img, &FrameContext { same_frame: Some(&earlier_frame), ..Default::default() });
            let mut fresh = a.analyze_in(&img, &FrameContext::default());
            assert_eq!(Arc::ptr_eq(again.object_candidates.as_ref().expect("objects"), &earlier), reused);
            (again.times, fresh.times) = (StageTimes::default(), StageTimes::default());
            assert!(again == fresh, "reused {reused}: the analysis differs from a fresh one");
        }
    }

    #[test]
    fn reports_unreadable_frames_and_keeps_going() {
        let w = worker();
        w.send(Command::Show(100_000));
        match w.wait(Duration::from_secs(30)) {
            Some(Event::Failed { frame, message }) => assert!(frame == 100_000 && message.contains("out of range"), "{message}"),
            _ => panic!("expected a failure"),
        }
        w.send(Command::Show(3));
        assert_eq!(ready(&w).frame, 3);
    }

    #[test]
    fn newest_show_wins_and_cached_results_come_back() {
        let w = worker();
        for n in 0..5 {
            w.send(Command::Show(n));
        }
        let mut last = ready(&w);
        while let Some(Event::Ready(a)) = w.wait(Duration::from_millis(500)) {
            last = a;
        }
        assert_eq!(last.frame, 4, "the last request is answered");
        w.send(Command::Show(4));
        let again = ready(&w);
        assert!(Arc::ptr_eq(&again.analysis, &last.analysis), "served from the result cache");
    }

    /// Frames are analysed and presented on a pool of all cores but one
    /// (at least one), not on the global pool, and tracked frames equal
    /// those a tracker makes on the global pool.
    #[test]
    fn analysis_runs_on_its_own_pool() {
        let r = paper_dataset(1).remove(20);
        let rec: Arc<dyn Recording> = Arc::new(SyntheticRecording::new(r.scenario, "test"));
        let present: Present<(Analysed, usize, Option<usize>)> =
            Box::new(|a, _| (a, rayon::current_num_threads(), rayon::current_thread_index()));
        let analyzer = Analyzer::new(Params::default(), crate::vision::skin::builtin_model());
        let w = AnalysisWorker::spawn_with(rec.clone(), analyzer.clone(), present, Arc::new(|| {}));
        let mut tracker = crate::pipeline::Tracker::new();
        for n in 0..3 {
            w.send(Command::Show(n));
            let Some(Event::Ready((a, threads, index))) = w.wait(Duration::from_secs(30)) else { panic!("no answer for {n}") };
            assert_eq!((threads, index.is_some()), (analysis_threads(), true), "frame {n}");
            let want = tracker.step(&analyzer, &rec.frame(n).expect("a frame"));
            assert_eq!(a.analysis.objects, want.objects, "frame {n}");
            assert_eq!(a.analysis.hands, want.hands, "frame {n}");
        }
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        assert_eq!(analysis_threads(), cores.saturating_sub(1).max(1));
    }

    #[test]
    fn frames_asked_in_turn_are_made_ahead_and_others_are_not() {
        use std::sync::Mutex;
        let r = paper_dataset(1).remove(20);
        let rec: Arc<dyn Recording> = Arc::new(SyntheticRecording::new(r.scenario, "test"));
        let presented = Arc::new(Mutex::new(Vec::new()));
        let log = presented.clone();
        let present: Present<Analysed> = Box::new(move |a, _| {
            log.lock().expect("log").push(a.frame);
            a
        });
        let w = AnalysisWorker::spawn_with(
            rec,
            Analyzer::new(Params::default(), crate::vision::skin::builtin_model()),
            present,
            Arc::new(|| {}),
        );
        let answer = |n: usize| {
            w.send(Command::Show(n));
            match w.wait(Duration::from_secs(30)) {
                Some(Event::Ready(a)) => a,
                _ => panic!("no answer for {n}"),
            }
        };
        answer(3);
        answer(4);
        // 3 then 4: frame 5 is presented without being asked for.
        let end = Instant::now() + Duration::from_secs(30);
        while !presented.lock().expect("log").contains(&5) {
            assert!(Instant::now() < end, "frame 5 was not made ahead");
            std::thread::sleep(Duration::from_millis(5));
        }
        assert_eq!(answer(5).frame, 5);
        // Asked for a frame out of turn: nothing is made ahead of it.
        answer(12);
        answer(20);
        let log = presented.lock().expect("log").clone();
        assert_eq!(log.iter().filter(|&&n| n == 5).count(), 1, "frame 5 presented once: {log:?}");
        assert!(!log.contains(&13), "no frame made ahead after a jump: {log:?}");
    }
}
