//! `deixis annotations import-csv|export-csv`.

use std::path::PathBuf;

use clap::{Args, Subcommand};

use deixis::annotation::csv_io::{export_csv, import_csv};
use deixis::annotation::doc::KNOWN_COLORS;
use deixis::fsutil::write_atomic;

#[derive(Subcommand, Debug)]
pub enum AnnotationsCommand {
    /// One annotation document per row of the authors' table: DIR/<name>.deixis.json.
    ImportCsv(ImportArgs),
    /// The authors' table from the annotation documents in DIR.
    ExportCsv(ExportArgs),
}

#[derive(Args, Debug)]
pub struct ImportArgs {
    csv: PathBuf,
    #[arg(short, long)]
    output: PathBuf,
}

#[derive(Args, Debug)]
pub struct ExportArgs {
    dir: PathBuf,
    #[arg(short, long)]
    output: PathBuf,
}

pub fn run(cmd: AnnotationsCommand) -> anyhow::Result<()> {
    match cmd {
        AnnotationsCommand::ImportCsv(a) => {
            let text = std::fs::read_to_string(&a.csv).map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", a.csv.display()))?;
            // Everything is parsed and checked before the first file is written.
            let docs = import_csv(&text, &a.csv.display().to_string()).map_err(anyhow::Error::msg)?;
            std::fs::create_dir_all(&a.output).map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", a.output.display()))?;
            for d in &docs {
                d.save(&a.output.join(format!("{}{}", d.configuration, deixis::dataset::SIDECAR_SUFFIX)))?;
            }
            eprintln!("wrote {} annotation documents to {}", docs.len(), a.output.display());
            Ok(())
        }
        AnnotationsCommand::ExportCsv(a) => {
            let entries = deixis::dataset::open_dataset(&a.dir).map_err(anyhow::Error::msg)?;
            let docs: Vec<_> = entries.into_iter().map(|e| e.annotation).collect();
            let text = export_csv(&docs, &KNOWN_COLORS).map_err(anyhow::Error::msg)?;
            write_atomic(&a.output, text.as_bytes()).map_err(|e| anyhow::anyhow!("{}: cannot write: {e}", a.output.display()))?;
            Ok(())
        }
    }
}
