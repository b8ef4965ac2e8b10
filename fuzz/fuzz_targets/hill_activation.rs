//! Fuzz the Hill fibre and the activation step with arbitrary numbers.
//! The check itself is `checks::hill_activation` in `fuzz/checks.rs`, shared with the
//! corpus replay test `tests/fuzz_corpus.rs`.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../checks.rs"]
mod checks;

fuzz_target!(|data: &[u8]| checks::hill_activation(data));
