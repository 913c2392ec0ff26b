//! The app root: owns saved settings, view state and the open document,
//! polls the background threads, lays out the panels and applies the
//! commands they return.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::command::{AppCommand, DocumentCommand, JobCommand, PathPurpose, SettingsCommand, ViewCommand};
use crate::context::{trains_on, Textures, ViewerContext};
use crate::jobs::dialog::{DialogAnswer, DialogJob};
use crate::jobs::open::{open_path, sample, Opened, OpenedRecording, Opening};
use crate::overlays::textures::{ChromaPlaneTexture, FrameTextures};
use crate::panels::messages::Messages;
use crate::state::document::Document;
use crate::state::playback::Playback;
use crate::state::settings::Settings;
use crate::state::view::ViewState;
use deixis::dataset::Entry;
use deixis::gwr::model_file::GwrModel;
use deixis::params::Params;
use deixis::pipeline::Analyzer;
use deixis::vision::skin::{builtin_model, SkinModel};
use deixis::worker::Wake;

/// How the app starts.
#[derive(Clone, Debug, Default)]
pub struct Launch {
    /// Open this; else the last session's recording, else the sample.
    pub path: Option<PathBuf>,
    /// Open the built-in sample whatever the last session was.
    pub sample: bool,
    /// Where the session is remembered; `None` remembers nothing (tests).
    pub settings_path: Option<PathBuf>,
    pub params: Option<PathBuf>,
    pub skin: Option<PathBuf>,
    pub gwr: Option<PathBuf>,
    /// A live source to open instead of a recording (`/dev/video0`, a
    /// stream URL, `lavfi:GRAPH`, raw ffmpeg input arguments).
    pub live: Option<String>,
    /// Record the live source to this file from the start.
    pub record: Option<PathBuf>,
}

pub struct DatasetState {
    pub path: PathBuf,
    pub entries: Vec<Entry>,
    pub selected: Option<usize>,
}

/// The painted pixels' chroma (Cb, Cr, skin?) for the inspector, keyed by
/// (frame, label version, gains' bits).
pub type PaintedPoints = ((usize, u64, [u32; 3]), Vec<(u8, u8, bool)>);

/// The taught model's file name inside the recording's label folder.
pub const TAUGHT_MODEL_FILE: &str = "model.json";

/// Settings are written this long after the last change.
const SAVE_DELAY: Duration = Duration::from_secs(1);

pub struct DeixisApp {
    pub settings: Settings,
    settings_path: Option<PathBuf>,
    settings_changed_at: Option<Instant>,
    pub view: ViewState,
    pub doc: Option<Document>,
    pub dataset: Option<DatasetState>,
    pub messages: Messages,
    pub skin: SkinModel,
    /// Changes with every skin model loaded (texture cache key).
    pub skin_id: u64,
    pub gwr: Option<Arc<GwrModel>>,
    opening: Option<Opening>,
    dialog: Option<DialogJob>,
    pub export: Option<crate::state::export::Export>,
    pub playback: Playback,
    pub textures: Option<FrameTextures>,
    pub chroma_plane: Option<ChromaPlaneTexture>,
    /// The painted labels of the frame shown: (frame, label version, texture).
    pub labels_texture: Option<(usize, u64, egui::TextureHandle)>,
    /// The painted pixels' chroma for the inspector.
    pub painted_points: Option<PaintedPoints>,
    /// Timings in the status line (off in snapshot tests: they vary).
    pub show_timings: bool,
    pub training: crate::state::training_window::Training,
    pub evaluation: crate::state::evaluation_window::Evaluation,
    ctx_slot: Arc<Mutex<Option<egui::Context>>>,
    wake: Wake,
}

impl DeixisApp {
    /// The app as `launch` says; opening runs in the background.
    pub fn new(launch: Launch) -> Self {
        let (settings, problem) = match &launch.settings_path {
            Some(p) => Settings::load(p),
            None => (Settings::default(), None),
        };
        let mut app = Self::with_settings(settings, launch.settings_path.clone());
        if let Some(p) = problem {
            app.messages.error(p);
        }
        app.apply_launch_models(&launch);
        if let Some(spec) = &launch.live {
            app.open_live_in_background(spec.clone(), launch.record.clone());
            return app;
        }
        let restore = app.settings.recording.clone().filter(|p| p.exists());
        match (launch.sample, &launch.path, restore) {
            (false, Some(p), _) => app.open_in_background(p.clone(), 0),
            (false, None, Some(p)) => {
                let frame = app.settings.frame;
                app.open_in_background(p, frame)
            }
            (forced, _, _) => {
                // The sample was the last session's recording too: its frame.
                let frame = if forced { 0 } else { app.settings.frame };
                app.show_recording(sample(), frame)
            }
        }
        app
    }

    /// The app on the built-in sample at `frame`, opened synchronously
    /// (tests); nothing is remembered.
    pub fn on_sample(settings: Settings, frame: usize) -> Self {
        let mut app = Self::with_settings(settings, None);
        app.show_recording(sample(), frame);
        app
    }

    /// The app on `path`, opened synchronously (tests); nothing remembered.
    pub fn on_path(settings: Settings, path: &Path, frame: usize) -> Result<Self, String> {
        let mut app = Self::with_settings(settings, None);
        app.opened(open_path(path)?, frame);
        Ok(app)
    }

    /// The app on a live source, opened synchronously (tests); nothing
    /// remembered.
    pub fn on_live(settings: Settings, spec: &str, record: Option<PathBuf>) -> Result<Self, String> {
        let mut app = Self::with_settings(settings, None);
        app.opened(crate::jobs::open::open_live(spec, record)?, 0);
        Ok(app)
    }

    fn with_settings(settings: Settings, settings_path: Option<PathBuf>) -> Self {
        let ctx_slot: Arc<Mutex<Option<egui::Context>>> = Arc::default();
        let slot = ctx_slot.clone();
        let wake: Wake = Arc::new(move || {
            if let Some(ctx) = slot.lock().ok().and_then(|g| g.clone()) {
                ctx.request_repaint();
            }
        });
        Self {
            settings,
            settings_path,
            settings_changed_at: None,
            view: ViewState::default(),
            doc: None,
            dataset: None,
            messages: Messages::default(),
            skin: builtin_model(),
            skin_id: 0,
            gwr: None,
            opening: None,
            dialog: None,
            export: None,
            playback: Playback::default(),
            textures: None,
            chroma_plane: None,
            labels_texture: None,
            painted_points: None,
            show_timings: true,
            training: Default::default(),
            evaluation: Default::default(),
            ctx_slot,
            wake,
        }
    }

    fn apply_launch_models(&mut self, launch: &Launch) {
        if let Some(p) = &launch.params {
            match Params::load(p) {
                Ok(params) => self.settings.params = params,
                Err(e) => self.messages.error(e.to_string()),
            }
        }
        let skin = launch.skin.clone().or_else(|| self.settings.skin_model.clone().filter(|p| p.exists()));
        if let Some(p) = skin {
            self.load_skin(&p);
        }
        let gwr = launch.gwr.clone().or_else(|| self.settings.gwr_model.clone().filter(|p| p.exists()));
        if let Some(p) = gwr {
            self.load_gwr(&p);
        }
    }

    pub fn analyzer(&self) -> Analyzer {
        Analyzer::new(self.settings.params.clone(), self.skin.clone()).with_gwr(self.gwr.clone())
    }

    fn open_in_background(&mut self, path: PathBuf, frame: usize) {
        let what = path.display().to_string();
        self.opening = Some(Opening::start(what, frame, move || open_path(&path), self.wake.clone()));
    }

    fn open_live_in_background(&mut self, spec: String, record: Option<PathBuf>) {
        let what = format!("live: {spec}");
        let body = move || crate::jobs::open::open_live(&spec, record);
        self.opening = Some(Opening::start(what, 0, body, self.wake.clone()));
    }

    /// Shows a live session in place of the open recording.
    fn show_live(&mut self, live: crate::state::live::OpenedLive) {
        self.playback.stop();
        if let Err(e) = self.flush_annotation() {
            self.messages.error(e);
        }
        self.dataset = None;
        self.view.annotate.on = false;
        self.view.annotate.selected_box = None;
        self.doc = Some(Document::live(live, self.analyzer(), self.wake.clone()));
    }

    /// Shows a freshly opened recording or dataset.
    pub fn opened(&mut self, opened: Opened, frame: usize) {
        match opened {
            Opened::Live(l) => self.show_live(*l),
            Opened::Recording(r) => {
                self.dataset = None;
                self.show_recording(*r, frame);
            }
            Opened::Dataset { path, entries, first } => {
                self.settings.remember(&path);
                let selected = match *first {
                    Ok(r) => {
                        let i = entries.iter().position(|e| Some(&e.recording) == r.path.as_ref());
                        self.show_recording(r, frame);
                        i
                    }
                    Err(e) => {
                        self.messages.error(e);
                        None
                    }
                };
                self.dataset = Some(DatasetState { path, entries, selected });
            }
        }
    }

    fn show_recording(&mut self, r: OpenedRecording, frame: usize) {
        if let Some(e) = &r.annotation_error {
            self.messages.error(format!("annotation not loaded: {e}"));
        }
        if let Some(p) = &r.path {
            if self.dataset.is_none() {
                self.settings.remember(p);
            }
        }
        self.settings.recording = r.path.clone();
        self.playback.stop();
        // Pending annotation edits of the recording being left are written now.
        if let Err(e) = self.flush_annotation() {
            self.messages.error(e);
        }
        self.view.annotate.selected_box = None;
        self.doc = Some(Document::new(r, self.analyzer(), self.wake.clone(), frame));
        self.settings_changed();
    }

    /// Writes unsaved annotation edits that have a file to go to.
    fn flush_annotation(&mut self) -> Result<(), String> {
        if let Some(e) = self.doc.as_mut().filter(|d| d.teach.pending_save()).and_then(|d| d.teach.save()) {
            return Err(e);
        }
        match self.doc.as_mut().filter(|d| d.editor.is_unsaved() && d.editor.path.is_some()) {
            Some(d) => d.editor.save().map_err(|e| e.to_string()),
            None => Ok(()),
        }
    }

    /// After an edit or undo the selected box may be gone.
    fn keep_selection_valid(&mut self) {
        let boxes = self.doc.as_ref().map_or(0, |d| d.annotation().objects.len());
        let a = &mut self.view.annotate;
        a.selected_box = a.selected_box.filter(|&i| i < boxes);
    }

    pub fn settings_changed(&mut self) {
        self.settings_changed_at = Some(Instant::now());
    }

    /// Waits until the current frame and the timeline are computed (tests).
    pub fn settle(&mut self, timeout: Duration) -> bool {
        if let Some(o) = self.opening.take() {
            let frame = o.frame;
            match o.wait() {
                Ok(opened) => self.opened(opened, frame),
                Err(e) => self.messages.error(e),
            }
        }
        let Some(doc) = &mut self.doc else { return true };
        let ok = doc.settle(timeout);
        for m in doc.take_messages() {
            self.messages.error(m);
        }
        ok
    }

    /// Everything that arrived from background threads.
    fn poll_background(&mut self, now: Instant) {
        if let Some(result) = self.opening.as_ref().and_then(Opening::poll) {
            let frame = self.opening.take().map_or(0, |o| o.frame);
            match result {
                Ok(opened) => self.opened(opened, frame),
                Err(e) => self.messages.error(e),
            }
        }
        if let Some((purpose, answer)) = self.dialog.as_ref().and_then(|d| Some((d.purpose, d.poll()?))) {
            self.dialog = None;
            match answer {
                DialogAnswer::Path(path) => self.apply(JobCommand::UsePath(purpose, path)),
                DialogAnswer::Unavailable => {
                    self.messages.info("No file dialog is available here (no desktop portal): type the path instead.");
                    self.view.path_prompt = Some((purpose, String::new()));
                }
                DialogAnswer::Cancelled => {}
            }
        }
        if let Some((message, failed)) = self.export.as_ref().and_then(|e| e.finished()) {
            self.export = None;
            if failed {
                self.messages.error(message);
            } else {
                self.messages.info(message);
            }
        }
        if let Some(e) = self.training.update() {
            self.messages.error(e);
        }
        if let Some(e) = self.evaluation.update() {
            self.messages.error(e);
        }
        if let Some(doc) = &mut self.doc {
            doc.playing = self.playback.playing;
            doc.update(now);
            for m in doc.take_messages() {
                self.messages.error(m);
            }
            if let Some(p) = doc.open_next.take() {
                self.messages.info(format!("the live session was recorded to {}: opened here", p.display()));
                self.open_in_background(p, 0);
            }
        }
    }

    fn advance_playback(&mut self, now: Instant) {
        let mode = self.settings.play_mode;
        let Some(doc) = &mut self.doc else { return };
        let fresh = doc.is_fresh();
        if let Some(n) = self.playback.advance(mode, now, doc.info.fps, doc.requested, fresh, doc.frames()) {
            doc.request(n);
        }
    }

    fn save_settings_when_due(&mut self, now: Instant) {
        let (Some(t), true) = (self.settings_changed_at, self.settings_path.is_some()) else { return };
        if now.duration_since(t) < SAVE_DELAY {
            return;
        }
        self.settings_changed_at = None;
        if let Err(e) = self.write_settings() {
            self.messages.error(e);
        }
    }

    /// Saves the session now (on exit).
    pub fn save_settings(&mut self) {
        if let Err(e) = self.write_settings() {
            eprintln!("deixis: {e}");
        }
    }

    /// The settings with the frame on screen, to the session file.
    fn write_settings(&mut self) -> Result<(), String> {
        let Some(path) = &self.settings_path else { return Ok(()) };
        if let Some(d) = &self.doc {
            self.settings.frame = d.requested;
        }
        self.settings.save(path)
    }

    pub fn load_skin(&mut self, path: &Path) {
        match deixis::vision::skin_file::load_any(Some(path)) {
            Ok(m) => self.set_skin(m, Some(path)),
            Err(e) => self.messages.error(format!("skin model not loaded: {e}")),
        }
    }

    /// The skin model of the app and its analysis; `path` is remembered.
    fn set_skin(&mut self, m: SkinModel, path: Option<&Path>) {
        self.skin = m.clone();
        self.skin_id += 1;
        self.settings.skin_model = path.map(Path::to_path_buf);
        if let Some(d) = &mut self.doc {
            d.set_skin(m);
        }
    }

    pub fn load_gwr(&mut self, path: &Path) {
        match GwrModel::load(path) {
            Ok(m) => self.set_gwr(Some(Arc::new(m)), Some(path)),
            Err(e) => self.messages.error(format!("GWR model not loaded: {e}")),
        }
    }

    /// The GWR of the app and its analysis; `path` is remembered.
    fn set_gwr(&mut self, m: Option<Arc<GwrModel>>, path: Option<&Path>) {
        self.gwr = m.clone();
        self.settings.gwr_model = path.map(Path::to_path_buf);
        if let Some(d) = &mut self.doc {
            d.set_gwr(m);
        }
    }

    /// Sends the edited parameters on, when they are valid.
    fn params_edited(&mut self) {
        match self.settings.params.validate() {
            Ok(()) => {
                if let Some(d) = &mut self.doc {
                    d.set_params(self.settings.params.clone());
                }
            }
            Err(e) => self.messages.error(format!("parameters not applied: {e}")),
        }
        self.settings_changed();
    }

    fn choose_path(&mut self, purpose: PathPurpose) {
        if purpose == PathPurpose::OpenLive {
            // A source is not a file: it is always typed.
            self.view.path_prompt = Some((purpose, String::new()));
            return;
        }
        match DialogJob::start(purpose, self.wake.clone()) {
            Some(job) => self.dialog = Some(job),
            None => self.view.path_prompt = Some((purpose, String::new())),
        }
    }

    fn use_path(&mut self, purpose: PathPurpose, path: PathBuf) {
        self.view.path_prompt = None;
        match purpose {
            PathPurpose::Open => self.open_in_background(path, 0),
            PathPurpose::LoadParams => match Params::load(&path) {
                Ok(p) => {
                    self.settings.params = p;
                    self.params_edited();
                }
                Err(e) => self.messages.error(e.to_string()),
            },
            PathPurpose::SaveParams => match deixis::fsutil::write_atomic(&path, self.settings.params.to_json_pretty().as_bytes()) {
                Ok(()) => self.messages.info(format!("parameters saved to {}", path.display())),
                Err(e) => self.messages.error(format!("{}: cannot save: {e}", path.display())),
            },
            PathPurpose::LoadSkin => self.load_skin(&path),
            PathPurpose::LoadGwr => self.load_gwr(&path),
            PathPurpose::ExportGwrJson | PathPurpose::ExportGwrNpy => self.export_model(purpose, &path),
            PathPurpose::ExportEvalMarkdown | PathPurpose::ExportEvalCsv | PathPurpose::ExportEvalJson => {
                self.export_evaluation(purpose, &path)
            }
            PathPurpose::ExportFrame | PathPurpose::ExportClip => self.start_export(purpose, path),
            PathPurpose::OpenLive => self.open_live_in_background(path.to_string_lossy().into_owned(), None),
            PathPurpose::RecordLive => match &mut self.doc {
                Some(d) if d.is_live() => d.live_command(deixis::live::worker::LiveCommand::StartRecording(path)),
                _ => self.messages.error("no live session is open to record"),
            },
            annotation => {
                if let Err(e) = self.annotation_file(annotation, &path) {
                    self.messages.error(e);
                }
            }
        }
        self.settings_changed();
    }

    /// The folder of named parameter sets.
    pub fn parameter_sets_dir(&self) -> Option<PathBuf> {
        self.settings.parameter_sets_dir.clone().or_else(|| self.settings_path.as_ref()?.parent().map(|d| d.join("parameter-sets")))
    }

    /// Names of the saved parameter sets, sorted.
    pub fn parameter_sets(&self) -> Vec<String> {
        self.context().parameter_sets()
    }

    fn parameter_set_path(&mut self, name: &str) -> Option<PathBuf> {
        let clean = name.trim();
        if clean.is_empty() || clean.contains(['/', '\\']) || clean.starts_with('.') {
            self.messages.error(format!("{name:?} is not a usable name for a parameter set (no slashes, not empty)"));
            return None;
        }
        let Some(dir) = self.parameter_sets_dir() else {
            self.messages.error("no folder for parameter sets (set DEIXIS_CONFIG_DIR or HOME)");
            return None;
        };
        if let Err(e) = std::fs::create_dir_all(&dir) {
            self.messages.error(format!("{}: cannot create: {e}", dir.display()));
            return None;
        }
        Some(dir.join(format!("{clean}.json")))
    }

    fn pick_ranges(&mut self, color: usize, rect_in_image: [u32; 4]) {
        self.view.eyedropper = None;
        let Some(img) = self.doc.as_ref().and_then(|d| d.shown.as_ref()).map(|s| s.image.clone()) else { return };
        let Some(ranges) = crate::panels::eyedropper::ranges_from_pixels(&img, rect_in_image) else {
            self.messages.info("the eyedropper's rectangle holds no pixel: drag over the object");
            return;
        };
        if let Some(c) = self.settings.params.objects.colors.get_mut(color) {
            c.ranges = ranges;
            self.params_edited();
        }
    }

    /// Applies one command from a panel, by its area.
    pub fn apply(&mut self, c: impl Into<AppCommand>) {
        match c.into() {
            AppCommand::Document(c) => self.apply_document(c),
            AppCommand::View(c) => self.apply_view(c),
            AppCommand::Jobs(c) => self.apply_jobs(c),
            AppCommand::Settings(c) => self.apply_settings(c),
        }
    }

    fn apply_document(&mut self, c: DocumentCommand) {
        match c {
            DocumentCommand::OpenSample => {
                self.dataset = None;
                self.show_recording(sample(), 0);
            }
            DocumentCommand::OpenDatasetEntry(i) => self.open_dataset_entry(i),
            DocumentCommand::OpenEntryAt { entry, frame } => self.open_entry_at(entry, frame),
            DocumentCommand::GoTo(n) => self.go_to(n),
            DocumentCommand::StepBy(k) => {
                self.playback.stop();
                let cur = self.doc.as_ref().map_or(0, |d| d.requested) as i64;
                self.go_to((cur + k).max(0) as usize);
            }
            DocumentCommand::TogglePlay => match &self.doc {
                Some(d) if d.is_live() => {
                    let paused = d.live_feed().is_some_and(|l| l.status.paused);
                    self.apply_live(crate::command::LiveAction::Pause(!paused));
                }
                Some(d) => self.playback.toggle(d.requested, d.frames()),
                None => {}
            },
            DocumentCommand::Live(a) => self.apply_live(a),
            DocumentCommand::Annotate { edit, group } => {
                let Some(d) = &mut self.doc else { return };
                if let Err(e) = d.editor.apply_in(edit, group, Instant::now()) {
                    self.messages.error(format!("annotation: {e}"));
                }
                self.keep_selection_valid();
            }
            DocumentCommand::SkinStroke(step) => self.skin_stroke(step),
            DocumentCommand::SaveTaughtModel => {
                if let Err(e) = self.save_taught_model() {
                    self.messages.error(e);
                }
            }
            DocumentCommand::Undo | DocumentCommand::Redo => self.undo_redo(c == DocumentCommand::Undo),
            DocumentCommand::SaveAnnotation => {
                self.save_annotation();
                if let Some(e) = self.doc.as_mut().and_then(|d| d.teach.labels.is_unsaved().then(|| d.teach.save()).flatten()) {
                    self.messages.error(e);
                }
            }
        }
    }

    fn apply_live(&mut self, a: crate::command::LiveAction) {
        use crate::command::LiveAction;
        use deixis::live::worker::LiveCommand;
        let Some(d) = self.doc.as_mut().filter(|d| d.is_live()) else { return };
        match a {
            LiveAction::Pause(p) => d.live_command(LiveCommand::Pause(p)),
            LiveAction::Record => self.choose_path(PathPurpose::RecordLive),
            LiveAction::StopRecording => d.live_command(LiveCommand::StopRecording),
            LiveAction::Reconnect => d.live_command(LiveCommand::Reconnect),
        }
    }

    /// Undo or redo of the skin labels in Skin mode, else of the annotation.
    fn undo_redo(&mut self, undo: bool) {
        let skin_mode = self.view.annotate.skin_mode;
        let Some(d) = &mut self.doc else { return };
        if skin_mode {
            let l = &mut d.teach.labels;
            if (if undo { l.undo() } else { l.redo() }).is_some() {
                d.teach.edited(Instant::now());
                d.reteach();
            }
            return;
        }
        if undo {
            d.editor.undo(Instant::now());
        } else {
            d.editor.redo(Instant::now());
        }
        self.keep_selection_valid();
    }

    fn open_entry_at(&mut self, entry: usize, frame: usize) {
        let Some(rec) = self.evaluation_entries().nth(entry).map(|e| e.recording.clone()) else { return };
        let i = self.dataset.as_ref().and_then(|ds| ds.entries.iter().position(|e| e.recording == rec));
        if let Some(i) = i {
            if self.doc.as_ref().and_then(|d| d.path.as_ref()) != Some(&rec) {
                self.open_dataset_entry(i);
            }
            self.go_to(frame);
        }
    }

    fn apply_view(&mut self, c: ViewCommand) {
        let v = &mut self.view;
        match c {
            ViewCommand::SetTransform(t) => v.transform = t,
            ViewCommand::FrameViewShown { rect, hover_in_image, hovered_node } => {
                (v.last_view_on_screen, v.hover_in_image, v.hovered_node) = (Some(rect), hover_in_image, hovered_node);
            }
            ViewCommand::FitView => v.transform.keep_fitted = true,
            ViewCommand::OneToOne => v.transform.one_to_one(),
            ViewCommand::SetNodeColour(c) => v.node_colour = c,
            ViewCommand::StartEyedropper(i) => v.eyedropper = Some(i),
            ViewCommand::SetPickStart(p) => v.pick_start_in_image = p,
            ViewCommand::Dismiss(i) => self.messages.dismiss(i),
            ViewCommand::ToggleAnnotate if self.doc.as_ref().is_some_and(Document::is_live) => {
                self.messages
                    .info("A live session is not annotated: record it (● Record), and the recording opens to annotate when you stop.");
            }
            ViewCommand::ToggleAnnotate => {
                v.annotate.on = !v.annotate.on;
                v.annotate.drag = None;
                v.eyedropper = None;
            }
            ViewCommand::SetSkinMode(on) => v.annotate.skin_mode = on,
            ViewCommand::SelectBox(i) => v.annotate.selected_box = i,
            ViewCommand::SetNewBoxLabel(l) => v.annotate.label = l,
            ViewCommand::SetBrush(b) => v.annotate.brush = b,
            ViewCommand::SetBrushRadius(r) => {
                let (lo, hi) = deixis::annotation::skin_labels::BRUSH_RADIUS_PX;
                v.annotate.brush_radius_px = r.clamp(lo, hi);
            }
            ViewCommand::BeginBoxDrag(start) => v.annotate.begin_drag(start),
            ViewCommand::EndBoxDrag => v.annotate.drag = None,
            ViewCommand::BeginBandDrag { interval, first_end } => {
                let group = v.annotate.new_group();
                v.annotate.band_drag = Some((interval, first_end, group));
            }
            ViewCommand::EndBandDrag => v.annotate.band_drag = None,
            ViewCommand::TypePath(p) => v.path_prompt = Some((p, String::new())),
            ViewCommand::SetPathText(t) => {
                if let Some((_, text)) = &mut v.path_prompt {
                    *text = t;
                }
            }
            ViewCommand::ClosePathPrompt => v.path_prompt = None,
            ViewCommand::SetParameterSetName(n) => v.parameter_set_name = n,
            ViewCommand::ToggleTraining => self.training.open = !self.training.open,
            ViewCommand::ShowTraining(open) => self.training.open = open,
            ViewCommand::ToggleEvaluation => self.evaluation.open = !self.evaluation.open,
            ViewCommand::ShowEvaluation(open) => self.evaluation.open = open,
            ViewCommand::SetEvaluationSetup(setup) => self.evaluation.setup = setup,
            ViewCommand::SelectGwrCell(i) => self.evaluation.gwr_cell = i,
            ViewCommand::SelectEvalCell(cell) => {
                let pp = self.settings.params.gwr.clone();
                self.evaluation.select(cell, self.gwr.as_ref(), &pp);
            }
        }
    }

    fn apply_jobs(&mut self, c: JobCommand) {
        match c {
            JobCommand::ChoosePath(p) => self.choose_path(p),
            JobCommand::UsePath(p, path) => self.use_path(p, path),
            JobCommand::CancelScan => {
                if let Some(d) = &mut self.doc {
                    d.cancel_scan();
                }
            }
            JobCommand::RestartScan => {
                if let Some(d) = &mut self.doc {
                    d.restart_scan();
                }
            }
            JobCommand::SetTrainingParams(p) => self.training.params = p,
            JobCommand::StartTraining => {
                let entries = self.training_entries();
                let cache = self.dataset.as_ref().map(|d| d.path.join(".deixis-cache"));
                self.training.start(entries, self.analyzer(), cache, self.wake.clone());
            }
            JobCommand::CancelTraining => {
                if let Some(j) = &self.training.job {
                    j.cancel();
                }
            }
            JobCommand::StopTrainingEarly => {
                if let Some(j) = &self.training.job {
                    j.stop_early();
                }
            }
            JobCommand::StartEvaluation => self.start_evaluation(),
            JobCommand::CancelEvaluation => {
                if let Some(j) = &self.evaluation.job {
                    j.cancel();
                }
            }
            JobCommand::CancelExport => {
                if let Some(e) = &self.export {
                    e.job.cancel();
                }
            }
        }
    }

    /// Exports the frame shown, or the annotated interval under the cursor
    /// (else the whole recording), as the layers are set now.
    fn start_export(&mut self, purpose: PathPurpose, path: PathBuf) {
        let Some(d) = &self.doc else { return self.messages.error("no recording is open to export") };
        if self.export.is_some() {
            return self.messages.error("an export is running: wait for it or cancel it");
        }
        if d.is_live() && purpose == PathPurpose::ExportClip {
            return self.messages.error("a live session has no clip to export: record it, and export from the recording");
        }
        let frames = match purpose {
            PathPurpose::ExportFrame => d.requested..d.requested + 1,
            _ => d
                .annotation()
                .intervals
                .iter()
                .find(|i| (i.first..=i.last).contains(&d.requested))
                .map_or(0..d.info.frames, |i| i.first..(i.last + 1).min(d.info.frames)),
        };
        let what = format!("frames {}–{} to {}", frames.start, frames.end - 1, path.display());
        let renderer = deixis::render::FrameRenderer {
            layers: self.settings.layers.clone(),
            scale: 1.0,
            annotation: Some(d.annotation().clone()),
            gwr: self.gwr.clone(),
        };
        let req = deixis::jobs::export::ExportRequest {
            recording: d.recording.clone(),
            frames,
            analyzer: self.analyzer(),
            renderer,
            output: path,
        };
        let job = deixis::jobs::export::spawn_export(req, self.wake.clone());
        self.export = Some(crate::state::export::Export { job, what });
    }

    fn start_evaluation(&mut self) {
        match self.evaluation.grid(self.settings.params.gwr.clone()) {
            Ok(grid) => {
                let entries: Vec<_> = self.evaluation_entries().cloned().collect();
                let cache = self.dataset.as_ref().map(|d| d.path.join(".deixis-cache"));
                let (analyzer, wake, method) = (self.analyzer(), self.wake.clone(), self.evaluation.setup.method);
                self.evaluation.status = format!("evaluating {} recordings…", entries.len());
                self.evaluation.job = Some(deixis::jobs::evaluation::EvalJob::start(entries, analyzer, method, grid, cache, wake));
            }
            Err(e) => self.messages.error(format!("evaluation: {e}")),
        }
    }

    fn apply_settings(&mut self, c: SettingsCommand) {
        match c {
            SettingsCommand::SetParams(p) => {
                self.settings.params = *p;
                self.params_edited();
            }
            SettingsCommand::ResetParams => {
                self.settings.params = Params::default();
                self.params_edited();
            }
            SettingsCommand::SaveParameterSet(name) => {
                if let Some(path) = self.parameter_set_path(&name) {
                    self.use_path(PathPurpose::SaveParams, path);
                }
            }
            SettingsCommand::LoadParameterSet(name) => {
                if let Some(path) = self.parameter_set_path(&name) {
                    self.use_path(PathPurpose::LoadParams, path);
                }
            }
            SettingsCommand::PickRanges { color, rect_in_image } => self.pick_ranges(color, rect_in_image),
            SettingsCommand::SetLayers(l) => {
                self.settings.layers = l;
                self.settings_changed();
            }
            SettingsCommand::SetPlayMode(m) => {
                self.settings.play_mode = m;
                self.settings_changed();
            }
            SettingsCommand::BuiltinSkin => self.set_skin(builtin_model(), None),
            SettingsCommand::UnloadGwr => self.set_gwr(None, None),
            SettingsCommand::UseTrainedModel => {
                if let Some(m) = self.training.model.clone() {
                    self.set_gwr(Some(m), None);
                }
            }
        }
    }

    /// What the evaluation runs on: every recording of the open dataset.
    pub fn evaluation_entries(&self) -> impl Iterator<Item = &deixis::dataset::Entry> {
        crate::context::evaluation_entries(self.dataset.as_ref())
    }

    fn export_evaluation(&mut self, purpose: PathPurpose, path: &Path) {
        let Some((report, _)) = &self.evaluation.result else { return };
        let text = match purpose {
            PathPurpose::ExportEvalMarkdown => deixis::eval::markdown::to_markdown(report),
            PathPurpose::ExportEvalCsv => deixis::jobs::evaluation::report_csv(report),
            _ => serde_json::to_string_pretty(report).unwrap_or_default(),
        };
        match deixis::fsutil::write_atomic(path, text.as_bytes()) {
            Ok(()) => self.messages.info(format!("evaluation written to {}", path.display())),
            Err(e) => self.messages.error(format!("{}: cannot write: {e}", path.display())),
        }
    }

    /// What training learns from: the open dataset's annotated recordings,
    /// or the open recording when its annotation is saved.
    pub fn training_entries(&self) -> Vec<deixis::dataset::Entry> {
        if let Some(ds) = &self.dataset {
            return ds.entries.iter().filter(|e| trains_on(e)).cloned().collect();
        }
        self.doc.as_ref().and_then(Document::as_entry).filter(trains_on).into_iter().collect()
    }

    /// How many recordings training would use (drawn every frame: no copies).
    pub fn training_entry_count(&self) -> usize {
        crate::context::training_entry_count(self.dataset.as_ref(), self.doc.as_ref())
    }

    fn export_model(&mut self, purpose: PathPurpose, path: &Path) {
        let Some(m) = self.training.model.clone().or_else(|| self.gwr.clone()) else {
            self.messages.error("no GWR model to export: train one or load one");
            return;
        };
        let result = match purpose {
            PathPurpose::ExportGwrNpy => deixis::gwr::npy_io::export_npy(&m, path).map_err(|e| e.to_string()),
            _ => m.save(path).map_err(|e| e.to_string()),
        };
        match result {
            Ok(()) => self.messages.info(format!("model written to {}", path.display())),
            Err(e) => self.messages.error(e),
        }
    }

    /// One step of painting skin labels on the frame shown.
    fn skin_stroke(&mut self, step: crate::command::StrokeStep) {
        use crate::command::StrokeStep;
        let (brush, radius) = (self.view.annotate.brush, self.view.annotate.brush_radius_px);
        let Some(d) = &mut self.doc else { return };
        let frame = d.shown.as_ref().map_or(d.requested, |s| s.frame);
        let result = match step {
            StrokeStep::Begin => {
                self.view.annotate.painting = true;
                d.teach.labels.begin_stroke(frame)
            }
            StrokeStep::Paint(at) => d.teach.labels.paint(at, radius, brush),
            StrokeStep::End => {
                self.view.annotate.painting = false;
                if d.teach.labels.end_stroke() {
                    d.teach.edited(Instant::now());
                    d.reteach();
                }
                Ok(())
            }
        };
        match result {
            Ok(()) => d.teach.version += 1,
            Err(e) => self.messages.error(e.to_string()),
        }
    }

    /// Writes the taught model to `<recording>.skin/model.json` and names it
    /// in the recording's sidecar, so reopening the recording uses it.
    fn save_taught_model(&mut self) -> Result<(), String> {
        let Some(d) = &mut self.doc else { return Err("no recording is open".into()) };
        let model = d.teach.taught.clone().ok_or("nothing taught yet: paint skin or not-skin labels first")?;
        let dir = d.teach.labels.dir.clone().ok_or("this recording has no folder to keep a taught model in")?;
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let path = dir.join(TAUGHT_MODEL_FILE);
        deixis::vision::skin_file::save(&model, &path).map_err(|e| e.to_string())?;
        let name = format!("{}/{TAUGHT_MODEL_FILE}", dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default());
        d.editor.apply(deixis::annotation::editor::Edit::SetSkinModel(Some(name)), Instant::now()).map_err(|e| e.to_string())?;
        self.messages.info(format!("taught skin model saved to {}", path.display()));
        Ok(())
    }

    fn save_annotation(&mut self) {
        let Some(d) = &mut self.doc else { return };
        if d.editor.path.is_none() {
            self.choose_path(PathPurpose::SaveAnnotationAs);
            return;
        }
        match d.editor.save() {
            Ok(()) => {}
            Err(e) => self.messages.error(e),
        }
    }

    /// Writes unsaved annotation edits once they have settled.
    fn autosave_annotation(&mut self, now: Instant) {
        let Some(d) = &mut self.doc else { return };
        if d.editor.autosave_due(now) {
            if let Err(e) = d.editor.save() {
                self.messages.error(e);
            }
        }
    }

    /// Import and export of the annotation.
    fn annotation_file(&mut self, purpose: PathPurpose, path: &Path) -> Result<(), String> {
        let Some(d) = &mut self.doc else { return Err("no recording is open".into()) };
        let p = path.display().to_string();
        let now = Instant::now();
        match purpose {
            PathPurpose::SaveAnnotationAs => d.editor.save_as(path).map_err(|e| e.to_string()),
            PathPurpose::ExportAnnotationJson => {
                deixis::fsutil::write_atomic(path, d.annotation().to_json_pretty().as_bytes()).map_err(|e| format!("{p}: {e}"))
            }
            PathPurpose::ExportAnnotationCsv => {
                let colors: Vec<&str> = d.editor.colors.iter().map(String::as_str).collect();
                let text =
                    deixis::annotation::csv_io::export_csv(std::slice::from_ref(d.annotation()), &colors).map_err(|e| e.to_string())?;
                deixis::fsutil::write_atomic(path, text.as_bytes()).map_err(|e| format!("{p}: {e}"))
            }
            PathPurpose::ImportAnnotationJson => {
                let doc = deixis::annotation::doc::AnnotationDoc::load(path).map_err(|e| e.to_string())?;
                d.editor.apply(deixis::annotation::editor::Edit::Replace(Box::new(doc)), now).map_err(|e| e.to_string())
            }
            PathPurpose::ImportAnnotationCsv => {
                let text = std::fs::read_to_string(path).map_err(|e| format!("{p}: cannot read: {e}"))?;
                let mut doc = deixis::annotation::csv_io::row_for(&text, &p, &d.annotation().configuration).map_err(|e| e.to_string())?;
                doc.frames = d.annotation().frames;
                d.editor.apply(deixis::annotation::editor::Edit::Replace(Box::new(doc)), now).map_err(|e| e.to_string())
            }
            _ => Ok(()),
        }
    }

    fn go_to(&mut self, n: usize) {
        if let Some(d) = &mut self.doc {
            d.request(n);
            self.settings_changed();
        }
    }

    fn open_dataset_entry(&mut self, i: usize) {
        let Some(ds) = &mut self.dataset else { return };
        let Some(e) = ds.entries.get(i) else { return };
        ds.selected = Some(i);
        match crate::jobs::open::open_recording(&e.recording, Some(&e.annotation_path)) {
            Ok(r) => self.show_recording(r, 0),
            Err(e) => self.messages.error(e),
        }
    }

    /// What the panels read this frame.
    pub fn context(&self) -> ViewerContext<'_> {
        ViewerContext {
            settings: &self.settings,
            view: &self.view,
            doc: self.doc.as_ref(),
            dataset: self.dataset.as_ref(),
            messages: &self.messages,
            skin: &self.skin,
            skin_id: self.skin_id,
            gwr: self.gwr.as_ref(),
            playback: &self.playback,
            training: &self.training,
            evaluation: &self.evaluation,
            export: self.export.as_ref().map(|e| (e.what.as_str(), e.progress())),
            opening: self.opening.as_ref().map(|o| o.what.as_str()),
            parameter_sets_dir: self.parameter_sets_dir(),
            show_timings: self.show_timings,
            textures: Textures {
                frame: self.textures.as_ref(),
                chroma_plane: self.chroma_plane.as_ref().map(|c| &c.texture),
                labels: self.labels_texture.as_ref().filter(|(f, _, _)| self.shown_frame() == Some(*f)).map(|(_, _, t)| t),
                painted_points: self.painted_points.as_ref(),
            },
        }
    }

    fn shown_frame(&self) -> Option<usize> {
        self.doc.as_ref().and_then(|d| d.shown.as_ref()).map(|s| s.frame)
    }

    /// Uploads what changed since the last frame (frame and mask textures,
    /// the skin plane, painted labels) before the panels draw.
    fn prepare_textures(&mut self, ctx: &egui::Context) {
        if let Some(s) = self.doc.as_mut().and_then(|d| d.shown.as_mut()) {
            FrameTextures::sync(&mut self.textures, ctx, s);
        }
        let (model, model_id, _) = crate::context::skin_in_use(self.doc.as_ref(), &self.skin, self.skin_id);
        ChromaPlaneTexture::sync(&mut self.chroma_plane, ctx, model, model_id, self.settings.params.skin.theta);
        let Some(doc) = &self.doc else { return };
        crate::overlays::textures::sync_labels_texture(&mut self.labels_texture, ctx, doc);
        crate::overlays::textures::sync_painted_points(&mut self.painted_points, doc);
    }

    /// One UI frame: poll, prepare textures, lay out the panels (which only
    /// read), then apply their commands.
    pub fn ui_root(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        if let Ok(mut slot) = self.ctx_slot.lock() {
            if slot.is_none() {
                crate::install_fonts(&ctx);
                *slot = Some(ctx.clone());
            }
        }
        let now = Instant::now();
        self.poll_background(now);
        self.advance_playback(now);
        self.prepare_textures(&ctx);
        let commands = {
            let cx = self.context();
            let mut out = crate::panels::shortcuts::shortcuts(&ctx, &cx);
            out.extend(crate::panels::shortcuts::dropped_files(&ctx));
            out.extend(crate::panels::panels_ui(ui, &cx));
            out.extend(crate::panels::training_panel::training_panel_ui(&ctx, &cx));
            out.extend(crate::panels::evaluation_panel::evaluation_panel_ui(&ctx, &cx));
            out.into_vec()
        };
        let changed = !commands.is_empty();
        for c in commands {
            self.apply(c);
        }
        self.save_settings_when_due(now);
        self.autosave_annotation(now);
        let unsaved = self.doc.as_ref().is_some_and(|d| d.editor.is_unsaved() && d.editor.path.is_some() && d.editor.save_error.is_none());
        let teaching = self.doc.as_ref().is_some_and(|d| d.teach.busy() || d.teach.pending_save());
        if changed {
            // Panels drew from the state before their commands: show the result.
            ctx.request_repaint();
        }
        let busy = unsaved
            || teaching
            || self.playback.playing
            || self.opening.is_some()
            || self.dialog.is_some()
            || self.settings_changed_at.is_some();
        if busy {
            ctx.request_repaint_after(Duration::from_millis(16));
        }
    }
}

impl eframe::App for DeixisApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.ui_root(ui);
    }

    fn on_exit(&mut self) {
        self.save_settings();
        if let Err(e) = self.flush_annotation() {
            eprintln!("deixis: {e}");
        }
    }
}
