//! A small, dependency-free mutation fuzzer for the readers' fuzz tests
//! (stable toolchain; no cargo-fuzz): ivg-scene's (PLY, OBJ/MTL, glTF, scene
//! files) and ivg-bake's (grid files) share it, so both mutate the same way.
//! Deterministic: a fixed-seed xorshift generator picks a seed file and
//! stacks 1–8 mutations on it (bit flips, interesting bytes, deleted /
//! duplicated / inserted ranges, numbers in the text replaced by extreme
//! ones, splices of two seeds). Each case runs under `catch_unwind`; a panic
//! writes the input to the temporary folder and fails with its path, so it
//! can become a regression test.
//!
//! Time bound: `IVG_FUZZ_SECONDS` per target (default 2 — a smoke run in the
//! ordinary test suite; CI or a person sets more).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// xorshift64*: enough randomness for mutations, fully reproducible.
pub struct Rng(u64);

impl Rng {
    /// A generator started from `seed`, any value (the state is made odd, so
    /// never zero).
    pub fn new(seed: u64) -> Rng {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// A number in `0..n` (0 when `n` is 0).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next_u64() % n as u64) as usize
        }
    }
}

const INTERESTING_BYTES: [u8; 12] = [
    0, 1, 0x7f, 0x80, 0xff, b'0', b'9', b'-', b' ', b'\n', b'.', b'e',
];
const EXTREME_NUMBERS: [&str; 12] = [
    "0",
    "-1",
    "4294967295",
    "4294967296",
    "18446744073709551615",
    "1e308",
    "-1e308",
    "3e38",
    "nan",
    "inf",
    "1e-45",
    "99999999999999999999999",
];

/// One mutated copy of `seeds[k]` for a random `k`.
pub fn mutate(rng: &mut Rng, seeds: &[Vec<u8>]) -> Vec<u8> {
    let mut data = seeds[rng.below(seeds.len())].clone();
    for _ in 0..1 + rng.below(8) {
        let len = data.len();
        match rng.below(8) {
            0 if len > 0 => {
                let i = rng.below(len);
                data[i] ^= 1 << rng.below(8);
            }
            1 if len > 0 => {
                let i = rng.below(len);
                data[i] = INTERESTING_BYTES[rng.below(INTERESTING_BYTES.len())];
            }
            2 if len > 1 => {
                let i = rng.below(len);
                let n = 1 + rng.below((len - i).min(64));
                data.drain(i..i + n);
            }
            3 if len > 1 => {
                let i = rng.below(len);
                let n = 1 + rng.below((len - i).min(256));
                let chunk: Vec<u8> = data[i..i + n].to_vec();
                let at = rng.below(len);
                data.splice(at..at, chunk);
            }
            4 => {
                let at = rng.below(len + 1);
                let n = 1 + rng.below(16);
                let bytes: Vec<u8> = (0..n).map(|_| rng.next_u64() as u8).collect();
                data.splice(at..at, bytes);
            }
            5 => replace_number(rng, &mut data),
            6 if len > 0 => data.truncate(rng.below(len)),
            _ => {
                let other = &seeds[rng.below(seeds.len())];
                if !other.is_empty() && len > 0 {
                    let cut = rng.below(len);
                    let from = rng.below(other.len());
                    data.truncate(cut);
                    data.extend_from_slice(&other[from..]);
                }
            }
        }
    }
    data
}

/// Replaces one run of ASCII digits with an extreme number.
fn replace_number(rng: &mut Rng, data: &mut Vec<u8>) {
    let starts: Vec<usize> = (0..data.len())
        .filter(|&i| data[i].is_ascii_digit() && (i == 0 || !data[i - 1].is_ascii_digit()))
        .collect();
    if starts.is_empty() {
        return;
    }
    let s = starts[rng.below(starts.len())];
    let mut e = s;
    while e < data.len() && (data[e].is_ascii_digit() || data[e] == b'.') {
        e += 1;
    }
    let n = EXTREME_NUMBERS[rng.below(EXTREME_NUMBERS.len())];
    data.splice(s..e, n.bytes());
}

/// The time budget per target.
pub fn budget() -> Duration {
    let secs = std::env::var("IVG_FUZZ_SECONDS")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
        .unwrap_or(2.0);
    Duration::from_secs_f64(secs.max(0.0))
}

/// Runs `target` on mutations of `seeds` for [`budget`] (each seed first,
/// unmutated). Returns the number of cases run. Panics, naming a file that
/// holds the input, if `target` panicked.
pub fn fuzz(name: &str, seed: u64, seeds: &[Vec<u8>], mut target: impl FnMut(&[u8])) -> u64 {
    assert!(!seeds.is_empty(), "{name}: empty seed corpus");
    let mut rng = Rng::new(seed);
    let start = Instant::now();
    let mut cases = 0u64;
    let limit = budget();
    let mut run = |input: &[u8], cases: u64| {
        if catch_unwind(AssertUnwindSafe(|| target(input))).is_err() {
            let path: PathBuf = std::env::temp_dir().join(format!("ivg-fuzz-crash-{name}-{cases}"));
            let _ = std::fs::write(&path, input);
            panic!(
                "fuzz target {name} panicked on case {cases}; input written to {}",
                path.display()
            );
        }
    };
    for s in seeds {
        run(s, cases);
        cases += 1;
    }
    while start.elapsed() < limit {
        let input = mutate(&mut rng, seeds);
        run(&input, cases);
        cases += 1;
    }
    println!(
        "fuzz {name}: {cases} cases in {:.1} s, no panic",
        start.elapsed().as_secs_f64()
    );
    cases
}
