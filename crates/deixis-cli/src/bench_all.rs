//! `deixis bench all`: every figure of the README's speed table in one run,
//! beside the machine's core count and the grayscale yardstick of the same
//! run, so a table measured on another day or machine can be compared.

use std::ffi::OsString;
use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use serde_json::{json, Value};

use super::bench::{self, BenchCodec, EvalBenchArgs, GwrBenchArgs, VideoBenchArgs, ViewerBenchArgs};
use super::bench_output::{self, LiveBenchArgs, RenderBenchArgs};

/// The authors' Python/OpenCV pipeline on one core of this machine kind, a
/// 700×950 real frame (the project brief's measurement; their code is not
/// part of deixis, so it is not re-run here).
const AUTHORS_MS_ONE_CORE: [f64; 2] = [18.0, 20.0];
/// `image::imageops::grayscale` on that frame in the same measurement: the
/// authors' figure in yardsticks, comparable on a slower or faster day.
const AUTHORS_GRAYSCALE_MS: f64 = 1.3;

#[derive(Args, Debug)]
pub struct AllBenchArgs {
    /// The frame for the per-frame pipeline (default: a built-in synthetic
    /// 700×950 frame). The README's table uses the authors' real frame
    /// `datasets/nico/skin/images/frame1.jpg` with `--skin datasets/nico/reference-skin`;
    /// the viewer is then also timed on that frame's folder.
    image: Option<PathBuf>,
    /// Skin model for the per-frame pipeline (default: built-in).
    #[arg(long)]
    skin: Option<PathBuf>,
    /// Timed runs per per-frame measurement.
    #[arg(long, default_value_t = 300)]
    repeats: usize,
    /// Shorter runs of everything (a check that it all runs, not figures to quote).
    #[arg(long)]
    quick: bool,
    /// The whole report as one line of JSON (else a table for people, then nothing else).
    #[arg(long)]
    json: bool,
}

pub fn run(a: &AllBenchArgs) -> anyhow::Result<()> {
    let report = all(a)?;
    if a.json {
        return bench::print_json(&report, true);
    }
    print!("{}", table(&report));
    Ok(())
}

/// One section, timed, with progress on stderr (the figures go to stdout).
fn section(name: &str, f: impl FnOnce() -> anyhow::Result<Value>) -> anyhow::Result<Value> {
    eprintln!("bench all: {name}…");
    let t = Instant::now();
    let mut v = f().map_err(|e| e.context(format!("bench all: {name}")))?;
    if let Value::Object(m) = &mut v {
        m.insert("bench_s".into(), json!(t.elapsed().as_secs_f64()));
        // A child's own word stands (it ran with its own pages).
        m.entry("small_pages_only").or_insert(json!(crate::memory::small_pages_only()));
    }
    Ok(v)
}

fn all(a: &AllBenchArgs) -> anyhow::Result<Value> {
    anyhow::ensure!(a.repeats >= 1, "--repeats must be at least 1");
    let (start, machine) = (Instant::now(), machine());
    let repeats = if a.quick { a.repeats.min(20) } else { a.repeats };
    // The pipeline's sections run as `deixis bench` runs them, in a child
    // process of their own: with huge pages where the kernel allows, while
    // this process (the viewer's sections) keeps to small pages from its
    // start (see `memory`; the viewer stalled on memory left by the others).
    let mut frame: Vec<OsString> = vec!["bench".into()];
    frame.extend(a.image.iter().map(|p| p.clone().into_os_string()));
    frame.extend(a.skin.iter().flat_map(|p| ["--skin".into(), p.clone().into_os_string()]));
    frame.extend(["--repeats".into(), repeats.to_string().into(), "--json".into()]);
    let pipeline = section("pipeline, every core", || child(&frame))?;
    frame.push("--one-core".into());
    let mut pipeline_one_core = section("pipeline, one core", || child(&frame))?;
    pipeline_one_core["threads"] = json!(1);
    let objects = section("objects stage on the sample as an MPEG-4 video", || {
        let (frames, rounds) = if a.quick { (20, 1) } else { (150, 4) };
        child(&["bench", "objects", "--frames", &frames.to_string(), "--rounds", &rounds.to_string(), "--json"].map(OsString::from))
    })?;
    let (frames, changes) = if a.quick { (10, 4) } else { (150, 40) };
    let viewer_on = |name: &str, recording: Option<PathBuf>| match cfg!(feature = "app") {
        true => section(name, || bench::bench_viewer(&ViewerBenchArgs { recording, frames, changes, json: true })),
        false => Ok(json!({ "skipped": "this deixis was built without the viewer (cargo feature `app`)" })),
    };
    let viewer = viewer_on("viewer, built-in sample", None)?;
    let folder = a.image.as_ref().and_then(|p| p.parent()).filter(|d| !d.as_os_str().is_empty()).map(PathBuf::from);
    let viewer_folder = match folder {
        Some(d) => viewer_on("viewer, the frame's folder", Some(d))?,
        None => Value::Null,
    };
    // The built-in sample as a video, with its annotation: the viewer decodes
    // it as it would a recording from disk.
    let viewer_video = match cfg!(feature = "app") {
        true => {
            let scratch = bench::bench_dir("viewer-video")?;
            let sample = deixis::synth::reenact::sample();
            let path = crate::synth::write_video(&sample, scratch.path())?;
            sample.annotation.save(&deixis::annotation::doc::sidecar_path(&path))?;
            viewer_on("viewer, the sample as an MPEG-4 video", Some(path))?
        }
        false => viewer_on("viewer, the sample as an MPEG-4 video", None)?,
    };
    let video_args = VideoBenchArgs {
        video: None,
        codec: BenchCodec::Mpeg4,
        gop: 12,
        frames: if a.quick { 30 } else { 300 },
        seeks: if a.quick { 10 } else { 100 },
        json: true,
    };
    let video = section("video decoding", || bench::bench_video(&video_args))?;
    let gwr = section("GWR training", || bench::bench_gwr(&GwrBenchArgs { json: true }))?;
    let eval = if a.quick {
        Value::Null
    } else {
        section("evaluation (extraction and grid)", || bench::bench_eval(&EvalBenchArgs { dataset: None, json: true }))?
    };
    let render = section("render", || {
        bench_output::bench_render(&RenderBenchArgs { recording: None, frames: if a.quick { 10 } else { 150 }, json: true })
    })?;
    let live =
        section("live", || bench_output::bench_live(&LiveBenchArgs { live: None, frames: if a.quick { 30 } else { 300 }, json: true }))?;
    let gray = pipeline_one_core["grayscale_ms"].as_f64().unwrap_or(f64::NAN);
    let frame_one = pipeline_one_core["frame_ms"].as_f64().unwrap_or(f64::NAN);
    let frame_one_in_yardsticks = pipeline_one_core["frame_over_grayscale"].as_f64().unwrap_or(frame_one / gray);
    Ok(json!({
        "deixis": env!("CARGO_PKG_VERSION"),
        "measured_utc": utc_now(),
        "machine": machine,
        "quick": a.quick,
        "grayscale_ms": gray,
        "authors": {
            "ms_one_core": AUTHORS_MS_ONE_CORE,
            "source": "the authors' Python/OpenCV pipeline on one core of this machine kind, a real 700×950 frame (project brief); not re-run",
            "grayscale_ms": AUTHORS_GRAYSCALE_MS,
            "over_deixis_one_core": AUTHORS_MS_ONE_CORE.map(|ms| ms / frame_one),
            "over_deixis_one_core_in_yardsticks": AUTHORS_MS_ONE_CORE.map(|ms| (ms / AUTHORS_GRAYSCALE_MS) / frame_one_in_yardsticks),
        },
        "pipeline": pipeline,
        "pipeline_one_core": pipeline_one_core,
        "viewer": viewer,
        "viewer_folder": viewer_folder,
        "viewer_video": viewer_video,
        "video": video,
        "objects_recording": objects,
        "gwr": gwr,
        "eval": eval,
        "render": render,
        "live": live,
        "seconds": start.elapsed().as_secs_f64(),
    }))
}

/// `deixis ARGS` run as a child process (memory as its command takes it),
/// its one line of JSON on stdout; its progress goes to our stderr.
fn child(args: &[OsString]) -> anyhow::Result<Value> {
    use anyhow::Context;
    let exe = std::env::current_exe().context("the path of this deixis")?;
    let shown = || args.iter().map(|a| a.to_string_lossy()).collect::<Vec<_>>().join(" ");
    let out = std::process::Command::new(&exe)
        .args(args)
        .stderr(std::process::Stdio::inherit())
        .output()
        .with_context(|| format!("running `deixis {}`", shown()))?;
    anyhow::ensure!(out.status.success(), "`deixis {}` failed ({})", shown(), out.status);
    serde_json::from_slice(&out.stdout).with_context(|| format!("the JSON of `deixis {}`", shown()))
}

/// Cores, CPU model and the kernel's idea of the load when the run began.
fn machine() -> Value {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let cpu = cpuinfo.lines().find_map(|l| l.strip_prefix("model name").and_then(|r| r.split_once(':')).map(|(_, m)| m.trim().to_string()));
    let load = std::fs::read_to_string("/proc/loadavg").ok().and_then(|s| s.split_whitespace().next().and_then(|x| x.parse::<f64>().ok()));
    json!({
        "cores": std::thread::available_parallelism().map_or(1, |n| n.get()),
        "cpu": cpu,
        "os": std::env::consts::OS,
        "arch": std::env::consts::ARCH,
        "load_1min_at_start": load,
        "transparent_huge_pages": std::fs::read_to_string("/sys/kernel/mm/transparent_hugepage/enabled").ok().map(|s| s.trim().to_string()),
    })
}

/// Now as `YYYY-MM-DDTHH:MM:SSZ` (days to a civil date: Howard Hinnant's algorithm).
fn utc_now() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs()) as i64;
    utc_from_unix_s(secs)
}

fn utc_from_unix_s(secs: i64) -> String {
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + (month <= 2) as i64;
    format!("{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z", rem / 3600, rem % 3600 / 60, rem % 60)
}

/// The README's speed table from a report: each figure, and per-frame
/// times also as multiples of the grayscale yardstick.
pub fn table(r: &Value) -> String {
    let f = |v: &Value| v.as_f64().map_or("–".to_string(), |x| format!("{x:.2}"));
    let g = r["grayscale_ms"].as_f64().unwrap_or(f64::NAN);
    let x = |v: &Value| v.as_f64().map_or("–".to_string(), |ms| format!("{:.2}×", ms / g));
    // A pipeline's own block-paired figure where it has one.
    let yardsticks = |p: &Value| p["frame_over_grayscale"].as_f64().map_or_else(|| x(&p["frame_ms"]), |r| format!("{r:.2}×"));
    let (p1, p, v, vf, vv) = (&r["pipeline_one_core"], &r["pipeline"], &r["viewer"], &r["viewer_folder"], &r["viewer_video"]);
    let m = &r["machine"];
    let mut rows = vec![
        ("per-frame pipeline, one core", format!("{} ms", f(&p1["frame_ms"])), yardsticks(p1)),
        ("  skin stage", format!("{} ms", f(&p1["stages"]["skin_ms"])), x(&p1["stages"]["skin_ms"])),
        ("  objects stage", format!("{} ms", f(&p1["stages"]["objects_ms"])), x(&p1["stages"]["objects_ms"])),
        ("  hand stage", format!("{} ms", f(&p1["stages"]["hand_ms"])), x(&p1["stages"]["hand_ms"])),
        ("per-frame pipeline, every core", format!("{} ms", f(&p["frame_ms"])), yardsticks(p)),
        (
            "objects stage on a video, one core: whole → re-checked",
            format!("{} → {} ms", f(&r["objects_recording"]["objects_ms_whole"]), f(&r["objects_recording"]["objects_ms_rechecked"])),
            String::new(),
        ),
        (
            "the authors' code over deixis, one core, in ms",
            format!("{}–{}×", f(&r["authors"]["over_deixis_one_core"][0]), f(&r["authors"]["over_deixis_one_core"][1])),
            String::new(),
        ),
        (
            "the same in grayscale yardsticks",
            format!(
                "{}–{}×",
                f(&r["authors"]["over_deixis_one_core_in_yardsticks"][0]),
                f(&r["authors"]["over_deixis_one_core_in_yardsticks"][1])
            ),
            String::new(),
        ),
        ("Θ change → redrawn (median, sample)", format!("{} ms", f(&v["param_change_ms_median"])), x(&v["param_change_ms_median"])),
        ("Θ change → redrawn (max, sample)", format!("{} ms", f(&v["param_change_ms_max"])), x(&v["param_change_ms_max"])),
        ("playback, every layer, sample", format!("{} frames/s", f(&v["playback_fps"])), String::new()),
        ("feature extraction, re-enactment", format!("{} frames/s", f(&r["eval"]["extract_fps"])), String::new()),
        ("render, every layer, to video", format!("{} frames/s", f(&r["render"]["frames_per_s"])), String::new()),
        (
            "live 30 frames/s: analysed",
            format!("{} frames/s, {} dropped", f(&r["live"]["analysed_fps"]), r["live"]["dropped"]),
            String::new(),
        ),
        ("video seek + decode (median)", format!("{} ms", f(&r["video"]["seek_ms_median"])), String::new()),
        ("video sequential decoding", format!("{} frames/s", f(&r["video"]["sequential_fps"])), String::new()),
        ("GWR training, per epoch", format!("{} ms", f(&r["gwr"]["ms_per_epoch"])), String::new()),
    ];
    if !vv.is_null() {
        rows.insert(10, ("playback, every layer, sample as video", format!("{} frames/s", f(&vv["playback_fps"])), String::new()));
    }
    if !vf.is_null() {
        rows.insert(10, ("playback, every layer, frame's folder", format!("{} frames/s", f(&vf["playback_fps"])), String::new()));
    }
    let mut out = format!(
        "deixis {} · {} · {} cores ({}) · grayscale yardstick {} ms (one core)\n\n| figure | measured | × grayscale |\n| --- | --- | --- |\n",
        r["deixis"].as_str().unwrap_or("?"),
        r["measured_utc"].as_str().unwrap_or("?"),
        m["cores"],
        m["cpu"].as_str().unwrap_or("unknown CPU"),
        f(&r["grayscale_ms"]),
    );
    for (name, value, times) in rows {
        out += &format!("| {name} | {value} | {times} |\n");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn civil_dates() {
        assert_eq!(utc_from_unix_s(0), "1970-01-01T00:00:00Z");
        assert_eq!(utc_from_unix_s(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(utc_from_unix_s(1_797_379_199), "2026-12-15T23:59:59Z");
    }

    #[test]
    fn table_reads_a_partial_report() {
        let r = json!({"grayscale_ms": 2.0, "pipeline_one_core": {"frame_ms": 3.0, "stages": {}}, "machine": {"cores": 2}});
        let t = table(&r);
        assert!(t.contains("| per-frame pipeline, one core | 3.00 ms | 1.50× |"), "{t}");
        assert!(t.contains("| feature extraction, re-enactment | – frames/s |"), "{t}");
        // The pipeline's block-paired figure is shown as it is.
        let r = json!({"grayscale_ms": 2.0, "pipeline_one_core": {"frame_ms": 3.0, "frame_over_grayscale": 1.25, "stages": {}}});
        assert!(table(&r).contains("| per-frame pipeline, one core | 3.00 ms | 1.25× |"), "{}", table(&r));
        // Each pipeline run against its own yardstick, not the one-core run's.
        let r = json!({"grayscale_ms": 2.0, "pipeline_one_core": {"frame_ms": 3.0, "stages": {}}, "pipeline": {"frame_ms": 2.0, "frame_over_grayscale": 0.8}});
        assert!(table(&r).contains("| per-frame pipeline, every core | 2.00 ms | 0.80× |"), "{}", table(&r));
    }
}
