//! # myolattice
//!
//! Volumetric muscle models after Ng-Thow-Hing, Agur & McKee: a trivariate
//! tensor-product B-spline solid that carries a muscle's external shape and its
//! internal fibre architecture, simulated with Lagrangian dynamics, volume
//! preservation and Hill-type contractile fibres.
//!
//! Data flows one way:
//! [`spline`] (basis, solid, fit, volume) → [`architecture`] (fibre sets, CVSF,
//! streamlines, measures) → [`mechanics`] (forces, Hill fibres, integrator) →
//! adapters ([`ros`], [`shm`], [`bag`], [`export`], [`plot`]); [`validate`] compares a muscle
//! with its OpenSim equivalent.
//!
//! The core (`spline`, `architecture`, `mechanics`, `model`) knows nothing of
//! ROS or files beyond (de)serialising its own model format.
#![warn(missing_docs)]
// `!(x > limit)` is this crate's NaN-rejecting check: a NaN fails it like an out-of-range
// value, which `x <= limit` would let through; `partial_cmp` would only hide that intent.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod architecture;
pub mod bag;
pub mod emg;
pub mod export;
pub mod interfaces;
pub mod mechanics;
pub mod model;
pub mod plot;
pub mod ros;
pub mod shm;
pub mod spline;
pub mod validate;
