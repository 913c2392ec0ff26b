//! The report as Markdown tables laid out like the paper's.

use std::fmt::Write;

use super::array::CLASSES;
use super::metrics::{MeanStd, Scores};
use super::EvalReport;
use crate::gwr::params::TrainingRule;

fn pct(v: Option<f64>) -> String {
    v.map_or("–".into(), |v| format!("{v:.2}"))
}

fn ms(v: &MeanStd) -> String {
    ms_to(v, 2)
}

fn ms_to(v: &MeanStd, decimals: usize) -> String {
    match (v.mean, v.std) {
        (Some(m), Some(s)) => format!("{m:.decimals$} ± {s:.decimals$}"),
        _ => "–".into(),
    }
}

fn columns() -> Vec<&'static str> {
    CLASSES.iter().copied().chain(["overall"]).collect()
}

pub fn to_markdown(r: &EvalReport) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# deixis evaluation\n\ndeixis {}; {} recordings ({} edge cases), {} pointing frames.\n",
        r.deixis_version, r.dataset.recordings, r.dataset.edge_cases, r.dataset.pointing_frames
    );
    if let Some(a) = &r.array {
        let _ = writeln!(md, "## Pointing array (Tables 2–3)\n\n| class | TP | FP | FN | miss | total | precision | recall | F1 | miss % |\n|---|---|---|---|---|---|---|---|---|---|");
        for c in columns() {
            let (n, s): (_, &Scores) = (&a.table.counts[c], &a.table.scores[c]);
            let _ = writeln!(
                md,
                "| {c} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                n.tp,
                n.fp,
                n.fn_,
                n.miss,
                n.total(),
                pct(s.precision),
                pct(s.recall),
                pct(s.f1),
                pct(s.miss)
            );
        }
        let p = &r.paper;
        let _ = writeln!(
            md,
            "\nPaper: precision {}, recall {}, F1 {} (a4: {}), miss {}.",
            p.array_precision, p.array_recall, p.array_f1_overall, p.array_f1_a4, p.array_miss
        );
        let _ = writeln!(
            md,
            "Frames without a target where the array still returned one: {} of {} ({} %).\n",
            a.noise_returned,
            a.noise_frames,
            pct(a.noise_share)
        );
    }
    if let Some(cells) = &r.gwr {
        let rule = match r.grid.as_ref().map(|g| g.base.rule) {
            Some(TrainingRule::AuthorsCode) => "the authors' code as it runs (`--gwr-rule authors-code`, its matrix-resize bug included)",
            _ => "the paper's (Marsland et al. 2002)",
        };
        let _ = writeln!(
            md,
            "## GWR network size (Table 4), mean ± std over folds\n\nTraining loop: {rule}.\n\n| a_T | epochs | nodes | edges | error |\n|---|---|---|---|---|"
        );
        for c in cells {
            let (a_t, e) = (c.insertion_threshold, c.epochs);
            let _ = writeln!(md, "| {a_t:.2} | {e} | {} | {} | {} |", ms(&c.nodes), ms(&c.edges), ms_to(&c.error, 4));
        }
        let _ = writeln!(
            md,
            "\n## Individual GWR: recall % / mean IoU (Tables 5–7)\n\n| a_T | epochs | {} |\n|---|---|{}",
            columns().join(" | "),
            "---|".repeat(columns().len())
        );
        for c in cells {
            let row: Vec<String> = columns()
                .iter()
                .map(|k| {
                    format!("{} / {}", ms(&c.individual_recall[*k]), c.individual_iou.get(*k).map_or("–".into(), |v| ms(&v.scaled(100.0))))
                })
                .collect();
            let _ = writeln!(md, "| {:.2} | {} | {} |", c.insertion_threshold, c.epochs, row.join(" | "));
        }
        let _ = writeln!(md, "\n## GWR with objects: precision / recall / F1 / miss % (Tables 8–10)\n");
        for c in cells {
            let _ = writeln!(
                md,
                "### a_T {:.2}, {} epochs\n\n| class | precision | recall | F1 | miss % |\n|---|---|---|---|---|",
                c.insertion_threshold, c.epochs
            );
            for k in columns() {
                let [p, rc, f, m] = &c.with_objects[k];
                let _ = writeln!(md, "| {k} | {} | {} | {} | {} |", ms(p), ms(rc), ms(f), ms(m));
            }
            let _ = writeln!(md);
        }
        let _ = writeln!(
            md,
            "Paper, a_T 0.90 / 30 epochs: recall {} overall ({:?} for a1–a4).\n",
            r.paper.gwr_objects_recall_090_30, r.paper.gwr_objects_recall_by_class_090_30
        );
        let _ = writeln!(md, "## Ambiguity and noise (Tables 11–13)\n\n| a_T | epochs | CDA % | FDN % | targets on no-target frames % |\n|---|---|---|---|---|");
        for c in cells {
            let _ =
                writeln!(md, "| {:.2} | {} | {} | {} | {} |", c.insertion_threshold, c.epochs, ms(&c.cda), ms(&c.fdn), ms(&c.noise_share));
        }
    }
    md
}

impl MeanStd {
    /// The same figure in other units (IoU as %).
    pub fn scaled(&self, k: f64) -> MeanStd {
        MeanStd { mean: self.mean.map(|m| m * k), std: self.std.map(|s| s * k), n: self.n }
    }
}

/// The GWR cell whose overall F1 (with objects) is highest.
fn best_cell(r: &EvalReport) -> Option<&super::gwr_cv::CellResult> {
    let f1 = |c: &super::gwr_cv::CellResult| c.with_objects.get("overall").and_then(|m| m[2].mean).unwrap_or(f64::MIN);
    r.gwr.as_ref()?.iter().max_by(|a, b| f1(a).total_cmp(&f1(b)))
}

/// One report per hand source, side by side: the array's F1 and the best
/// GWR cell's F1 (mean ± std over folds) per class.
pub fn sources_side_by_side(reports: &[(&str, &EvalReport)]) -> String {
    let mut md = String::from("## Hand sources side by side (F1 per class)\n\n| class |");
    for (name, r) in reports {
        let cell = best_cell(r).map_or(String::new(), |c| format!(" (a_T {}, {} epochs)", c.insertion_threshold, c.epochs));
        let _ = write!(md, " {name}: array | {name}: GWR{cell} |");
    }
    md.push_str("\n|---|");
    md.push_str(&"---|---|".repeat(reports.len()));
    md.push('\n');
    for c in columns() {
        let _ = write!(md, "| {c} |");
        for (_, r) in reports {
            let array = r.array.as_ref().map_or("–".into(), |a| pct(a.table.scores[c].f1));
            let gwr = best_cell(r).and_then(|cell| cell.with_objects.get(c)).map_or("–".into(), |m| ms(&m[2]));
            let _ = write!(md, " {array} | {gwr} |");
        }
        md.push('\n');
    }
    md
}
