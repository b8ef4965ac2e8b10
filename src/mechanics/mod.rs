//! Muscle mechanics: Lagrangian dynamics of the control points with volume
//! preservation, Hill-type contractile fibres and an elastic aponeurosis.
//!
//! The entry point is [`Muscle`]: build it from a [`crate::model::MuscleModel`]
//! and a [`MechanicsConfig`], set excitations, call [`Muscle::step`], read
//! [`Muscle::state`].

pub mod activation;
pub mod banded;
pub mod config;
pub mod ensemble;
pub mod hill;
pub mod joints;
pub mod muscle;
pub mod state;

pub use activation::*;
pub use config::*;
pub use ensemble::*;
pub use hill::*;
pub use joints::*;
pub use muscle::*;
pub use state::*;
