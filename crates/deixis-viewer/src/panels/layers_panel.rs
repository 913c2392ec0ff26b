//! The layers panel: visibility, opacity and solo per layer, in drawing order.

use crate::command::{Commands, SettingsCommand, ViewCommand};
use crate::context::ViewerContext;
use deixis::overlay::layers::{Layer, LayerSettings};
use deixis::overlay::topology::NodeColour;

/// Edits a copy of the layer settings and the node colouring; sends them
/// when they changed.
pub fn layers_panel_ui(ui: &mut egui::Ui, cx: &ViewerContext) -> Commands {
    let mut out = Commands::default();
    let (mut layers, mut node_colour) = (cx.settings.layers.clone(), cx.view.node_colour);
    layers_ui(ui, &mut layers, &mut node_colour);
    if layers != cx.settings.layers {
        out.send(SettingsCommand::SetLayers(layers));
    }
    if node_colour != cx.view.node_colour {
        out.send(ViewCommand::SetNodeColour(node_colour));
    }
    out
}

fn layers_ui(ui: &mut egui::Ui, layers: &mut LayerSettings, node_colour: &mut NodeColour) {
    ui.heading("Layers");
    if let Some(s) = layers.solo {
        ui.horizontal(|ui| {
            ui.label(format!("solo: {}", s.title()));
            if ui.small_button("end solo (Esc)").clicked() {
                layers.solo = None;
            }
        });
    }
    egui::Grid::new("layers_grid").num_columns(3).striped(true).show(ui, |ui| {
        for layer in Layer::ALL {
            let key = layer.solo_key();
            let style = layers.style_mut(layer);
            ui.checkbox(&mut style.visible, layer.title());
            ui.add(egui::Slider::new(&mut style.opacity, 0.0..=1.0).show_value(false).text(""))
                .on_hover_text(format!("{} opacity", layer.title()));
            if let Some(k) = key {
                let soloed = layers.solo == Some(layer);
                if ui.selectable_label(soloed, format!("solo {k}")).on_hover_text(format!("Show only this layer (key {k})")).clicked() {
                    layers.toggle_solo(layer);
                }
            } else {
                ui.label("");
            }
            ui.end_row();
        }
    });
    ui.checkbox(&mut layers.labels, "Labels (drawn last)");
    ui.horizontal(|ui| {
        ui.label("GWR nodes by");
        ui.radio_value(node_colour, NodeColour::Habituation, "habituation");
        ui.radio_value(node_colour, NodeColour::Activation, "activation");
    });
}
