//! `deixis bench`: median per-frame times of the pipeline and its stages,
//! with `image::imageops::grayscale` on the same frame as an in-run yardstick.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use serde_json::json;

use deixis::imageio::load_rgb;
use deixis::pipeline::Analyzer;
use deixis::stats::{median, quantile};

#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct BenchArgs {
    #[command(subcommand)]
    what: Option<BenchWhat>,
    #[command(flatten)]
    frame: FrameBenchArgs,
}

impl BenchArgs {
    /// The per-frame pipeline's benchmarks (a frame, the objects stage on a
    /// recording in memory); `all` runs them as child processes.
    pub(crate) fn takes_huge_pages(&self) -> bool {
        matches!(self.what, None | Some(BenchWhat::Objects(_)))
    }
}

#[derive(clap::Subcommand, Debug)]
pub enum BenchWhat {
    /// GWR training speed on a fixed set: 5000 samples, 40 Gaussian clusters in [0,1]^5, σ 0.03, a_T 0.9, 10 epochs.
    Gwr(GwrBenchArgs),
    /// Video decoding, per decoder of the build: sequential frames/s and random seek-plus-decode time.
    Video(VideoBenchArgs),
    /// The evaluation: feature extraction frames/s on the re-enactment, and the default GWR grid on extracted features.
    Eval(EvalBenchArgs),
    /// The viewer without a window: parameter change → redrawn frame, and playback with every layer on.
    Viewer(ViewerBenchArgs),
    /// The objects stage on a recording, on one core: run on every whole frame against re-checked where the frame changed.
    Objects(super::bench_objects::ObjectsBenchArgs),
    /// Rendering a recording with every layer to video (analysis + drawing + encoding): frames/s.
    Render(super::bench_output::RenderBenchArgs),
    /// A live 30 frames/s source: frames/s analysed, frames dropped, latency.
    Live(super::bench_output::LiveBenchArgs),
    /// The viewer on a long video: play, scan the whole timeline, seek at random and train a GWR, measuring resident memory and the longest UI pass.
    Long(LongBenchArgs),
    /// Every figure of the README's speed table in one run, with the machine's core count and the grayscale yardstick of the same run.
    All(super::bench_all::AllBenchArgs),
}

#[derive(Args, Debug)]
pub struct LongBenchArgs {
    /// A video (default: a generated 700×950 MPEG-4 video of --minutes at 10 frames/s, kept in the temporary folder for later runs).
    pub(crate) video: Option<PathBuf>,
    /// The generated video's length.
    #[arg(long, default_value_t = 120.0)]
    pub(crate) minutes: f64,
    /// Frames played in turn.
    #[arg(long, default_value_t = 300)]
    pub(crate) play: usize,
    /// Random seeks.
    #[arg(long, default_value_t = 1000)]
    pub(crate) seeks: usize,
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args, Debug)]
pub struct ViewerBenchArgs {
    /// A recording or dataset (default: the built-in sample).
    pub(crate) recording: Option<PathBuf>,
    /// Frames played.
    #[arg(long, default_value_t = 150)]
    pub(crate) frames: usize,
    /// Parameter changes timed.
    #[arg(long, default_value_t = 40)]
    pub(crate) changes: usize,
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args, Debug)]
pub struct EvalBenchArgs {
    /// A dataset (default: the default re-enactment, written to a temporary folder).
    pub(crate) dataset: Option<PathBuf>,
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args, Debug)]
pub struct VideoBenchArgs {
    /// A video (default: a 700×950 test video with sensor-like noise,
    /// written to a temporary folder).
    pub(crate) video: Option<PathBuf>,
    /// The generated video's codec.
    #[arg(long, value_enum, default_value = "mpeg4")]
    pub(crate) codec: BenchCodec,
    /// The generated video's keyframe interval (the re-enactment's videos use 12).
    #[arg(long, default_value_t = 12)]
    pub(crate) gop: usize,
    /// The generated video's length.
    #[arg(long, default_value_t = 300)]
    pub(crate) frames: usize,
    /// Random seeks timed per decoder.
    #[arg(long, default_value_t = 100)]
    pub(crate) seeks: usize,
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub(crate) enum BenchCodec {
    Mpeg4,
    H264,
}

#[derive(Args, Debug)]
pub struct GwrBenchArgs {
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args, Debug)]
pub struct FrameBenchArgs {
    /// A frame to time on (default: a built-in synthetic 700×950 frame).
    pub(crate) image: Option<PathBuf>,
    /// Skin model (default: built-in).
    #[arg(long)]
    pub(crate) skin: Option<PathBuf>,
    /// Timed runs per measurement.
    #[arg(long, default_value_t = 300)]
    pub(crate) repeats: usize,
    #[arg(long)]
    pub(crate) json: bool,
    /// Time the landmark front end too: palm detection plus hand model, and
    /// a tracked frame (hand model only, from the last frame's landmarks).
    #[arg(long, value_parser = super::parse_hand_source)]
    pub(crate) hand_source: Option<deixis::vision::landmarks::HandSource>,
    /// On one core: a one-thread pool pinned to the CPU it starts on, as
    /// `taskset -c N` would give it.
    #[arg(long)]
    pub(crate) one_core: bool,
}

/// One line of JSON, or pretty JSON for people.
pub fn print_json(out: &serde_json::Value, one_line: bool) -> anyhow::Result<()> {
    if one_line {
        println!("{out}");
    } else {
        println!("{}", serde_json::to_string_pretty(out)?);
    }
    Ok(())
}

/// Runs per block of the alternation.
const BLOCK: usize = 100;

pub fn run(a: BenchArgs) -> anyhow::Result<()> {
    use super::bench_output::{bench_live, bench_render};
    match a.what {
        Some(BenchWhat::Gwr(g)) => print_json(&bench_gwr(&g)?, g.json),
        Some(BenchWhat::Video(v)) => print_json(&bench_video(&v)?, v.json),
        Some(BenchWhat::Eval(e)) => print_json(&bench_eval(&e)?, e.json),
        Some(BenchWhat::Viewer(v)) => print_json(&bench_viewer(&v)?, v.json),
        Some(BenchWhat::Long(l)) => print_json(&bench_long(&l)?, l.json),
        Some(BenchWhat::Render(r)) => print_json(&bench_render(&r)?, r.json),
        Some(BenchWhat::Objects(o)) => print_json(&super::bench_objects::bench_objects(&o)?, o.json),
        Some(BenchWhat::Live(l)) => print_json(&bench_live(&l)?, l.json),
        Some(BenchWhat::All(all)) => super::bench_all::run(&all),
        None => print_json(&bench_frame(&a.frame)?, a.frame.json),
    }
}

#[cfg(feature = "app")]
pub(crate) fn bench_viewer(a: &ViewerBenchArgs) -> anyhow::Result<serde_json::Value> {
    let r = deixis_viewer::bench::viewer_bench(a.recording.as_deref(), a.frames, a.changes).map_err(anyhow::Error::msg)?;
    Ok(serde_json::to_value(&r)?)
}

#[cfg(feature = "app")]
fn bench_long(a: &LongBenchArgs) -> anyhow::Result<serde_json::Value> {
    use deixis_viewer::bench::long_run;
    anyhow::ensure!(a.minutes.is_finite() && a.minutes > 0.0 && a.minutes <= 24.0 * 60.0, "--minutes must be in (0, 1440]");
    let scratch = std::env::temp_dir().join("deixis-bench-long");
    std::fs::create_dir_all(&scratch)?;
    let video = match a.video.clone() {
        Some(v) => v,
        None => long_run::write_long_video(&scratch, (a.minutes * 60.0 * 10.0).round().max(2.0) as usize).map_err(anyhow::Error::msg)?,
    };
    let r = long_run::long_run_bench(&video, a.play, a.seeks, &scratch).map_err(anyhow::Error::msg)?;
    Ok(serde_json::to_value(&r)?)
}

#[cfg(not(feature = "app"))]
fn bench_long(_: &LongBenchArgs) -> anyhow::Result<serde_json::Value> {
    anyhow::bail!("this deixis was built without the viewer (cargo feature `app`)")
}

#[cfg(not(feature = "app"))]
pub(crate) fn bench_viewer(_: &ViewerBenchArgs) -> anyhow::Result<serde_json::Value> {
    anyhow::bail!("this deixis was built without the viewer (cargo feature `app`)")
}

pub(crate) fn bench_gwr(_: &GwrBenchArgs) -> anyhow::Result<serde_json::Value> {
    use deixis::gwr::{
        params::GwrParams,
        synthetic::bench_set,
        train::{train, Control},
    };
    let data = bench_set();
    let p = GwrParams { insertion_threshold: 0.9, epochs: 10, ..Default::default() };
    let t = train(&data, &p, &mut |_, _| Control::Continue, None).map_err(anyhow::Error::msg)?;
    let ms_per_epoch = t.history.iter().map(|h| h.elapsed_ms).sum::<f64>() / t.history.len().max(1) as f64;
    Ok(json!({
        "samples": data.len(),
        "epochs": t.history.len(),
        "ms_per_epoch": ms_per_epoch,
        "nodes": t.network.len(),
        "edges": t.network.edge_count(),
    }))
}

/// A fresh temporary folder for generated benchmark inputs, removed with
/// its contents when the guard drops.
pub fn bench_dir(kind: &str) -> std::io::Result<deixis::fsutil::ScratchDir> {
    deixis::fsutil::ScratchDir::new(&format!("bench-{kind}"))
}

pub(crate) fn bench_video(a: &VideoBenchArgs) -> anyhow::Result<serde_json::Value> {
    use deixis::recording::video::{Decoder, TestCodec, TestVideo};
    anyhow::ensure!(a.seeks >= 1 && a.frames >= 2 && a.gop >= 1, "--seeks, --frames (≥ 2) and --gop must be positive");
    let scratch = bench_dir("video")?;
    let (path, generated) = match a.video.clone() {
        Some(p) => (p, None),
        None => {
            let codec = match a.codec {
                BenchCodec::Mpeg4 => TestCodec::Mpeg4,
                BenchCodec::H264 => TestCodec::H264,
            };
            let spec = TestVideo { frames: a.frames, fps: 30, gop: a.gop, codec, noise: 8 };
            let p = scratch.path().join(if codec == TestCodec::H264 { "bench.mp4" } else { "bench.avi" });
            spec.write(&p)?;
            (p, Some(json!({ "codec": codec, "gop": a.gop, "frames": a.frames, "noise": 8 })))
        }
    };
    let mut per_decoder = serde_json::Map::new();
    for &decoder in Decoder::available() {
        per_decoder.insert(serde_json::to_value(decoder)?.as_str().unwrap_or("?").to_string(), time_decoder(&path, decoder, a.seeks)?);
    }
    let default = serde_json::to_value(Decoder::default())?.as_str().unwrap_or("?").to_string();
    let mut out = per_decoder.get(&default).cloned().unwrap_or_default();
    out["decoder"] = json!(default);
    out["decoders"] = serde_json::Value::Object(per_decoder);
    out["generated"] = generated.unwrap_or(serde_json::Value::Null);
    Ok(out)
}

/// Sequential decoding, then `seeks` random frames on a fresh handle (so
/// none comes from the cache), each a jump away from the last.
fn time_decoder(path: &std::path::Path, decoder: deixis::recording::video::Decoder, seeks: usize) -> anyhow::Result<serde_json::Value> {
    let video = deixis::recording::video::open(path, decoder)?;
    let frames = video.info().frames;
    let t = Instant::now();
    let mut decoded = 0usize;
    for (_, f) in video.frames(0..frames) {
        f?;
        decoded += 1;
    }
    let sequential_fps = decoded as f64 / t.elapsed().as_secs_f64();
    let fresh = deixis::recording::video::open(path, decoder)?;
    let mut rng = deixis::rng::Rng::new(7);
    let mut times = Vec::with_capacity(seeks);
    for _ in 0..seeks {
        let n = rng.below(frames);
        let t = Instant::now();
        fresh.frame(n)?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    Ok(json!({
        "frames": frames,
        "sequential_fps": sequential_fps,
        "seeks": seeks,
        "seek_ms_median": median(times.clone()),
        "seek_ms_p90": quantile(&times, 0.9),
        "seek_ms_max": times.iter().cloned().fold(0.0, f64::max),
    }))
}

pub(crate) fn bench_eval(a: &EvalBenchArgs) -> anyhow::Result<serde_json::Value> {
    use deixis::eval::{extract, gwr_cv::GridConfig, Method};
    use std::sync::atomic::AtomicUsize;
    let scratch = bench_dir("eval")?;
    let dir = match a.dataset.clone() {
        Some(d) => d,
        None => {
            let d = scratch.path().to_path_buf();
            for r in deixis::synth::reenact::paper_dataset(1).into_iter().chain(deixis::synth::reenact::edge_cases(1)) {
                let p = d.join(format!("{}.scenario.json", r.scenario.name));
                deixis::fsutil::write_atomic(&p, r.scenario.to_json_pretty().as_bytes())?;
                r.annotation.save(&deixis::annotation::doc::sidecar_path(&p))?;
            }
            d
        }
    };
    let entries = deixis::dataset::open_dataset(&dir).map_err(anyhow::Error::msg)?;
    let analyzer = Analyzer::new(Default::default(), deixis::vision::skin::builtin_model());
    let done = AtomicUsize::new(0);
    let t = Instant::now();
    let recs = extract::extract_dataset(&entries, &analyzer, None, &done).map_err(anyhow::Error::msg)?;
    let extract_s = t.elapsed().as_secs_f64();
    let frames = done.load(std::sync::atomic::Ordering::Relaxed);
    let t = Instant::now();
    deixis::eval::evaluate(&recs, deixis::dataset::summarize(&entries), &analyzer, Method::Gwr, &GridConfig::default(), &|| ())
        .map_err(anyhow::Error::msg)?;
    let grid_s = t.elapsed().as_secs_f64();
    Ok(
        json!({ "extract_fps": frames as f64 / extract_s, "frames": frames, "extract_s": extract_s, "grid_s": grid_s, "trainings": 9, "cells": 27 }),
    )
}

pub(crate) fn bench_frame(a: &FrameBenchArgs) -> anyhow::Result<serde_json::Value> {
    if !a.one_core {
        return bench_frame_here(a);
    }
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    one.install(|| {
        let pinned = pin_to_current_cpu();
        bench_frame_here(a).map(|mut v| {
            v["pinned_to_one_cpu"] = json!(pinned);
            v
        })
    })
}

/// [`bench_frame`] on the calling thread and its pool.
fn bench_frame_here(a: &FrameBenchArgs) -> anyhow::Result<serde_json::Value> {
    anyhow::ensure!(a.repeats >= 1, "--repeats must be at least 1");
    let img = match &a.image {
        Some(p) => load_rgb(p)?,
        None => deixis::synth::scene::render(&deixis::synth::scene::Scene::sample()),
    };
    let analyzer = super::prepared_analyzer(Default::default(), super::load_skin_model(a.skin.as_ref())?, a.hand_source)?;
    let landmarks = bench_landmarks(&analyzer, &img, a.repeats)?;
    for _ in 0..5 {
        std::hint::black_box(analyzer.analyze(&img, &[]));
        std::hint::black_box(image::imageops::grayscale(&img));
    }
    // Alternate blocks of each, so both see the same machine; within a block
    // frames run back to back, as in a recording. (Short blocks measure the
    // hypervisor waking the idle second core, not the pipeline.)
    let (mut total, mut stages, mut gray, mut blocks) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    while total.len() < a.repeats {
        let (first_frame, first_gray) = (total.len(), gray.len());
        for _ in 0..BLOCK.min(a.repeats - total.len()) {
            let t = Instant::now();
            let fa = std::hint::black_box(analyzer.analyze(&img, &[]));
            total.push(t.elapsed().as_secs_f64() * 1e3);
            stages.push(fa.times);
        }
        for _ in 0..BLOCK {
            let t = Instant::now();
            std::hint::black_box(image::imageops::grayscale(&img));
            gray.push(t.elapsed().as_secs_f64() * 1e3);
        }
        blocks.push(BlockPair { frame_ms: median(total[first_frame..].to_vec()), grayscale_ms: median(gray[first_gray..].to_vec()) });
    }
    let stage = |f: fn(&deixis::pipeline::StageTimes) -> f64| median(stages.iter().map(f).collect());
    let (frame_ms, grayscale_ms) = (median(total), median(gray));
    Ok(json!({
        "frame_ms": frame_ms,
        "stages": {
            "skin_ms": stage(|s| s.skin_ms),
            "hand_ms": stage(|s| s.hand_ms),
            "objects_ms": stage(|s| s.objects_ms),
            "intention_ms": stage(|s| s.intention_ms),
            "array_ms": stage(|s| s.array_ms),
            "features_ms": stage(|s| s.features_ms),
        },
        "grayscale_ms": grayscale_ms,
        "frame_over_grayscale": in_yardsticks(&blocks),
        "blocks": blocks,
        "width": img.width(),
        "height": img.height(),
        "repeats": a.repeats,
        "threads": rayon::current_num_threads(),
        "small_pages_only": crate::memory::small_pages_only(),
        "hand_source": analyzer.params().hand.source,
        "landmarks": landmarks,
    }))
}

/// The medians of one block of frames and of the yardstick block after it.
#[derive(Clone, Copy, Debug, serde::Serialize)]
struct BlockPair {
    frame_ms: f64,
    grayscale_ms: f64,
}

/// The frame time in yardsticks: the median over the blocks of a block's
/// frame time over its yardstick's. The VMs switch between two speeds
/// within seconds, so the medians of the whole run may come from
/// different speeds (a 1.08 ms frame beside a 1.18 ms yardstick), while
/// a block and the one after it (~0.2 s) mostly see the same.
fn in_yardsticks(blocks: &[BlockPair]) -> f64 {
    median(blocks.iter().map(|b| b.frame_ms / b.grayscale_ms).collect())
}

/// The landmark front end's cost on `img`: a frame that needs the palm
/// detector, and a tracked one (`null` for the skin source).
fn bench_landmarks(analyzer: &Analyzer, img: &image::RgbImage, repeats: usize) -> anyhow::Result<serde_json::Value> {
    use deixis::vision::landmarks::{find_hands, LandmarkParams};
    let Some(models) = analyzer.hand_models() else { return Ok(serde_json::Value::Null) };
    let p = LandmarkParams { max_hands: 1, ..analyzer.params().landmarks.clone() };
    let (first, _) = find_hands(models, img, &[], 0, &p)?;
    anyhow::ensure!(!first.is_empty(), "the landmark models found no hand on the bench frame");
    let n = repeats.clamp(1, 100);
    let (mut detect, mut palm, mut tracked) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..n {
        let t = Instant::now();
        let (_, times) = find_hands(models, img, &[], 0, &p)?;
        detect.push(t.elapsed().as_secs_f64() * 1e3);
        palm.push(times.palm_ms);
    }
    // Tracked frames back to back, as in a recording.
    for _ in 0..n {
        let t = Instant::now();
        let (hands, times) = find_hands(models, img, &first, 1, &p)?;
        tracked.push(t.elapsed().as_secs_f64() * 1e3);
        anyhow::ensure!(!times.detected && !hands.is_empty(), "tracking lost the hand on the bench frame");
    }
    // And inside the whole pipeline of a recording (the skin stage between).
    let mut params = analyzer.params().clone();
    params.landmarks.max_hands = 1;
    params.hand.source = deixis::vision::landmarks::HandSource::Landmarks;
    let mut a = analyzer.clone();
    a.set_params(params);
    let mut tracker = deixis::pipeline::Tracker::new();
    let in_pipeline: Vec<f64> = (0..=n).map(|_| tracker.step(&a, img).times.landmarks_ms).skip(1).collect();
    Ok(json!({
        "detect_ms_median": median(detect),
        "palm_ms_median": median(palm),
        "tracked_ms_median": median(tracked),
        "tracked_in_pipeline_ms_median": median(in_pipeline),
        "repeats": n,
        "palm_model": models.sources().0,
        "hand_model": models.sources().1,
    }))
}

/// Keeps the calling thread on the CPU it runs on (Linux; elsewhere a
/// no-op). The one-core pipeline figure is one core, as `taskset -c N`
/// gives it: left free, the pool's one thread moved between this machine's
/// two cores and lost its caches (1.12 against 1.05 ms pinned). Returns
/// whether the kernel took it.
pub(crate) fn pin_to_current_cpu() -> bool {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: sched_getcpu takes no argument and returns the calling
        // thread's CPU, or −1 on failure.
        let cpu = unsafe { libc::sched_getcpu() };
        let Some(cpu) = usize::try_from(cpu).ok().filter(|&c| c < libc::CPU_SETSIZE as usize) else { return false };
        // SAFETY: a zeroed cpu_set_t is a valid empty set; CPU_SET sets bit
        // `cpu` (< CPU_SETSIZE, checked above) inside it; the call reads
        // size_of::<cpu_set_t>() bytes of the set and changes only the
        // calling thread's (pid 0) affinity.
        unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_SET(cpu, &mut set);
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0
        }
    }
    #[cfg(not(target_os = "linux"))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yardsticks_pair_each_block_with_its_own_yardstick() {
        // A run whose machine slowed down between the frames and the
        // yardstick of its second block: the frames ran fast in two blocks
        // of three, the yardstick slow in two, so the run's medians compare
        // a fast frame (0.6 ms) with a slow yardstick (1.6 ms): 0.375.
        let b = |frame_ms, grayscale_ms| BlockPair { frame_ms, grayscale_ms };
        let blocks = [b(0.6, 1.2), b(0.6, 1.6), b(1.0, 1.6)];
        assert!((in_yardsticks(&blocks) - 0.5).abs() < 1e-12);
        assert!((in_yardsticks(&[b(1.0, 1.6)]) - 0.625).abs() < 1e-12);
        let json = serde_json::to_value(b(0.5, 1.0)).unwrap();
        assert_eq!(json, serde_json::json!({"frame_ms": 0.5, "grayscale_ms": 1.0}));
    }

    #[test]
    fn a_bench_folder_is_removed_with_what_it_holds() {
        let dir = bench_dir("unit-guard").unwrap();
        std::fs::write(dir.path().join("input.avi"), b"x").unwrap();
        let path = dir.path().to_path_buf();
        drop(dir);
        assert!(!path.exists());
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn a_pinned_thread_stays_on_its_cpu() {
        let on = std::thread::spawn(|| {
            assert!(pin_to_current_cpu());
            // SAFETY: as in pin_to_current_cpu.
            let cpu = unsafe { libc::sched_getcpu() };
            (0..200).all(|_| {
                std::thread::yield_now();
                // SAFETY: as above.
                unsafe { libc::sched_getcpu() == cpu }
            })
        });
        assert!(on.join().expect("the thread ran"), "the thread moved");
    }
}
