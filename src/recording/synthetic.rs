//! Synthetic recordings: frames rendered on demand from a scenario, no
//! files on disk but the (small) scenario itself.

use std::path::Path;
use std::sync::Arc;

use super::{Backend, FrameCache, FrameResult, Recording, RecordingError, RecordingInfo};
use crate::synth::gesture::Scenario;

pub fn is_scenario_path(p: &Path) -> bool {
    p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.ends_with(".scenario.json"))
}

pub struct SyntheticRecording {
    source: String,
    scenario: Scenario,
    info: RecordingInfo,
    cache: FrameCache,
    /// The still part of every frame, rendered on first use.
    background: std::sync::OnceLock<image::RgbImage>,
}

impl SyntheticRecording {
    pub fn new(scenario: Scenario, source: &str) -> Self {
        let info = RecordingInfo {
            frames: scenario.frames,
            fps: scenario.fps,
            width: crate::synth::scene::FRAME_WIDTH,
            height: crate::synth::scene::FRAME_HEIGHT,
            backend: Backend::Synthetic,
        };
        Self { source: source.to_string(), scenario, info, cache: FrameCache::new(8), background: std::sync::OnceLock::new() }
    }

    pub fn open(path: &Path) -> Result<Self, RecordingError> {
        let scenario = Scenario::load(path).map_err(|reason| RecordingError::Other { path: path.display().to_string(), reason })?;
        Ok(Self::new(scenario, &path.display().to_string()))
    }

    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }
}

impl Recording for SyntheticRecording {
    fn info(&self) -> &RecordingInfo {
        &self.info
    }

    fn source(&self) -> String {
        self.source.clone()
    }

    fn frame(&self, n: usize) -> FrameResult {
        if n >= self.info.frames {
            return Err(self.out_of_range(n));
        }
        if let Some(img) = self.cache.get(n) {
            return Ok(img);
        }
        let scene = self.scenario.scene_at(n);
        let background = self.background.get_or_init(|| crate::synth::scene::render_background(&scene));
        let img = Arc::new(crate::synth::scene::render_over(background, &scene));
        self.cache.put(n, img.clone());
        Ok(img)
    }
}
