//! Fuzz `--ros-args` parsing, name resolution and params-file YAML.
//! The check itself is `checks::ros_args` in `fuzz/checks.rs`, shared with the
//! corpus replay test `tests/fuzz_corpus.rs`.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../checks.rs"]
mod checks;

fuzz_target!(|data: &[u8]| checks::ros_args(data));
