//! A temporary folder for unit tests, removed when its guard drops (kept
//! when the test panics, so a failure can be looked at).

use std::path::{Path, PathBuf};

/// `deixis-unit-NAME-PID` under the system's temporary folder, emptied.
pub struct TempDir(PathBuf);

impl TempDir {
    pub fn new(name: &str) -> TempDir {
        let d = std::env::temp_dir().join(format!("deixis-unit-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap_or_else(|e| panic!("create {}: {e}", d.display()));
        TempDir(d)
    }
}

impl std::ops::Deref for TempDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for TempDir {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("kept {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_folder_goes_with_its_guard() {
        let dir = super::TempDir::new("guard");
        std::fs::write(dir.join("a.txt"), b"x").unwrap();
        let path = dir.to_path_buf();
        assert!(path.join("a.txt").is_file());
        drop(dir);
        assert!(!path.exists());
    }
}
