//! Mutations of seed files: structure-aware for JSON (numbers at the edges
//! of their types, wrong types, missing and unknown keys, long arrays and
//! strings, nesting), and byte-level for everything (bit flips, special
//! bytes and words, cuts, repeats and splices).

use serde_json::Value;

pub use deixis::rng::Rng;

/// True with `percent` % probability.
fn chance(rng: &mut Rng, percent: usize) -> bool {
    rng.below(100) < percent
}

const NUMBERS: &[&str] = &[
    "0",
    "-0",
    "-1",
    "1",
    "0.5",
    "-0.5",
    "2",
    "3",
    "7",
    "255",
    "256",
    "65535",
    "65536",
    "4294967295",
    "4294967296",
    "1e6",
    "1e7",
    "10000001",
    "9007199254740993",
    "-9223372036854775808",
    "18446744073709551615",
    "18446744073709551616",
    "1e15",
    "3e38",
    "-3e38",
    "1e300",
    "1.7976931348623157e308",
    "-1.7976931348623157e308",
    "5e-324",
    "1e-310",
    "0.999999",
    "1.000001",
    "100",
    "1000",
    "-1000",
    "360",
    "-360",
    "180",
    "90",
    "1e-9",
];

const STRINGS: &[&str] =
    &["", " ", "x", "0", "NaN", "inf", "-inf", "null", "true", "../../../../etc/passwd", "\u{0}", "é✋🖐", "a/b\\c", "C:\\x"];

/// Replaces, removes or grows one node of a JSON document.
fn mutate_json(v: &mut Value, rng: &mut Rng, donor: &Value) {
    let mut paths = Vec::new();
    collect(v, &mut Vec::new(), &mut paths);
    let path = &paths[rng.below(paths.len())];
    let Some(node) = node_at(v, path) else { return };
    match rng.below(12) {
        0..=3 => *node = Value::from_str_lossy(NUMBERS[rng.below(NUMBERS.len())]),
        4 => *node = Value::String(STRINGS[rng.below(STRINGS.len())].into()),
        5 => *node = [Value::Null, Value::Bool(true), Value::Array(vec![]), Value::Object(Default::default())][rng.below(4)].clone(),
        6 => *node = Value::String("x".repeat(1 << rng.below(17))),
        7 => {
            let mut d = Vec::new();
            collect(donor, &mut Vec::new(), &mut d);
            if let Some(n) = node_at(&mut donor.clone(), &d[rng.below(d.len())]) {
                *node = n.clone();
            }
        }
        8 => {
            let depth = 1 + rng.below(300);
            let mut nested = node.clone();
            for _ in 0..depth {
                nested = Value::Array(vec![nested]);
            }
            *node = nested;
        }
        _ => match node {
            Value::Array(a) if !a.is_empty() => match rng.below(4) {
                0 => {
                    let i = rng.below(a.len());
                    a.remove(i);
                }
                1 => a.clear(),
                2 => a.truncate(rng.below(a.len())),
                _ => {
                    let e = a[rng.below(a.len())].clone();
                    // Bounded by bytes added, or nested repeats grow without
                    // limit in memory before the size check sees them.
                    let len = serde_json::to_vec(&e).map_or(1, |v| v.len().max(1));
                    let most = if chance(rng, 10) { 5000 } else { 8 }.min(MAX_INPUT_BYTES / len).max(1);
                    let times = 1 + rng.below(most);
                    a.extend(std::iter::repeat_n(e, times));
                }
            },
            Value::Object(o) if !o.is_empty() => {
                let keys: Vec<String> = o.keys().cloned().collect();
                let k = &keys[rng.below(keys.len())];
                match rng.below(3) {
                    0 => {
                        o.remove(k);
                    }
                    1 => {
                        let e = o.get(k).cloned().unwrap_or(Value::Null);
                        o.insert(format!("{k}_unknown"), e);
                    }
                    _ => {
                        let e = o.remove(k).unwrap_or(Value::Null);
                        o.insert(k.to_uppercase(), e);
                    }
                }
            }
            Value::Number(_) => *node = Value::from_str_lossy(NUMBERS[rng.below(NUMBERS.len())]),
            _ => *node = Value::Null,
        },
    }
}

trait FromStrLossy {
    fn from_str_lossy(s: &str) -> Value;
}

impl FromStrLossy for Value {
    /// A number token as serde_json reads it (beyond f64's range: a string).
    fn from_str_lossy(s: &str) -> Value {
        serde_json::from_str(s).unwrap_or_else(|_| Value::String(s.into()))
    }
}

fn collect(v: &Value, at: &mut Vec<PathStep>, out: &mut Vec<Vec<PathStep>>) {
    out.push(at.clone());
    match v {
        Value::Array(a) => {
            for (i, e) in a.iter().enumerate().take(64) {
                at.push(PathStep::Index(i));
                collect(e, at, out);
                at.pop();
            }
        }
        Value::Object(o) => {
            for (k, e) in o {
                at.push(PathStep::Key(k.clone()));
                collect(e, at, out);
                at.pop();
            }
        }
        _ => {}
    }
}

#[derive(Clone)]
enum PathStep {
    Index(usize),
    Key(String),
}

fn node_at<'a>(v: &'a mut Value, path: &[PathStep]) -> Option<&'a mut Value> {
    let mut node = v;
    for step in path {
        node = match step {
            PathStep::Index(i) => node.get_mut(*i)?,
            PathStep::Key(k) => node.get_mut(k.as_str())?,
        };
    }
    Some(node)
}

const WORDS: &[u32] = &[0, 1, 0x7F, 0x80, 0xFF, 0xFFFF, 0x7FFF_FFFF, 0x8000_0000, 0xFFFF_FFFF, 0x1_0000, 0x0100_0000];

/// Byte-level changes, one to eight of them.
fn mutate_bytes(data: &mut Vec<u8>, rng: &mut Rng, donor: &[u8]) {
    for _ in 0..1 + rng.below(8) {
        if data.is_empty() {
            data.push(rng.next_u64() as u8);
            continue;
        }
        let i = rng.below(data.len());
        match rng.below(9) {
            0 => data[i] ^= 1 << rng.below(8),
            1 => data[i] = [0u8, 0xFF, 0x7F, 0x80, b'0', b'9', b'-', b'.', b'e', b'"', b'{', b'['][rng.below(12)],
            2 => {
                let w = WORDS[rng.below(WORDS.len())].to_le_bytes();
                let w = if chance(rng, 50) { w } else { WORDS[rng.below(WORDS.len())].to_be_bytes() };
                for (k, b) in w.iter().enumerate() {
                    if let Some(d) = data.get_mut(i + k) {
                        *d = *b;
                    }
                }
            }
            3 => {
                let n = 1 + rng.below(16);
                let bytes: Vec<u8> = (0..n).map(|_| rng.next_u64() as u8).collect();
                data.splice(i..i, bytes);
            }
            4 => {
                let end = (i + 1 + rng.below(64)).min(data.len());
                data.drain(i..end);
            }
            5 => {
                let end = (i + 1 + rng.below(64)).min(data.len());
                let chunk = data[i..end].to_vec();
                data.splice(i..i, chunk);
            }
            6 => data.truncate(i),
            7 if !donor.is_empty() => {
                let j = rng.below(donor.len());
                let end = (j + 1 + rng.below(256)).min(donor.len());
                let at = rng.below(data.len() + 1);
                data.splice(at..at, donor[j..end].iter().copied());
            }
            _ => data[i] = rng.next_u64() as u8,
        }
    }
}

/// Inputs are kept below this size: a file of hundreds of MB is slow to
/// read, not a find.
pub const MAX_INPUT_BYTES: usize = 1 << 20;

/// One mutated input from `seed` (with material from `donor`).
pub fn mutate(seed: &[u8], donor: &[u8], rng: &mut Rng) -> Vec<u8> {
    for _ in 0..4 {
        let out = mutate_once(seed, donor, rng);
        if out.len() <= MAX_INPUT_BYTES.max(seed.len()) {
            return out;
        }
    }
    let mut out = seed.to_vec();
    mutate_bytes(&mut out, rng, &[]);
    out
}

fn mutate_once(seed: &[u8], donor: &[u8], rng: &mut Rng) -> Vec<u8> {
    if chance(rng, 70) {
        if let Ok(mut v) = serde_json::from_slice::<Value>(seed) {
            let donor_v = serde_json::from_slice::<Value>(donor).unwrap_or(Value::Null);
            for _ in 0..1 + rng.below(4) {
                mutate_json(&mut v, rng, &donor_v);
            }
            let mut out = if chance(rng, 50) { serde_json::to_vec(&v) } else { serde_json::to_vec_pretty(&v) }.unwrap_or_default();
            if chance(rng, 10) {
                mutate_bytes(&mut out, rng, donor);
            }
            return out;
        }
    }
    let mut out = seed.to_vec();
    mutate_bytes(&mut out, rng, donor);
    out
}
