//! The file adapter: formats and file reads and writes around the core.
//!
//! The core ([`crate::spline`], [`crate::architecture`], [`crate::mechanics`],
//! [`crate::model`]) opens no file; what it reads it gets as text. This module holds
//! what touches the file system for it:
//!
//! - [`model`]: the model file format (YAML/JSON schema, reader with its field checks,
//!   writer) and the bundled soleus; it adds `load`, `save`, `from_yaml_str`,
//!   `from_json_str`, `to_yaml_string` and `bundled_soleus` to [`MuscleModel`](crate::model::MuscleModel);
//! - [`fibres`]: reading a fibre CSV file into [`FibreSet`](crate::architecture::FibreSet)s
//!   (the parsing itself is the core's [`FibreSet::parse_csv`](crate::architecture::FibreSet::parse_csv));
//! - [`files`]: reading input files with limits (regular files only, up to a size cap).

pub mod fibres;
pub mod files;
pub mod model;
#[cfg(feature = "osim")]
pub mod osim;
pub mod spec;
