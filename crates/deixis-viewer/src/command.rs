//! What panels ask the app to do. Panels read a [`crate::ViewerContext`]
//! and return commands; only the root (`deixis_app`) applies them, one area
//! at a time: the document, the view, the jobs and the settings.

use std::path::PathBuf;

use deixis::annotation::editor::Edit;
use deixis::annotation::skin_labels::Brush;
use deixis::gwr::params::GwrParams;
use deixis::params::Params;
use egui::{Pos2, Rect};

use crate::state::evaluation_window::{Cell, EvaluationSetup};
use crate::state::settings::PlayMode;
use crate::state::view::{BoxDragStart, ViewTransform};
use deixis::overlay::layers::LayerSettings;
use deixis::overlay::topology::NodeColour;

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
    /// The frame shown with its layers (PNG).
    ExportFrame,
    /// The annotated interval under the cursor (else the whole recording)
    /// with its layers: a video, or an existing folder for PNGs.
    ExportClip,
    /// A live source, always typed: `/dev/video0`, a stream URL,
    /// `lavfi:GRAPH` or raw ffmpeg input arguments.
    OpenLive,
    /// Where the live session is recorded (a video file).
    RecordLive,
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
            PathPurpose::ExportFrame => "Export the frame with its layers (PNG)",
            PathPurpose::ExportClip => "Export the clip with its layers (.mp4/.mkv/.webm, or a folder for PNGs)",
            PathPurpose::OpenLive => "Open a live source (/dev/video0, rtsp://…, udp://…, lavfi:testsrc2, or ffmpeg input arguments)",
            PathPurpose::RecordLive => "Record the live session to (.mkv/.mp4/.webm)",
        }
    }

    /// Dialogs for these ask where to write.
    pub fn saves(self) -> bool {
        matches!(
            self,
            PathPurpose::SaveParams
                | PathPurpose::SaveAnnotationAs
                | PathPurpose::ExportAnnotationCsv
                | PathPurpose::ExportAnnotationJson
                | PathPurpose::ExportFrame
                | PathPurpose::ExportClip
                | PathPurpose::RecordLive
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

/// One request from a panel, by the area it changes.
#[derive(Clone, Debug, PartialEq)]
pub enum AppCommand {
    Document(DocumentCommand),
    View(ViewCommand),
    Jobs(JobCommand),
    Settings(SettingsCommand),
}

/// The open recording or dataset and its annotation.
#[derive(Clone, Debug, PartialEq)]
pub enum DocumentCommand {
    OpenSample,
    OpenDatasetEntry(usize),
    /// Recording `entry` of the evaluated list, at `frame`.
    OpenEntryAt {
        entry: usize,
        frame: usize,
    },
    GoTo(usize),
    StepBy(i64),
    TogglePlay,
    /// An edit of the ground truth; edits of one `group` are one undo step.
    Annotate {
        edit: Edit,
        group: Option<u64>,
    },
    /// A step of a skin-label stroke on the frame shown.
    SkinStroke(StrokeStep),
    /// Writes the taught skin model beside the labels and names it in the sidecar.
    SaveTaughtModel,
    Undo,
    Redo,
    SaveAnnotation,
    /// Of a live session.
    Live(LiveAction),
}

/// What the live bar asks of a live session.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LiveAction {
    /// Freeze the view on the frame shown (capture goes on) or go live again.
    Pause(bool),
    /// Asks where to record, then records.
    Record,
    /// Stops recording; the recording then opens as a recording.
    StopRecording,
    /// Opens the source again after it went away.
    Reconnect,
}

/// How the frame is looked at, and which windows and fields are open;
/// nothing here is saved.
#[derive(Clone, Debug, PartialEq)]
pub enum ViewCommand {
    /// Zoom and pan of the frame view.
    SetTransform(ViewTransform),
    /// What the frame view saw this frame: its rectangle on screen, the image
    /// pixel and the GWR node under the cursor.
    FrameViewShown {
        rect: Rect,
        hover_in_image: Option<Pos2>,
        hovered_node: Option<usize>,
    },
    FitView,
    OneToOne,
    SetNodeColour(NodeColour),
    StartEyedropper(usize),
    /// Where an eyedropper drag started (`None`: it ended).
    SetPickStart(Option<Pos2>),
    Dismiss(usize),
    /// Annotation mode on or off.
    ToggleAnnotate,
    /// Boxes (`false`) or skin labels (`true`) in annotation mode.
    SetSkinMode(bool),
    SelectBox(Option<usize>),
    /// The colour new boxes get.
    SetNewBoxLabel(String),
    SetBrush(Brush),
    SetBrushRadius(f64),
    /// A box drag begins; the root gives it its undo group.
    BeginBoxDrag(BoxDragStart),
    EndBoxDrag,
    /// An interval end on the timeline is grabbed; the root gives the drag its undo group.
    BeginBandDrag {
        interval: usize,
        first_end: bool,
    },
    EndBandDrag,
    /// Show the typed-path field for `purpose`.
    TypePath(PathPurpose),
    SetPathText(String),
    ClosePathPrompt,
    SetParameterSetName(String),
    ToggleTraining,
    ShowTraining(bool),
    ToggleEvaluation,
    ShowEvaluation(bool),
    SetEvaluationSetup(EvaluationSetup),
    /// The GWR grid cell whose table is shown.
    SelectGwrCell(usize),
    SelectEvalCell(Cell),
}

/// Work off the UI thread: dialogs, opening, the scan, training, evaluation.
#[derive(Clone, Debug, PartialEq)]
pub enum JobCommand {
    /// Ask for a path: a native dialog when one exists, else a path field.
    ChoosePath(PathPurpose),
    /// A path for `purpose` (from the dialog, the field, a drop or a menu).
    UsePath(PathPurpose, PathBuf),
    /// Stops the timeline scan where it is.
    CancelScan,
    /// Scans the timeline again from the start.
    RestartScan,
    SetTrainingParams(GwrParams),
    StartTraining,
    CancelTraining,
    StopTrainingEarly,
    StartEvaluation,
    CancelEvaluation,
    CancelExport,
}

/// What is saved between sessions: parameters, layers, models, play mode.
#[derive(Clone, Debug, PartialEq)]
pub enum SettingsCommand {
    /// New pipeline parameters (applied when valid).
    SetParams(Box<Params>),
    ResetParams,
    SaveParameterSet(String),
    LoadParameterSet(String),
    /// Sets an object colour's ranges from the pixels in a rectangle.
    PickRanges {
        color: usize,
        rect_in_image: [u32; 4],
    },
    SetLayers(LayerSettings),
    SetPlayMode(PlayMode),
    BuiltinSkin,
    UnloadGwr,
    /// The trained model becomes the viewer's GWR.
    UseTrainedModel,
}

impl From<DocumentCommand> for AppCommand {
    fn from(c: DocumentCommand) -> Self {
        AppCommand::Document(c)
    }
}

impl From<ViewCommand> for AppCommand {
    fn from(c: ViewCommand) -> Self {
        AppCommand::View(c)
    }
}

impl From<JobCommand> for AppCommand {
    fn from(c: JobCommand) -> Self {
        AppCommand::Jobs(c)
    }
}

impl From<SettingsCommand> for AppCommand {
    fn from(c: SettingsCommand) -> Self {
        AppCommand::Settings(c)
    }
}

/// Where panels put their commands (rerun's `CommandSender`).
#[derive(Debug, Default)]
pub struct Commands(Vec<AppCommand>);

impl Commands {
    pub fn send(&mut self, c: impl Into<AppCommand>) {
        self.0.push(c.into());
    }

    pub fn extend(&mut self, other: Commands) {
        self.0.extend(other.0);
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    pub fn into_vec(self) -> Vec<AppCommand> {
        self.0
    }
}
