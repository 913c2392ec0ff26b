//! Shared helpers for tests that read the paper's real data.
#![allow(dead_code)] // Each test binary uses a different subset.

use std::path::PathBuf;

#[cfg(feature = "app")]
pub mod app;

/// The authors' real data: `$DEIXIS_SHARED/data/nico` when that is set,
/// else the copy in `datasets/nico`; `None` with a note on stderr when it is
/// missing. Under `CI=true` missing data fails the test instead.
pub fn nico_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("DEIXIS_SHARED") {
        Some(root) => PathBuf::from(root).join("data/nico"),
        None => PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("datasets/nico"),
    };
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

/// A temporary folder unique to this test, removed when the guard drops
/// (see [`deixis::fsutil::ScratchDir`]: kept when the test panics or under
/// `DEIXIS_KEEP_TEST_DIRS`).
pub fn temp_dir(name: &str) -> TempDir {
    TempDir::new(&format!("test-{name}")).unwrap_or_else(|e| panic!("create a scratch folder for {name}: {e}"))
}

pub use deixis::fsutil::ScratchDir as TempDir;

/// Compares `img` with `tests/golden/NAME` pixel for pixel (written first
/// under `UPDATE_GOLDEN=1`).
pub fn check_golden(name: &str, img: &image::DynamicImage) {
    use image::GenericImageView;
    let path = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("tests/golden").join(name);
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        img.save(&path).unwrap();
    }
    let want = image::open(&path).unwrap_or_else(|e| panic!("{}: {e} (run with UPDATE_GOLDEN=1 once)", path.display()));
    assert_eq!(want.color(), img.color(), "{name}: colour type");
    assert_eq!(want.dimensions(), img.dimensions(), "{name}: size");
    let differing = want
        .as_bytes()
        .chunks(img.color().bytes_per_pixel() as usize)
        .zip(img.as_bytes().chunks(img.color().bytes_per_pixel() as usize))
        .filter(|(a, b)| a != b)
        .count();
    assert_eq!(differing, 0, "{name}: {differing} pixels differ from the golden image");
}

/// Compares `text` with `tests/golden/NAME` (written first under
/// `UPDATE_GOLDEN=1`); the first differing line is reported.
pub fn check_golden_text(name: &str, text: &str) {
    let path = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("tests/golden").join(name);
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).unwrap();
        }
        std::fs::write(&path, text).unwrap();
    }
    let want = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e} (run with UPDATE_GOLDEN=1 once)", path.display()));
    if want != text {
        let (n, (a, b)) = want
            .lines()
            .zip(text.lines())
            .enumerate()
            .find(|(_, (a, b))| a != b)
            .unwrap_or((want.lines().count().min(text.lines().count()), ("(end)", "(end)")));
        panic!(
            "{name}: line {} differs from the golden file:\n  want {a}\n  got  {b}\n({} lines wanted, {} got)",
            n + 1,
            want.lines().count(),
            text.lines().count()
        );
    }
}
