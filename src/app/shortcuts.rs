//! Keyboard shortcuts and dropped files, read once per frame. Keys do
//! nothing while a text field has focus.

use egui::{Context, Key, Modifiers};

use super::command::{AppCommand, PathPurpose};
use super::layers::{Layer, LayerSettings};

fn solo_key(layer: Layer) -> Option<Key> {
    layer.solo_key().and_then(Key::from_name)
}

/// Commands for the keys pressed this frame; solo keys act on `layers`.
pub fn shortcuts(ctx: &Context, layers: &mut LayerSettings) -> Vec<AppCommand> {
    if ctx.egui_wants_keyboard_input() {
        return Vec::new();
    }
    let mut out = Vec::new();
    ctx.input_mut(|i| {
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
