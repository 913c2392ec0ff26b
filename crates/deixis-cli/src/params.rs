//! `deixis params`: the parameter schema (every numeric tunable with its
//! default, range, unit and doc) as a table or JSON, and checking a file.

use std::path::PathBuf;

use clap::Args;

use deixis::params::{schema, Params};

#[derive(Args, Debug)]
pub struct ParamsArgs {
    /// Check this parameter file and print it with every default filled in.
    file: Option<PathBuf>,
    /// The schema as JSON: `[{"path","group","label","kind","default","min","max","log","unit","doc"}]`.
    #[arg(long, conflicts_with = "file")]
    json: bool,
}

pub fn run(a: ParamsArgs) -> anyhow::Result<()> {
    match a.file {
        Some(f) => println!("{}", Params::load(&f)?.to_json_pretty()),
        None if a.json => println!("{}", serde_json::to_string_pretty(&schema::to_json())?),
        None => print!("{}", schema::markdown_table()),
    }
    Ok(())
}
