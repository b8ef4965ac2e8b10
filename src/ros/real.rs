//! Adapter from [`crate::mechanics::Muscle`] to [`MuscleBackend`]: the only file
//! that calls the mechanics API.

use super::backend::{BackendError, MuscleBackend, SyntheticMuscle};
use crate::model::MuscleModel;
use std::path::Path;

/// Builds the real muscle from a model and an optional mechanics config file.
pub fn build(model: MuscleModel, source: String, config: Option<&Path>) -> Result<Box<dyn MuscleBackend>, BackendError> {
    // The mechanics `Muscle` is not implemented yet: fall back to the synthetic
    // stand-in so the node runs. Replace with the real adapter when it lands.
    let _ = config;
    log::warn!("mechanics::Muscle not available yet: running the synthetic stand-in muscle");
    Ok(Box::new(SyntheticMuscle::from_model(model, source, 1e-3)))
}
