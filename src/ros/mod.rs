//! The ROS 2 Jazzy node (`myolattice node`) over ros2-client / RustDDS.
//!
//! The node is a thin adapter over the simulated muscle. Its pure parts are
//! separate modules that are unit-tested without DDS:
//! * [`args`]: `--ros-args` parsing, remaps, parameter files, name resolution;
//! * [`input`]: activation-command validation, stale-input decay and counters.
pub mod args;
pub mod backend;
pub mod input;
pub mod kinematics;
pub mod markers;
pub mod muscles;
pub mod node;
pub mod qos;
/// Reading input files with limits (moved to [`crate::io::files`]; the path stays).
pub use crate::io::files;
mod real;
pub mod settings;

pub use node::{run, NodeError, NodeRunOptions};
pub use real::model_info_of;
