//! Physical parameters of a simulation (under construction).
use serde::{Deserialize, Serialize};

/// Every physical parameter of a simulation, SI units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MechanicsConfig {
    /// Time step (s).
    pub dt: f64,
}

impl Default for MechanicsConfig {
    fn default() -> Self {
        Self { dt: 1e-3 }
    }
}
