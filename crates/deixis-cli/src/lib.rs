//! The `deixis` command line: argument parsing and one module per command.

mod analyze;
mod annotations;
mod bench;
mod bench_all;
mod bench_objects;
mod bench_output;
mod dataset;
mod eval;
mod gwr;
pub mod memory;
mod params;
mod render;
mod skin;
mod synth;
mod synth_assets;
mod view;

use std::path::PathBuf;

use clap::{Parser, Subcommand};

#[derive(Parser, Debug)]
#[command(name = "deixis", version, about = "Pointing-gesture analysis after Jirak et al. (2020)")]
pub struct Cli {
    /// Without a command: the viewer (as `deixis view`).
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Train, score and import skin models.
    #[command(subcommand)]
    Skin(skin::SkinCommand),
    /// Train, inspect, import and export growing-when-required networks.
    #[command(subcommand)]
    Gwr(gwr::GwrCommand),
    /// Import and export annotation documents (the authors' CSV table).
    #[command(subcommand)]
    Annotations(annotations::AnnotationsCommand),
    /// Summaries of annotated datasets.
    #[command(subcommand)]
    Dataset(dataset::DatasetCommand),
    /// Facts about one recording (video, image folder, scenario).
    #[command(subcommand)]
    Recording(dataset::RecordingCommand),
    /// The paper's evaluation: pointing array and cross-validated GWR grid, per ambiguity class.
    Eval(eval::EvalArgs),
    /// Write the re-enactment of the paper's 95 configurations (and 23 edge cases).
    Synth(synth::SynthArgs),
    /// Run the per-frame pipeline on recordings: image folders, images, videos, scenarios.
    Analyze(analyze::AnalyzeArgs),
    /// Draw a recording's layers into a video, a PNG or a folder of PNGs (as the viewer draws them).
    Render(render::RenderArgs),
    /// Time the pipeline and its stages on one frame, or `bench gwr`.
    Bench(bench::BenchArgs),
    /// The parameter schema (defaults, ranges, units, docs), or check a parameter file.
    Params(params::ParamsArgs),
    /// The desktop viewer: step through a recording with every stage drawn, tune parameters live.
    View(view::ViewArgs),
}

impl Command {
    /// Whether the command runs the per-frame pipeline on frames in memory
    /// (`analyze`, `skin`, the frame and objects benchmarks) and so takes the
    /// huge pages the kernel allows; every other keeps to small pages (see
    /// [`memory`]). `bench all` runs the pipeline's sections as children.
    fn takes_huge_pages(&self) -> bool {
        match self {
            Command::Analyze(_) | Command::Skin(_) => true,
            Command::Bench(b) => b.takes_huge_pages(),
            _ => false,
        }
    }
}

/// Where a skin model comes from: a deixis JSON model, a folder with the
/// authors' `cr_cb_skin.npy` and `cr_cb_no_skin.npy`, or the built-in one.
pub fn load_skin_model(path: Option<&PathBuf>) -> anyhow::Result<deixis::vision::skin::SkinModel> {
    Ok(deixis::vision::skin_file::load_any(path.map(PathBuf::as_path))?)
}

/// An analyser for `params` with `--hand-source` applied, its landmark
/// models loaded when the source needs them (a bad model file is an error here).
pub fn prepared_analyzer(
    mut params: deixis::params::Params,
    skin: deixis::vision::skin::SkinModel,
    hand_source: Option<deixis::vision::landmarks::HandSource>,
) -> anyhow::Result<deixis::pipeline::Analyzer> {
    if let Some(s) = hand_source {
        params.hand.source = s;
    }
    let mut analyzer = deixis::pipeline::Analyzer::new(params, skin);
    analyzer.ensure_hand_models()?;
    Ok(analyzer)
}

/// `--hand-source` values: `skin`, `landmarks`, `fused`.
pub fn parse_hand_source(s: &str) -> Result<deixis::vision::landmarks::HandSource, String> {
    deixis::vision::landmarks::HandSource::parse(s).ok_or_else(|| format!("unknown hand source {s:?} (skin, landmarks or fused)"))
}

/// Parses arguments, runs the command and returns the process exit code;
/// errors print one line naming the problem.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    let Some(command) = cli.command else {
        memory::use_small_pages();
        return report(view::run(view::ViewArgs::default()));
    };
    if command.takes_huge_pages() {
        memory::allow_huge_pages();
    } else {
        memory::use_small_pages();
    }
    let result = match command {
        Command::Skin(c) => skin::run(c),
        Command::Gwr(c) => gwr::run(c),
        Command::Annotations(c) => annotations::run(c),
        Command::Dataset(c) => dataset::run_dataset(c),
        Command::Recording(c) => dataset::run_recording(c),
        Command::Synth(a) => synth::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Analyze(a) => analyze::run(a),
        Command::Render(a) => render::run(a),
        Command::Bench(b) => bench::run(b),
        Command::Params(p) => params::run(p),
        Command::View(a) => view::run(a),
    };
    report(result)
}

fn report(result: anyhow::Result<()>) -> i32 {
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("deixis: error: {}", format!("{e:#}").replace('\n', " "));
            1
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pipeline's commands take huge pages, every other keeps to small ones.
    #[test]
    fn huge_pages_for_the_pipeline_on_frames_in_memory() {
        let huge = |args: &[&str]| {
            let cli = Cli::try_parse_from(std::iter::once("deixis").chain(args.iter().copied())).expect("parses");
            cli.command.expect("a command").takes_huge_pages()
        };
        let take: [&[&str]; 5] = [
            &["analyze", "x.mp4"],
            &["bench"],
            &["bench", "objects"],
            &["bench", "--one-core"],
            &["skin", "eval", "--model", "m", "--images", "i", "--masks", "k"],
        ];
        for args in take {
            assert!(huge(args), "{args:?}");
        }
        let keep: [&[&str]; 10] = [
            &["view"],
            &["render", "x.mp4", "-o", "y.mp4"],
            &["eval", "d"],
            &["bench", "viewer"],
            &["bench", "live"],
            &["bench", "long"],
            &["bench", "render"],
            &["bench", "eval"],
            &["bench", "gwr"],
            &["bench", "all"],
        ];
        for args in keep {
            assert!(!huge(args), "{args:?}");
        }
    }
}
