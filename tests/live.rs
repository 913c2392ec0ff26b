//! Live input through the system ffmpeg: a lavfi test source, a UDP stream
//! sent by an ffmpeg child, dropping under load, the end of a source, and
//! recording a live session.

mod common;

use std::process::{Child, Command, Stdio};
use std::time::Duration;

use deixis::live::{analyse_live, CaptureOptions, LiveCapture, LiveError, LiveSpec, Next};
use deixis::params::Params;
use deixis::pipeline::Analyzer;

fn analyzer() -> Analyzer {
    Analyzer::new(Params::default(), deixis::vision::skin::builtin_model())
}

fn start(spec: &str) -> LiveCapture {
    LiveCapture::start(&LiveSpec::parse(spec).unwrap(), CaptureOptions::default())
        .expect("ffmpeg opens the source (scripts/test installs ffmpeg)")
}

#[test]
fn a_lavfi_source_gives_its_size_rate_and_frames_in_order() {
    let cap = start("lavfi:testsrc2=size=160x120:rate=30");
    let info = cap.info().clone();
    assert_eq!((info.width, info.height, info.fps), (160, 120, Some(30.0)));
    let mut indices = Vec::new();
    let summary = analyse_live(&cap, &analyzer(), Some(20), Duration::from_secs(5), |r| {
        assert_eq!(r.frame.image.dimensions(), (160, 120));
        indices.push(r.frame.index);
        true
    });
    assert_eq!(summary.analysed, 20);
    assert!(indices.windows(2).all(|w| w[0] < w[1]), "{indices:?}");
    // Delivered in real time: 20 frames at 30 frames/s take about 0.63 s.
    assert!(summary.analysed_fps < 45.0, "{summary:?}");
    assert_eq!(summary.dropped, 0, "a fast analyser drops nothing: {summary:?}");
}

#[test]
fn a_slow_analyser_drops_the_oldest_frames_and_stays_current() {
    let cap = start("lavfi:testsrc2=size=320x240:rate=30");
    let mut latencies = Vec::new();
    let summary = analyse_live(&cap, &analyzer(), Some(12), Duration::from_secs(5), |r| {
        latencies.push(r.latency_ms);
        // An analyser four times too slow for the source.
        std::thread::sleep(Duration::from_millis(130));
        true
    });
    assert_eq!(summary.analysed, 12);
    assert!(summary.dropped >= 20, "about 3 of every 4 frames are dropped: {summary:?}");
    // Latency does not grow with the backlog: each frame taken is at most
    // the queue (2 frames) plus one analysis old.
    let late = latencies[4..].iter().copied().fold(0.0, f64::max);
    assert!(late < 400.0, "latency stays bounded: {latencies:?}");
}

#[test]
fn a_source_that_ends_says_so_and_a_missing_one_names_the_problem() {
    let cap = start("lavfi:testsrc2=size=64x48:rate=30:duration=0.3");
    let mut frames = 0;
    let why = loop {
        match cap.next(Duration::from_secs(5)) {
            Next::Frame(_) => frames += 1,
            Next::Ended(why) => break why,
            Next::Waiting => panic!("the source should end"),
        }
    };
    assert!(frames >= 8, "{frames} frames before the end");
    assert!(why.contains("the source ended"), "{why}");

    let spec = LiveSpec::parse("-i /no/such/camera.mp4").unwrap();
    let e = LiveCapture::start(&spec, CaptureOptions::default()).err().expect("no such input");
    let msg = e.to_string();
    assert!(matches!(e, LiveError::Open { .. }), "{msg}");
    assert!(msg.contains("/no/such/camera.mp4") && msg.contains("No such file"), "{msg}");
}

#[test]
fn a_live_session_is_recorded_and_opens_as_a_recording() {
    let dir = common::temp_dir("live-record");
    let path = dir.join("session.mp4");
    let cap = start("lavfi:testsrc2=size=160x120:rate=30");
    cap.start_recording(&path).unwrap();
    assert!(cap.start_recording(&path).is_err(), "one recording at a time");
    let summary = analyse_live(&cap, &analyzer(), Some(15), Duration::from_secs(5), |_| true);
    assert_eq!(summary.analysed, 15);
    assert!(!path.exists(), "written under a temporary name until it stops");
    let written = cap.stop().expect("a recording ran").unwrap();
    assert_eq!(written, path);
    let rec = deixis::recording::open(&path).unwrap();
    let info = rec.info();
    assert_eq!((info.width, info.height), (160, 120));
    assert!(info.frames >= 15, "{} frames recorded", info.frames);
    assert!(deixis::render::video::partial_files(&path).is_empty());
}

/// Sends `video` in a loop as MPEG-TS over UDP to `port`, in real time.
fn udp_sender(video: &std::path::Path, port: u16) -> Child {
    Command::new("ffmpeg")
        .args(["-hide_banner", "-loglevel", "error", "-nostdin", "-re", "-stream_loop", "-1", "-i"])
        .arg(video)
        .args(["-c:v", "mpeg4", "-q:v", "3", "-f", "mpegts", &format!("udp://127.0.0.1:{port}?pkt_size=1316")])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("ffmpeg runs")
}

#[test]
fn analyze_live_reads_a_udp_stream_and_gives_one_row_per_frame() {
    let dir = common::temp_dir("live-udp");
    let video = dir.join("count.avi");
    deixis::recording::video::write_test_video(&video, 48, 25, 12).unwrap();
    let port = 20000 + (std::process::id() % 20000) as u16;
    let mut sender = udp_sender(&video, port);
    let out = Command::new(env!("CARGO_BIN_EXE_deixis"))
        .args(["analyze", "--live", &format!("udp://127.0.0.1:{port}"), "--frames", "50", "--json"])
        .output()
        .unwrap();
    let _ = sender.kill();
    let _ = sender.wait();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let rows: Vec<serde_json::Value> =
        String::from_utf8_lossy(&out.stdout).lines().map(|l| serde_json::from_str(l).expect("a JSON row")).collect();
    assert_eq!(rows.len(), 50, "{stderr}");
    assert!(rows.iter().all(|r| r["source"] == format!("udp://127.0.0.1:{port}") && r["live"]["latency_ms"].is_number()));
    assert!(stderr.contains("50 frames analysed"), "{stderr}");
}

#[test]
fn analyze_live_refuses_bad_specs_and_counts() {
    let run = |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_deixis")).args(args).output().unwrap();
    let out = run(&["analyze", "--live", "clip.mp4"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("clip.mp4") && err.contains("not a live source"), "{err}");
    let out = run(&["analyze", "--live", "lavfi:testsrc2", "--frames", "2..5"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("number of frames to analyse"), "{err}");
}

/// (A build without the viewer says that instead.)
#[cfg(feature = "app")]
#[test]
fn view_live_says_what_is_wrong_before_a_window_opens() {
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_deixis")).args(args).env_remove("DISPLAY").env_remove("WAYLAND_DISPLAY").output().unwrap()
    };
    let out = run(&["view", "--no-session", "--live", "clip.mp4"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("not a live source"), "{err}");
    let out = run(&["view", "--no-session", "--record", "x.mkv"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("--live"), "{err}");
}
