//! `deixis eval`: the paper's protocol on an annotated dataset.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use deixis::eval::gwr_cv::GridConfig;
use deixis::eval::{extract, markdown, Method};
use deixis::gwr::params::{GwrParams, TrainingRule};
use deixis::pipeline::Analyzer;

#[derive(Args, Debug)]
pub struct EvalArgs {
    /// A dataset folder (recordings with `.deixis.json` sidecars) or manifest.
    dataset: PathBuf,
    /// array, gwr or both.
    #[arg(long, default_value = "both")]
    method: String,
    #[arg(long, default_value_t = 3)]
    folds: usize,
    #[arg(long, default_value = "0.85,0.9,0.95", value_delimiter = ',')]
    insertion_thresholds: Vec<f64>,
    #[arg(long, default_value = "30,50,100", value_delimiter = ',')]
    epochs: Vec<usize>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The GWR's training loop: `paper` (Marsland et al.) or `authors-code`
    /// (the authors' code as it runs, for reproducing Table 4).
    #[arg(long, default_value = "paper")]
    gwr_rule: TrainingRule,
    /// Skin model (default: built-in).
    #[arg(long)]
    skin: Option<PathBuf>,
    /// Pipeline parameters (JSON).
    #[arg(long)]
    params: Option<PathBuf>,
    /// Every table cell per fold with its counts, parameters, seed, dataset summary and version.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Tables laid out like the paper's.
    #[arg(long)]
    markdown: Option<PathBuf>,
    /// PNG charts.
    #[arg(long)]
    plots: Option<PathBuf>,
    /// Re-analyse frames even when cached features exist.
    #[arg(long)]
    no_cache: bool,
    /// Run the protocol once per hand source (`skin,landmarks,fused`) and
    /// print the tables side by side; `--json`/`--markdown` then get one
    /// file per source (`NAME.SOURCE.EXT`).
    #[arg(long, value_delimiter = ',', value_parser = super::parse_hand_source)]
    hand_source: Vec<deixis::vision::landmarks::HandSource>,
}

/// Files and bytes directly in `dir` (0, 0 when it cannot be read).
fn dir_size(dir: &Path) -> (usize, u64) {
    let Ok(entries) = std::fs::read_dir(dir) else { return (0, 0) };
    entries.flatten().filter_map(|e| e.metadata().ok()).filter(|m| m.is_file()).fold((0, 0), |(n, b), m| (n + 1, b + m.len()))
}

/// Where features are cached: beside the dataset.
pub fn cache_dir(dataset: &Path) -> PathBuf {
    if dataset.is_dir() {
        dataset.join(".deixis-cache")
    } else {
        dataset.parent().unwrap_or(Path::new(".")).join(".deixis-cache")
    }
}

fn bar(len: u64, what: &str) -> ProgressBar {
    let b = ProgressBar::new(len);
    b.set_style(
        ProgressStyle::with_template(&format!("{what} {{bar:30}} {{pos}}/{{len}} {{per_sec}} {{eta}}"))
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    b
}

pub fn grid_from(a: &EvalArgs) -> anyhow::Result<GridConfig> {
    anyhow::ensure!(
        !a.insertion_thresholds.is_empty() && a.insertion_thresholds.iter().all(|t| (0.0..=1.0).contains(t)),
        "--insertion-thresholds must be values within 0–1"
    );
    anyhow::ensure!(!a.epochs.is_empty() && a.epochs.iter().all(|e| (1..=100_000).contains(e)), "--epochs must be counts within 1–100000");
    Ok(GridConfig {
        folds: a.folds,
        insertion_thresholds: a.insertion_thresholds.clone(),
        epochs: a.epochs.clone(),
        seed: a.seed,
        base: GwrParams { rule: a.gwr_rule, ..Default::default() },
        ..Default::default()
    })
}

/// `NAME.SOURCE.EXT` beside `p`.
fn per_source(p: &Path, source: &str) -> PathBuf {
    let stem = p.file_stem().map_or("eval".into(), |s| s.to_string_lossy().into_owned());
    let ext = p.extension().map_or(String::new(), |e| format!(".{}", e.to_string_lossy()));
    p.with_file_name(format!("{stem}.{source}{ext}"))
}

pub fn run(a: EvalArgs) -> anyhow::Result<()> {
    if a.hand_source.is_empty() {
        let analyzer =
            super::prepared_analyzer(super::analyze::load_params(a.params.as_deref())?, super::load_skin_model(a.skin.as_ref())?, None)?;
        return run_one(&a, analyzer, a.json.clone(), a.markdown.clone(), a.plots.clone(), true).map(|_| ());
    }
    let mut reports = Vec::new();
    for &source in &a.hand_source {
        let params = super::analyze::load_params(a.params.as_deref())?;
        let analyzer = super::prepared_analyzer(params, super::load_skin_model(a.skin.as_ref())?, Some(source))?;
        let name = source.name();
        let (json, md, plots) = (
            a.json.as_ref().map(|p| per_source(p, name)),
            a.markdown.as_ref().map(|p| per_source(p, name)),
            a.plots.as_ref().map(|p| p.join(name)),
        );
        eprintln!("hand source {name}");
        reports.push((name, run_one(&a, analyzer, json, md, plots, false)?));
    }
    let refs: Vec<(&str, &deixis::eval::EvalReport)> = reports.iter().map(|(n, r)| (*n, r)).collect();
    print!("{}", markdown::sources_side_by_side(&refs));
    Ok(())
}

fn run_one(
    a: &EvalArgs,
    analyzer: Analyzer,
    json: Option<PathBuf>,
    markdown_path: Option<PathBuf>,
    plots: Option<PathBuf>,
    print_tables: bool,
) -> anyhow::Result<deixis::eval::EvalReport> {
    let method: Method = a.method.parse().map_err(anyhow::Error::msg)?;
    let grid = grid_from(a)?;
    let entries = deixis::dataset::open_dataset(&a.dataset).map_err(anyhow::Error::msg)?;
    let cache = (!a.no_cache).then(|| cache_dir(&a.dataset));
    let frames = bar(extract::frames_to_extract(&entries) as u64, "features");
    let done = AtomicUsize::new(0);
    let recs = std::thread::scope(|s| {
        let worker = s.spawn(|| extract::extract_dataset(&entries, &analyzer, cache.as_deref(), &done));
        while !worker.is_finished() {
            frames.set_position(done.load(Ordering::Relaxed) as u64);
            std::thread::sleep(std::time::Duration::from_millis(100));
        }
        worker.join().map_err(|_| anyhow::anyhow!("feature extraction stopped unexpectedly"))
    })??;
    frames.finish_and_clear();
    if let Some(dir) = &cache {
        // The cache grows with every parameter set; say how big it is.
        let (files, bytes) = dir_size(dir);
        eprintln!("feature cache: {files} files, {:.1} MB in {} (delete it to free the space)", bytes as f64 / 1e6, dir.display());
    }
    let trainings = bar((grid.insertion_thresholds.len() * grid.folds) as u64, "trainings");
    let report = deixis::eval::evaluate(&recs, deixis::dataset::summarize(&entries), &analyzer, method, &grid, &|| trainings.inc(1))
        .map_err(anyhow::Error::msg)?;
    trainings.finish_and_clear();
    let md = markdown::to_markdown(&report);
    if let Some(p) = &json {
        deixis::fsutil::write_atomic(p, serde_json::to_string_pretty(&report)?.as_bytes())
            .map_err(|e| anyhow::anyhow!("{}: cannot write: {e}", p.display()))?;
    }
    if let Some(p) = &markdown_path {
        deixis::fsutil::write_atomic(p, md.as_bytes()).map_err(|e| anyhow::anyhow!("{}: cannot write: {e}", p.display()))?;
    }
    if let Some(dir) = &plots {
        deixis::eval::plots::write_plots(&report, dir)?;
    }
    if print_tables && json.is_none() && markdown_path.is_none() {
        print!("{md}");
    }
    Ok(report)
}
