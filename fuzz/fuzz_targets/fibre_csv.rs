//! Fuzz `FibreSet::parse_csv` (the digitised fibre-set CSV reader).
//! The check itself is `checks::fibre_csv` in `fuzz/checks.rs`, shared with the
//! corpus replay test `tests/fuzz_corpus.rs`.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../checks.rs"]
mod checks;

fuzz_target!(|data: &[u8]| checks::fibre_csv(data));
