//! The simulated muscle (API contract; the body is being written).
//!
//! Planned API, stable for adapters (node, shm, bag):
//! ```text
//! Muscle::new(model: &MuscleModel, config: &MechanicsConfig) -> Result<Muscle, MechanicsError>
//! Muscle::bundled_soleus() -> Muscle                   // embedded default model + default config
//! muscle.dt() -> f64
//! muscle.group_names() -> &[String]                    // excitation groups (regions / fibre groups)
//! muscle.fibre_count() -> usize
//! muscle.fibre_group(fibre: usize) -> usize
//! muscle.set_excitation(e: f64)                        // every group, clamped to [0,1]
//! muscle.set_group_excitations(values: &[f64]) -> Result<(), MechanicsError>  // one per group
//! muscle.set_muscle_tendon_length(l: f64)              // prescribed-length boundary condition
//! muscle.step() -> Result<&MuscleState, StepError>     // advances by dt, never yields NaN
//! muscle.state() -> &MuscleState
//! muscle.reset()                                       // back to rest
//! muscle.model() -> &MuscleModel
//! muscle.fibre_polyline(fibre: usize, samples: usize) -> Vec<Vector3<f64>>   // current fibre curve
//! ```
