//! Fuzz `MuscleModel::from_yaml_str` (the model file loader, YAML).
//! The check itself is `checks::model_yaml` in `fuzz/checks.rs`, shared with the
//! corpus replay test `tests/fuzz_corpus.rs`.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../checks.rs"]
mod checks;

fuzz_target!(|data: &[u8]| checks::model_yaml(data));
