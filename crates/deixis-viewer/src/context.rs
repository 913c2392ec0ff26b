//! What every panel reads, and nothing it can change: the settings, the view
//! state, the document, the models, the jobs' state and the textures the root
//! prepared for this frame (rerun's `ViewerContext`). Panels answer with
//! [`crate::command::Commands`].

use std::path::PathBuf;
use std::sync::Arc;

use crate::deixis_app::{DatasetState, PaintedPoints};
use crate::overlays::textures::FrameTextures;
use crate::panels::messages::Messages;
use crate::state::document::Document;
use crate::state::evaluation_window::Evaluation;
use crate::state::playback::Playback;
use crate::state::settings::Settings;
use crate::state::training_window::Training;
use crate::state::view::ViewState;
use deixis::dataset::Entry;
use deixis::gwr::model_file::GwrModel;
use deixis::vision::skin::SkinModel;

pub struct ViewerContext<'a> {
    pub settings: &'a Settings,
    pub view: &'a ViewState,
    pub doc: Option<&'a Document>,
    pub dataset: Option<&'a DatasetState>,
    pub messages: &'a Messages,
    pub skin: &'a SkinModel,
    /// Changes with every skin model loaded (texture cache key).
    pub skin_id: u64,
    pub gwr: Option<&'a Arc<GwrModel>>,
    pub playback: &'a Playback,
    pub training: &'a Training,
    pub evaluation: &'a Evaluation,
    /// The export running: what it writes, frames written and to write.
    pub export: Option<(&'a str, (usize, usize))>,
    /// What is being opened in the background, if anything.
    pub opening: Option<&'a str>,
    /// Where named parameter sets are kept.
    pub parameter_sets_dir: Option<PathBuf>,
    /// Timings in the status line (off in snapshot tests: they vary).
    pub show_timings: bool,
    pub textures: Textures<'a>,
}

/// Textures and derived data the root made ready before the panels ran.
#[derive(Clone, Copy, Default)]
pub struct Textures<'a> {
    pub frame: Option<&'a FrameTextures>,
    /// The skin model's Cb/Cr plane at Θ.
    pub chroma_plane: Option<&'a egui::TextureHandle>,
    /// The painted labels of the frame shown.
    pub labels: Option<&'a egui::TextureHandle>,
    pub painted_points: Option<&'a PaintedPoints>,
}

impl ViewerContext<'_> {
    /// The skin model in use: taught from painted labels, else the loaded
    /// one; with an id that changes whenever it does, and whether it is taught.
    pub fn skin_in_use(&self) -> (&SkinModel, u64, bool) {
        skin_in_use(self.doc, self.skin, self.skin_id)
    }

    /// How many recordings training would use.
    pub fn training_entry_count(&self) -> usize {
        training_entry_count(self.dataset, self.doc)
    }

    /// What the evaluation runs on: every recording of the open dataset.
    pub fn evaluation_entries(&self) -> impl Iterator<Item = &Entry> {
        evaluation_entries(self.dataset)
    }

    /// Names of the saved parameter sets, sorted.
    pub fn parameter_sets(&self) -> Vec<String> {
        let Some(dir) = &self.parameter_sets_dir else { return Vec::new() };
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .map(|r| r.flatten().filter_map(|e| e.file_name().to_string_lossy().strip_suffix(".json").map(str::to_string)).collect())
            .unwrap_or_default();
        names.sort();
        names
    }
}

pub(crate) fn skin_in_use<'a>(doc: Option<&'a Document>, skin: &'a SkinModel, skin_id: u64) -> (&'a SkinModel, u64, bool) {
    match doc.and_then(|d| d.teach.taught.as_ref().map(|m| (m, d.teach.taught_id))) {
        Some((m, k)) => (m, (skin_id << 32) + k + 1, true),
        None => (skin, skin_id << 32, false),
    }
}

pub(crate) fn evaluation_entries(dataset: Option<&DatasetState>) -> impl Iterator<Item = &Entry> {
    dataset.into_iter().flat_map(|ds| ds.entries.iter()).filter(|e| e.recording.exists())
}

pub(crate) fn trains_on(e: &Entry) -> bool {
    e.recording.exists() && !e.annotation.intervals.is_empty()
}

pub(crate) fn training_entry_count(dataset: Option<&DatasetState>, doc: Option<&Document>) -> usize {
    match dataset {
        Some(ds) => ds.entries.iter().filter(|e| trains_on(e)).count(),
        None => doc.is_some_and(|d| d.path.is_some() && d.editor.path.is_some() && !d.annotation().intervals.is_empty()) as usize,
    }
}
