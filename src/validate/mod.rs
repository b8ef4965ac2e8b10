//! Muscle-level validation against OpenSim 4.6 and in-vivo data (issue 17, point 4).
//!
//! The same protocols a physiologist runs on a muscle — isometric force–length sweeps,
//! isokinetic ramps, excitation steps, activation staircases — are run on a myolattice
//! [`Muscle`](crate::mechanics::Muscle) ([`protocol`]) and, through
//! `scripts/opensim_muscle.py`, on its lumped OpenSim equivalent, one
//! `DeGrooteFregly2016Muscle` with the same F_max, L_opt, pennation and tendon
//! ([`mod@reference`]). [`suite`] holds the checks with the bounds of issue 17; [`report`] writes
//! the table as CSV and Markdown. `myolattice validate -o DIR` runs it all.
//!
//! Two muscles are compared: the limit case, a parallel-fibred block ([`parallel_block`]),
//! where a volumetric model must reproduce the lumped one, and the bundled pennate soleus,
//! where 3-D effects (pennation change, fibre-length spread, aponeurosis strain) are real but
//! load lost to the tissue is not.
//!
//! # Examples
//! ```
//! use myolattice::mechanics::{InsertionMode, MechanicsConfig};
//! use myolattice::validate::{excitation_step, parallel_block};
//! let block = parallel_block(0.04, 0.02, 0.02);
//! let r = excitation_step("step", &block, &MechanicsConfig::default(), InsertionMode::Isometric, 0.2).unwrap();
//! assert_eq!(r.samples.len(), 201);
//! assert!(r.last().tension > r.first().tension);
//! ```

pub mod block;
pub mod protocol;
pub mod reference;
pub mod report;
pub mod suite;

pub use block::*;
pub use protocol::*;
pub use reference::*;
pub use report::*;
pub use suite::*;

use thiserror::Error;

/// Errors of the validation suite.
///
/// # Examples
///
/// ```
/// use myolattice::plot::{line_chart, Series};
/// use myolattice::validate::ValidateError;
/// let dir = tempfile::tempdir().unwrap();
/// let p = dir.path().join("empty.png");
/// let plot_error = line_chart(&p, "t", "x", "y", &[Series { name: "", points: &[] }]).unwrap_err();
/// let text = plot_error.to_string();
/// // Wrapped errors keep their message (transparent), so it still names the file.
/// let e = ValidateError::from(plot_error);
/// assert!(matches!(e, ValidateError::Plot(_)));
/// assert_eq!(e.to_string(), text);
/// ```
#[derive(Debug, Error)]
pub enum ValidateError {
    /// A protocol could not run.
    #[error(transparent)]
    Protocol(#[from] ProtocolError),
    /// The table could not be written.
    #[error(transparent)]
    Report(#[from] ReportError),
    /// A plot could not be drawn.
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
    /// A file could not be written.
    #[error("{path}")]
    Io {
        /// File.
        path: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}
