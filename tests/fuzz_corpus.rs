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
