//! `deixis dataset info` and `deixis recording info`.

use std::path::PathBuf;

use clap::{Args, Subcommand};

#[derive(Subcommand, Debug)]
pub enum DatasetCommand {
    /// Counts per ambiguity class and object number, edge cases, pointing frames.
    Info(InfoArgs),
}

#[derive(Subcommand, Debug)]
pub enum RecordingCommand {
    /// Frames, rate, size and backend of a recording.
    Info(InfoArgs),
}

#[derive(Args, Debug)]
pub struct InfoArgs {
    path: PathBuf,
    #[arg(long)]
    json: bool,
}

pub fn run_dataset(cmd: DatasetCommand) -> anyhow::Result<()> {
    let DatasetCommand::Info(a) = cmd;
    let entries = deixis::dataset::open_dataset(&a.path).map_err(anyhow::Error::msg)?;
    let s = deixis::dataset::summarize(&entries);
    if a.json {
        println!("{}", serde_json::to_string(&s)?);
    } else {
        println!("{} recordings, {} pointing frames, {} edge cases", s.recordings, s.pointing_frames, s.edge_cases);
        println!("by class:   {}", s.by_class.iter().map(|(k, v)| format!("{k} {v}")).collect::<Vec<_>>().join(", "));
        println!("by objects: {}", s.by_objects.iter().map(|(k, v)| format!("{k} {v}")).collect::<Vec<_>>().join(", "));
    }
    Ok(())
}

pub fn run_recording(cmd: RecordingCommand) -> anyhow::Result<()> {
    let RecordingCommand::Info(a) = cmd;
    let rec = deixis::recording::open(&a.path)?;
    let i = rec.info();
    if a.json {
        println!("{}", serde_json::to_string(i)?);
    } else {
        println!("{}: {} frames at {} fps, {}×{}, {:?}", rec.source(), i.frames, i.fps, i.width, i.height, i.backend);
    }
    Ok(())
}
