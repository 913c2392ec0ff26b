//! What panels ask the app to do. Panels draw and return commands; the app
//! applies them in one place.

use std::path::PathBuf;

/// Files chosen through a dialog or a typed path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathPurpose {
    Open,
    LoadParams,
    SaveParams,
    LoadSkin,
    LoadGwr,
}

impl PathPurpose {
    pub fn title(self) -> &'static str {
        match self {
            PathPurpose::Open => "Open a recording or dataset",
            PathPurpose::LoadParams => "Load parameters (JSON)",
            PathPurpose::SaveParams => "Save parameters as (JSON)",
            PathPurpose::LoadSkin => "Load a skin model",
            PathPurpose::LoadGwr => "Load a GWR model",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum AppCommand {
    /// Ask for a path: a native dialog when one exists, else a path field.
    ChoosePath(PathPurpose),
    /// Show the typed-path field for `purpose`.
    TypePath(PathPurpose),
    UsePath(PathPurpose, PathBuf),
    OpenSample,
    OpenDatasetEntry(usize),
    GoTo(usize),
    StepBy(i64),
    TogglePlay,
    /// The parameters in the settings were edited in place.
    ParamsEdited,
    ResetParams,
    SaveParameterSet(String),
    LoadParameterSet(String),
    BuiltinSkin,
    UnloadGwr,
    StartEyedropper(usize),
    /// Sets an object colour's ranges from the pixels in a rectangle.
    PickRanges {
        color: usize,
        rect_in_image: [u32; 4],
    },
    FitView,
    OneToOne,
    Dismiss(usize),
}
