//! The viewer's analysis worker: each analysed frame is turned into what
//! the UI draws (overlay primitives, frame and mask images) on the worker's
//! thread, so the UI thread only uploads textures and paints.

use std::sync::Arc;
use std::time::Instant;

use image::RgbImage;

use crate::overlays::masks::{frame_images, FrameImages, ObjectsShown};
use deixis::overlay::{overlay_for, Overlay};
use deixis::pipeline::{Analyzer, FrameAnalysis};
use deixis::recording::Recording;
use deixis::worker::{Analysed, AnalysisWorker, Event, Present, Wake};

/// One frame ready to draw.
pub struct Presented {
    pub frame: usize,
    pub generation: u64,
    pub image: Arc<RgbImage>,
    pub analysis: Arc<FrameAnalysis>,
    /// The analysis (and colours' names) whose object masks these are: the
    /// one that first showed them, kept while they repeat, so that the UI
    /// knows its texture by identity.
    pub objects: ObjectsShown,
    pub overlay: Overlay,
    /// Taken by the UI when it uploads them.
    pub images: Option<FrameImages>,
    /// Decode and analysis.
    pub analysis_ms: f64,
    /// Building the overlay and the images.
    pub present_ms: f64,
    /// When the present step ended (the result was ready for the UI).
    pub made_at: Instant,
}

pub type Presentation = Event<Box<Presented>>;

/// The analysis worker of a viewer: each frame comes back as draw data,
/// made on the worker's thread; `wake` asks the UI to repaint.
pub fn spawn_presenter(recording: Arc<dyn Recording>, analyzer: Analyzer, wake: Wake) -> AnalysisWorker<Box<Presented>> {
    AnalysisWorker::spawn_with(recording, analyzer, presenter(), wake)
}

/// What the present step made last, so that what did not change since is
/// not made again.
#[derive(Default)]
pub struct LastPresented {
    image: Option<Arc<RgbImage>>,
    objects: Option<ObjectsShown>,
}

/// The present step for a worker's thread (it remembers what it presented
/// last, to skip converting an unchanged image or object masks).
pub fn presenter() -> Present<Box<Presented>> {
    let mut last = LastPresented::default();
    Box::new(move |a, analyzer| present(a, analyzer, &mut last))
}

/// Turns one analysed frame into draw data; the frame image and the object
/// masks' patch are made only when they differ from those of `last` (a
/// parameter change other than the objects' leaves both as they were; the
/// objects' patch spans most of a frame and was ~60 % of the step).
pub fn present(a: Analysed, analyzer: &Analyzer, last: &mut LastPresented) -> Box<Presented> {
    let t = Instant::now();
    let names: Vec<String> = analyzer.params().objects.colors.iter().map(|c| c.name.clone()).collect();
    let overlay = overlay_for(&a.analysis);
    let same_image = last.image.as_ref().is_some_and(|l| Arc::ptr_eq(l, &a.image));
    let fresh = ObjectsShown { analysis: a.analysis.clone(), color_names: names.clone() };
    let kept = last.objects.take().filter(|l| l.shows_the_same(&fresh));
    let same_objects = kept.is_some();
    let objects = kept.unwrap_or(fresh);
    let images = frame_images(&a.image, &a.analysis, &names, same_image, same_objects);
    (last.image, last.objects) = (Some(a.image.clone()), Some(objects.clone()));
    Box::new(Presented {
        frame: a.frame,
        generation: a.generation,
        image: a.image,
        analysis: a.analysis,
        objects,
        overlay,
        images: Some(images),
        analysis_ms: a.elapsed_ms,
        present_ms: t.elapsed().as_secs_f64() * 1e3,
        made_at: Instant::now(),
    })
}
