//! Fuzz the digitised fibre CSV reader `FibreSet::parse_csv`: never panics,
//! and everything it accepts is finite (no NaN reaches the fit).
#![no_main]

use libfuzzer_sys::fuzz_target;
use myolattice::architecture::{FibreSet, LengthUnit};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let unit = if data.len() % 2 == 0 {
        LengthUnit::Metre
    } else {
        LengthUnit::Millimetre
    };
    if let Ok(sets) = FibreSet::parse_csv(text, "fuzz.csv", unit) {
        for set in &sets {
            for layer in &set.layers {
                for fibre in &layer.fibres {
                    for p in &fibre.points {
                        assert!(
                            p.iter().all(|c| c.is_finite()),
                            "non-finite point accepted: {p:?}"
                        );
                    }
                }
            }
        }
    }
});
