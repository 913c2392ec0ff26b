//! Saved settings: what the app remembers between sessions (recording,
//! frame, layers, parameters, recent files). View state (zoom, pan, hover)
//! is deliberately not here.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use deixis::fsutil::write_atomic;
use deixis::overlay::layers::LayerSettings;
use deixis::params::Params;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlayMode {
    /// Every frame in turn, as fast as analysis allows.
    #[default]
    EveryFrame,
    /// The recording's frame rate; frames are skipped when analysis lags.
    RealTime,
}

pub const RECENT_MAX: usize = 10;

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    pub recording: Option<PathBuf>,
    /// The annotation file of the recording, when not its sidecar.
    pub annotation: Option<PathBuf>,
    pub frame: usize,
    pub layers: LayerSettings,
    pub params: Params,
    pub play_mode: PlayMode,
    pub skin_model: Option<PathBuf>,
    pub gwr_model: Option<PathBuf>,
    pub recent: Vec<PathBuf>,
    /// The folder named parameter sets are saved to and loaded from.
    pub parameter_sets_dir: Option<PathBuf>,
}

impl Settings {
    /// Keeps what is valid of loaded settings: bad parameters or layer
    /// styles fall back to their defaults, with a message naming the file.
    fn checked(self, path: &Path) -> (Settings, Option<String>) {
        let mut s = self;
        let mut problems = Vec::new();
        if let Err(reason) = s.params.validate() {
            s.params = Params::default();
            problems.push(format!("saved parameters ignored: {reason}"));
        }
        if let Err(reason) = s.layers.validate() {
            s.layers = LayerSettings::default();
            problems.push(format!("saved layer styles ignored: {reason}"));
        }
        let message = (!problems.is_empty()).then(|| format!("{}: {}", path.display(), problems.join("; ")));
        (s, message)
    }

    /// Puts `path` first in the recent list (no duplicates, at most ten).
    pub fn remember(&mut self, path: &Path) {
        self.recent.retain(|p| p != path);
        self.recent.insert(0, path.to_path_buf());
        self.recent.truncate(RECENT_MAX);
    }

    /// Reads saved settings; a missing file gives defaults, a broken one
    /// defaults and a message (the broken file is left for inspection).
    pub fn load(path: &Path) -> (Settings, Option<String>) {
        match std::fs::read_to_string(path) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => (Settings::default(), None),
            Err(e) => (Settings::default(), Some(format!("{}: cannot read the saved session: {e}", path.display()))),
            Ok(text) => match serde_json::from_str::<Settings>(&text) {
                Ok(s) => s.checked(path),
                Err(e) => (Settings::default(), Some(format!("{}: saved session ignored: {e}", path.display()))),
            },
        }
    }

    pub fn save(&self, path: &Path) -> Result<(), String> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create: {e}", dir.display()))?;
        }
        let text = serde_json::to_string_pretty(self).map_err(|e| e.to_string())?;
        write_atomic(path, text.as_bytes()).map_err(|e| format!("{}: cannot save the session: {e}", path.display()))
    }
}

/// Where the session is kept: `$DEIXIS_CONFIG_DIR`, else
/// `$XDG_CONFIG_HOME/deixis`, else `~/.config/deixis`.
pub fn session_path() -> Option<PathBuf> {
    let dir = std::env::var_os("DEIXIS_CONFIG_DIR")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("XDG_CONFIG_HOME").map(|d| PathBuf::from(d).join("deixis")))
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config/deixis")))?;
    Some(dir.join("session.json"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_broken_files_fall_back_to_defaults() {
        let dir = std::env::temp_dir().join(format!("deixis-settings-{}", std::process::id()));
        let path = dir.join("session.json");
        let mut s = Settings { frame: 42, ..Settings::default() };
        s.params.skin.theta = 7.5;
        s.remember(Path::new("/a"));
        s.remember(Path::new("/b"));
        s.remember(Path::new("/a"));
        assert_eq!(s.recent, vec![PathBuf::from("/a"), PathBuf::from("/b")]);
        s.save(&path).unwrap();
        assert_eq!(Settings::load(&path), (s, None));
        std::fs::write(&path, "{not json").unwrap();
        let (d, msg) = Settings::load(&path);
        assert_eq!(d, Settings::default());
        assert!(msg.unwrap().contains("session.json"));
        std::fs::write(&path, r#"{"frame": 3, "params": {"skin": {"theta": -2}}}"#).unwrap();
        let (d, msg) = Settings::load(&path);
        assert_eq!((d.frame, d.params.skin.theta), (3, 5.0));
        assert!(msg.unwrap().contains("skin.theta"));
        let mut bad_layers = serde_json::to_value(Settings::default()).unwrap();
        bad_layers["layers"]["styles"][0][1]["opacity"] = serde_json::json!(7.0);
        std::fs::write(&path, bad_layers.to_string()).unwrap();
        let (d, msg) = Settings::load(&path);
        assert_eq!(d.layers, LayerSettings::default());
        let msg = msg.unwrap();
        assert!(msg.contains("session.json") && msg.contains(".opacity = 7 is out of range (0–1)"), "{msg}");
        assert_eq!(Settings::load(&dir.join("none.json")), (Settings::default(), None));
        let _ = std::fs::remove_dir_all(dir);
    }
}
