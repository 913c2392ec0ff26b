//! Shared helpers for tests that read the paper's real data.
#![allow(dead_code)] // Each test binary uses a different subset.

use std::path::PathBuf;

#[cfg(feature = "app")]
pub mod app;

/// `$DEIXIS_SHARED/data/nico` (default `../shared` beside the crate), or
/// `None` with a note on stderr when it is missing. Under `CI=true` missing
/// data fails the test instead.
pub fn nico_dir() -> Option<PathBuf> {
    let root =
        std::env::var_os("DEIXIS_SHARED").map(PathBuf::from).unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    let dir = root.join("data/nico");
    if dir.join("skin/images").is_dir() {
        return Some(dir);
    }
    let msg = format!("real data not found at {} (set DEIXIS_SHARED to the folder holding data/nico)", dir.display());
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("{msg}; under CI=true this is a failure, not a skip");
    }
    eprintln!("SKIPPED: {msg}");
    None
}

/// A temporary folder unique to this test.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("deixis-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap_or_else(|e| panic!("create {}: {e}", d.display()));
    d
}
