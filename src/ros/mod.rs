//! The ROS 2 Jazzy node (`myolattice node`) over ros2-client / RustDDS.
//!
//! The node is a thin adapter over the simulated muscle. Its pure parts are
//! separate modules that are unit-tested without DDS:
//! * [`args`]: `--ros-args` parsing, remaps, parameter files, name resolution;
//! * [`input`]: activation-command validation, stale-input decay and counters.
pub mod args;
pub mod backend;
pub mod files;
pub mod input;
pub mod kinematics;
pub mod markers;
pub mod muscles;
pub mod node;
pub mod qos;
mod real;
pub mod realtime;
pub mod settings;

pub use node::{run, NodeError, NodeRunOptions};
pub use real::model_info_of;
