//! Fuzz `MechanicsConfig::from_yaml_str` (the simulation config loader).
//! The check itself is `checks::mechanics_config` in `fuzz/checks.rs`, shared with the
//! corpus replay test `tests/fuzz_corpus.rs`.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../checks.rs"]
mod checks;

fuzz_target!(|data: &[u8]| checks::mechanics_config(data));
