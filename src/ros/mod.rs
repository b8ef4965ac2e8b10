//! The ROS 2 Jazzy node (`myolattice node`) over ros2-client / RustDDS.
//!
//! The node is a thin adapter over the simulated muscle. Its pure parts are
//! separate modules that are unit-tested without DDS:
//! * [`args`]: `--ros-args` parsing, remaps, parameter files, name resolution;
//! * [`input`]: activation-command validation, stale-input decay and counters;
//! * [`kinematics`]: joint-state and length input, validation and extrapolation;
//! * [`settings`]: the declared parameters, their ranges and typed settings.
//!
//! The muscle sits behind [`MuscleBackend`] ([`backend`]); [`factory`] loads its files and
//! builds either the real mechanics (through the private adapter `real`, the node's only
//! caller of the mechanics API) or the [`SyntheticMuscle`] ([`synthetic`]);
//! [`model_info`](mod@model_info) builds the `model_info` message. The running node is [`node`], one module
//! per job (discovery, parameters, endpoints, pacing, inputs, fault policy, publishing,
//! diagnostics).
pub mod args;
pub mod backend;
pub mod factory;
pub mod input;
pub mod kinematics;
pub mod markers;
pub mod model_info;
pub mod muscles;
pub mod node;
pub mod qos;
/// Reading input files with limits (moved to [`crate::io::files`]; the path stays).
pub use crate::io::files;
mod real;
pub mod realtime;
pub mod settings;
pub mod synthetic;

pub use backend::{BackendInfo, BackendStepError, MuscleBackend};
pub use factory::{load_backend, BackendError, BackendSpec};
pub use model_info::{model_info, model_info_from};
pub use node::{run, NodeError, NodeRunOptions};
pub use real::model_info_of;
pub use synthetic::SyntheticMuscle;

/// The crate's error printer ([`crate::error_chain`]), where the node's code has always found it.
pub use crate::errors::error_chain;
