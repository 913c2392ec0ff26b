//! `deixis gwr train|predict|info|import-npy|export-npy`.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

use deixis::gwr::features_file::read_features;
use deixis::gwr::model_file::GwrModel;
use deixis::gwr::npy_io::{export_npy, import_npy, parse_frame_size, parse_ranges};
use deixis::gwr::params::{GwrParams, PredictParams, TrainingRule};
use deixis::gwr::train::{train, Control};

#[derive(Subcommand, Debug)]
pub enum GwrCommand {
    /// Train a network on a features file (JSON or CSV; see `gwr::features_file`).
    Train(TrainArgs),
    /// Predict boxes for vectors already in the model's normalised space.
    Predict(PredictArgs),
    /// Size, parameters and training history of a model.
    Info(InfoArgs),
    /// Convert the authors' npy layout (weights, labels, edges, error_count) to a deixis model.
    ImportNpy(ImportArgs),
    /// Write a deixis model in the authors' npy layout.
    ExportNpy(ExportArgs),
}

#[derive(Args, Debug)]
pub struct TrainArgs {
    features: PathBuf,
    #[arg(short, long)]
    output: PathBuf,
    /// a_T (the paper sweeps 0.85, 0.90, 0.95).
    #[arg(long, default_value_t = 0.9)]
    insertion_threshold: f64,
    #[arg(long, default_value_t = 30)]
    epochs: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The training loop: `paper` (Marsland et al.) or `authors-code` (the
    /// authors' code as it runs, its matrix-resize bug included).
    #[arg(long, default_value = "paper")]
    rule: TrainingRule,
    /// Frame size that label boxes are normalised by, when the file names none.
    #[arg(long, default_value = "700x950")]
    frame_size: String,
}

#[derive(Args, Debug)]
pub struct PredictArgs {
    model: PathBuf,
    /// A JSON array of vectors in the model's normalised feature space.
    #[arg(long)]
    input: PathBuf,
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
pub struct InfoArgs {
    model: PathBuf,
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
pub struct ImportArgs {
    dir: PathBuf,
    #[arg(short, long)]
    output: PathBuf,
    /// Min:max per feature that the model's inputs were normalised with.
    #[arg(long, default_value = "74.20:114.01,86:543,216:375,59:610,384:619")]
    feature_ranges: String,
    #[arg(long, default_value = "700x950")]
    frame_size: String,
}

#[derive(Args, Debug)]
pub struct ExportArgs {
    model: PathBuf,
    #[arg(short, long)]
    output: PathBuf,
}

pub fn run(cmd: GwrCommand) -> anyhow::Result<()> {
    match cmd {
        GwrCommand::Train(a) => train_cmd(a),
        GwrCommand::Predict(a) => predict(a),
        GwrCommand::Info(a) => info(a),
        GwrCommand::ImportNpy(a) => {
            let ranges = parse_ranges(&a.feature_ranges)?;
            let (model, notes) = import_npy(&a.dir, &ranges, parse_frame_size(&a.frame_size)?)?;
            notes.iter().for_each(|n| eprintln!("note: {n}"));
            model.save(&a.output)?;
            eprintln!("imported {} nodes, {} edges -> {}", model.network.len(), model.network.edge_count(), a.output.display());
            Ok(())
        }
        GwrCommand::ExportNpy(a) => Ok(export_npy(&GwrModel::load(&a.model)?, &a.output)?),
    }
}

fn train_cmd(a: TrainArgs) -> anyhow::Result<()> {
    let set = read_features(&a.features).map_err(anyhow::Error::msg)?;
    let frame_size = match set.frame_size {
        Some(fs) => fs,
        None => parse_frame_size(&a.frame_size)?,
    };
    let normalization = set.normalization();
    let data = set.to_train_data(&normalization, frame_size).map_err(anyhow::Error::msg)?;
    let params =
        GwrParams { insertion_threshold: a.insertion_threshold, epochs: a.epochs, seed: a.seed, rule: a.rule, ..Default::default() };
    params.validate().map_err(anyhow::Error::msg)?;
    let bar = ProgressBar::new(a.epochs as u64);
    bar.set_style(ProgressStyle::with_template("{bar:30} epoch {pos}/{len} {msg}").unwrap_or_else(|_| ProgressStyle::default_bar()));
    let trained = train(
        &data,
        &params,
        &mut |s, _| {
            bar.set_position(s.epoch as u64);
            bar.set_message(format!("nodes {} edges {} error {:.4}", s.nodes, s.edges, s.mean_distance));
            Control::Continue
        },
        None,
    )
    .map_err(anyhow::Error::msg)?;
    bar.finish();
    let model = GwrModel { params, normalization, frame_size, network: trained.network, history: trained.history };
    model.save(&a.output)?;
    eprintln!("{} nodes, {} edges -> {}", model.network.len(), model.network.edge_count(), a.output.display());
    Ok(())
}

fn predict(a: PredictArgs) -> anyhow::Result<()> {
    let model = GwrModel::load(&a.model)?;
    let p = a.input.display().to_string();
    let text = std::fs::read_to_string(&a.input).map_err(|e| anyhow::anyhow!("{p}: cannot read: {e}"))?;
    let vectors: Vec<Vec<f64>> = serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{p}: expected a JSON array of vectors: {e}"))?;
    let pp = PredictParams::default();
    for (i, v) in vectors.iter().enumerate() {
        let pred = model.predict_normalized(v, &pp).map_err(|e| anyhow::anyhow!("{p}: vector {i}: {e}"))?;
        let bmu_box: [f64; 4] = pred.bmu_box.into();
        let union_box: [f64; 4] = pred.union_box.into();
        if a.json {
            println!("{}", json!({ "bmu": pred.bmu, "activation": pred.activation, "bmu_box": bmu_box, "union_box": union_box }));
        } else {
            println!(
                "{i:>4} bmu {:>5} activation {:.4} box {:?} union {:?}",
                pred.bmu,
                pred.activation,
                bmu_box.map(|v| v.round()),
                union_box.map(|v| v.round())
            );
        }
    }
    Ok(())
}

fn info(a: InfoArgs) -> anyhow::Result<()> {
    let m = GwrModel::load(&a.model)?;
    let out = json!({
        "nodes": m.network.len(),
        "edges": m.network.edge_count(),
        "dim": m.network.dim(),
        "frame_size": m.frame_size,
        "params": m.params,
        "normalization": m.normalization,
        "history": m.history,
    });
    if a.json {
        println!("{out}");
    } else {
        println!(
            "{} nodes, {} edges, {} features, frame {}×{}",
            m.network.len(),
            m.network.edge_count(),
            m.network.dim(),
            m.frame_size[0],
            m.frame_size[1]
        );
        println!("params: {}", serde_json::to_string(&m.params)?);
        println!("normalization: min {:?} max {:?}", m.normalization.min, m.normalization.max);
        for h in &m.history {
            println!(
                "epoch {:>4}: nodes {:>6} edges {:>6} error {:.5} insertions {:>5}",
                h.epoch, h.nodes, h.edges, h.mean_distance, h.insertions
            );
        }
    }
    Ok(())
}
