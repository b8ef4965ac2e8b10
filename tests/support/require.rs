//! Missing prerequisites of a test (a Python peer, the venv, the isolated network
//! namespace, a private mount namespace): locally the test prints `SKIPPED` and why and
//! returns; under `MYOLATTICE_REQUIRE_PEERS=1` (set by `scripts/test.sh`) it fails, so CI
//! cannot pass by skipping.
#![allow(dead_code)]

/// The variable under which a missing prerequisite fails the test.
pub const REQUIRE_VAR: &str = "MYOLATTICE_REQUIRE_PEERS";

/// True when missing prerequisites fail tests (`MYOLATTICE_REQUIRE_PEERS=1`).
pub fn required() -> bool {
    std::env::var_os(REQUIRE_VAR).is_some_and(|v| v == "1")
}

/// Reports a missing prerequisite of `test`: panics under `MYOLATTICE_REQUIRE_PEERS=1`,
/// else prints `SKIPPED <test>: <why>`; the caller then returns.
pub fn missing(test: &str, why: &str) {
    if required() {
        panic!("{test}: {why} ({REQUIRE_VAR}=1: a missing peer, venv or namespace fails the test)");
    }
    eprintln!("SKIPPED {test}: {why} (set {REQUIRE_VAR}=1 to make this a failure)");
}

/// True inside the isolated loopback-only network namespace (scripts/netns-run): the
/// only interface is `lo`.
pub fn isolated_netns() -> bool {
    let Ok(t) = std::fs::read_to_string("/proc/self/net/dev") else {
        return false;
    };
    let ifs: Vec<&str> = t
        .lines()
        .skip(2)
        .filter_map(|l| l.split(':').next())
        .map(str::trim)
        .collect();
    ifs == ["lo"]
}
