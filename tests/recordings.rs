//! Recordings: video random access against a full decode, and bad input.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use deixis::recording::video::{self, Decoder};
use deixis::recording::{self, RecordingError};
use image::RgbImage;

/// A 48-frame test video (a counter in every frame, keyframes every 12).
fn test_video(dir: &Path) -> PathBuf {
    let path = dir.join("count.avi");
    deixis::recording::video::write_test_video(&path, 48, 25, 12).expect("ffmpeg writes a test video (scripts/test installs ffmpeg)");
    path
}

#[test]
fn random_access_equals_sequential_decode() {
    let dir = common::temp_dir("video");
    random_access_matches_for_every_decoder(&test_video(&dir));
}

/// H.264 with B-frames in an MP4: decode order differs from presentation
/// order, and every frame carries noise.
#[test]
fn random_access_in_h264_with_b_frames() {
    let dir = common::temp_dir("video-h264");
    let path = dir.join("count.mp4");
    video::TestVideo { frames: 48, fps: 25, gop: 12, codec: video::TestCodec::H264, noise: 10 }.write(&path).unwrap();
    random_access_matches_for_every_decoder(&path);
}

fn random_access_matches_for_every_decoder(path: &Path) {
    for &decoder in Decoder::available() {
        eprintln!("decoder {decoder:?}");
        random_access_matches(path, decoder);
    }
}

/// Every decoder of the build gives the same pixels for every frame.
#[test]
fn decoders_agree() {
    let dir = common::temp_dir("video-decoders");
    let path = test_video(&dir);
    let frames: Vec<Vec<RgbImage>> = Decoder::available()
        .iter()
        .map(|&d| video::open(&path, d).unwrap().frames(0..48).map(|(_, f)| (*f.unwrap()).clone()).collect())
        .collect();
    for (d, f) in Decoder::available().iter().zip(&frames).skip(1) {
        assert_eq!(f.len(), frames[0].len());
        for (n, (a, b)) in f.iter().zip(&frames[0]).enumerate() {
            assert!(a == b, "{d:?} and {:?} differ on frame {n}", Decoder::available()[0]);
        }
    }
}

fn random_access_matches(path: &Path, decoder: Decoder) {
    let video = video::open(path, decoder).unwrap();
    let info = video.info().clone();
    assert_eq!((info.frames, info.width, info.height, info.fps), (48, 700, 950, 25.0));
    let t = std::time::Instant::now();
    let all: Vec<RgbImage> = video.frames(0..48).map(|(_, f)| (*f.unwrap()).clone()).collect();
    eprintln!("sequential decode: {:.0} frames/s", 48.0 / t.elapsed().as_secs_f64());
    assert_eq!(all.len(), 48);
    // A fresh handle, so no frame comes from the cache.
    let fresh = video::open(path, decoder).unwrap();
    for n in [0, 1, 5, 11, 12, 13, 23, 24, 30, 35, 46, 47, 3, 2, 1, 0, 40, 25] {
        let t = std::time::Instant::now();
        let f = fresh.frame(n).unwrap();
        eprintln!("frame {n}: seek and decode {:.1} ms", t.elapsed().as_secs_f64() * 1e3);
        assert!(*f == all[n], "frame {n} by random access differs from the full decode");
    }
    assert!(matches!(fresh.frame(48), Err(RecordingError::OutOfRange { .. })));
}

#[test]
fn damaged_videos_and_folders_fail_cleanly() {
    let dir = common::temp_dir("bad-recordings");
    let path = test_video(&dir);
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.join("cut.avi");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    match recording::open(&cut) {
        Err(e) => assert!(e.to_string().contains("cut.avi"), "{e}"),
        Ok(v) => {
            // Whatever ffprobe counted, reading on must end in a clean error or all frames.
            let results: Vec<_> = v.frames(0..v.info().frames).collect();
            if let Some((_, Err(e))) = results.last() {
                assert!(e.to_string().contains("cut.avi"), "{e}");
            }
        }
    }
    let fake = dir.join("notes.mp4");
    std::fs::write(&fake, "not a video").unwrap();
    let e = recording::open(&fake).err().expect("a text file is no video").to_string();
    assert!(e.contains("notes.mp4") && e.contains("not a video"), "{e}");
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    assert!(recording::open(&empty).err().unwrap().to_string().contains("no images"));
    let mixed = dir.join("mixed");
    std::fs::create_dir_all(&mixed).unwrap();
    RgbImage::new(20, 10).save(mixed.join("f1.png")).unwrap();
    RgbImage::new(10, 10).save(mixed.join("f2.png")).unwrap();
    let e = recording::open(&mixed).err().unwrap().to_string();
    assert!(e.contains("f2.png") && e.contains("10×10"), "{e}");
}

#[test]
fn missing_ffmpeg_says_how_to_install_it() {
    let dir = common::temp_dir("no-ffmpeg");
    let path = test_video(&dir);
    let info = |decoder: &str| {
        Command::new(env!("CARGO_BIN_EXE_deixis"))
            .args(["recording", "info"])
            .arg(&path)
            .env("PATH", "")
            .env("DEIXIS_VIDEO_DECODER", decoder)
            .output()
            .unwrap()
    };
    if cfg!(feature = "libav") {
        assert!(info("libav").status.success(), "libav needs no ffmpeg executable");
    }
    let out = info("executable");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert!(err.contains("install ffmpeg") && err.contains("apt-get install ffmpeg"), "{err}");
}

#[test]
fn recording_info_contract() {
    let dir = common::temp_dir("rec-info");
    let path = test_video(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_deixis")).args(["recording", "info", "--json"]).arg(&path).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v, serde_json::json!({"frames": 48, "fps": 25.0, "width": 700, "height": 950, "backend": "video"}));
}

#[test]
fn a_bad_decoder_name_is_an_error() {
    let dir = common::temp_dir("bad-decoder");
    let path = test_video(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_deixis"))
        .args(["recording", "info"])
        .arg(&path)
        .env("DEIXIS_VIDEO_DECODER", "vlc")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert!(err.contains("DEIXIS_VIDEO_DECODER") && err.contains("\"vlc\" is no video decoder"), "{err}");
}

/// `bench long` on a short generated video: every phase runs, the scan
/// fills progressively, restarts on a parameter change and completes.
#[cfg(feature = "app")]
#[test]
fn the_long_run_bench_plays_scans_seeks_and_trains() {
    let dir = common::temp_dir("bench-long");
    let path = dir.join("short.avi");
    video::TestVideo { frames: 240, fps: 10, gop: 12, codec: video::TestCodec::Mpeg4, noise: 0 }.write(&path).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_deixis"))
        .args(["bench", "long", "--play", "10", "--seeks", "20", "--json"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["frames"], 240);
    let scan = &v["scan"];
    assert_eq!((scan["completed"].as_bool(), scan["restarted_on_param_change"].as_bool()), (Some(true), Some(true)), "{scan}");
    assert!(scan["progressive_updates"].as_u64().unwrap() > 10, "{scan}");
    assert_eq!(v["seeks"]["frames"], 20);
    assert!(v["training"]["frames"].as_u64().unwrap() > 0);
    let rss = v["rss_peak_mib"].as_f64().unwrap();
    assert!(rss > 10.0 && rss < 4096.0, "{rss}");
    assert!(v["ui_ms_max"].as_f64().unwrap() > 0.0);
}
