//! `deixis bench objects`: the objects stage on a recording, run on every
//! whole frame against re-checked where the frame changed (the tracker's
//! memory, `vision::hsv_recheck`), on one core, the two ways in turn.

use std::path::PathBuf;
use std::sync::Arc;

use clap::Args;
use serde_json::{json, Value};

use deixis::params::Params;
use deixis::pipeline::{Analyzer, Tracker};

#[derive(Args, Debug)]
pub struct ObjectsBenchArgs {
    /// A recording (default: the built-in sample written as an MPEG-4 video, as the viewer bench plays it).
    recording: Option<PathBuf>,
    /// Frames from the recording's start, decoded before anything is timed.
    #[arg(long, default_value_t = 150)]
    frames: usize,
    /// Passes over those frames per way, the two ways alternating.
    #[arg(long, default_value_t = 4)]
    rounds: usize,
    #[arg(long)]
    pub(crate) json: bool,
}

/// Per way: the objects stage's and all stages' mean time per frame, the
/// median over rounds; for the re-check, the share of compared blocks
/// decided again and of colours whose cleaning was kept.
pub fn bench_objects(a: &ObjectsBenchArgs) -> anyhow::Result<Value> {
    anyhow::ensure!(a.frames >= 2, "--frames must be at least 2");
    anyhow::ensure!(a.rounds >= 1, "--rounds must be at least 1");
    let scratch = super::bench::bench_dir("objects")?;
    let path = match &a.recording {
        Some(p) => p.clone(),
        None => crate::synth::write_video(&deixis::synth::reenact::sample(), scratch.path())?,
    };
    let rec = deixis::recording::open(&path)?;
    let n = a.frames.min(rec.info().frames);
    anyhow::ensure!(n >= 2, "{}: {n} frame(s); the bench needs at least 2", path.display());
    let frames = (0..n).map(|i| rec.frame(i)).collect::<Result<Vec<Arc<image::RgbImage>>, _>>()?;
    let analyzer = Analyzer::new(Params::default(), deixis::vision::skin::builtin_model());
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let (pinned, rounds) = one.install(|| {
        let pinned = super::bench::pin_to_current_cpu();
        let rounds: Vec<[Pass; 2]> =
            (0..a.rounds).map(|_| [Tracker::without_objects_memory(), Tracker::new()].map(|t| pass(t, &analyzer, &frames))).collect();
        (pinned, rounds)
    });
    let median = |way: usize, f: fn(&Pass) -> f64| deixis::stats::median(rounds.iter().map(|r| f(&r[way])).collect());
    let last = &rounds[rounds.len() - 1][1];
    Ok(json!({
        "recording": path.file_name().map(|f| f.to_string_lossy().into_owned()),
        "frames": n,
        "rounds": a.rounds,
        "threads": 1,
        "pinned_to_one_cpu": pinned,
        "small_pages_only": crate::memory::small_pages_only(),
        "objects_ms_whole": median(0, |p| p.objects_ms),
        "objects_ms_rechecked": median(1, |p| p.objects_ms),
        "stages_ms_whole": median(0, |p| p.stages_ms),
        "stages_ms_rechecked": median(1, |p| p.stages_ms),
        "blocks_decided_again": last.blocks_again,
        "frames_compared": last.compared,
        "colour_cleanings_kept": last.colours_kept,
    }))
}

/// One pass of a tracker over the frames.
struct Pass {
    objects_ms: f64,
    stages_ms: f64,
    /// Of the blocks of compared frames, the share decided again.
    blocks_again: f64,
    compared: usize,
    /// Of the colours of compared frames, the share whose cleaning stood.
    colours_kept: f64,
}

fn pass(mut tracker: Tracker, analyzer: &Analyzer, frames: &[Arc<image::RgbImage>]) -> Pass {
    let (mut objects_ms, mut stages_ms, mut again, mut blocks, mut kept, mut colours, mut compared) = (0.0, 0.0, 0, 0, 0, 0, 0);
    for img in frames {
        let fa = tracker.step(analyzer, img);
        (objects_ms, stages_ms) = (objects_ms + fa.times.objects_ms, stages_ms + fa.times.total_ms());
        if let Some(r) = tracker.last_recheck().filter(|r| !r.fresh) {
            (again, blocks, compared) = (again + r.blocks_changed, blocks + r.blocks, compared + 1);
            kept += (0..fa.object_masks.len()).filter(|&c| !r.color_changed(c)).count();
            colours += fa.object_masks.len();
        }
    }
    let share = |a: usize, b: usize| if b == 0 { f64::NAN } else { a as f64 / b as f64 };
    let n = frames.len() as f64;
    Pass {
        objects_ms: objects_ms / n,
        stages_ms: stages_ms / n,
        blocks_again: share(again, blocks),
        compared,
        colours_kept: share(kept, colours),
    }
}
