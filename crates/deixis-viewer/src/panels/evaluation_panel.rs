//! The evaluation window: run the paper's protocol on the open dataset in
//! the background, the tables per ambiguity class for the pointing array
//! and the GWR side by side, a click on a cell lists its frames (a click on
//! a frame goes there), and export as Markdown, CSV or JSON.

use crate::command::{Commands, DocumentCommand, JobCommand, PathPurpose, ViewCommand};
use crate::context::ViewerContext;
use crate::state::evaluation_window::Cell;
use deixis::eval::array::CLASSES;
use deixis::eval::metrics::{MeanStd, Outcome};
use deixis::eval::Method;

const OUTCOMES: [(Outcome, &str); 4] = [(Outcome::Tp, "TP"), (Outcome::Fp, "FP"), (Outcome::Fn, "FN"), (Outcome::Miss, "miss")];

/// Scores are percentages already.
fn pct(v: Option<f64>) -> String {
    v.map_or("–".into(), |x| format!("{x:.1}"))
}

fn mean_std(m: &MeanStd) -> String {
    match (m.mean, m.std) {
        (Some(a), Some(s)) => format!("{a:.1} ± {s:.1}"),
        (Some(a), None) => format!("{a:.1}"),
        _ => "–".into(),
    }
}

pub fn evaluation_panel_ui(ctx: &egui::Context, cx: &ViewerContext) -> Commands {
    let mut out = Commands::default();
    let mut open = cx.evaluation.open;
    egui::Window::new("Evaluation").open(&mut open).default_size([760.0, 560.0]).show(ctx, |ui| {
        let n = cx.evaluation_entries().count();
        ui.label(match cx.dataset {
            Some(d) => format!("dataset {} · {n} recordings", d.path.display()),
            None => "open a dataset (a folder of annotated recordings) to evaluate".into(),
        });
        settings_ui(ui, cx, n, &mut out);
        if let Some(job) = &cx.evaluation.job {
            let (done, total) = job.progress();
            ui.add(
                egui::ProgressBar::new(done as f32 / total.max(1) as f32).text(format!("features {done}/{} frames, then the grid", total)),
            );
        }
        ui.label(&cx.evaluation.status);
        tables_ui(ui, cx, &mut out);
        frames_ui(ui, cx, &mut out);
    });
    if open != cx.evaluation.open {
        out.send(ViewCommand::ShowEvaluation(open));
    }
    out
}

fn settings_ui(ui: &mut egui::Ui, cx: &ViewerContext, n: usize, out: &mut Commands) {
    let e = cx.evaluation;
    let mut setup = e.setup.clone();
    ui.horizontal(|ui| {
        for (m, name) in [(Method::Array, "array"), (Method::Gwr, "GWR"), (Method::Both, "both")] {
            ui.radio_value(&mut setup.method, m, name);
        }
        ui.add(egui::DragValue::new(&mut setup.folds).range(2..=10).prefix("folds "));
    });
    ui.horizontal(|ui| {
        let l = ui.label("a_T");
        ui.add(egui::TextEdit::singleline(&mut setup.thresholds).desired_width(120.0)).labelled_by(l.id);
        let l = ui.label("epochs");
        ui.add(egui::TextEdit::singleline(&mut setup.epochs).desired_width(90.0)).labelled_by(l.id);
        if e.running() {
            if ui.button("cancel").clicked() {
                out.send(JobCommand::CancelEvaluation);
            }
        } else if ui.add_enabled(n > 0, egui::Button::new("run the evaluation")).clicked() {
            out.send(JobCommand::StartEvaluation);
        }
        if e.result.is_some() {
            for (label, p) in [
                ("Markdown…", PathPurpose::ExportEvalMarkdown),
                ("CSV…", PathPurpose::ExportEvalCsv),
                ("JSON…", PathPurpose::ExportEvalJson),
            ] {
                if ui.small_button(label).clicked() {
                    out.send(JobCommand::ChoosePath(p));
                }
            }
        }
    });
    if setup != e.setup {
        out.send(ViewCommand::SetEvaluationSetup(setup));
    }
}

fn tables_ui(ui: &mut egui::Ui, cx: &ViewerContext, out: &mut Commands) {
    let Some((report, _)) = &cx.evaluation.result else { return };
    let cells = report.gwr.as_deref().unwrap_or_default();
    if !cells.is_empty() {
        let current =
            cells.get(cx.evaluation.gwr_cell).map_or(String::new(), |c| format!("a_T {:.2}, {} epochs", c.insertion_threshold, c.epochs));
        egui::ComboBox::from_label("GWR cell").selected_text(current).show_ui(ui, |ui| {
            for (i, c) in cells.iter().enumerate() {
                if ui
                    .selectable_label(cx.evaluation.gwr_cell == i, format!("a_T {:.2}, {} epochs", c.insertion_threshold, c.epochs))
                    .clicked()
                {
                    out.send(ViewCommand::SelectGwrCell(i));
                }
            }
        });
    }
    let cell = cells.get(cx.evaluation.gwr_cell);
    egui::Grid::new("eval_table").striped(true).num_columns(12).show(ui, |ui| {
        for h in ["class", "array TP", "FP", "FN", "miss", "P %", "R %", "F1 %", "GWR P %", "R %", "F1 %", "GWR frames (viewer model)"] {
            ui.strong(h);
        }
        ui.end_row();
        for class in CLASSES.iter().copied().chain(["overall"]) {
            ui.label(class);
            match report.array.as_ref().and_then(|a| a.table.counts.get(class).zip(a.table.scores.get(class))) {
                Some((c, s)) => {
                    for ((o, _), v) in OUTCOMES.iter().zip([c.tp, c.fp, c.fn_, c.miss]) {
                        if ui.button(v.to_string()).on_hover_text("list these frames").clicked() {
                            out.send(ViewCommand::SelectEvalCell(Cell { gwr: false, class: class.into(), outcome: *o }));
                        }
                    }
                    for v in [s.precision, s.recall, s.f1] {
                        ui.label(pct(v));
                    }
                }
                None => (0..7).for_each(|_| {
                    ui.label("–");
                }),
            }
            match cell.and_then(|c| c.with_objects.get(class)) {
                Some([p, r, f1, _]) => [p, r, f1].iter().for_each(|m| {
                    ui.label(mean_std(m));
                }),
                None => (0..3).for_each(|_| {
                    ui.label("–");
                }),
            }
            ui.horizontal(|ui| {
                for (o, name) in OUTCOMES {
                    if ui.add_enabled(cx.gwr.is_some(), egui::Button::new(name).small()).clicked() {
                        out.send(ViewCommand::SelectEvalCell(Cell { gwr: true, class: class.into(), outcome: o }));
                    }
                }
            });
            ui.end_row();
        }
    });
    if let Some(a) = &report.array {
        ui.weak(format!("no-target frames where the array still returned one: {} of {}", a.noise_returned, a.noise_frames));
    }
}

fn frames_ui(ui: &mut egui::Ui, cx: &ViewerContext, out: &mut Commands) {
    let e = &cx.evaluation;
    let (Some(cell), Some((_, recs))) = (&e.cell, &e.result) else { return };
    let who = if cell.gwr { "GWR (viewer model)" } else { "array" };
    ui.separator();
    ui.label(format!("{who}, {}, {:?}: {} frames", cell.class, cell.outcome, e.frames.len()));
    egui::ScrollArea::vertical().id_salt("eval_frames").max_height(160.0).show(ui, |ui| {
        ui.horizontal_wrapped(|ui| {
            for f in e.frames.iter().take(2000) {
                let name = recs.get(f.recording).map_or("?", |r| r.name.as_str());
                if ui.small_button(format!("{name} #{}", f.frame)).clicked() {
                    out.send(DocumentCommand::OpenEntryAt { entry: f.recording, frame: f.frame });
                }
            }
        });
    });
}
