//! The `deixis` binary: all logic lives in the library.

/// Frames are analysed and presented in buffers of a few MB each (masks,
/// textures, histograms). glibc's allocator hands such blocks back to the
/// kernel and takes them again, page fault by page fault, on every frame;
/// mimalloc keeps them for reuse (`deixis bench viewer`: the present step
/// of a played frame, and the per-frame pipeline).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    std::process::exit(deixis_cli::main());
}
