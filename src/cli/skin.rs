//! `deixis skin train|eval|import-npy`.

use std::path::PathBuf;

use clap::{Args, Subcommand, ValueEnum};
use serde_json::json;

use crate::vision::skin::ChromaNormalization;
use crate::vision::skin_file;
use crate::vision::skin_train::{evaluate_skin, leave_one_out, load_masked_images, mean_iou, train_skin_model, MaskScore, MaskedImage};

#[derive(Subcommand, Debug)]
pub enum SkinCommand {
    /// Train a skin model from images and masks matched by file stem.
    Train(TrainArgs),
    /// Score a model's raw skin classification against masks (pixel IoU).
    Eval(EvalArgs),
    /// Leave-one-out: train on all images but one, score that one, for each image.
    Loo(LooArgs),
    /// Convert the authors' histograms (cr_cb_skin.npy, cr_cb_no_skin.npy) to a deixis model.
    ImportNpy(ImportArgs),
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Normalization {
    WhitePatch,
    None,
}

#[derive(Args, Debug)]
pub struct TrainArgs {
    #[arg(long)]
    images: PathBuf,
    #[arg(long)]
    masks: PathBuf,
    #[arg(short, long)]
    output: PathBuf,
    /// Chroma normalisation before the lookup.
    #[arg(long, value_enum, default_value = "white-patch")]
    normalization: Normalization,
    /// Gaussian smoothing of the histograms, in bins (0 = none).
    #[arg(long, default_value_t = 1.0)]
    smoothing: f64,
}

#[derive(Args, Debug)]
pub struct EvalArgs {
    /// A deixis model, or a folder with the authors' npy histograms.
    #[arg(long)]
    model: PathBuf,
    #[arg(long)]
    images: PathBuf,
    #[arg(long)]
    masks: PathBuf,
    /// Θ (default: the paper's 5).
    #[arg(long, default_value_t = 5.0)]
    theta: f64,
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
pub struct LooArgs {
    #[arg(long)]
    images: PathBuf,
    #[arg(long)]
    masks: PathBuf,
    #[arg(long, value_enum, default_value = "white-patch")]
    normalization: Normalization,
    #[arg(long, default_value_t = 1.0)]
    smoothing: f64,
    #[arg(long, default_value_t = 5.0)]
    theta: f64,
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
pub struct ImportArgs {
    /// Folder holding cr_cb_skin.npy and cr_cb_no_skin.npy.
    dir: PathBuf,
    #[arg(short, long)]
    output: PathBuf,
}

pub fn run(cmd: SkinCommand) -> anyhow::Result<()> {
    match cmd {
        SkinCommand::Train(a) => train(a),
        SkinCommand::Eval(a) => eval(a),
        SkinCommand::Loo(a) => loo(a),
        SkinCommand::ImportNpy(a) => {
            let m = skin_file::import_authors_npy(&a.dir.join("cr_cb_skin.npy"), &a.dir.join("cr_cb_no_skin.npy"))?;
            skin_file::save(&m, &a.output)?;
            Ok(())
        }
    }
}

fn train(a: TrainArgs) -> anyhow::Result<()> {
    check_smoothing(a.smoothing)?;
    let items = load_masked_images(&a.images, &a.masks)?;
    let refs: Vec<&MaskedImage> = items.iter().collect();
    let model = train_skin_model(&refs, a.normalization.into(), a.smoothing);
    skin_file::save(&model, &a.output)?;
    eprintln!(
        "trained on {} images ({} skin, {} non-skin pixels) -> {}",
        items.len(),
        model.skin.total(),
        model.non_skin.total(),
        a.output.display()
    );
    Ok(())
}

impl From<Normalization> for ChromaNormalization {
    fn from(n: Normalization) -> Self {
        match n {
            Normalization::WhitePatch => ChromaNormalization::WhitePatch,
            Normalization::None => ChromaNormalization::None,
        }
    }
}

fn check_smoothing(s: f64) -> anyhow::Result<()> {
    anyhow::ensure!(s.is_finite() && (0.0..=32.0).contains(&s), "--smoothing {s} is outside 0..32");
    Ok(())
}

fn loo(a: LooArgs) -> anyhow::Result<()> {
    check_smoothing(a.smoothing)?;
    anyhow::ensure!(a.theta.is_finite() && a.theta > 0.0, "--theta {} must be a positive number", a.theta);
    let items = load_masked_images(&a.images, &a.masks)?;
    anyhow::ensure!(items.len() >= 2, "leave-one-out needs at least two images, found {}", items.len());
    let scores = leave_one_out(&items, a.normalization.into(), a.smoothing, a.theta);
    print_scores(&scores, a.json);
    Ok(())
}

fn print_scores(scores: &[MaskScore], json: bool) {
    let mean = mean_iou(scores);
    if json {
        println!("{}", json!({ "images": scores, "mean_iou": mean }));
    } else {
        println!("{:<24} {:>6} {:>9} {:>6}", "image", "IoU", "precision", "recall");
        for s in scores {
            println!("{:<24} {:>6.3} {:>9.3} {:>6.3}", s.name, s.iou, s.precision, s.recall);
        }
        println!("mean IoU {mean:.4} over {} images", scores.len());
    }
}

fn eval(a: EvalArgs) -> anyhow::Result<()> {
    anyhow::ensure!(a.theta.is_finite() && a.theta > 0.0, "--theta {} must be a positive number", a.theta);
    let model = super::load_skin_model(Some(&a.model))?;
    let items = load_masked_images(&a.images, &a.masks)?;
    let refs: Vec<&MaskedImage> = items.iter().collect();
    print_scores(&evaluate_skin(&model, &model.table(a.theta), &refs), a.json);
    Ok(())
}
