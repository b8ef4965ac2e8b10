//! Fuzz `MuscleModel::from_json_str`: never panics; an accepted model
//! round-trips through its YAML form.
#![no_main]

use libfuzzer_sys::fuzz_target;
use myolattice::model::MuscleModel;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(model) = MuscleModel::from_json_str(text, "fuzz.json") {
        let yaml = model.to_yaml_string();
        MuscleModel::from_yaml_str(&yaml, "roundtrip.yaml").expect("a model's own YAML must parse");
    }
});
