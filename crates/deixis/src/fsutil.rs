//! File writes that never leave a half-written file behind, and scratch
//! folders that go when they are no longer needed.

use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `bytes` to a temporary file beside `path`, syncs it and renames it
/// over `path`. On any error the previous file at `path` is untouched and the
/// temporary file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().ok_or_else(|| std::io::Error::other("path has no file name"))?;
    let tmp = dir.join(format!(".{}.tmp-{}", name.to_string_lossy(), std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// A scratch folder, `deixis-NAME-PID` under the system's temporary
/// folder, emptied when made and removed with its contents when the guard
/// drops, except while a panic unwinds (so a failed test's files can be
/// looked at) or when `DEIXIS_KEEP_TEST_DIRS` is set; a kept folder is
/// named on stderr. Tests and benches used to leave theirs behind (7.8 GB
/// of them once filled the disk).
#[derive(Debug)]
pub struct ScratchDir(PathBuf);

impl ScratchDir {
    pub fn new(name: &str) -> std::io::Result<ScratchDir> {
        let d = std::env::temp_dir().join(format!("deixis-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d)?;
        Ok(ScratchDir(d))
    }

    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl std::ops::Deref for ScratchDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for ScratchDir {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<std::ffi::OsStr> for ScratchDir {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}

impl Drop for ScratchDir {
    fn drop(&mut self) {
        if std::thread::panicking() || std::env::var_os("DEIXIS_KEEP_TEST_DIRS").is_some() {
            eprintln!("kept {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scratch_folder_goes_with_its_guard() {
        let dir = ScratchDir::new("unit-guard").unwrap();
        std::fs::write(dir.join("a.txt"), b"x").unwrap();
        let path = dir.to_path_buf();
        assert!(path.join("a.txt").is_file());
        drop(dir);
        assert!(!path.exists());
    }

    #[test]
    fn replaces_and_keeps_old_file_on_failure() {
        let dir = ScratchDir::new("unit-fsutil").unwrap();
        let f = dir.join("a.json");
        write_atomic(&f, b"one").unwrap();
        write_atomic(&f, b"two").unwrap();
        assert_eq!(std::fs::read(&f).unwrap(), b"two");
        // Renaming onto a non-empty directory fails: the old contents stay.
        let d = dir.join("sub");
        std::fs::create_dir_all(d.join("x")).unwrap();
        assert!(write_atomic(&d, b"three").is_err());
        assert!(d.join("x").is_dir());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2);
    }
}
