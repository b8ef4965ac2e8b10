//! Fuzz `MuscleModel::from_json_str` (the model file loader, JSON).
//! The check itself is `checks::model_json` in `fuzz/checks.rs`, shared with the
//! corpus replay test `tests/fuzz_corpus.rs`.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../checks.rs"]
mod checks;

fuzz_target!(|data: &[u8]| checks::model_json(data));
