//! `deixis render`: a recording with its layers drawn in, to a video, one
//! PNG or a folder of PNGs, through the core rasteriser (as the viewer
//! draws it).

use std::path::PathBuf;
use std::sync::Arc;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use deixis::annotation::doc::sidecar_path;
use deixis::annotation::AnnotationDoc;
use deixis::gwr::model_file::GwrModel;
use deixis::overlay::LayerSettings;
use deixis::pipeline::{Analyzer, Tracker};
use deixis::recording::{self, parse_frame_range, Backend};
use deixis::render::frame::side_by_side;
use deixis::render::{FrameRenderer, Output, RenderError, Sink};

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// A recording: video, image folder, image or `*.scenario.json`.
    recording: PathBuf,
    /// `.mp4`/`.mkv`/`.webm` (a video through ffmpeg), `.png` (one frame), or an existing folder (one PNG per frame).
    #[arg(short, long)]
    output: PathBuf,
    /// Only these frames: `A..B` (end exclusive), `A..=B`, `A..` or `N`.
    #[arg(long)]
    frames: Option<String>,
    /// Layers with optional opacity, e.g. `skin_raw:0.5,hull,array,gwr,labels`; default: the viewer's default layers.
    #[arg(long)]
    layers: Option<String>,
    /// Pipeline parameters as JSON.
    #[arg(long)]
    params: Option<PathBuf>,
    /// Skin model (deixis JSON or the authors' npy folder); default: built-in.
    #[arg(long)]
    skin: Option<PathBuf>,
    /// A GWR model: its verdict (layer `gwr`) and topology (`gwr_topology`).
    #[arg(long)]
    gwr: Option<PathBuf>,
    /// Output size as a multiple of the frame's (lines and text scale too).
    #[arg(long, default_value_t = 1.0)]
    scale: f32,
    /// Frames per second of a video; default: the recording's.
    #[arg(long)]
    fps: Option<f64>,
    /// A second parameter file, rendered to the right of the first for before/after figures.
    #[arg(long)]
    side_by_side: Option<PathBuf>,
}

fn bar(len: u64) -> ProgressBar {
    let b = ProgressBar::new(len);
    b.set_style(
        ProgressStyle::with_template("render {bar:30} {pos}/{len} {per_sec} {eta}").unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    b
}

pub fn run(a: RenderArgs) -> anyhow::Result<()> {
    anyhow::ensure!(a.scale.is_finite() && (0.05..=8.0).contains(&a.scale), "--scale {} is out of range (0.05–8)", a.scale);
    if let Some(f) = a.fps {
        anyhow::ensure!(f.is_finite() && f > 0.0 && f <= 1000.0, "--fps {f} is out of range (0–1000]");
    }
    let output = Output::for_path(&a.output)?;
    if matches!(output, Output::Video(_)) {
        // ffmpeg's encoders are asked meanwhile (0.2 s), before the first frame needs them.
        deixis::render::video::warm_up();
    }
    let layers = match &a.layers {
        Some(spec) => LayerSettings::from_spec(spec)?,
        None => LayerSettings::default(),
    };
    let gwr = a.gwr.as_ref().map(|p| GwrModel::load(p).map(Arc::new)).transpose()?;
    let skin = super::load_skin_model(a.skin.as_ref())?;
    let analyzer = |params: Option<&PathBuf>| -> anyhow::Result<Analyzer> {
        Ok(super::prepared_analyzer(super::analyze::load_params(params.map(PathBuf::as_path))?, skin.clone(), None)?.with_gwr(gwr.clone()))
    };
    let first = analyzer(a.params.as_ref())?;
    let second = a.side_by_side.as_ref().map(|p| analyzer(Some(p))).transpose()?;
    let rec = recording::open(&a.recording)?;
    let info = rec.info();
    let range = match &a.frames {
        Some(r) => parse_frame_range(r, info.frames).map_err(|e| anyhow::anyhow!("{}: {e}", rec.source()))?,
        None => 0..info.frames,
    };
    if let Output::Png(p) = &output {
        if range.len() != 1 {
            return Err(RenderError::OnePng { path: p.display().to_string(), frames: range.len() }.into());
        }
    }
    let sidecar = sidecar_path(&a.recording);
    let annotation = sidecar.exists().then(|| AnnotationDoc::load(&sidecar)).transpose()?;
    let renderer = FrameRenderer { layers, scale: a.scale, annotation, gwr };
    let names = |p: &Option<PathBuf>| p.as_ref().map_or("default parameters".to_string(), |p| p.display().to_string());
    let (left_name, right_name) = (names(&a.params), names(&a.side_by_side));
    let track = info.backend != Backend::Images;
    let mut trackers = (Tracker::new(), Tracker::new());
    let mut sink = Sink::new(output, a.fps.unwrap_or(info.fps));
    let progress = bar(range.len() as u64);
    // Frames are analysed on a thread of their own, ahead of drawing and encoding.
    let analyse = |img: &image::RgbImage, an: &Analyzer, t: &mut Tracker| if track { t.step(an, img) } else { an.analyze(img, &[]) };
    let frames = rec.frames(range).map(|(n, f)| (n, f.map_err(anyhow::Error::from)));
    deixis::render::ahead::with_analysis_ahead(
        frames,
        |_, img| {
            let left = analyse(img, &first, &mut trackers.0);
            let right = second.as_ref().map(|s| analyse(img, s, &mut trackers.1));
            (left, right)
        },
        |n, img, (left, right)| {
            let mut out = renderer.render(n, img, &left, &first);
            if let (Some(s), Some(fa)) = (&second, right) {
                out = side_by_side(&out, &left_name, &renderer.render(n, img, &fa, s), &right_name);
            }
            if let Some(codec) = sink.write(n, &out)? {
                progress.suspend(|| eprintln!("{}: encoding with {}", a.output.display(), codec.name()));
            }
            progress.inc(1);
            Ok(())
        },
    )?;
    progress.finish_and_clear();
    if let Some(path) = sink.finish()? {
        eprintln!("{}: written", path.display());
    }
    Ok(())
}
