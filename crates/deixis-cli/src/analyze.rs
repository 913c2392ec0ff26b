//! `deixis analyze`: the pipeline on images, one JSON line or table row per frame.

use std::path::{Path, PathBuf};

use clap::Args;
use serde::Serialize;

use deixis::gwr::model_file::GwrModel;
use deixis::live::{analyse_live, CaptureOptions, LiveCapture, LiveSpec};
use deixis::params::Params;
use deixis::pipeline::{FrameAnalysis, HandAnalysis, SkinStageReport, Tracker};
use deixis::recording::{self, parse_frame_range, Backend};
use deixis::vision::landmarks::{HandLandmarks, HandSource};

#[derive(Args, Debug)]
pub struct AnalyzeArgs {
    /// Recordings: folders of images (natural order), images, videos, `*.scenario.json`.
    #[arg(required_unless_present = "live", conflicts_with = "live")]
    paths: Vec<PathBuf>,
    /// Analyse a live source as frames arrive: `/dev/videoN`, a stream URL
    /// (`rtsp://`, `udp://`, `http://`), `lavfi:GRAPH`, or raw ffmpeg input
    /// arguments starting with `-`. Frames are dropped when analysis falls
    /// behind; `--frames N` stops after N analysed frames.
    #[arg(long, value_name = "SPEC", allow_hyphen_values = true)]
    live: Option<String>,
    /// With --live: also write the captured stream to this video file.
    #[arg(long, requires = "live")]
    record: Option<PathBuf>,
    /// Skin model (deixis JSON, or a folder with the authors' npy files); default: built-in.
    #[arg(long)]
    skin: Option<PathBuf>,
    /// Pipeline parameters as JSON (see `Params`); unknown fields are errors.
    #[arg(long)]
    params: Option<PathBuf>,
    /// A GWR model (deixis JSON): each frame then carries the GWR's verdict.
    #[arg(long)]
    gwr: Option<PathBuf>,
    /// Track the hand from frame to frame (search window, α over 5 frames)
    /// in image folders too; videos and scenarios are tracked by default.
    #[arg(long)]
    track: bool,
    /// Analyse every frame on its own, also in videos and scenarios.
    #[arg(long, conflicts_with = "track")]
    no_track: bool,
    /// Only these frames: `A..B` (end exclusive), `A..=B`, `A..` or `N`.
    #[arg(long)]
    frames: Option<String>,
    /// One JSON object per frame per line.
    #[arg(long)]
    json: bool,
    /// Where hands come from (overrides `hand.source` of the parameters).
    #[arg(long, value_parser = super::parse_hand_source)]
    hand_source: Option<HandSource>,
}

/// The stable per-frame JSON that scripts rely on.
#[derive(Serialize)]
pub struct FrameRecord {
    pub source: String,
    pub frame: usize,
    /// The pointing hand, else the larger one.
    pub hand: Option<HandRecord>,
    /// Every hand found, largest first.
    pub hands: Vec<HandRecord>,
    /// What the skin stage adapted: gains, normalisation, the refit, Θ.
    pub skin: SkinRecord,
    pub objects: Vec<ObjectRecord>,
    pub array: Option<ArrayRecord>,
    /// Present only when a GWR model was given (`null` when it gave no verdict).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gwr: Option<Option<GwrRecord>>,
    pub hand_source: HandSource,
    /// MediaPipe's hands (`landmarks` and `fused`): 21 landmarks each.
    pub landmarks: Vec<HandLandmarks>,
    /// Live input only: latency and the frames dropped so far.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub live: Option<LiveRecord>,
}

#[derive(Serialize)]
pub struct LiveRecord {
    /// From the frame's arrival to the end of its analysis.
    pub latency_ms: f64,
    pub captured: usize,
    pub dropped: usize,
}

#[derive(Serialize)]
pub struct GwrRecord {
    pub activation: f64,
    pub bmu_box: [f64; 4],
    pub union_box: [f64; 4],
    pub target: Option<String>,
    pub ambiguous: bool,
    pub noise: bool,
    pub candidates: Vec<String>,
}

#[derive(Serialize)]
pub struct SkinRecord {
    pub gains: [f32; 3],
    #[serde(flatten)]
    pub stage: SkinStageReport,
}

#[derive(Serialize)]
pub struct HandRecord {
    pub bbox: [u32; 4],
    pub centroid: [f64; 2],
    pub fingertips: Vec<[f64; 2]>,
    pub pointing: bool,
    pub alpha_deg: Option<f64>,
    pub finger_width_px: Option<f64>,
    /// Index, middle, ring, little finger bends from the landmarks.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub finger_bends_deg: Option<[f64; 4]>,
}

impl HandRecord {
    fn new(h: &HandAnalysis) -> Self {
        HandRecord {
            bbox: h.hand.bbox,
            centroid: [h.hand.centroid.x, h.hand.centroid.y],
            fingertips: h.clusters.iter().map(|c| [c.rho.x, c.rho.y]).collect(),
            pointing: h.pointing,
            alpha_deg: h.alpha_smoothed_deg,
            finger_width_px: h.finger_width_px,
            finger_bends_deg: h.finger_bends_deg,
        }
    }
}

#[derive(Serialize)]
pub struct ObjectRecord {
    pub color: String,
    #[serde(rename = "box")]
    pub bbox: [f64; 4],
}

#[derive(Serialize)]
pub struct ArrayRecord {
    pub target: Option<String>,
    pub phi: Option<f64>,
}

impl FrameRecord {
    pub fn new(source: String, frame: usize, fa: &FrameAnalysis, with_gwr: bool) -> Self {
        let hand = fa.hand.as_ref().map(HandRecord::new);
        let hands = fa.hands.iter().map(HandRecord::new).collect();
        let skin = SkinRecord { gains: fa.chroma_gains.rgb, stage: fa.skin_stage.clone() };
        let objects = fa.objects.iter().map(|o| ObjectRecord { color: o.color.clone(), bbox: o.bbox.into() }).collect();
        let array = fa.array.as_ref().map(|a| ArrayRecord { target: a.target.clone(), phi: a.phi });
        let gwr = with_gwr.then(|| {
            fa.gwr.as_ref().map(|g| GwrRecord {
                activation: g.prediction.activation,
                bmu_box: g.prediction.bmu_box.into(),
                union_box: g.prediction.union_box.into(),
                target: g.target.clone(),
                ambiguous: g.ambiguous,
                noise: g.noise,
                candidates: g.candidates.clone(),
            })
        });
        let landmarks = fa.landmarks.clone();
        FrameRecord { source, frame, hand, hands, skin, objects, array, gwr, hand_source: fa.hand_source, landmarks, live: None }
    }
}

pub fn load_params(path: Option<&Path>) -> anyhow::Result<Params> {
    Ok(match path {
        Some(p) => Params::load(p)?,
        None => Params::default(),
    })
}

pub fn run(a: AnalyzeArgs) -> anyhow::Result<()> {
    let gwr = a.gwr.as_ref().map(|p| GwrModel::load(p).map(std::sync::Arc::new)).transpose()?;
    let analyzer =
        super::prepared_analyzer(load_params(a.params.as_deref())?, super::load_skin_model(a.skin.as_ref())?, a.hand_source)?.with_gwr(gwr);
    if let Some(spec) = &a.live {
        return run_live(spec, &a, &analyzer);
    }
    // Open everything first: a bad path fails before any output.
    let recordings = a.paths.iter().map(|p| recording::open(p)).collect::<Result<Vec<_>, _>>()?;
    // The table's header comes with its first row, so a first frame that
    // cannot be read leaves stdout empty.
    let mut header_due = !a.json;
    for rec in &recordings {
        let info = rec.info();
        let range = match &a.frames {
            Some(r) => parse_frame_range(r, info.frames).map_err(|e| anyhow::anyhow!("{}: {e}", rec.source()))?,
            None => 0..info.frames,
        };
        // Videos and scenarios are recordings of one gesture sequence; a
        // folder of images is one only when asked.
        let track = !a.no_track && (a.track || info.backend != Backend::Images);
        let mut tracker = Tracker::new();
        for (n, frame) in rec.frames(range) {
            let img = frame?;
            let fa = if track { tracker.step(&analyzer, &img) } else { analyzer.analyze(&img, &[]) };
            let out = FrameRecord::new(rec.frame_name(n), n, &fa, analyzer.gwr().is_some());
            if a.json {
                println!("{}", serde_json::to_string(&out)?);
            } else {
                if std::mem::take(&mut header_due) {
                    print_header();
                }
                print_row(&out);
            }
        }
    }
    Ok(())
}

/// `analyze --live`: rows as frames are analysed, a summary on stderr.
fn run_live(spec: &str, a: &AnalyzeArgs, analyzer: &deixis::pipeline::Analyzer) -> anyhow::Result<()> {
    let limit = match &a.frames {
        Some(n) => Some(n.trim().parse::<usize>().ok().filter(|&n| n > 0).ok_or_else(|| {
            anyhow::anyhow!("--frames {n:?}: with --live, --frames is the number of frames to analyse (a whole number above 0)")
        })?),
        None => None,
    };
    let spec = LiveSpec::parse(spec)?;
    let capture = LiveCapture::start(&spec, CaptureOptions::default())?;
    if let Some(path) = &a.record {
        capture.start_recording(path)?;
    }
    let info = capture.info().clone();
    let fps = info.fps.map_or("unknown rate".to_string(), |f| format!("{f} frames/s"));
    eprintln!("live: {} ({}×{}, {fps})", spec.text, info.width, info.height);
    let with_gwr = analyzer.gwr().is_some();
    let mut header_due = !a.json;
    let mut failed = None;
    let summary = analyse_live(&capture, analyzer, limit, LIVE_SILENCE, |r| {
        let mut out = FrameRecord::new(spec.text.clone(), r.frame.index, &r.analysis, with_gwr);
        out.live = Some(LiveRecord { latency_ms: r.latency_ms, captured: r.counts.captured, dropped: r.counts.dropped });
        let written = if a.json {
            serde_json::to_string(&out).map(|line| println!("{line}")).map_err(anyhow::Error::from)
        } else {
            if std::mem::take(&mut header_due) {
                print_header();
            }
            print_row(&out);
            Ok(())
        };
        failed = written.err();
        failed.is_none()
    });
    if let Some(e) = failed {
        return Err(e);
    }
    if let Some(done) = capture.stop() {
        eprintln!("recorded {}", done?.display());
    }
    eprintln!(
        "live: {} frames analysed ({:.1} frames/s), {} captured, {} dropped, latency median {:.1} ms, max {:.1} ms",
        summary.analysed, summary.analysed_fps, summary.captured, summary.dropped, summary.latency_ms_median, summary.latency_ms_max
    );
    match (summary.ended, limit) {
        (Some(why), Some(n)) if summary.analysed < n => {
            anyhow::bail!("{}: stopped after {} of {n} frames: {why}", spec.text, summary.analysed)
        }
        (Some(why), _) => eprintln!("live: {why}"),
        _ => {}
    }
    Ok(())
}

/// A live source silent this long is taken as gone.
const LIVE_SILENCE: std::time::Duration = std::time::Duration::from_secs(10);

fn print_header() {
    println!(
        "{:<20} {:>5} {:>20} {:>16} {:>5} {:>6} {:>8} {:>6}",
        "source", "frame", "hand [x,y,w,h]", "fingertip", "point", "α°", "target", "φ"
    );
}

fn print_row(r: &FrameRecord) {
    let (hand, tip, point, alpha) = match &r.hand {
        None => ("-".to_string(), "-".to_string(), "-".to_string(), "-".to_string()),
        Some(h) => (
            format!("{:?}", h.bbox),
            h.fingertips.first().map_or("-".into(), |t| format!("({:.0}, {:.0})", t[0], t[1])),
            if h.pointing { "yes" } else { "no" }.to_string(),
            h.alpha_deg.map_or("-".into(), |v| format!("{v:.1}")),
        ),
    };
    let (target, phi) = match &r.array {
        None => ("-".to_string(), "-".to_string()),
        Some(a) => (a.target.clone().unwrap_or("none".into()), a.phi.map_or("-".into(), |p| format!("{p:.2}"))),
    };
    println!("{:<20} {:>5} {:>20} {:>16} {:>5} {:>6} {:>8} {:>6}", r.source, r.frame, hand, tip, point, alpha, target, phi);
}
