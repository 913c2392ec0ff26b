//! Replays every fuzz corpus file and every input that once crashed
//! through its target (see tests/fuzz/mod.rs): none may panic or give an
//! error that does not name the file.

mod fuzz;

#[test]
fn every_corpus_and_crash_input_is_refused_cleanly_or_read() {
    for t in fuzz::targets::all() {
        let dir = fuzz::scratch(&format!("replay-{}", t.name));
        let seeds = fuzz::seeds(&t);
        assert!(!seeds.is_empty(), "{}: an empty corpus", t.name);
        for (file, data) in &seeds {
            // Heavy use for every replayed input: they are few.
            (t.run)(&dir, file, data, true);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// The committed corpus holds what the project's writers make today.
#[test]
fn the_committed_corpus_has_every_seed() {
    for t in fuzz::targets::all() {
        for (name, data) in (t.seeds)() {
            let p = fuzz::corpus_dir(t.name).join(&name);
            let committed = std::fs::read(&p).unwrap_or_default();
            assert!(
                committed == data || is_jpeg(&name),
                "{} is missing or stale: run `cargo run --example fuzz -- --write-seeds`",
                p.display()
            );
        }
    }
}

/// JPEG encoders may differ by a bit between platforms; presence is enough.
fn is_jpeg(name: &str) -> bool {
    name.ends_with(".jpg") && fuzz::corpus_dir("image").join(name).exists()
}
