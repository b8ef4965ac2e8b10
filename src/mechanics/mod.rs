//! Muscle mechanics: Lagrangian dynamics of the control points with volume
//! preservation, Hill-type contractile fibres and an elastic aponeurosis.
//!
//! The entry point is [`Muscle`]: build it from a [`crate::model::MuscleModel`]
//! and a [`MechanicsConfig`], set excitations, call [`Muscle::step`], read
//! [`Muscle::state`].
//!
//! Where to find what:
//! * [`muscle`]: the model overview and [`Muscle`], the composition of everything below;
//! * [`lattice`]: the spatial points, collocation operators and lumped masses;
//! * [`elements`]: the force elements (matrix, cell volume, global volume, fibres,
//!   aponeurosis, tendon) and their trait [`elements::ForceElement`];
//! * [`attachments`]: origin patch, fixed faces, sliding ends, the kinematic drive;
//! * [`integrator`]: the linearly implicit Euler step with its constant banded matrix;
//! * [`checks`]: the checks after each step and the rollback;
//! * [`activation`], [`hill`], [`joints`], [`config`], [`state`], [`ensemble`], [`banded`].

// the core does no file or network I/O (clippy.toml)
#![deny(clippy::disallowed_methods, clippy::disallowed_types)]
pub mod activation;
pub mod attachments;
pub mod banded;
pub mod cell_tangent;
pub mod checks;
pub mod config;
pub mod elements;
pub mod ensemble;
pub mod hill;
pub mod integrator;
pub mod joints;
pub mod lattice;
pub mod muscle;
pub mod state;

pub use activation::*;
pub use checks::Checkpoint;
pub use config::*;
pub use ensemble::*;
pub use hill::*;
pub use joints::*;
pub use muscle::*;
pub use state::*;
