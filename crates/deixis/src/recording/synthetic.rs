//! Synthetic recordings: frames rendered on demand from a scenario, no
//! files on disk but the (small) scenario itself.

use std::path::Path;
use std::sync::Arc;

use super::{Backend, FrameCache, FrameResult, Recording, RecordingError, RecordingInfo};
use crate::synth::gesture::Scenario;
use crate::synth::render::Renderer;

pub fn is_scenario_path(p: &Path) -> bool {
    p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.ends_with(".scenario.json"))
}

pub struct SyntheticRecording {
    source: String,
    /// Holds the scenario and the still part of every frame, made on first use.
    renderer: Renderer,
    info: RecordingInfo,
    cache: FrameCache,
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
        Self { source: source.to_string(), renderer: Renderer::new(scenario), info, cache: FrameCache::new(8) }
    }

    pub fn open(path: &Path) -> Result<Self, RecordingError> {
        let scenario = Scenario::load(path)?;
        Ok(Self::new(scenario, &path.display().to_string()))
    }

    pub fn scenario(&self) -> &Scenario {
        self.renderer.scenario()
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
        let img = self.renderer.frame(n).map_err(|e| RecordingError::Other { path: self.source.clone(), reason: e.to_string() })?;
        let img = Arc::new(img);
        self.cache.put(n, img.clone());
        Ok(img)
    }
}
