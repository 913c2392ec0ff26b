//! `deixis synth`: write the re-enactment as a dataset.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use clap::{Args, ValueEnum};
use rayon::prelude::*;

use deixis::annotation::csv_io::import_csv;
use deixis::annotation::doc::sidecar_path;
use deixis::fsutil::write_atomic;
use deixis::synth::gesture::Style;
use deixis::synth::reenact::{csv_dataset, edge_cases, paper_dataset, Recorded};
use deixis::synth::render::Renderer;

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum Format {
    /// Small scenario files, rendered on demand (the default).
    Scenario,
    /// A folder of PNG frames per recording.
    Images,
    /// One video per recording (needs ffmpeg).
    Video,
}

#[derive(Args, Debug)]
pub struct SynthArgs {
    /// The dataset folder to write (or, with --build-assets, the assets folder).
    #[arg(short, long, required_unless_present = "realism")]
    output: Option<PathBuf>,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Use the exact boxes and intervals of the authors' table instead of the paper's rules.
    #[arg(long)]
    layouts: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "scenario")]
    format: Format,
    /// Leave out the 23 edge-case and noise recordings.
    #[arg(long)]
    no_edge_cases: bool,
    /// Only recordings whose name starts with this.
    #[arg(long)]
    only: Option<String>,
    /// How frames look: `photo` (composited from the real frames) or `flat` (drawn shapes).
    #[arg(long, value_enum, default_value = "photo")]
    style: StyleArg,
    /// Build the photographic assets from a folder with `images/` and `masks/`
    /// (the authors' `datasets/nico/skin`) into --output, instead of a dataset.
    #[arg(long, value_name = "REAL_DIR", conflicts_with_all = ["layouts", "realism"])]
    build_assets: Option<PathBuf>,
    /// Measure how close rendered frames are to the real frames in this folder
    /// (colour histograms; hand features against the authors' GWR), instead of writing.
    #[arg(long, value_name = "DIR_OF_REAL_FRAMES")]
    realism: Option<PathBuf>,
    /// Rendered frames the realism measure samples (seeded by --seed).
    #[arg(long, default_value_t = 48)]
    sample: usize,
    /// Print the realism report as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum StyleArg {
    Photo,
    Flat,
}

impl From<StyleArg> for Style {
    fn from(s: StyleArg) -> Style {
        match s {
            StyleArg::Photo => Style::Photo,
            StyleArg::Flat => Style::Flat,
        }
    }
}

pub fn run(a: SynthArgs) -> anyhow::Result<()> {
    if let Some(real) = &a.build_assets {
        let out = a.output.as_ref().ok_or_else(|| anyhow::anyhow!("--build-assets needs --output DIR"))?;
        return super::synth_assets::build_assets(real, out);
    }
    let recs = recordings(&a)?;
    if let Some(real) = &a.realism {
        return super::synth_assets::realism(real, &recs, a.sample, a.seed, a.json);
    }
    let output = a.output.as_ref().ok_or_else(|| anyhow::anyhow!("--output DIR is needed"))?;
    std::fs::create_dir_all(output).map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", output.display()))?;
    for r in &recs {
        let path = write_recording(r, output, a.format)?;
        r.annotation.save(&sidecar_path(&path))?;
    }
    eprintln!("wrote {} recordings to {}", recs.len(), output.display());
    Ok(())
}

/// The recordings the arguments ask for, in the chosen style.
fn recordings(a: &SynthArgs) -> anyhow::Result<Vec<Recorded>> {
    let mut recs = match &a.layouts {
        Some(csv) => {
            let text = std::fs::read_to_string(csv).map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", csv.display()))?;
            csv_dataset(&import_csv(&text, &csv.display().to_string()).map_err(anyhow::Error::msg)?, a.seed)
        }
        None => paper_dataset(a.seed),
    };
    if !a.no_edge_cases {
        recs.extend(edge_cases(a.seed));
    }
    if let Some(prefix) = &a.only {
        recs.retain(|r| r.scenario.name.starts_with(prefix.as_str()));
        anyhow::ensure!(!recs.is_empty(), "--only {prefix:?}: no recording has a name starting so");
    }
    for r in &mut recs {
        r.scenario.style = a.style.into();
    }
    Ok(recs)
}

fn write_recording(r: &Recorded, dir: &Path, format: Format) -> anyhow::Result<PathBuf> {
    let name = &r.scenario.name;
    match format {
        Format::Scenario => {
            let path = dir.join(format!("{name}.scenario.json"));
            write_atomic(&path, r.scenario.to_json_pretty().as_bytes())
                .map_err(|e| anyhow::anyhow!("{}: cannot write: {e}", path.display()))?;
            Ok(path)
        }
        Format::Images => {
            // Render into a hidden folder, then rename: never half a recording.
            let (tmp, path) = (dir.join(format!(".{name}.partial")), dir.join(name));
            std::fs::create_dir_all(&tmp)?;
            let renderer = Renderer::new(r.scenario.clone());
            (0..r.scenario.frames).into_par_iter().try_for_each(|n| -> anyhow::Result<()> {
                renderer.frame(n)?.save(tmp.join(format!("frame{n:04}.png")))?;
                Ok(())
            })?;
            if path.exists() {
                std::fs::remove_dir_all(&path)?;
            }
            std::fs::rename(&tmp, &path)?;
            Ok(path)
        }
        Format::Video => write_video(r, dir),
    }
}

/// `r` as an MPEG-4 video in `dir`, encoded by the ffmpeg executable.
pub(crate) fn write_video(r: &Recorded, dir: &Path) -> anyhow::Result<PathBuf> {
    let (tmp, path) = (dir.join(format!(".{}.partial.avi", r.scenario.name)), dir.join(format!("{}.avi", r.scenario.name)));
    let size = format!("{}x{}", deixis::synth::scene::FRAME_WIDTH, deixis::synth::scene::FRAME_HEIGHT);
    let mut child = Command::new("ffmpeg")
        .args(["-v", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", &size, "-r", &r.scenario.fps.to_string(), "-i", "-"])
        .args(["-c:v", "mpeg4", "-q:v", "3", "-g", "12"])
        .arg(&tmp)
        .stdin(Stdio::piped())
        .spawn()
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => {
                anyhow::anyhow!("ffmpeg is not installed: install ffmpeg (Debian/Ubuntu: apt-get install ffmpeg)")
            }
            _ => anyhow::anyhow!("cannot run ffmpeg: {e}"),
        })?;
    let mut stdin = child.stdin.take().ok_or_else(|| anyhow::anyhow!("ffmpeg has no input pipe"))?;
    let renderer = Renderer::new(r.scenario.clone());
    for chunk in (0..r.scenario.frames).collect::<Vec<_>>().chunks(8) {
        let frames: Vec<image::RgbImage> =
            chunk.par_iter().map(|&n| renderer.frame(n).map_err(anyhow::Error::from)).collect::<anyhow::Result<_>>()?;
        for f in frames {
            stdin.write_all(f.as_raw())?;
        }
    }
    drop(stdin);
    let status = child.wait()?;
    anyhow::ensure!(status.success(), "ffmpeg failed to encode {}", path.display());
    std::fs::rename(&tmp, &path)?;
    Ok(path)
}
