//! A mutation fuzzer of the project's own (stable toolchain, no coverage
//! instrumentation): seeds from `tests/fuzz/corpus/<target>/` and the
//! committed data files, mutated by `mutate`, fed to `targets`. Panics,
//! hangs and errors that do not name the file are finds; each is saved to
//! `tests/fuzz/crashes/<target>/` and replayed by `tests/fuzz_corpus.rs`.
//!
//! Run: `cargo run --profile fuzz --no-default-features --features app --example fuzz -- TARGET [--inputs N] [--minutes M]`.

#![allow(dead_code)]

pub mod mutate;
pub mod targets;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

pub fn corpus_dir(target: &str) -> PathBuf {
    targets::repo_root().join("tests/fuzz/corpus").join(target)
}

pub fn crashes_dir(target: &str) -> PathBuf {
    targets::repo_root().join("tests/fuzz/crashes").join(target)
}

/// The file name an input is read under: a corpus file `name~tag` is `name`.
pub fn file_name_of(path: &Path) -> String {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    name.split('~').next().unwrap_or_default().to_string()
}

/// The seeds of `t`: its corpus, its crashes and its data files, sorted.
pub fn seeds(t: &targets::Target) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<PathBuf> = [corpus_dir(t.name), crashes_dir(t.name)]
        .iter()
        .filter_map(|d| std::fs::read_dir(d).ok())
        .flat_map(|rd| rd.filter_map(|e| e.ok()).map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files.extend(t.data_seeds.iter().map(|p| targets::repo_root().join(p)));
    files.iter().map(|p| (file_name_of(p), std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())))).collect()
}

pub fn hash(data: &[u8]) -> u64 {
    data.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x100_0000_01b3))
}

/// Whether an input also gets the costly use (analysis, rendering): one in 16.
pub fn heavy(data: &[u8]) -> bool {
    hash(data).is_multiple_of(16)
}

/// A scratch folder of this process for target `name`.
pub fn scratch(name: &str) -> PathBuf {
    let base = std::env::var_os("DEIXIS_FUZZ_SCRATCH").map(PathBuf::from).unwrap_or_else(std::env::temp_dir);
    let d = base.join(format!("deixis-fuzz-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("a scratch folder");
    d
}

pub struct Report {
    pub inputs: u64,
    pub elapsed: Duration,
    pub finds: Vec<(PathBuf, String)>,
    pub slowest_ms: f64,
}

/// An input running longer than this is a hang.
pub const HANG: Duration = Duration::from_secs(10);

/// Mutates and runs until `inputs` inputs or `time` have passed.
pub fn fuzz(t: &targets::Target, inputs: u64, time: Duration, seed: u64) -> Report {
    let pool = seeds(t);
    assert!(!pool.is_empty(), "{}: no seeds", t.name);
    let dir = scratch(t.name);
    let current: Arc<Mutex<(String, Vec<u8>)>> = Arc::default();
    let started_ms = Arc::new(AtomicU64::new(u64::MAX));
    let clock = Instant::now();
    watchdog(t.name, current.clone(), started_ms.clone(), clock);
    let mut rng = mutate::Rng::new(seed);
    let (mut n, mut finds, mut slowest) = (0u64, Vec::new(), 0f64);
    std::panic::set_hook(Box::new(|_| {}));
    while n < inputs && clock.elapsed() < time {
        let (file, base) = &pool[rng.below(pool.len())];
        let donor = &pool[rng.below(pool.len())].1;
        let data = mutate::mutate(base, donor, &mut rng);
        if let Ok(mut c) = current.lock() {
            *c = (file.clone(), data.clone());
        }
        let t0 = Instant::now();
        started_ms.store(clock.elapsed().as_millis() as u64, Ordering::SeqCst);
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| (t.run)(&dir, file, &data, heavy(&data))));
        started_ms.store(u64::MAX, Ordering::SeqCst);
        slowest = slowest.max(t0.elapsed().as_secs_f64() * 1e3);
        if let Err(p) = r {
            let msg = p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string())).unwrap_or_default();
            finds.push((save_find(t.name, file, &data), msg));
        }
        n += 1;
    }
    let _ = std::panic::take_hook();
    let _ = std::fs::remove_dir_all(&dir);
    Report { inputs: n, elapsed: clock.elapsed(), finds, slowest_ms: slowest }
}

fn save_find(target: &str, file: &str, data: &[u8]) -> PathBuf {
    let dir = crashes_dir(target);
    let _ = std::fs::create_dir_all(&dir);
    let p = dir.join(format!("{file}~{:016x}", hash(data)));
    let _ = std::fs::write(&p, data);
    p
}

/// Saves the running input and ends the process when it hangs.
fn watchdog(target: &'static str, current: Arc<Mutex<(String, Vec<u8>)>>, started_ms: Arc<AtomicU64>, clock: Instant) {
    std::thread::spawn(move || loop {
        std::thread::sleep(Duration::from_millis(200));
        let s = started_ms.load(Ordering::SeqCst);
        if s != u64::MAX && clock.elapsed().as_millis() as u64 > s + HANG.as_millis() as u64 {
            let (file, data) = current.lock().map(|c| c.clone()).unwrap_or_default();
            let p = save_find(target, &file, &data);
            eprintln!("fuzz {target}: HANG over {:?}; input saved to {}", HANG, p.display());
            std::process::exit(3);
        }
    });
}
