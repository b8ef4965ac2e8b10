//! Fuzz `MuscleModel::from_yaml_str`: never panics; a model it accepts
//! serialises to YAML that parses back to the same YAML.
#![no_main]

use libfuzzer_sys::fuzz_target;
use myolattice::model::MuscleModel;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(model) = MuscleModel::from_yaml_str(text, "fuzz.yaml") {
        let yaml = model.to_yaml_string();
        let again = MuscleModel::from_yaml_str(&yaml, "roundtrip.yaml")
            .expect("a model's own YAML must parse");
        assert_eq!(
            again.to_yaml_string(),
            yaml,
            "YAML round trip is not stable"
        );
    }
});
