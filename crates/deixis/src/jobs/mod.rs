//! Background jobs of the core, egui-free and tested on their own: the
//! evaluation (`evaluation`) and GWR training (`training`) jobs, and what they
//! share: a thread of its own that reports events, a cancel flag, frame
//! progress, and feature extraction in chunks with a cancellation check
//! between them.

pub mod background;
pub mod evaluation;
pub mod export;
pub mod training;

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{channel, Receiver};
use std::sync::Arc;
use std::time::Duration;

use crate::dataset::Entry;
use crate::eval::extract::{extract_dataset, RecordingFeatures};
use crate::pipeline::Analyzer;

pub use crate::worker::Wake;

/// A job on a thread of its own: the one job type of deixis. It reports
/// events through a channel (each `send` wakes the UI), can be cancelled
/// (also when dropped) and counts frames done. The viewer's opening, file
/// dialog, timeline scan and skin teaching use it as well as the training and
/// evaluation jobs here.
pub struct Job<E> {
    events: Receiver<E>,
    cancel: Arc<AtomicBool>,
    frames_done: Arc<AtomicUsize>,
    frames_total: usize,
}

/// What a job's body gets: ways to report, the cancel flag, frame progress.
pub struct JobContext<'a, E> {
    /// Reports an event and wakes the UI.
    pub send: &'a (dyn Fn(E) + Sync),
    /// Reports an event without waking the UI (a job that reports every
    /// frame wakes it in batches); `false` once nobody listens.
    pub send_quiet: &'a (dyn Fn(E) -> bool + Sync),
    pub wake: &'a (dyn Fn() + Sync),
    pub cancel: &'a AtomicBool,
    pub frames_done: &'a AtomicUsize,
}

impl<E: Send + 'static> Job<E> {
    /// Runs `body` on a new thread named `name`; the error when no thread
    /// can be made.
    pub fn try_spawn(
        name: &str,
        frames_total: usize,
        wake: Wake,
        body: impl FnOnce(JobContext<E>) + Send + 'static,
    ) -> std::io::Result<Self> {
        let (tx, events) = channel();
        let cancel = Arc::new(AtomicBool::new(false));
        let frames_done = Arc::new(AtomicUsize::new(0));
        let (c, done) = (cancel.clone(), frames_done.clone());
        std::thread::Builder::new().name(name.into()).spawn(move || {
            let send = |e: E| {
                let _ = tx.send(e);
                wake();
            };
            let send_quiet = |e: E| tx.send(e).is_ok();
            body(JobContext { send: &send, send_quiet: &send_quiet, wake: &*wake, cancel: &c, frames_done: &done });
        })?;
        Ok(Self { events, cancel, frames_done, frames_total })
    }

    /// As [`Job::try_spawn`]; when no thread can be made, the job reports
    /// `failed(reason)` at once.
    pub fn spawn(
        name: &str,
        frames_total: usize,
        wake: Wake,
        failed: fn(String) -> E,
        body: impl FnOnce(JobContext<E>) + Send + 'static,
    ) -> Self {
        Self::try_spawn(name, frames_total, wake, body).unwrap_or_else(|e| {
            let (tx, events) = channel();
            let _ = tx.send(failed(format!("cannot start {name}: {e}")));
            Self { events, cancel: Arc::default(), frames_done: Arc::default(), frames_total }
        })
    }

    /// Every event that arrived.
    pub fn poll(&self) -> Vec<E> {
        self.events.try_iter().collect()
    }

    /// The next event, if one arrived.
    pub fn try_next(&self) -> Option<E> {
        self.events.try_recv().ok()
    }

    /// Waits for the next event (tests).
    pub fn wait(&self, timeout: Duration) -> Option<E> {
        self.events.recv_timeout(timeout).ok()
    }

    /// Blocks until the next event; `None` when the job ended without one.
    pub fn wait_forever(&self) -> Option<E> {
        self.events.recv().ok()
    }

    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// Frames analysed so far, and how many will be.
    pub fn progress(&self) -> (usize, usize) {
        (self.frames_done.load(Ordering::Relaxed), self.frames_total)
    }
}

impl<E> Drop for Job<E> {
    fn drop(&mut self) {
        self.cancel.store(true, Ordering::Relaxed);
    }
}

/// Recordings extracted per step between cancellation checks.
const CHUNK: usize = 2;

/// Features of every recording, `CHUNK` at a time; `Ok(None)` when
/// cancelled; `on_chunk` is told how many recordings are done.
pub fn extract_cancellable(
    entries: &[Entry],
    analyzer: &Analyzer,
    cache: Option<&Path>,
    done: &AtomicUsize,
    cancel: &AtomicBool,
    mut on_chunk: impl FnMut(usize),
) -> Result<Option<Vec<RecordingFeatures>>, crate::eval::EvalError> {
    let mut recs = Vec::new();
    for chunk in entries.chunks(CHUNK) {
        if cancel.load(Ordering::Relaxed) {
            return Ok(None);
        }
        recs.extend(extract_dataset(chunk, analyzer, cache, done)?);
        on_chunk(recs.len());
    }
    Ok(Some(recs))
}
