//! A folder of images as a recording (natural order: frame2 before frame10).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::{Backend, FrameCache, FrameResult, Recording, RecordingError, RecordingInfo};
use crate::imageio::{list_images, load_rgb, ImageIoError};

/// Image sequences carry no timing; this rate is assumed (the paper's camera).
pub const DEFAULT_FPS: f64 = 30.0;

pub struct ImageFolder {
    source: String,
    files: Vec<PathBuf>,
    info: RecordingInfo,
    cache: FrameCache,
}

impl ImageFolder {
    /// Every image in `dir`; all must have the first one's size (checked
    /// from the headers, without decoding).
    pub fn open(dir: &Path) -> Result<Self, RecordingError> {
        Self::from_files(list_images(dir)?, &dir.display().to_string())
    }

    pub fn from_files(files: Vec<PathBuf>, source: &str) -> Result<Self, RecordingError> {
        let dims = crate::imageio::header_size;
        let first = files.first().ok_or_else(|| ImageIoError::Empty { path: source.to_string() })?;
        let (w, h) = dims(first)?;
        for f in &files[1..] {
            let (fw, fh) = dims(f)?;
            if (fw, fh) != (w, h) {
                return Err(RecordingError::MixedSizes { path: f.display().to_string(), w: fw, h: fh, first_w: w, first_h: h });
            }
        }
        let info = RecordingInfo { frames: files.len(), fps: DEFAULT_FPS, width: w, height: h, backend: Backend::Images };
        Ok(Self { source: source.to_string(), files, info, cache: FrameCache::new(16) })
    }

    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }
}

impl Recording for ImageFolder {
    fn info(&self) -> &RecordingInfo {
        &self.info
    }

    fn source(&self) -> String {
        self.source.clone()
    }

    fn frame_name(&self, n: usize) -> String {
        self.files.get(n).map(|p| crate::imageio::file_name(p)).unwrap_or_else(|| format!("#{n}"))
    }

    fn frame(&self, n: usize) -> FrameResult {
        let path = self.files.get(n).ok_or_else(|| self.out_of_range(n))?;
        if let Some(img) = self.cache.get(n) {
            return Ok(img);
        }
        let img = load_rgb(path)?;
        if img.dimensions() != (self.info.width, self.info.height) {
            let (w, h) = img.dimensions();
            return Err(RecordingError::MixedSizes {
                path: path.display().to_string(),
                w,
                h,
                first_w: self.info.width,
                first_h: self.info.height,
            });
        }
        let img = Arc::new(img);
        self.cache.put(n, img.clone());
        Ok(img)
    }
}
