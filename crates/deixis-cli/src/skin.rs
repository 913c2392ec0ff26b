//! `deixis skin train|eval|import-npy`.

use std::path::PathBuf;

use clap::{Args, Subcommand, ValueEnum};
use serde_json::json;

use deixis::params::Params;
use deixis::synth::light::{standard_conditions, LightCondition};
use deixis::vision::skin::ChromaNormalization;
use deixis::vision::skin_file;
use deixis::vision::skin_train::{
    adapt_skin_model, evaluate_pipeline_skin, evaluate_skin, label_agreement, leave_one_out_under, load_labelled_images,
    load_masked_images, mean_iou, train_skin_model, MaskScore, MaskedImage, Scoring,
};

#[derive(Subcommand, Debug)]
pub enum SkinCommand {
    /// Train a skin model from images and masks matched by file stem.
    Train(TrainArgs),
    /// Score the skin stage as the pipeline runs it (or the model alone, `--raw`) against masks.
    Eval(EvalArgs),
    /// Leave-one-out: train on all images but one, score that one, for each image.
    Loo(LooArgs),
    /// Adapt a base model to tri-state masks (255 skin, 0 not skin, 128 unlabelled), as the viewer's Skin mode does.
    Adapt(AdaptArgs),
    /// Convert the authors' histograms (cr_cb_skin.npy, cr_cb_no_skin.npy) to a deixis model.
    ImportNpy(ImportArgs),
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Normalization {
    GreyEdge,
    WhitePatch,
    None,
}

/// How a skin mask is scored: the pipeline's skin stage (default) or the model alone.
#[derive(Args, Debug)]
pub struct ScoringArgs {
    /// Pipeline parameters (JSON); their `skin` section decides normalisation
    /// override, adaptation and Θ (unless --theta is given).
    #[arg(long)]
    params: Option<PathBuf>,
    /// Θ; overrides the parameters' `skin.theta` (default: the paper's 5).
    #[arg(long)]
    theta: Option<f64>,
    /// Score the model alone: its own normalisation and Θ, no adaptation,
    /// no cube separation, no hole filling.
    #[arg(long)]
    raw: bool,
}

impl ScoringArgs {
    fn scoring(&self) -> anyhow::Result<Scoring> {
        let mut params = match &self.params {
            Some(p) => Params::load(p)?,
            None => Params::default(),
        };
        if let Some(t) = self.theta {
            anyhow::ensure!(t.is_finite() && t > 0.0 && t <= 1e6, "--theta {t} must be a number in 0 < Θ ≤ 1e6");
            params.skin.theta = t;
        }
        Ok(if self.raw { Scoring::Raw { theta: params.skin.theta } } else { Scoring::Pipeline(Box::new(params)) })
    }
}

#[derive(Args, Debug)]
pub struct TrainArgs {
    #[arg(long)]
    images: PathBuf,
    #[arg(long)]
    masks: PathBuf,
    #[arg(short, long)]
    output: PathBuf,
    /// Chroma normalisation before the lookup (the model keeps it).
    #[arg(long, value_enum, default_value = "grey-edge")]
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
    #[command(flatten)]
    scoring: ScoringArgs,
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
pub struct LooArgs {
    #[arg(long)]
    images: PathBuf,
    #[arg(long)]
    masks: PathBuf,
    #[arg(long, value_enum, default_value = "grey-edge")]
    normalization: Normalization,
    #[arg(long, default_value_t = 1.0)]
    smoothing: f64,
    #[command(flatten)]
    scoring: ScoringArgs,
    /// Score each held-out frame under every standard light condition
    /// (colour temperature 2800–8000 K, exposure, a strong warm cast).
    #[arg(long)]
    conditions: bool,
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
pub struct AdaptArgs {
    /// The base model (deixis JSON, or a folder with the authors' npy files).
    #[arg(long)]
    model: PathBuf,
    /// The frames the masks label (matched by file stem; frames without a mask are skipped).
    #[arg(long)]
    images: PathBuf,
    /// Tri-state masks: ≥ 192 skin, ≤ 63 not skin, between unlabelled.
    #[arg(long)]
    masks: PathBuf,
    #[arg(short, long)]
    output: PathBuf,
    /// Weight of the painted pixels against the base model's own (1 = as much as the whole base set).
    #[arg(long, default_value_t = deixis::vision::skin_train::DEFAULT_TEACH_WEIGHT)]
    weight: f64,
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
        SkinCommand::Adapt(a) => adapt(a),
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
            Normalization::GreyEdge => ChromaNormalization::GreyEdge,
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
    let scoring = a.scoring.scoring()?;
    if let Scoring::Pipeline(p) = &scoring {
        // A landmark model that cannot load is an error before any work.
        super::prepared_analyzer((**p).clone(), deixis::vision::skin::builtin_model(), None)?;
    }
    let items = load_masked_images(&a.images, &a.masks)?;
    anyhow::ensure!(items.len() >= 2, "leave-one-out needs at least two images, found {}", items.len());
    if !a.conditions {
        print_scores(&leave_one_out_under(&items, a.normalization.into(), a.smoothing, &scoring, None), a.json);
        return Ok(());
    }
    let per: Vec<(LightCondition, Vec<MaskScore>)> = standard_conditions()
        .into_iter()
        .map(|c| {
            let s = leave_one_out_under(&items, a.normalization.into(), a.smoothing, &scoring, Some(&c));
            (c, s)
        })
        .collect();
    if a.json {
        let rows: Vec<_> =
            per.iter().map(|(c, s)| json!({ "condition": c, "mean_iou": mean_iou(s), "min_iou": min_iou(s), "images": s })).collect();
        println!("{}", json!({ "conditions": rows }));
    } else {
        println!("{:<14} {:>7} {:>9} {:>8} {:>8}", "condition", "kelvin", "exposure", "mean IoU", "min IoU");
        for (c, s) in &per {
            let note = if c.stress { "  (stress: most skin clipped)" } else { "" };
            println!("{:<14} {:>7.0} {:>9.2} {:>8.4} {:>8.4}{note}", c.name, c.kelvin, c.exposure, mean_iou(s), min_iou(s));
        }
    }
    Ok(())
}

fn adapt(a: AdaptArgs) -> anyhow::Result<()> {
    anyhow::ensure!(a.weight.is_finite() && a.weight > 0.0 && a.weight <= 1e6, "--weight {} must be a number in 0 < w ≤ 1e6", a.weight);
    let base = super::load_skin_model(Some(&a.model))?;
    let items = load_labelled_images(&a.images, &a.masks)?;
    anyhow::ensure!(!items.is_empty(), "{}: no masks to adapt to", a.masks.display());
    let refs: Vec<&MaskedImage> = items.iter().collect();
    let model = adapt_skin_model(&base, &refs, a.weight);
    let theta = deixis::params::SkinParams::default().theta;
    for item in &items {
        let (before, after) = (label_agreement(&base, theta, item), label_agreement(&model, theta, item));
        eprintln!(
            "{}: {} skin and {} non-skin labels; agreement {:.1} % before, {:.1} % after",
            item.name,
            before.skin_px,
            before.non_skin_px,
            100.0 * before.share(),
            100.0 * after.share()
        );
    }
    skin_file::save(&model, &a.output)?;
    eprintln!("adapted to {} labelled frames -> {}", items.len(), a.output.display());
    Ok(())
}

fn min_iou(scores: &[MaskScore]) -> f64 {
    scores.iter().map(|s| s.iou).fold(f64::INFINITY, f64::min)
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
    let scoring = a.scoring.scoring()?;
    let model = super::load_skin_model(Some(&a.model))?;
    let items = load_masked_images(&a.images, &a.masks)?;
    let refs: Vec<&MaskedImage> = items.iter().collect();
    let scores = match scoring {
        Scoring::Raw { theta } => evaluate_skin(&model, &model.table(theta), &refs),
        Scoring::Pipeline(p) => evaluate_pipeline_skin(&super::prepared_analyzer(*p, model, None)?, &refs),
    };
    print_scores(&scores, a.json);
    Ok(())
}
