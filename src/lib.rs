//! # myolattice
//!
//! Volumetric muscle models after Ng-Thow-Hing, Agur & McKee: a trivariate
//! tensor-product B-spline solid that carries a muscle's external shape and its
//! internal fibre architecture, simulated with Lagrangian dynamics, volume
//! preservation and Hill-type contractile fibres.
//!
//! ## The flow, and what the compiler checks of it
//!
//! Data flows one way, from the core out to the adapters:
//!
//! ```text
//!  core (always built; no file, network, ROS, shared-memory, bag or plot dependency)
//!    spline ──► architecture ──► mechanics
//!       │                           ▲
//!       └──► model (MuscleModel) ───┘
//!
//!  adapters (each a cargo feature; they use the core, the core never uses them)
//!    io ........ model / fibre files: the model file schema, reads and writes     [io]
//!      io::spec  parametric muscle specs (`myolattice make`)                      [io]
//!      io::osim  OpenSim .osim muscles: parameters, path, joint kinematics      [osim]
//!    emg ....... EMG recordings → excitations for mechanics                        [io]
//!    interfaces  the ROS 2 message types (CDR), shared by ros, bag and shm       [msgs]
//!    plot ...... PNG plots of fits and curves                                    [plot]
//!    export .... VTK and time-series files of solids and runs                  [export]
//!    validate .. the muscle against its OpenSim equivalent, with reports     [validate]
//!    bag ....... rosbag2 MCAP recording and replay (uses interfaces, emg)         [bag]
//!    shm ....... iceoryx2 shared-memory frames (uses interfaces)                  [shm]
//!    ros ....... the ROS 2 node (uses interfaces, shm)                            [ros]
//!  bin/myolattice: the command line over all of them                              [cli]
//! ```
//!
//! - The core: [`spline`] (basis, solid, fit, volume, the parameter cube's [`spline::Face`])
//!   → [`architecture`] (fibre sets, CVSF, streamlines, measures) → [`mechanics`] (forces,
//!   Hill fibres, integrator); [`model`] is one muscle solid with its anatomy labels, the
//!   input of mechanics; [`errors`] is the one error convention of every layer (a message
//!   says what and where, its `source()` says why, [`error_chain`] prints both).
//!   The core parses text it is given (mechanics configs, fibre CSV) but opens no file:
//!   `clippy.toml` disallows the `std::fs` calls, and the core modules deny that lint, so
//!   `cargo clippy` fails on a file read there.
//! - `cargo build --no-default-features --lib` builds the core alone (CI does, and runs its
//!   unit tests): a core module that named an adapter, or an adapter dependency (ros2-client /
//!   RustDDS, iceoryx2, mcap, plotters, smol, signal-hook, clap), would not compile.
//! - The default features (`cli`) turn on every adapter; a program that needs only the core
//!   depends on `myolattice` with `default-features = false` (and, say, `features = ["io"]`
//!   to read model files).
#![warn(missing_docs)]
// `!(x > limit)` is this crate's NaN-rejecting check: a NaN fails it like an out-of-range
// value, which `x <= limit` would let through; `partial_cmp` would only hide that intent.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

// the core
pub mod architecture;
pub mod errors;
pub mod mechanics;
pub mod model;
pub mod spline;

// the adapters
#[cfg(feature = "bag")]
pub mod bag;
#[cfg(feature = "io")]
pub mod emg;
#[cfg(feature = "export")]
pub mod export;
#[cfg(feature = "msgs")]
pub mod interfaces;
#[cfg(feature = "io")]
pub mod io;
#[cfg(feature = "plot")]
pub mod plot;
#[cfg(feature = "ros")]
pub mod ros;
#[cfg(feature = "shm")]
pub mod shm;
#[cfg(feature = "validate")]
pub mod validate;

pub use errors::error_chain;
