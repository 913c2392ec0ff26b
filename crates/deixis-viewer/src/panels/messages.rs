//! Dismissable messages: every error the user should see, never a panic.

use egui::{Color32, RichText};

use crate::command::{Commands, ViewCommand};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    Info,
    Error,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Message {
    pub level: Level,
    pub text: String,
}

#[derive(Default)]
pub struct Messages {
    pub items: Vec<Message>,
}

/// At most this many are kept; the oldest go first.
const MAX_MESSAGES: usize = 8;

impl Messages {
    /// An error (a message or a typed error: its text is shown).
    pub fn error(&mut self, text: impl std::fmt::Display) {
        self.push(Level::Error, text.to_string());
    }

    pub fn info(&mut self, text: impl std::fmt::Display) {
        self.push(Level::Info, text.to_string());
    }

    fn push(&mut self, level: Level, text: String) {
        // The same message again (a failing frame during playback) once.
        if self.items.iter().any(|m| m.text == text) {
            return;
        }
        self.items.push(Message { level, text });
        if self.items.len() > MAX_MESSAGES {
            self.items.remove(0);
        }
    }

    pub fn dismiss(&mut self, i: usize) {
        if i < self.items.len() {
            self.items.remove(i);
        }
    }
}

/// The message strip at the top of the frame view.
pub fn messages_ui(ui: &mut egui::Ui, messages: &Messages) -> Commands {
    let mut out = Commands::default();
    for (i, m) in messages.items.iter().enumerate() {
        let (fill, icon) = match m.level {
            Level::Error => (Color32::from_rgb(110, 20, 20), "⚠"),
            Level::Info => (Color32::from_rgb(20, 60, 100), "ℹ"),
        };
        egui::Frame::new().fill(fill).inner_margin(6.0).corner_radius(4.0).show(ui, |ui| {
            ui.horizontal(|ui| {
                // The cross first, so a long message never pushes it away.
                if ui.small_button("✕").on_hover_text("Dismiss").clicked() {
                    out.send(ViewCommand::Dismiss(i));
                }
                ui.add(egui::Label::new(RichText::new(format!("{icon} {}", m.text)).color(Color32::WHITE)).wrap());
            });
        });
    }
    out
}
