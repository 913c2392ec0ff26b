//! Keyboard shortcuts and dropped files, read once per frame. Keys do
//! nothing while a text field has focus.

use egui::{Context, Key, Modifiers};

use crate::command::{AppCommand, PathPurpose};
use crate::overlays::layers::{Layer, LayerSettings};
use crate::DeixisApp;
use deixis::annotation::boxes::{drag_box, Handle};
use deixis::annotation::editor::Edit;
use deixis::geometry::{BoxPx, Point};

/// What annotation keys act on, when annotation mode is on.
pub struct EditTarget {
    /// The selected box: index, box, colour.
    pub selected: Option<(usize, BoxPx, String)>,
    pub frame: usize,
    pub frame_size: [u32; 2],
}

impl EditTarget {
    pub fn of(app: &DeixisApp) -> Option<Self> {
        let d = app.doc.as_ref().filter(|_| app.view.annotate.on)?;
        let a = d.annotation();
        let selected = app.view.annotate.selected_box.and_then(|i| a.objects.get(i).map(|o| (i, o.bbox, o.color.clone())));
        Some(Self { selected, frame: d.requested, frame_size: [d.info.width, d.info.height] })
    }
}

/// Undo, redo, save; in annotation mode also delete, nudge and `[` `]`.
fn edit_keys(i: &mut egui::InputState, target: Option<&EditTarget>, out: &mut Vec<AppCommand>) {
    if i.consume_key(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z) || i.consume_key(Modifiers::COMMAND, Key::Y) {
        out.push(AppCommand::Redo);
    }
    if i.consume_key(Modifiers::COMMAND, Key::Z) {
        out.push(AppCommand::Undo);
    }
    if i.consume_key(Modifiers::COMMAND, Key::S) {
        out.push(AppCommand::SaveAnnotation);
    }
    let Some((index, bbox, color)) = target.and_then(|t| t.selected.clone()) else { return };
    let Some(t) = target else { return };
    if i.consume_key(Modifiers::NONE, Key::Delete) || i.consume_key(Modifiers::NONE, Key::Backspace) {
        out.push(AppCommand::Annotate { edit: Edit::RemoveBox { index }, group: None });
        out.push(AppCommand::SelectBox(None));
        return;
    }
    for (key, dx, dy) in [(Key::ArrowLeft, -1.0, 0.0), (Key::ArrowRight, 1.0, 0.0), (Key::ArrowUp, 0.0, -1.0), (Key::ArrowDown, 0.0, 1.0)] {
        for (m, step) in [(Modifiers::SHIFT, 10.0), (Modifiers::NONE, 1.0)] {
            if i.consume_key(m, key) {
                let moved = drag_box(&bbox, Handle::Move, Point::new(dx * step, dy * step), t.frame_size);
                out.push(AppCommand::Annotate { edit: Edit::SetBox { index, bbox: moved }, group: None });
            }
        }
    }
    if i.consume_key(Modifiers::NONE, Key::OpenBracket) {
        out.push(AppCommand::Annotate { edit: Edit::MarkFirst { object: color.clone(), frame: t.frame }, group: None });
    }
    if i.consume_key(Modifiers::NONE, Key::CloseBracket) {
        out.push(AppCommand::Annotate { edit: Edit::MarkLast { object: color, frame: t.frame }, group: None });
    }
}

fn solo_key(layer: Layer) -> Option<Key> {
    layer.solo_key().and_then(Key::from_name)
}

/// Commands for the keys pressed this frame; solo keys act on `layers`.
pub fn shortcuts(ctx: &Context, layers: &mut LayerSettings, target: Option<EditTarget>) -> Vec<AppCommand> {
    if ctx.egui_wants_keyboard_input() {
        return Vec::new();
    }
    let mut out = Vec::new();
    ctx.input_mut(|i| {
        // Editing keys first: with a box selected, arrows nudge it.
        edit_keys(i, target.as_ref(), &mut out);
        let big = 10;
        if i.consume_key(Modifiers::NONE, Key::Space) {
            out.push(AppCommand::TogglePlay);
        }
        if i.consume_key(Modifiers::SHIFT, Key::ArrowRight) {
            out.push(AppCommand::StepBy(big));
        }
        if i.consume_key(Modifiers::SHIFT, Key::ArrowLeft) {
            out.push(AppCommand::StepBy(-big));
        }
        if i.consume_key(Modifiers::NONE, Key::ArrowRight) {
            out.push(AppCommand::StepBy(1));
        }
        if i.consume_key(Modifiers::NONE, Key::ArrowLeft) {
            out.push(AppCommand::StepBy(-1));
        }
        if i.consume_key(Modifiers::NONE, Key::Home) {
            out.push(AppCommand::GoTo(0));
        }
        if i.consume_key(Modifiers::NONE, Key::End) {
            out.push(AppCommand::GoTo(usize::MAX));
        }
        if i.consume_key(Modifiers::NONE, Key::F) {
            out.push(AppCommand::FitView);
        }
        if i.consume_key(Modifiers::NONE, Key::Z) {
            out.push(AppCommand::OneToOne);
        }
        if i.consume_key(Modifiers::COMMAND, Key::O) {
            out.push(AppCommand::ChoosePath(PathPurpose::Open));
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
    out
}

/// Files dropped on the window: the first one is opened.
pub fn dropped_files(ctx: &Context) -> Vec<AppCommand> {
    ctx.input(|i| i.raw.dropped_files.first().map(|f| f.path().to_path_buf()))
        .map(|p| AppCommand::UsePath(PathPurpose::Open, p))
        .into_iter()
        .collect()
}
