//! Fuzz the activation-command handler: arbitrary CDR bytes and field values.
//! The check itself is `checks::activation_command` in `fuzz/checks.rs`, shared with the
//! corpus replay test `tests/fuzz_corpus.rs`.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../checks.rs"]
mod checks;

fuzz_target!(|data: &[u8]| checks::activation_command(data));
