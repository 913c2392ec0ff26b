//! The fuzz runner (see tests/fuzz/mod.rs).
//!
//! `cargo run --profile fuzz --no-default-features --features app --example fuzz -- [TARGET…|all] [--inputs N] [--minutes M] [--seed S]`
//! `… --example fuzz -- --write-seeds` renews the committed seeds.

#[path = "../tests/fuzz/mod.rs"]
mod fuzz;

use std::time::Duration;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |flag: &str| args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1)).cloned();
    let number = |flag: &str, default: f64| match value(flag) {
        None => default,
        Some(v) => v.parse::<f64>().unwrap_or_else(|_| {
            eprintln!("fuzz: {flag} {v:?} is not a number");
            std::process::exit(2)
        }),
    };
    let all = fuzz::targets::all();
    if args.iter().any(|a| a == "--write-seeds") {
        for t in &all {
            let dir = fuzz::corpus_dir(t.name);
            std::fs::create_dir_all(&dir).expect("the corpus folder");
            for (name, data) in (t.seeds)() {
                std::fs::write(dir.join(&name), data).expect("a seed is written");
            }
        }
        return;
    }
    let inputs = number("--inputs", 1e6) as u64;
    let minutes = number("--minutes", 60.0);
    let seed = number("--seed", 1.0) as u64;
    let flags = ["--inputs", "--minutes", "--seed"];
    let names: Vec<&String> = args
        .iter()
        .enumerate()
        .filter(|(i, a)| !(a.starts_with("--") || *i > 0 && flags.contains(&args[i - 1].as_str())))
        .map(|(_, a)| a)
        .collect();
    let chosen: Vec<&fuzz::targets::Target> = if names.is_empty() || names.iter().any(|n| *n == "all") {
        all.iter().collect()
    } else {
        names
            .iter()
            .map(|n| {
                all.iter().find(|t| t.name == n.as_str()).unwrap_or_else(|| {
                    eprintln!("fuzz: no target {n:?}; targets: {}", all.iter().map(|t| t.name).collect::<Vec<_>>().join(", "));
                    std::process::exit(2)
                })
            })
            .collect()
    };
    let mut found = 0;
    for t in chosen {
        let r = fuzz::fuzz(t, inputs, Duration::from_secs_f64(minutes * 60.0), seed);
        println!(
            "{{\"target\": \"{}\", \"inputs\": {}, \"seconds\": {:.1}, \"inputs_per_s\": {:.0}, \"slowest_ms\": {:.1}, \"finds\": {}}}",
            t.name,
            r.inputs,
            r.elapsed.as_secs_f64(),
            r.inputs as f64 / r.elapsed.as_secs_f64(),
            r.slowest_ms,
            r.finds.len()
        );
        for (p, msg) in &r.finds {
            eprintln!("  find: {} — {}", p.display(), msg.lines().next().unwrap_or(""));
        }
        found += r.finds.len();
    }
    if found > 0 {
        std::process::exit(1);
    }
}
