//! `deixis view`: the desktop viewer (and `deixis` with no arguments).

use std::path::PathBuf;

use clap::Args;

#[derive(Args, Debug, Default)]
pub struct ViewArgs {
    /// A video, a folder of images, an image, a `*.scenario.json`, or a
    /// dataset (folder with annotation sidecars, or a manifest). Without it:
    /// the last session's recording, else the built-in sample.
    pub path: Option<PathBuf>,
    /// Open the built-in sample (a re-enacted a4 configuration).
    #[arg(long, conflicts_with = "path")]
    pub sample: bool,
    /// Parameters (JSON, any subset).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// A skin model (deixis JSON, or a folder with the authors' npy files).
    #[arg(long)]
    pub skin: Option<PathBuf>,
    /// A GWR model (deixis JSON).
    #[arg(long)]
    pub gwr: Option<PathBuf>,
    /// A live source instead of a recording: `/dev/video0`, a stream URL
    /// (`rtsp://…`, `udp://…`), `lavfi:GRAPH` (an ffmpeg test source in real
    /// time), or raw ffmpeg input arguments starting with `-`.
    #[arg(long, conflicts_with_all = ["path", "sample"])]
    pub live: Option<String>,
    /// Record the live source to this video file from the start; it opens as
    /// a recording when you stop it.
    #[arg(long, requires = "live")]
    pub record: Option<PathBuf>,
    /// Do not read or write the remembered session.
    #[arg(long)]
    pub no_session: bool,
}

#[cfg(feature = "app")]
pub fn run(a: ViewArgs) -> anyhow::Result<()> {
    if let Some(p) = &a.path {
        anyhow::ensure!(p.exists(), "{}: no such file or folder", p.display());
    }
    if let Some(spec) = &a.live {
        // A bad spec is said here, before a window opens.
        deixis::live::LiveSpec::parse(spec)?;
    }
    let settings_path = if a.no_session { None } else { deixis_viewer::state::settings::session_path() };
    Ok(deixis_viewer::run(deixis_viewer::Launch {
        path: a.path,
        sample: a.sample,
        settings_path,
        params: a.params,
        skin: a.skin,
        gwr: a.gwr,
        live: a.live,
        record: a.record,
    })?)
}

#[cfg(not(feature = "app"))]
pub fn run(_: ViewArgs) -> anyhow::Result<()> {
    anyhow::bail!("this deixis was built without the viewer (cargo feature `app`)")
}
