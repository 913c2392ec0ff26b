//! Teaching the skin model by painting: the open recording's painted labels,
//! the background job that adapts the base model to them after each stroke,
//! and the labels' agreement before and after.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use deixis::annotation::skin_labels::{labels_dir, SkinLabels};
use deixis::jobs::Job;
use deixis::recording::Recording;
use deixis::vision::skin::SkinModel;
use deixis::vision::skin_train::{adapt_skin_model, label_agreement, DEFAULT_TEACH_WEIGHT};
use deixis::worker::Wake;

/// Labels are written this long after the last stroke.
const AUTOSAVE_DELAY: Duration = Duration::from_millis(800);

/// What a teach job found.
pub struct Taught {
    /// `None` when nothing is labelled any more: the base model again.
    pub model: Option<SkinModel>,
    /// Agreement of the labels on the job's frame, before and after (0–1).
    pub agreement: Option<(f64, f64)>,
}

pub struct SkinTeach {
    pub labels: SkinLabels,
    job: Option<Job<Taught>>,
    /// A stroke ended while a job ran: teach again when it is done.
    again: bool,
    pub agreement: Option<(f64, f64)>,
    /// The taught model in use (`None`: the base model).
    pub taught: Option<SkinModel>,
    /// Changes with every label edit (texture cache key).
    pub version: u64,
    /// Changes with every model taught (texture cache key).
    pub taught_id: u64,
    last_edit: Option<Instant>,
    pub save_error: Option<String>,
}

impl SkinTeach {
    /// The labels saved beside `path` (none for a recording without a file);
    /// a problem with them is returned as a message and the labels start empty.
    pub fn open(path: Option<&Path>, recording: &dyn Recording) -> (Self, Option<String>) {
        let info = recording.info();
        let names: Vec<String> = (0..info.frames).map(|n| recording.frame_name(n)).collect();
        let dir: Option<PathBuf> = path.map(labels_dir);
        let (labels, problem) = match dir.clone() {
            Some(d) => match SkinLabels::load(d.clone(), info.width, info.height, &names) {
                Ok(l) => (l, None),
                Err(e) => (SkinLabels::new(Some(d), info.width, info.height, &names), Some(format!("skin labels not loaded: {e}"))),
            },
            None => (SkinLabels::new(None, info.width, info.height, &names), None),
        };
        let teach = Self {
            labels,
            job: None,
            again: false,
            agreement: None,
            taught: None,
            version: 0,
            taught_id: 0,
            last_edit: None,
            save_error: None,
        };
        (teach, problem)
    }

    /// A label edit happened now (stroke, undo, redo).
    pub fn edited(&mut self, now: Instant) {
        self.version += 1;
        self.last_edit = Some(now);
    }

    /// Adapts `base` to every labelled frame in the background; `frame`'s
    /// agreement is reported.
    pub fn teach(&mut self, base: &SkinModel, recording: Arc<dyn Recording>, frame: usize, theta: f64, wake: Wake) {
        if self.job.is_some() {
            self.again = true;
            return;
        }
        let (labels, base) = (self.labels.clone(), base.clone());
        let spawned = Job::try_spawn("deixis-teach", 0, wake, move |cx| {
            let items = labels.masked_images(|n| recording.frame(n).ok().map(|img| (*img).clone()));
            let refs: Vec<_> = items.iter().collect();
            let model = (!refs.is_empty()).then(|| adapt_skin_model(&base, &refs, DEFAULT_TEACH_WEIGHT));
            let here = items.iter().find(|i| Some(i.name.as_str()) == labels.stem(frame));
            let agreement = match (&model, here) {
                (Some(m), Some(item)) => Some((label_agreement(&base, theta, item).share(), label_agreement(m, theta, item).share())),
                _ => None,
            };
            (cx.send)(Taught { model, agreement });
        });
        match spawned {
            Ok(job) => self.job = Some(job),
            Err(e) => self.save_error = Some(format!("cannot start teaching the skin model: {e}")),
        }
    }

    /// The finished job's result, if one finished; `true` in the second
    /// field when another teach was asked for meanwhile.
    pub fn poll(&mut self) -> Option<(Taught, bool)> {
        let taught = self.job.as_ref()?.try_next()?;
        Some(self.received(taught))
    }

    fn received(&mut self, taught: Taught) -> (Taught, bool) {
        self.job = None;
        self.agreement = taught.agreement.or(self.agreement);
        self.taught = taught.model.clone();
        self.taught_id += 1;
        (taught, std::mem::take(&mut self.again))
    }

    /// Waits for a running job (tests).
    pub fn wait(&mut self, timeout: Duration) -> Option<(Taught, bool)> {
        let taught = self.job.as_ref()?.wait(timeout)?;
        Some(self.received(taught))
    }

    pub fn busy(&self) -> bool {
        self.job.is_some()
    }

    /// Writes the labels once edits have settled; the error, if any.
    pub fn autosave(&mut self, now: Instant) -> Option<String> {
        let due = self.last_edit.is_some_and(|t| now.duration_since(t) >= AUTOSAVE_DELAY);
        if !due || !self.labels.is_unsaved() || self.labels.dir.is_none() {
            return None;
        }
        self.last_edit = None;
        self.save()
    }

    /// Writes the labels now; the error, if any (also kept in `save_error`).
    pub fn save(&mut self) -> Option<String> {
        match self.labels.save() {
            Ok(()) => {
                self.save_error = None;
                None
            }
            Err(e) => {
                let m = format!("skin labels not saved: {e}");
                self.save_error = Some(m.clone());
                Some(m)
            }
        }
    }

    /// Whether labels wait to be written.
    pub fn pending_save(&self) -> bool {
        self.labels.is_unsaved() && self.labels.dir.is_some() && self.save_error.is_none()
    }
}
