//! The open recording: its presenter (analysis and draw data off the UI
//! thread), the frame asked for and the one on screen, the annotation, and
//! the timeline scan. A live session is a document too: fed by the live
//! worker instead, with no timeline scan, annotation or skin teaching.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::jobs::open::OpenedRecording;
use crate::jobs::present::{spawn_presenter, Presentation, Presented};
use crate::jobs::scan::Scan;
use crate::state::live::{LiveFeed, LiveFrames, OpenedLive};
use deixis::annotation::doc::{AnnotationDoc, KNOWN_COLORS};
use deixis::annotation::editor::AnnotationEditor;
use deixis::gwr::model_file::GwrModel;
use deixis::params::Params;
use deixis::pipeline::Analyzer;
use deixis::recording::{Recording, RecordingInfo};
use deixis::vision::skin::SkinModel;
use deixis::worker::{AnalysisWorker, Command, Wake};

/// The timeline scan starts this long after the last parameter change, so
/// dragging a slider does not restart it on every step.
const SCAN_DELAY: Duration = Duration::from_millis(400);

pub struct Document {
    pub path: Option<PathBuf>,
    pub title: String,
    pub recording: Arc<dyn Recording>,
    pub info: RecordingInfo,
    /// The ground truth being viewed and edited (a new, empty document
    /// when the recording had none).
    pub editor: AnnotationEditor,
    presenter: Feed,
    /// A mirror of the worker's analyser, for timeline scans.
    analyzer: Analyzer,
    /// The frame asked for.
    pub requested: usize,
    /// The latest frame on screen (possibly older than `requested`, or of
    /// older parameters, while the new one is computed).
    pub shown: Option<Box<Presented>>,
    /// Results of this generation are fresh.
    pub generation: u64,
    pub scan: Option<Scan>,
    scan_due: Option<Instant>,
    /// Painted skin labels and the model taught from them.
    pub teach: crate::jobs::skin_teach::SkinTeach,
    /// The model the labels adapt (the app's loaded one).
    base_skin: SkinModel,
    /// Problems for the user, taken by the app.
    messages: Vec<String>,
    /// A file the app should open in place of this document (a live
    /// recording the user stopped).
    pub open_next: Option<PathBuf>,
    /// The viewer plays the recording (set by the app): the scan waits.
    pub playing: bool,
    /// The last frame and generation whose analysis failed.
    failed: Option<(usize, u64)>,
    wake: Wake,
}

/// Where the frames come from.
enum Feed {
    Recorded(AnalysisWorker<Box<Presented>>),
    Live(Box<LiveFeed>),
}

impl Feed {
    fn send(&self, c: Command) {
        use deixis::live::worker::LiveCommand;
        match (self, c) {
            (Feed::Recorded(w), c) => {
                w.send(c);
            }
            // Live frames come as they arrive: there is nothing to ask for.
            (Feed::Live(_), Command::Show(_)) => {}
            (Feed::Live(l), Command::SetParams(p)) => l.send(LiveCommand::SetParams(p)),
            (Feed::Live(l), Command::SetSkin(m)) => l.send(LiveCommand::SetSkin(m)),
            (Feed::Live(l), Command::SetGwr(g)) => l.send(LiveCommand::SetGwr(g)),
        }
    }

    fn poll(&mut self) -> Vec<Presentation> {
        match self {
            Feed::Recorded(w) => w.poll(),
            Feed::Live(l) => l.poll(),
        }
    }

    fn wait(&mut self, timeout: Duration) -> Option<Presentation> {
        match self {
            Feed::Recorded(w) => w.wait(timeout),
            Feed::Live(l) => l.wait(timeout),
        }
    }
}

impl Document {
    /// A live session: analysed as frames arrive, recorded to `record`
    /// from the start when given.
    pub fn live(opened: OpenedLive, analyzer: Analyzer, wake: Wake) -> Self {
        let OpenedLive { capture, record } = opened;
        let spec = capture.spec().text.clone();
        let frames = Arc::new(LiveFrames::new(&spec, capture.info()));
        let present = crate::jobs::present::presenter();
        let worker = deixis::live::worker::LiveWorker::spawn(capture, analyzer.clone(), present, wake.clone());
        if let Some(p) = record {
            worker.send(deixis::live::worker::LiveCommand::StartRecording(p));
        }
        let opened = OpenedRecording {
            path: None,
            title: format!("live: {spec}"),
            recording: frames.clone(),
            annotation: None,
            annotation_path: None,
            annotation_error: None,
        };
        let feed = Feed::Live(Box::new(LiveFeed::new(worker, frames)));
        let mut d = Self::with_feed(opened, analyzer, wake, feed);
        d.scan_due = None;
        d
    }

    pub fn new(opened: OpenedRecording, analyzer: Analyzer, wake: Wake, frame: usize) -> Self {
        let presenter = spawn_presenter(opened.recording.clone(), analyzer.clone(), wake.clone());
        let mut d = Self::with_feed(opened, analyzer, wake, Feed::Recorded(presenter));
        d.request(frame);
        if !d.use_named_model() {
            d.reteach();
        }
        d
    }

    fn with_feed(opened: OpenedRecording, analyzer: Analyzer, wake: Wake, presenter: Feed) -> Self {
        let info = opened.recording.info().clone();
        let editor = editor_for(opened.annotation, opened.annotation_path, &opened.title, &info, analyzer.params());
        let (teach, problem) = crate::jobs::skin_teach::SkinTeach::open(opened.path.as_deref(), opened.recording.as_ref());
        let base_skin = analyzer.skin_model().clone();
        Self {
            path: opened.path,
            title: opened.title,
            recording: opened.recording,
            info,
            editor,
            presenter,
            analyzer,
            requested: 0,
            shown: None,
            generation: 0,
            scan: None,
            scan_due: Some(Instant::now()),
            teach,
            base_skin,
            messages: problem.into_iter().collect(),
            open_next: None,
            playing: false,
            failed: None,
            wake,
        }
    }

    /// The live session, when this document is one.
    pub fn live_feed(&self) -> Option<&LiveFeed> {
        match &self.presenter {
            Feed::Live(l) => Some(l),
            Feed::Recorded(_) => None,
        }
    }

    pub fn is_live(&self) -> bool {
        self.live_feed().is_some()
    }

    /// Pause, record, reconnect (nothing on a recording).
    pub fn live_command(&mut self, c: deixis::live::worker::LiveCommand) {
        if let Feed::Live(l) = &mut self.presenter {
            if matches!(c, deixis::live::worker::LiveCommand::StopRecording) {
                l.open_when_stopped = true;
            }
            l.send(c);
        }
    }

    /// A live recording that stopped: the file to open now (the user
    /// stopped it) and what to tell the user.
    fn take_recorded(&mut self) -> Option<PathBuf> {
        let Feed::Live(l) = &mut self.presenter else { return None };
        match l.take_recorded()? {
            Ok(p) if std::mem::take(&mut l.open_when_stopped) => return Some(p),
            Ok(p) => self.messages.push(format!("the recording was finished and kept: {}", p.display())),
            Err(e) => self.messages.push(format!("recording failed: {e}")),
        }
        None
    }

    /// Uses the skin model the sidecar names (relative to its folder), if
    /// any; whether one was named.
    fn use_named_model(&mut self) -> bool {
        let Some(name) = self.annotation().skin_model.clone() else { return false };
        let folder = self.editor.path.as_ref().and_then(|p| p.parent()).map(std::path::Path::to_path_buf).unwrap_or_default();
        match deixis::vision::skin_file::load(&folder.join(&name)) {
            Ok(m) => {
                self.teach.taught = Some(m.clone());
                self.use_taught(Some(m));
            }
            Err(e) => self.messages.push(format!("the skin model the annotation names is not loaded: {e}")),
        }
        true
    }

    /// Adapts the base model to the painted labels again (nothing when
    /// there are none and none were taught).
    pub fn reteach(&mut self) {
        if self.teach.labels.labelled_frames().is_empty() && self.teach.taught.is_none() {
            return;
        }
        let theta = self.analyzer.params().skin.theta;
        self.teach.teach(&self.base_skin, self.recording.clone(), self.requested, theta, self.wake.clone());
    }

    /// The skin model in use: taught or base.
    fn use_taught(&mut self, model: Option<SkinModel>) {
        let m = model.unwrap_or_else(|| self.base_skin.clone());
        self.analyzer.set_skin_model(m.clone());
        self.changed(Command::SetSkin(m));
    }

    /// The model the analysis uses, taught from the labels when there are any.
    pub fn skin_in_use(&self) -> &SkinModel {
        self.analyzer.skin_model()
    }

    pub fn annotation(&self) -> &AnnotationDoc {
        self.editor.doc()
    }

    /// The recording as a dataset entry, when it and its annotation have files.
    pub fn as_entry(&self) -> Option<deixis::dataset::Entry> {
        Some(deixis::dataset::Entry {
            recording: self.path.clone()?,
            annotation_path: self.editor.path.clone()?,
            annotation: self.annotation().clone(),
        })
    }

    /// Frames of the recording (of a live session: those seen so far).
    pub fn frames(&self) -> usize {
        if self.is_live() {
            return self.shown.as_ref().map_or(0, |s| s.frame + 1);
        }
        self.info.frames
    }

    /// Asks for frame `n` (clamped to the recording; a live session shows
    /// the newest frame whatever is asked).
    pub fn request(&mut self, n: usize) {
        if self.is_live() {
            return;
        }
        self.requested = n.min(self.frames().saturating_sub(1));
        if let Some(scan) = &self.scan {
            scan.set_paused(true);
        }
        self.presenter.send(Command::Show(self.requested));
    }

    /// The requested frame is still being made (neither shown fresh nor failed).
    fn awaiting(&self) -> bool {
        !self.is_fresh() && self.failed != Some((self.requested, self.generation))
    }

    /// The requested frame, with the current parameters, is on screen.
    pub fn is_fresh(&self) -> bool {
        self.shown.as_ref().is_some_and(|s| s.frame == self.requested && s.generation == self.generation)
    }

    fn changed(&mut self, c: Command) {
        self.presenter.send(c);
        self.generation += 1;
        self.scan = None;
        if !self.is_live() {
            self.scan_due = Some(Instant::now() + SCAN_DELAY);
        }
        self.presenter.send(Command::Show(self.requested));
    }

    pub fn set_params(&mut self, p: Params) {
        self.editor.colors = box_colors(&p);
        // The worker first: this thread's copy remakes the same tables.
        self.changed(Command::SetParams(Box::new(p.clone())));
        self.analyzer.set_params(p);
    }

    /// A new base model: used as it is, or taught again when there are labels.
    pub fn set_skin(&mut self, s: SkinModel) {
        self.base_skin = s;
        self.teach.taught = None;
        self.use_taught(None);
        self.reteach();
    }

    pub fn set_gwr(&mut self, g: Option<Arc<GwrModel>>) {
        self.analyzer = self.analyzer.clone().with_gwr(g.clone());
        self.changed(Command::SetGwr(g));
    }

    /// Takes in what the threads produced.
    pub fn update(&mut self, now: Instant) {
        for p in self.presenter.poll() {
            self.receive(p);
        }
        if let Some(p) = self.take_recorded() {
            self.open_next = Some(p);
        }
        if let Some((taught, again)) = self.teach.poll() {
            self.use_taught(taught.model);
            if again {
                self.reteach();
            }
        }
        if let Some(e) = self.teach.autosave(now) {
            self.messages.push(e);
        }
        if self.scan_due.is_some_and(|t| now >= t) {
            self.scan_due = None;
            self.scan = Some(Scan::start(self.recording.clone(), self.analyzer.clone(), self.generation, self.wake.clone()));
        }
        let foreground = self.playing || self.awaiting();
        if let Some(scan) = &mut self.scan {
            // The frame on screen first: the scan waits while one is awaited.
            scan.set_paused(foreground);
            let was_error = scan.error.is_some();
            scan.update();
            if let (false, Some(e)) = (was_error, &scan.error) {
                self.messages.push(format!("{}: {e}", self.title));
            }
        }
    }

    pub fn cancel_scan(&mut self) {
        self.scan_due = None;
        if let Some(scan) = &mut self.scan {
            scan.cancel();
        }
    }

    pub fn restart_scan(&mut self) {
        if self.is_live() {
            return;
        }
        self.scan = None;
        self.scan_due = Some(Instant::now());
    }

    /// Messages for the user since the last call.
    pub fn take_messages(&mut self) -> Vec<String> {
        std::mem::take(&mut self.messages)
    }

    fn receive(&mut self, p: Presentation) {
        match p {
            Presentation::Ready(p) => self.take(p),
            Presentation::Failed { frame, message } => {
                // Nothing more will come for it: the scan need not wait.
                if frame == self.requested {
                    self.failed = Some((frame, self.generation));
                }
                self.messages.push(format!("frame {frame}: {message}"));
            }
        }
    }

    fn take(&mut self, p: Box<Presented>) {
        if self.is_live() {
            // The newest frame is what a live view shows.
            self.requested = p.frame;
            self.shown = Some(p);
            return;
        }
        // Keep the newest useful frame: the requested one of the current
        // generation wins; a stale one is shown only until then.
        let better = match &self.shown {
            None => true,
            Some(s) => p.generation >= s.generation || p.frame == self.requested,
        };
        if better {
            self.shown = Some(p);
        }
    }

    /// Waits until the requested frame is fresh and the scan is done
    /// (tests and benchmarks); false on timeout.
    pub fn settle(&mut self, timeout: Duration) -> bool {
        let end = Instant::now() + timeout;
        while let Some((taught, again)) = self.teach.wait(timeout) {
            self.use_taught(taught.model);
            if !again {
                break;
            }
            self.reteach();
        }
        loop {
            let now = Instant::now();
            if let Some(p) = self.presenter.wait(Duration::from_millis(5)) {
                let failed = matches!(p, Presentation::Failed { .. });
                self.receive(p);
                if failed {
                    return false;
                }
            }
            // Scans start at once when settling.
            if self.scan_due.is_some() {
                self.scan_due = Some(now);
            }
            self.update(now);
            let scanned = self.is_live() || self.scan.as_ref().is_some_and(|s| s.done);
            if self.is_fresh() && scanned {
                return true;
            }
            if now > end {
                return false;
            }
        }
    }

    /// Waits only for the requested frame (benchmarks).
    pub fn wait_frame(&mut self, timeout: Duration) -> bool {
        let end = Instant::now() + timeout;
        while !self.is_fresh() {
            if Instant::now() > end {
                return false;
            }
            match self.presenter.wait(Duration::from_millis(50)) {
                Some(p @ Presentation::Failed { .. }) => {
                    self.receive(p);
                    return false;
                }
                Some(p) => self.receive(p),
                None => {}
            }
        }
        true
    }
}

/// Box colours: the detector's colours and the authors' three.
pub fn box_colors(p: &Params) -> Vec<String> {
    let mut c: Vec<String> = KNOWN_COLORS.iter().map(|s| s.to_string()).collect();
    for o in &p.objects.colors {
        if !c.contains(&o.name) {
            c.push(o.name.clone());
        }
    }
    c
}

fn editor_for(doc: Option<AnnotationDoc>, path: Option<PathBuf>, title: &str, info: &RecordingInfo, p: &Params) -> AnnotationEditor {
    let doc = doc.unwrap_or_else(|| {
        // A new document named after the recording (its class from the name).
        let name = title.split('.').next().unwrap_or(title);
        let mut d = AnnotationDoc::new(name, [info.width, info.height]);
        d.frames = Some(info.frames);
        d
    });
    AnnotationEditor::new(doc, path, box_colors(p))
}
