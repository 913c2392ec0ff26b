//! Opening recordings and datasets off the UI thread, and the built-in
//! sample that works on a fresh machine without data.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use deixis::annotation::doc::{sidecar_path, AnnotationDoc};
use deixis::dataset::{open_dataset, Entry};
use deixis::jobs::Job;
use deixis::recording::synthetic::SyntheticRecording;
use deixis::recording::{open, Recording};

/// A recording ready to show, with its annotation when it has one.
pub struct OpenedRecording {
    /// `None` for the built-in sample.
    pub path: Option<PathBuf>,
    pub title: String,
    pub recording: Arc<dyn Recording>,
    pub annotation: Option<AnnotationDoc>,
    pub annotation_path: Option<PathBuf>,
    /// A sidecar that exists but could not be read.
    pub annotation_error: Option<String>,
}

pub enum Opened {
    Recording(Box<OpenedRecording>),
    /// A folder of annotated recordings or a manifest; the first recording
    /// is opened with it.
    Dataset {
        path: PathBuf,
        entries: Vec<Entry>,
        first: Box<Result<OpenedRecording, String>>,
    },
    /// A live source (camera, stream, filter graph), running.
    Live(Box<crate::state::live::OpenedLive>),
}

/// Starts a live source (ffmpeg's probe can take seconds: run it off the
/// UI thread).
pub fn open_live(spec: &str, record: Option<PathBuf>) -> Result<Opened, String> {
    use deixis::live::{CaptureOptions, LiveCapture, LiveSpec};
    let spec = LiveSpec::parse(spec).map_err(|e| e.to_string())?;
    let capture = LiveCapture::start(&spec, CaptureOptions::default()).map_err(|e| e.to_string())?;
    Ok(Opened::Live(Box::new(crate::state::live::OpenedLive { capture, record })))
}

/// The built-in sample: a re-enacted a4 configuration (three cubes) under
/// the recorded light, rendered on the fly (photographic; the default skin
/// model needs no cast removed).
pub fn sample() -> OpenedRecording {
    let r = deixis::synth::reenact::sample();
    let title = format!("built-in sample ({})", r.annotation.configuration);
    OpenedRecording {
        path: None,
        recording: Arc::new(SyntheticRecording::new(r.scenario, &title)),
        title,
        annotation: Some(r.annotation),
        annotation_path: None,
        annotation_error: None,
    }
}

/// Opens one recording; its annotation is `annotation` or the sidecar.
pub fn open_recording(path: &Path, annotation: Option<&Path>) -> Result<OpenedRecording, String> {
    let recording: Arc<dyn Recording> = Arc::from(open(path).map_err(|e| e.to_string())?);
    let annotation_path = annotation.map(Path::to_path_buf).unwrap_or_else(|| sidecar_path(path));
    let (annotation, annotation_error) = if annotation_path.exists() {
        match AnnotationDoc::load(&annotation_path) {
            Ok(d) => (Some(d), None),
            Err(e) => (None, Some(e.to_string())),
        }
    } else {
        (None, None)
    };
    let title = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| path.display().to_string());
    Ok(OpenedRecording {
        path: Some(path.to_path_buf()),
        title,
        recording,
        annotation,
        annotation_path: Some(annotation_path),
        annotation_error,
    })
}

fn looks_like_dataset(path: &Path) -> bool {
    if path.is_dir() {
        let Ok(read) = std::fs::read_dir(path) else { return false };
        return read.flatten().any(|e| e.file_name().to_string_lossy().ends_with(deixis::dataset::SIDECAR_SUFFIX));
    }
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    name.ends_with(".json") && !name.ends_with(".scenario.json") && !name.ends_with(deixis::dataset::SIDECAR_SUFFIX)
}

/// Opens a dataset (folder with annotation sidecars, or a manifest) or a
/// recording (video, image folder, image, scenario).
pub fn open_path(path: &Path) -> Result<Opened, String> {
    if looks_like_dataset(path) {
        let entries = open_dataset(path).map_err(|e| e.to_string())?;
        let first = entries.iter().find(|e| e.recording.exists()).map_or_else(
            || Err(format!("{}: none of its recordings exists", path.display())),
            |e| open_recording(&e.recording, Some(&e.annotation_path)),
        );
        return Ok(Opened::Dataset { path: path.to_path_buf(), entries, first: Box::new(first) });
    }
    open_recording(path, None).map(|r| Opened::Recording(Box::new(r)))
}

/// An open in progress.
pub struct Opening {
    pub what: String,
    /// The frame to show once open (a restored session's frame).
    pub frame: usize,
    job: Job<Result<Opened, String>>,
}

impl Opening {
    pub fn start(
        what: String,
        frame: usize,
        body: impl FnOnce() -> Result<Opened, String> + Send + 'static,
        wake: deixis::worker::Wake,
    ) -> Self {
        let job = Job::spawn("deixis-open", 0, wake, Err, move |cx| (cx.send)(body()));
        Self { what, frame, job }
    }

    pub fn poll(&self) -> Option<Result<Opened, String>> {
        self.job.try_next()
    }

    /// Blocks until done (tests).
    pub fn wait(&self) -> Result<Opened, String> {
        self.job.wait_forever().unwrap_or_else(|| Err("the open was abandoned".into()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sample_is_an_annotated_three_cube_recording() {
        let s = sample();
        let a = s.annotation.unwrap();
        assert_eq!((a.ambiguity_class, a.objects.len()), (deixis::annotation::doc::AmbiguityClass::A4, 3));
        assert!(s.recording.info().frames > 100);
    }

    #[test]
    fn the_committed_re_enactment_opens_as_a_dataset_and_bad_paths_explain() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets/reenactment");
        match open_path(&dir) {
            Ok(Opened::Dataset { entries, first, .. }) => {
                assert_eq!(entries.len(), 118);
                assert!(first.is_ok());
            }
            _ => panic!("expected a dataset"),
        }
        let e = open_path(Path::new("/no/such/file.mp4")).err().unwrap();
        assert!(e.contains("/no/such/file.mp4"), "{e}");
    }
}
