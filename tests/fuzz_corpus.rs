//! Replays the committed fuzz corpus through the fuzz targets' checks on the stable
//! toolchain: every file in `fuzz/seeds/TARGET/` and `fuzz/regressions/TARGET/`
//! (the inputs the fuzzer once failed on). The checks are the same code the
//! libFuzzer binaries run (`fuzz/checks.rs`); `scripts/fuzz.sh` does the fuzzing
//! itself (nightly). See docs/fuzzing.md.

#[path = "../fuzz/checks.rs"]
mod checks;

use std::path::{Path, PathBuf};

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz")
}

fn files(dir: &Path) -> Vec<PathBuf> {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut v: Vec<PathBuf> = rd
        .map(|e| e.expect("readable directory entry").path())
        .filter(|p| p.is_file())
        .collect();
    v.sort();
    v
}

fn replay(kind: &str) -> usize {
    let mut count = 0;
    let mut failures = Vec::new();
    for &(target, check) in checks::TARGETS {
        for path in files(&fuzz_dir().join(kind).join(target)) {
            let data = std::fs::read(&path).expect("readable corpus file");
            count += 1;
            if std::panic::catch_unwind(|| check(&data)).is_err() {
                failures.push(path.display().to_string());
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{kind}: checks failed on {failures:#?}"
    );
    count
}

#[test]
fn seeds_pass_the_fuzz_checks() {
    for &(target, _) in checks::TARGETS {
        assert!(
            !files(&fuzz_dir().join("seeds").join(target)).is_empty(),
            "fuzz/seeds/{target} has no seeds"
        );
    }
    assert!(replay("seeds") > 0);
}

#[test]
fn regressions_pass_the_fuzz_checks() {
    replay("regressions");
}

#[test]
fn every_fuzz_target_has_a_check() {
    let manifest = std::fs::read_to_string(fuzz_dir().join("Cargo.toml")).unwrap();
    let bins: Vec<&str> = manifest
        .lines()
        .filter_map(|l| l.strip_prefix("name = \""))
        .filter_map(|l| l.strip_suffix('"'))
        .filter(|n| *n != "myolattice-fuzz")
        .collect();
    let checked: Vec<&str> = checks::TARGETS.iter().map(|t| t.0).collect();
    assert_eq!(bins, checked, "fuzz/Cargo.toml targets vs checks::TARGETS");
}

/// A deterministic mutation driver (no coverage feedback, stable toolchain) for the two
/// issue-14 targets: each seed of `fuzz/seeds/TARGET/` mutated by a fixed xorshift stream
/// (bit flips, byte overwrites with interesting values, inserted and removed runs, splices of
/// two seeds, f64 bit patterns such as NaN, ±inf, subnormals and ±1e300). It runs
/// `MYOLATTICE_FUZZ_ITERATIONS` inputs per target (default 10 000, what CI runs; 10^6 for the
/// figures in docs/fuzzing.md), and fails with the first input whose check panics, saved
/// to `target/fuzz-driver-failures/` to be copied into `fuzz/regressions/TARGET/`.
#[test]
fn mutation_driver_on_the_issue_14_targets() {
    let n: u64 = std::env::var("MYOLATTICE_FUZZ_ITERATIONS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10_000);
    for target in ["kinematics_input", "runtime_parameters"] {
        let check = checks::TARGETS
            .iter()
            .find(|t| t.0 == target)
            .expect("target listed")
            .1;
        let seeds: Vec<Vec<u8>> = files(&fuzz_dir().join("seeds").join(target))
            .iter()
            .chain(files(&fuzz_dir().join("regressions").join(target)).iter())
            .map(|p| std::fs::read(p).unwrap())
            .collect();
        assert!(!seeds.is_empty());
        let mut rng = XorShift(0x9E37_79B9_7F4A_7C15 ^ target.len() as u64);
        let t0 = std::time::Instant::now();
        let mut input = Vec::new();
        for i in 0..n {
            mutate(&mut rng, &seeds, &mut input);
            let data = input.clone();
            if std::panic::catch_unwind(|| check(&data)).is_err() {
                let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/fuzz-driver-failures");
                std::fs::create_dir_all(&dir).unwrap();
                let f = dir.join(format!("{target}-{i}"));
                std::fs::write(&f, &data).unwrap();
                panic!(
                    "{target}: input {i} fails its check; saved to {}",
                    f.display()
                );
            }
        }
        let s = t0.elapsed().as_secs_f64();
        eprintln!(
            "FIGURES mutation driver {target}: {n} executions in {s:.1} s, {:.0} exec/s, 0 failures",
            n as f64 / s
        );
    }
}

struct XorShift(u64);

impl XorShift {
    fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        x
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// One input: a seed (sometimes spliced with another), then 1–8 mutations, at most 4096 bytes.
fn mutate(rng: &mut XorShift, seeds: &[Vec<u8>], out: &mut Vec<u8>) {
    const INTERESTING: [f64; 10] = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1e300,
        -1e300,
        5e-324,
        0.0,
        -1000.0,
        1e6,
        -0.5,
    ];
    out.clear();
    out.extend_from_slice(&seeds[rng.below(seeds.len())]);
    if rng.below(4) == 0 {
        let other = &seeds[rng.below(seeds.len())];
        let cut = rng.below(out.len() + 1);
        out.truncate(cut);
        let from = rng.below(other.len() + 1);
        out.extend_from_slice(&other[from..]);
    }
    for _ in 0..1 + rng.below(8) {
        let len = out.len();
        match rng.below(6) {
            0 if len > 0 => {
                let i = rng.below(len);
                out[i] ^= 1 << rng.below(8);
            }
            1 if len > 0 => {
                let i = rng.below(len);
                out[i] = [0, 1, 0x7f, 0x80, 0xff][rng.below(5)];
            }
            2 => {
                let x = INTERESTING[rng.below(INTERESTING.len())].to_le_bytes();
                let i = rng.below(len + 1);
                let end = (i + 8).min(len);
                out.splice(i..end, x);
            }
            3 => {
                let i = rng.below(len + 1);
                let run: Vec<u8> = (0..1 + rng.below(32)).map(|_| rng.next() as u8).collect();
                out.splice(i..i, run);
            }
            4 if len > 1 => {
                let i = rng.below(len);
                let j = (i + 1 + rng.below(32)).min(len);
                out.drain(i..j);
            }
            _ => {
                let i = rng.below(len + 1);
                out.insert(i, rng.next() as u8);
            }
        }
    }
    out.truncate(4096);
}
