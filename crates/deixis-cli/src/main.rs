//! The `deixis` binary: all logic lives in the library.

fn main() {
    std::process::exit(deixis_cli::main());
}
