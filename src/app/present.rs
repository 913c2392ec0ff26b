//! The presenter thread: owns the analysis worker, and turns each analysed
//! frame into what the UI draws (overlay primitives, frame and mask images),
//! so the UI thread only uploads textures and paints.

use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use image::RgbImage;

use super::masks::{frame_images, FrameImages};
use super::overlay::{overlay_for, Overlay};
use crate::pipeline::{Analyzer, FrameAnalysis};
use crate::recording::Recording;
use crate::worker::{AnalysisWorker, Command, Event};

/// One frame ready to draw.
pub struct Presented {
    pub frame: usize,
    pub generation: u64,
    pub image: Arc<RgbImage>,
    pub analysis: Arc<FrameAnalysis>,
    pub overlay: Overlay,
    /// Taken by the UI when it uploads them.
    pub images: Option<FrameImages>,
    /// Decode and analysis.
    pub analysis_ms: f64,
    /// Building the overlay and the images.
    pub present_ms: f64,
}

pub enum Presentation {
    Ready(Box<Presented>),
    Failed { frame: usize, message: String },
}

/// Called from the presenter thread when something new is ready (the app
/// passes the egui context's repaint request).
pub type Wake = Arc<dyn Fn() + Send + Sync>;

pub struct Presenter {
    commands: Option<Sender<Command>>,
    events: Receiver<Presentation>,
    thread: Option<JoinHandle<()>>,
}

fn color_names(a: &Analyzer) -> Vec<String> {
    a.params().objects.colors.iter().map(|c| c.name.clone()).collect()
}

impl Presenter {
    pub fn spawn(recording: Arc<dyn Recording>, analyzer: Analyzer, wake: Wake) -> Self {
        let (commands, inbox) = channel::<Command>();
        let (outbox, events) = channel();
        let thread = std::thread::Builder::new()
            .name("deixis-present".into())
            .spawn(move || {
                let mut names = color_names(&analyzer);
                let worker = AnalysisWorker::spawn(recording, analyzer);
                let mut last_image: Option<Arc<RgbImage>> = None;
                loop {
                    loop {
                        match inbox.try_recv() {
                            Ok(c) => {
                                if let Command::SetParams(p) = &c {
                                    names = p.objects.colors.iter().map(|c| c.name.clone()).collect();
                                }
                                worker.send(c);
                            }
                            Err(std::sync::mpsc::TryRecvError::Empty) => break,
                            Err(std::sync::mpsc::TryRecvError::Disconnected) => return,
                        }
                    }
                    let Some(event) = worker.wait(Duration::from_millis(4)) else { continue };
                    if outbox.send(present(event, &names, &mut last_image)).is_err() {
                        return;
                    }
                    wake();
                }
            })
            .ok();
        Self { commands: Some(commands), events, thread }
    }

    pub fn send(&self, c: Command) {
        if let Some(s) = &self.commands {
            let _ = s.send(c);
        }
    }

    pub fn poll(&self) -> Vec<Presentation> {
        self.events.try_iter().collect()
    }

    /// Waits for the next presentation (tests and benchmarks).
    pub fn wait(&self, timeout: Duration) -> Option<Presentation> {
        self.events.recv_timeout(timeout).ok()
    }
}

impl Drop for Presenter {
    fn drop(&mut self) {
        self.commands.take();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Turns one analysed frame into draw data; the frame image is converted
/// only when it differs from `last_image`.
pub fn present(event: Event, color_names: &[String], last_image: &mut Option<Arc<RgbImage>>) -> Presentation {
    match event {
        Event::Failed { frame, message } => Presentation::Failed { frame, message },
        Event::Ready(a) => {
            let t = Instant::now();
            let overlay = overlay_for(&a.analysis);
            let same = last_image.as_ref().is_some_and(|l| Arc::ptr_eq(l, &a.image));
            let images = frame_images(&a.image, &a.analysis, color_names, same);
            *last_image = Some(a.image.clone());
            Presentation::Ready(Box::new(Presented {
                frame: a.frame,
                generation: a.generation,
                image: a.image,
                analysis: a.analysis,
                overlay,
                images: Some(images),
                analysis_ms: a.elapsed_ms,
                present_ms: t.elapsed().as_secs_f64() * 1e3,
            }))
        }
    }
}
