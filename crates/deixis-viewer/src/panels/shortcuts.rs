//! Keyboard shortcuts and dropped files, read once per frame. Keys do
//! nothing while a text field has focus.

use egui::{Context, Key, Modifiers};

use crate::command::{Commands, DocumentCommand, JobCommand, PathPurpose, SettingsCommand, ViewCommand};
use crate::context::ViewerContext;
use deixis::annotation::boxes::{drag_box, Handle};
use deixis::annotation::editor::Edit;
use deixis::geometry::{BoxPx, Point};
use deixis::overlay::layers::Layer;

/// What annotation keys act on, when annotation mode is on.
pub struct EditTarget {
    /// The selected box: index, box, colour.
    pub selected: Option<(usize, BoxPx, String)>,
    pub frame: usize,
    pub frame_size: [u32; 2],
}

impl EditTarget {
    pub fn of(cx: &ViewerContext) -> Option<Self> {
        let d = cx.doc.filter(|_| cx.view.annotate.on)?;
        let a = d.annotation();
        let selected = cx.view.annotate.selected_box.and_then(|i| a.objects.get(i).map(|o| (i, o.bbox, o.color.clone())));
        Some(Self { selected, frame: d.requested, frame_size: [d.info.width, d.info.height] })
    }
}

/// Undo, redo, save; in annotation mode also delete, nudge and `[` `]`.
fn edit_keys(i: &mut egui::InputState, target: Option<&EditTarget>, out: &mut Commands) {
    if i.consume_key(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z) || i.consume_key(Modifiers::COMMAND, Key::Y) {
        out.send(DocumentCommand::Redo);
    }
    if i.consume_key(Modifiers::COMMAND, Key::Z) {
        out.send(DocumentCommand::Undo);
    }
    if i.consume_key(Modifiers::COMMAND, Key::S) {
        out.send(DocumentCommand::SaveAnnotation);
    }
    let Some((index, bbox, color)) = target.and_then(|t| t.selected.clone()) else { return };
    let Some(t) = target else { return };
    if i.consume_key(Modifiers::NONE, Key::Delete) || i.consume_key(Modifiers::NONE, Key::Backspace) {
        out.send(DocumentCommand::Annotate { edit: Edit::RemoveBox { index }, group: None });
        out.send(ViewCommand::SelectBox(None));
        return;
    }
    for (key, dx, dy) in [(Key::ArrowLeft, -1.0, 0.0), (Key::ArrowRight, 1.0, 0.0), (Key::ArrowUp, 0.0, -1.0), (Key::ArrowDown, 0.0, 1.0)] {
        for (m, step) in [(Modifiers::SHIFT, 10.0), (Modifiers::NONE, 1.0)] {
            if i.consume_key(m, key) {
                let moved = drag_box(&bbox, Handle::Move, Point::new(dx * step, dy * step), t.frame_size);
                out.send(DocumentCommand::Annotate { edit: Edit::SetBox { index, bbox: moved }, group: None });
            }
        }
    }
    if i.consume_key(Modifiers::NONE, Key::OpenBracket) {
        out.send(DocumentCommand::Annotate { edit: Edit::MarkFirst { object: color.clone(), frame: t.frame }, group: None });
    }
    if i.consume_key(Modifiers::NONE, Key::CloseBracket) {
        out.send(DocumentCommand::Annotate { edit: Edit::MarkLast { object: color, frame: t.frame }, group: None });
    }
}

fn solo_key(layer: Layer) -> Option<Key> {
    layer.solo_key().and_then(Key::from_name)
}

/// Commands for the keys pressed this frame; solo keys change a copy of the
/// layer settings.
pub fn shortcuts(ctx: &Context, cx: &ViewerContext) -> Commands {
    let mut out = Commands::default();
    if ctx.egui_wants_keyboard_input() {
        return out;
    }
    let target = EditTarget::of(cx);
    let mut layers = cx.settings.layers.clone();
    ctx.input_mut(|i| {
        // Editing keys first: with a box selected, arrows nudge it.
        edit_keys(i, target.as_ref(), &mut out);
        let big = 10;
        if i.consume_key(Modifiers::NONE, Key::Space) {
            out.send(DocumentCommand::TogglePlay);
        }
        if i.consume_key(Modifiers::SHIFT, Key::ArrowRight) {
            out.send(DocumentCommand::StepBy(big));
        }
        if i.consume_key(Modifiers::SHIFT, Key::ArrowLeft) {
            out.send(DocumentCommand::StepBy(-big));
        }
        if i.consume_key(Modifiers::NONE, Key::ArrowRight) {
            out.send(DocumentCommand::StepBy(1));
        }
        if i.consume_key(Modifiers::NONE, Key::ArrowLeft) {
            out.send(DocumentCommand::StepBy(-1));
        }
        if i.consume_key(Modifiers::NONE, Key::Home) {
            out.send(DocumentCommand::GoTo(0));
        }
        if i.consume_key(Modifiers::NONE, Key::End) {
            out.send(DocumentCommand::GoTo(usize::MAX));
        }
        if i.consume_key(Modifiers::NONE, Key::F) {
            out.send(ViewCommand::FitView);
        }
        if i.consume_key(Modifiers::NONE, Key::Z) {
            out.send(ViewCommand::OneToOne);
        }
        if i.consume_key(Modifiers::COMMAND, Key::O) {
            out.send(JobCommand::ChoosePath(PathPurpose::Open));
        }
        if i.consume_key(Modifiers::NONE, Key::Escape) {
            layers.solo = None;
        }
        for layer in Layer::ALL {
            if let Some(k) = solo_key(layer) {
                if i.consume_key(Modifiers::NONE, k) {
                    layers.toggle_solo(layer);
                }
            }
        }
    });
    if layers != cx.settings.layers {
        out.send(SettingsCommand::SetLayers(layers));
    }
    out
}

/// Files dropped on the window: the first one is opened.
pub fn dropped_files(ctx: &Context) -> Commands {
    let mut out = Commands::default();
    if let Some(p) = ctx.input(|i| i.raw.dropped_files.first().map(|f| f.path().to_path_buf())) {
        out.send(JobCommand::UsePath(PathPurpose::Open, p));
    }
    out
}
