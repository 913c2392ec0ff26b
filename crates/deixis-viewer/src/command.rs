//! What panels ask the app to do. Panels draw and return commands; the app
//! applies them in one place.

use std::path::PathBuf;

use deixis::annotation::editor::Edit;

/// Files chosen through a dialog or a typed path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathPurpose {
    Open,
    LoadParams,
    SaveParams,
    LoadSkin,
    LoadGwr,
    SaveAnnotationAs,
    ImportAnnotationCsv,
    ExportAnnotationCsv,
    ImportAnnotationJson,
    ExportAnnotationJson,
    ExportGwrJson,
    /// A folder for the authors' npy layout.
    ExportGwrNpy,
    ExportEvalMarkdown,
    ExportEvalCsv,
    ExportEvalJson,
}

impl PathPurpose {
    pub fn title(self) -> &'static str {
        match self {
            PathPurpose::Open => "Open a recording or dataset",
            PathPurpose::LoadParams => "Load parameters (JSON)",
            PathPurpose::SaveParams => "Save parameters as (JSON)",
            PathPurpose::LoadSkin => "Load a skin model",
            PathPurpose::LoadGwr => "Load a GWR model",
            PathPurpose::SaveAnnotationAs => "Save the annotation as (deixis JSON)",
            PathPurpose::ImportAnnotationCsv => "Import the annotation from the authors' CSV",
            PathPurpose::ExportAnnotationCsv => "Export the annotation as the authors' CSV",
            PathPurpose::ImportAnnotationJson => "Import an annotation (deixis JSON)",
            PathPurpose::ExportAnnotationJson => "Export the annotation (deixis JSON)",
            PathPurpose::ExportGwrJson => "Export the trained GWR (deixis JSON)",
            PathPurpose::ExportGwrNpy => "Export the trained GWR (folder for the authors' npy files)",
            PathPurpose::ExportEvalMarkdown => "Export the evaluation (Markdown)",
            PathPurpose::ExportEvalCsv => "Export the evaluation tables (CSV)",
            PathPurpose::ExportEvalJson => "Export the evaluation (JSON)",
        }
    }

    /// Dialogs for these ask where to write.
    pub fn saves(self) -> bool {
        matches!(
            self,
            PathPurpose::SaveParams | PathPurpose::SaveAnnotationAs | PathPurpose::ExportAnnotationCsv | PathPurpose::ExportAnnotationJson
        )
    }
}

/// The steps of painting one stroke.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StrokeStep {
    Begin,
    /// A brush disc at this point (image pixels).
    Paint(deixis::geometry::Point),
    /// The button was released: the stroke is one undo step, and the model is taught.
    End,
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
    /// Stops the timeline scan where it is.
    CancelScan,
    /// Scans the timeline again from the start.
    RestartScan,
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
    /// Annotation mode on or off.
    ToggleAnnotate,
    /// An edit of the ground truth; edits of one `group` are one undo step.
    Annotate {
        edit: Edit,
        group: Option<u64>,
    },
    SelectBox(Option<usize>),
    /// A step of a skin-label stroke on the frame shown.
    SkinStroke(StrokeStep),
    /// Writes the taught skin model beside the labels and names it in the sidecar.
    SaveTaughtModel,
    Undo,
    Redo,
    SaveAnnotation,
    ToggleTraining,
    StartTraining,
    CancelTraining,
    StopTrainingEarly,
    /// The trained model becomes the viewer's GWR.
    UseTrainedModel,
    ToggleEvaluation,
    StartEvaluation,
    CancelEvaluation,
    SelectEvalCell(crate::state::evaluation_window::Cell),
    /// Recording `entry` of the evaluated list, at `frame`.
    OpenEntryAt {
        entry: usize,
        frame: usize,
    },
}
