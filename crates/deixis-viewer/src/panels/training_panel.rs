//! The training window: the dataset, every GWR parameter, extract and
//! train on a worker thread with live plots of nodes, edges and mean error
//! per epoch, cancel or stop early, then use or export the model.

use egui_plot::{Legend, Line, Plot};

use crate::command::{Commands, JobCommand, PathPurpose, SettingsCommand, ViewCommand};
use crate::context::ViewerContext;
use deixis::gwr::params::{GwrParams, TrainingRule};

pub fn training_panel_ui(ctx: &egui::Context, cx: &ViewerContext) -> Commands {
    let mut out = Commands::default();
    let mut open = cx.training.open;
    egui::Window::new("Train a GWR").open(&mut open).default_size([460.0, 620.0]).show(ctx, |ui| {
        let n = cx.training_entry_count();
        let source = match cx.dataset {
            Some(d) => format!("dataset {} · {n} annotated recordings", d.path.display()),
            None => format!("the open recording only ({n} with a saved annotation); open a dataset for more"),
        };
        ui.label(source);
        let running = cx.training.running();
        let mut params = cx.training.params.clone();
        params_ui(ui, &mut params, running);
        if params != cx.training.params {
            out.send(JobCommand::SetTrainingParams(params));
        }
        let t = &cx.training;
        ui.horizontal(|ui| {
            if t.running() {
                if ui.button("cancel").on_hover_text("Stop and keep nothing").clicked() {
                    out.send(JobCommand::CancelTraining);
                }
                if ui.button("stop early").on_hover_text("Keep the model after the current epoch").clicked() {
                    out.send(JobCommand::StopTrainingEarly);
                }
            } else if ui.add_enabled(n > 0, egui::Button::new("extract features and train")).clicked() {
                out.send(JobCommand::StartTraining);
            }
        });
        if let Some(job) = &t.job {
            let (done, total) = job.progress();
            if t.samples == 0 {
                let share = done as f32 / total.max(1) as f32;
                ui.add(
                    egui::ProgressBar::new(share)
                        .text(format!("features: {done}/{} frames, {}/{} recordings", total, t.extracted.0, t.extracted.1)),
                );
            } else {
                let share = t.history.len() as f32 / t.params.epochs.max(1) as f32;
                ui.add(egui::ProgressBar::new(share).text(format!("epoch {}/{}", t.history.len(), t.params.epochs)));
            }
        }
        ui.label(&t.status);
        plots_ui(ui, cx);
        let t = &cx.training;
        if let Some(m) = &t.model {
            ui.horizontal(|ui| {
                if ui.button("use in the viewer").clicked() {
                    out.send(SettingsCommand::UseTrainedModel);
                }
                if ui.button("export JSON…").clicked() {
                    out.send(JobCommand::ChoosePath(PathPurpose::ExportGwrJson));
                }
                if ui
                    .button("export npy…")
                    .on_hover_text("The authors' layout: a folder of weights/labels/edges/error_count .npy")
                    .clicked()
                {
                    out.send(JobCommand::ChoosePath(PathPurpose::ExportGwrNpy));
                }
                ui.weak(format!("{} nodes", m.network.len()));
            });
        }
    });
    if open != cx.training.open {
        out.send(ViewCommand::ShowTraining(open));
    }
    out
}

fn plots_ui(ui: &mut egui::Ui, cx: &ViewerContext) {
    let h = &cx.training.history;
    if h.is_empty() {
        return;
    }
    let series = |f: fn(&deixis::gwr::train::EpochStats) -> f64| -> Vec<[f64; 2]> { h.iter().map(|s| [s.epoch as f64, f(s)]).collect() };
    ui.label("network size per epoch");
    Plot::new("training_size").height(150.0).legend(Legend::default()).allow_scroll(false).show(ui, |p| {
        p.line(Line::new("nodes", series(|s| s.nodes as f64)));
        p.line(Line::new("edges", series(|s| s.edges as f64)));
    });
    ui.label("mean distance to the BMU per epoch");
    Plot::new("training_error").height(120.0).legend(Legend::default()).allow_scroll(false).show(ui, |p| {
        p.line(Line::new("mean error", series(|s| s.mean_distance)));
    });
}

fn params_ui(ui: &mut egui::Ui, p: &mut GwrParams, running: bool) {
    ui.add_enabled_ui(!running, |ui| {
        egui::Grid::new("gwr_params").num_columns(1).show(ui, |ui| {
            for t in deixis::params::schema::GWR_TRAINING {
                crate::panels::params_panel::tunable_ui(ui, p, t);
                ui.end_row();
            }
            ui.add(egui::DragValue::new(&mut p.seed).prefix("seed "));
            ui.end_row();
            ui.horizontal(|ui| {
                ui.label("loop");
                ui.radio_value(&mut p.rule, TrainingRule::Paper, "paper").on_hover_text("Marsland et al. 2002, as the paper states it");
                ui.radio_value(&mut p.rule, TrainingRule::AuthorsCode, "authors' code")
                    .on_hover_text("the authors' code as it runs, its matrix-resize bug included: reproduces Table 4's network sizes");
            });
            ui.end_row();
        });
    });
}
