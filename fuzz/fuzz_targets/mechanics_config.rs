//! Fuzz `MechanicsConfig::from_yaml_str`: never panics; an accepted
//! configuration validates again and builds valid activation dynamics.
#![no_main]

use libfuzzer_sys::fuzz_target;
use myolattice::mechanics::MechanicsConfig;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(cfg) = MechanicsConfig::from_yaml_str(text, "fuzz.yaml") {
        cfg.validate().expect("an accepted configuration validates");
        let a = cfg.activation.step(0.5, 1.0, cfg.dt);
        assert!(a.is_finite() && (cfg.activation.min_activation..=1.0).contains(&a));
    }
});
