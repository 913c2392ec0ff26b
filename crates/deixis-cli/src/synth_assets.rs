//! `deixis synth --build-assets` (the photographic plates and sprites from
//! real frames) and `deixis synth --realism` (rendered against real frames).

use std::path::{Path, PathBuf};

use anyhow::Context;
use rayon::prelude::*;
use serde::Serialize;

use deixis::fsutil::write_atomic;
use deixis::imageio::{list_images, load_rgb};
use deixis::pipeline::Analyzer;
use deixis::rng::Rng;
use deixis::synth::photo::build::{build, load_real_frames};
use deixis::synth::realism::{self, colour_realism, crcb_histogram, summary, ColourRealism};
use deixis::synth::reenact::Recorded;
use deixis::synth::render::Renderer;

const ATTRIBUTION: &str = "# Photographic re-enactment assets

Made by `deixis synth --build-assets datasets/nico/skin -o assets/reenactment`
from the 12 real frames and hand masks of the paper's authors — Doreen Jirak,
David Biertimpel, Matthias Kerzel and Stefan Wermter, *Solving visual object
ambiguities when pointing: an unsupervised learning approach* (Neural Computing
and Applications, 2020) — published under the MIT licence (see `LICENSE` here,
© 2020 David Biertimpel).

- `plate0.jpg` … `plate11.jpg`: each real frame with the arm, hand, their shadow
  and the cubes removed, filled from the other frames (exposure-matched median);
- `hands.png`: the hand (its mask as alpha) and sleeve of each frame;
- `cubes.png`: every cube the detector found that the hand does not touch;
- `photo.json`: where each sprite sits, the fingertips, knuckle rows and finger
  directions, the frames' exposure gains and the noise measured on the curtain.
";

/// Frames in `dir`, or in `dir/images` when that exists.
fn real_images(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let images = if dir.join("images").is_dir() { dir.join("images") } else { dir.to_path_buf() };
    let list = list_images(&images)?;
    anyhow::ensure!(!list.is_empty(), "{}: no images", images.display());
    Ok(list)
}

pub fn build_assets(real: &Path, out: &Path) -> anyhow::Result<()> {
    let frames = load_real_frames(&real_images(real)?, &real.join("masks"))?;
    let built = build(&frames, &real.display().to_string()).map_err(anyhow::Error::msg)?;
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    for (i, p) in built.plates.iter().enumerate() {
        let mut bytes = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 90).encode_image(p)?;
        write_atomic(&out.join(format!("plate{i}.jpg")), &bytes)?;
    }
    for (name, atlas) in [("hands.png", &built.hands_atlas), ("cubes.png", &built.cubes_atlas)] {
        write_atomic(&out.join(name), &best_png(atlas)?)?;
    }
    write_atomic(&out.join("photo.json"), serde_json::to_string_pretty(&built.meta)?.as_bytes())?;
    let licence = real.join("../LICENSE");
    if licence.is_file() {
        std::fs::copy(&licence, out.join("LICENSE")).with_context(|| format!("{}: cannot copy", licence.display()))?;
    }
    write_atomic(&out.join("README.md"), ATTRIBUTION.as_bytes())?;
    eprintln!(
        "wrote {} plates, {} hand and {} cube sprites to {} (exposure SD {:.3}, curtain noise {:.2} levels)",
        built.plates.len(),
        built.meta.hands.len(),
        built.meta.cubes.len(),
        out.display(),
        built.meta.exposure_sd,
        built.meta.noise_sigma
    );
    Ok(())
}

/// `atlas` as a PNG at the best compression: the atlases are committed
/// (`assets/reenactment`), where image's default (fast) compression
/// stores them ~15 % larger.
fn best_png(atlas: &image::RgbaImage) -> anyhow::Result<Vec<u8>> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let mut bytes = Vec::new();
    atlas.write_with_encoder(PngEncoder::new_with_quality(&mut bytes, CompressionType::Best, FilterType::Adaptive))?;
    Ok(bytes)
}

#[derive(Serialize)]
struct FeatureRealism {
    /// Rendered pointing frames whose hand gave features.
    frames: usize,
    /// Distance to the nearest prototype of the authors' model, features
    /// normalised by the min–max their live code uses: median, 90th
    /// percentile, mean.
    nearest_prototype: [f64; 3],
    /// The prototypes' own nearest-neighbour spacing: median, 90th percentile, mean.
    prototype_spacing: [f64; 3],
    /// The same distance for the real frames (all point), as the yardstick.
    real_frames: usize,
    real_nearest_prototype: [f64; 3],
    /// Both distances in the space the model was trained in (α / 180°,
    /// x / 700, y / 950; `gwr::npy_io::AUTHORS_TRAINING_RANGES`).
    nearest_prototype_training_space: [f64; 3],
    real_nearest_prototype_training_space: [f64; 3],
}

#[derive(Serialize)]
struct RealismReport {
    colour: ColourRealism,
    features: Option<FeatureRealism>,
}

/// Node weights (normalised features) and the per-feature min–max.
type Prototypes = (Vec<[f64; 5]>, [(f64, f64); 5]);

/// The authors' GWR prototypes and their min–max, from a `reference-gwr`
/// folder next to the real frames (up to three levels up).
fn reference_prototypes(real: &Path) -> Option<Prototypes> {
    let dir = real.ancestors().take(4).map(|a| a.join("reference-gwr")).find(|d| d.join("weights.npy").is_file())?;
    let w = deixis::npy::read_f64(&dir.join("weights.npy"), &[None, Some(5)]).ok()?;
    let text = std::fs::read_to_string(dir.join("predictions.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    let mm: Vec<(f64, f64)> =
        v["normalization"]["min_max"].as_array()?.iter().filter_map(|r| Some((r[0].as_f64()?, r[1].as_f64()?))).collect();
    let mm: [(f64, f64); 5] = mm.try_into().ok()?;
    Some((w.data.chunks_exact(5).map(|c| [c[0], c[1], c[2], c[3], c[4]]).collect(), mm))
}

/// Seeded (recording, frame) picks: `n` anywhere, or `n` inside pointing holds.
fn picks(recs: &[Recorded], n: usize, seed: u64, pointing: bool) -> Vec<(usize, usize)> {
    let mut rng = Rng::new(seed ^ if pointing { 0x90 } else { 0x17 });
    let pool: Vec<usize> = (0..recs.len()).filter(|&i| !pointing || !recs[i].scenario.pointing_intervals().is_empty()).collect();
    if pool.is_empty() {
        return Vec::new();
    }
    (0..n)
        .map(|_| {
            let r = pool[rng.below(pool.len())];
            let s = &recs[r].scenario;
            let ivs = s.pointing_intervals();
            let frame = if pointing {
                let (_, a, b) = &ivs[rng.below(ivs.len())];
                a + rng.below(b - a + 1)
            } else {
                rng.below(s.frames)
            };
            (r, frame)
        })
        .collect()
}

pub fn realism(real: &Path, recs: &[Recorded], sample: usize, seed: u64, json: bool) -> anyhow::Result<()> {
    anyhow::ensure!(sample > 0, "--sample must be at least 1");
    let real_frames = real_images(real)?.par_iter().map(|p| load_rgb(p)).collect::<Result<Vec<_>, _>>()?;
    let real_hists: Vec<Vec<f64>> = real_frames.iter().map(crcb_histogram).collect();
    anyhow::ensure!(real_hists.len() >= 2, "{}: the realism measure needs at least two real frames", real.display());
    // One renderer per recording: its still part is prepared once, on first use.
    let renderers: Vec<Renderer> = recs.iter().map(|r| Renderer::new(r.scenario.clone())).collect();
    let render = |(r, n): (usize, usize)| renderers[r].frame(n).map_err(anyhow::Error::from);
    let rendered = picks(recs, sample, seed, false)
        .into_par_iter()
        .map(|p| render(p).map(|i| crcb_histogram(&i)))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let colour = colour_realism(&rendered, &real_hists).ok_or_else(|| anyhow::anyhow!("nothing to compare"))?;
    let features = match reference_prototypes(real) {
        Some((protos, mm)) => {
            let analyzer = Analyzer::new(deixis::params::Params::default(), deixis::vision::skin::builtin_model());
            let features_of = |img: &image::RgbImage| Some(analyzer.analyze(img, &[]).hand?.features?.vector());
            let rendered: Vec<[f64; 5]> =
                picks(recs, sample, seed, true).into_par_iter().filter_map(|p| features_of(&render(p).ok()?)).collect();
            let real: Vec<[f64; 5]> = real_frames.par_iter().filter_map(features_of).collect();
            let distances = |vs: &[[f64; 5]], ranges: &[(f64, f64); 5]| {
                let normalised: Vec<[f64; 5]> = vs.iter().map(|&v| realism::normalised(v, ranges)).collect();
                summary(&mut realism::nearest_prototype(&normalised, &protos))
            };
            let fixed = &deixis::gwr::npy_io::AUTHORS_TRAINING_RANGES;
            Some(FeatureRealism {
                frames: rendered.len(),
                nearest_prototype: distances(&rendered, &mm),
                prototype_spacing: summary(&mut realism::prototype_spacing(&protos)),
                real_frames: real.len(),
                real_nearest_prototype: distances(&real, &mm),
                nearest_prototype_training_space: distances(&rendered, fixed),
                real_nearest_prototype_training_space: distances(&real, fixed),
            })
        }
        None => {
            eprintln!("note: no reference-gwr folder near {}: hand features are not compared", real.display());
            None
        }
    };
    let report = RealismReport { colour, features };
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    let c = &report.colour;
    println!(
        "colour: {} rendered frames, mean distance to the nearest of {} real frames {:.4}; real frames between each other {:.4}; ratio {:.2}",
        c.rendered_frames, c.real_frames, c.mean_nearest_real, c.mean_real_pairwise, c.ratio
    );
    if let Some(f) = &report.features {
        println!(
            "features: {} pointing frames; distance to the nearest prototype median {:.3}, p90 {:.3}, mean {:.3}; real frames ({}) median {:.3}, p90 {:.3}; prototype spacing median {:.3}, p90 {:.3}",
            f.frames,
            f.nearest_prototype[0],
            f.nearest_prototype[1],
            f.nearest_prototype[2],
            f.real_frames,
            f.real_nearest_prototype[0],
            f.real_nearest_prototype[1],
            f.prototype_spacing[0],
            f.prototype_spacing[1]
        );
        println!(
            "features in the model's training space (α/180°, x/700, y/950): median {:.3}, p90 {:.3}; real frames median {:.3}, p90 {:.3}",
            f.nearest_prototype_training_space[0],
            f.nearest_prototype_training_space[1],
            f.real_nearest_prototype_training_space[0],
            f.real_nearest_prototype_training_space[1]
        );
    }
    Ok(())
}
