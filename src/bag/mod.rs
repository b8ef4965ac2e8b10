//! rosbag2 bags (MCAP storage) without ROS: record a simulation with the same
//! topics, types and stamps the node publishes, and drive a simulation from
//! an activation or EMG topic of an existing bag.
//!
//! * [`BagWriter`]: generic writer (folder + `metadata.yaml` version 9 +
//!   `.mcap` with profile `ros2`, `ros2msg` schemas with dependencies, `cdr`
//!   payloads with the encapsulation header, QoS metadata, summary and
//!   statistics). Finished on drop, so an interrupted run leaves a valid bag;
//!   a failed write (disk full, I/O error) closes it at the last complete
//!   chunk ([`BagError::WriteFailed`]).
//! * [`BagReader`]: reads bags written by rosbag2, rosbags or this crate.
//! * [`SimulationRecorder`]: one call per simulation step.
//! * [`ActivationTrack`]: excitation commands from a bag topic
//!   (`myolattice/msg/ActivationCommand` or `std_msgs/msg/Float64MultiArray`),
//!   replayed with zero-order hold and the node's command semantics.
//! * [`emg_from_bag`]: raw EMG samples from a `Float64MultiArray` topic.
//! * [`type_hash::rihs01`]: RIHS01 type hashes (REP 2011) for the metadata.

pub mod metadata;
pub mod qos;
pub mod reader;
pub mod recorder;
pub mod replay;
pub mod type_hash;
pub mod writer;

use std::path::{Path, PathBuf};

pub use qos::Qos;
pub use reader::{decode_cdr, BagReader, CdrDecodeError, RawMessage, TopicInfo};
pub use recorder::{topics, RecorderConfig, SimulationRecorder};
pub use replay::{emg_from_bag, ActivationTrack};
pub use writer::{BagSink, BagSummary, BagWriter, TopicId, CHUNK_SIZE, RESERVE_FILE};

/// Errors of bag reading and writing; each names the file, topic or message.
///
/// # Examples
/// ```
/// use myolattice::bag::{BagError, BagReader, BagWriter, Qos};
/// use myolattice::interfaces::std_msgs::Float64MultiArray;
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("run");
/// let mut bag = BagWriter::create(&path).unwrap();
/// // a relative topic name is refused, naming the topic
/// let e = bag.add_topic_for::<Float64MultiArray>("x", &Qos::reliable(10)).unwrap_err();
/// assert!(matches!(&e, BagError::TopicName(n) if n == "x"));
/// assert!(e.to_string().contains("\"x\""));
/// bag.add_topic_for::<Float64MultiArray>("/x", &Qos::reliable(10)).unwrap();
/// bag.finish().unwrap();
/// // a second bag in the same (now non-empty) folder is refused
/// assert!(matches!(BagWriter::create(&path), Err(BagError::Exists(p)) if p == path));
/// // a missing topic: the error lists the topics there are, with types
/// let e = BagReader::open(&path).unwrap().topic_type("/y").unwrap_err();
/// assert!(matches!(e, BagError::NoTopic { .. }));
/// let text = e.to_string();
/// assert!(text.contains("\"/y\"") && text.contains("/x") && text.contains("std_msgs/msg/Float64MultiArray"));
/// ```
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// A file could not be read or written (e.g. no space left on device,
    /// permission denied, read-only file system).
    #[error("{path}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP layer failed.
    #[error("{path}: MCAP: {message}")]
    Mcap {
        /// The MCAP file.
        path: PathBuf,
        /// The error.
        message: String,
    },
    /// Writing the bag failed (no space left on device, I/O error, …). The
    /// MCAP file was cut back to the end of its last complete chunk and closed
    /// there (summary, footer, and `metadata.yaml` with the counts kept), so
    /// the bag stays valid and readable with `kept` messages, unless
    /// `close_error` says that failed too. The writer accepts no more messages.
    #[error("{}", write_failed_text(.dir, .file, .error, .kept, .lost, .kept_until_ns, .close_error))]
    WriteFailed {
        /// The bag folder.
        dir: PathBuf,
        /// The file whose write failed (the MCAP file, or the reserve file
        /// that keeps space for closing the bag).
        file: PathBuf,
        /// The OS error.
        error: std::io::Error,
        /// Messages kept in the bag.
        kept: u64,
        /// Messages accepted after the last complete chunk, not in the bag.
        lost: u64,
        /// Latest log time kept (ns; 0 without messages).
        kept_until_ns: u64,
        /// Why the bag could not be closed after the failure, if it could not.
        close_error: Option<Box<CloseError>>,
    },
    /// An earlier write failed; the bag accepts no more messages (it was
    /// closed when that write failed, see [`BagError::WriteFailed`]).
    #[error("{path}: bag stopped after an earlier error: {message}")]
    Failed {
        /// The MCAP file.
        path: PathBuf,
        /// The first error.
        message: String,
    },
    /// The output folder exists and is not empty.
    #[error("{0}: bag folder exists and is not empty (rosbag2 refuses to overwrite too)")]
    Exists(PathBuf),
    /// `metadata.yaml` is not rosbag2 bag metadata (YAML error or a missing field).
    #[error("{path}: not rosbag2 bag metadata: {message}")]
    Metadata {
        /// The metadata file.
        path: PathBuf,
        /// The parse error, with its line and column.
        message: String,
    },
    /// Not a rosbag2 MCAP bag.
    #[error("{0}: not an MCAP file or a rosbag2 bag with MCAP storage")]
    NotMcap(PathBuf),
    /// The bag has been finished.
    #[error("bag already finished")]
    Finished,
    /// A topic handle that was not returned by this writer.
    #[error("unknown topic handle {0}")]
    UnknownTopic(usize),
    /// A topic name that is not absolute or has spaces.
    #[error("topic name {0:?}: must be absolute (start with '/') without spaces")]
    TopicName(String),
    /// A type name not of the form `pkg/msg/Type`.
    #[error("type name {0:?}: must be pkg/msg/Type")]
    TypeName(String),
    /// The same topic added twice with different types.
    #[error("topic {topic}: already added with type {existing}, not {requested}")]
    TopicType {
        /// Topic name.
        topic: String,
        /// Type it has.
        existing: String,
        /// Type asked for.
        requested: String,
    },
    /// The topic is not in the bag.
    #[error("{path}: no topic {topic:?}; topics: {available}")]
    NoTopic {
        /// The bag.
        path: PathBuf,
        /// Requested topic.
        topic: String,
        /// Topics present, with types.
        available: String,
    },
    /// A topic has a type this function cannot use.
    #[error("topic {topic}: type {type_name} not supported here; use {supported}")]
    UnsupportedType {
        /// Topic name.
        topic: String,
        /// Its type.
        type_name: String,
        /// Types accepted.
        supported: String,
    },
    /// A message could not be serialized.
    #[error("topic {topic}: CDR serialization failed: {message}")]
    Serialize {
        /// Topic name.
        topic: String,
        /// The error.
        message: String,
    },
    /// A message could not be decoded.
    #[error("topic {topic}, message {index}")]
    Decode {
        /// Topic name.
        topic: String,
        /// 0-based message index on the topic.
        index: usize,
        /// Why it does not decode.
        #[source]
        source: reader::CdrDecodeError,
    },
    /// A message holds values that cannot drive the model.
    #[error("topic {topic}, message {index}: {message}")]
    BadValue {
        /// Topic name.
        topic: String,
        /// 0-based message index on the topic.
        index: usize,
        /// What is wrong.
        message: String,
    },
    /// A recorder setting is out of range; nothing was created.
    #[error("RecorderConfig.{field} = {value}: {reason}")]
    RecorderConfig {
        /// The setting.
        field: &'static str,
        /// Its value.
        value: String,
        /// What it must be.
        reason: &'static str,
    },
}

fn write_failed_text(
    dir: &Path,
    file: &Path,
    error: &std::io::Error,
    kept: &u64,
    lost: &u64,
    kept_until_ns: &u64,
    close_error: &Option<Box<CloseError>>,
) -> String {
    let head = format!(
        "bag {}: writing {} failed: {error}",
        dir.display(),
        file.display()
    );
    match close_error {
        None if *kept == 0 => format!(
            "{head}; the bag was closed empty (valid, no messages); {lost} messages were not saved"
        ),
        None => format!(
            "{head}; the bag was closed with the {kept} messages written before (log times up to {:.6} s); {lost} later messages were not saved",
            *kept_until_ns as f64 * 1e-9
        ),
        Some(e) => format!(
            "{head}; closing the bag after it failed too: {}{}",
            crate::error_chain(e.as_ref()),
            e.hint(*kept)
        ),
    }
}

/// Why a bag could not be closed after a failed write (the `close_error` of
/// [`BagError::WriteFailed`]). The messages say what failed; `source()` holds the OS error.
///
/// # Examples
/// ```
/// use myolattice::bag::CloseError;
/// let e = CloseError::Truncate {
///     file: "run/run_0.mcap".into(),
///     end: 4096,
///     source: std::io::Error::new(std::io::ErrorKind::Other, "Input/output error"),
/// };
/// let text = myolattice::error_chain(&e);
/// assert!(text.contains("run/run_0.mcap") && text.ends_with("Input/output error"), "{text}");
/// // how to get the kept messages back
/// assert!(e.hint(12).contains("mcap recover run/run_0.mcap") && e.hint(12).contains("first 12"));
/// ```
#[derive(Debug, thiserror::Error)]
pub enum CloseError {
    /// The MCAP file had been closed already.
    #[error("the file was already closed")]
    AlreadyClosed,
    /// Cutting the MCAP file back to its last complete chunk failed.
    #[error("cutting {} back to its last complete chunk ({end} bytes) failed", .file.display())]
    Truncate {
        /// The MCAP file.
        file: PathBuf,
        /// The end of its last complete chunk (bytes).
        end: u64,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// Writing the summary failed, and cutting the file back to write a bare footer failed too.
    #[error("writing the footer of {} failed ({summary_error}), and cutting it back again too", .file.display())]
    CutAgain {
        /// The MCAP file.
        file: PathBuf,
        /// Why the summary could not be written.
        summary_error: std::io::Error,
        /// Why the second cut failed.
        #[source]
        source: std::io::Error,
    },
    /// Writing the bare footer (after the summary failed) failed.
    #[error("writing the footer of {} failed", .file.display())]
    Footer {
        /// The MCAP file.
        file: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP file is closed, but its `metadata.yaml` could not be written.
    #[error("{} is closed with the messages kept, but writing its metadata.yaml failed", .file.display())]
    Metadata {
        /// The MCAP file.
        file: PathBuf,
        /// The write's error (names `metadata.yaml`).
        #[source]
        source: Box<BagError>,
    },
}

impl CloseError {
    /// What the user can do to get the `kept` messages back (empty if nothing can).
    pub fn hint(&self, kept: u64) -> String {
        match self {
            CloseError::AlreadyClosed => String::new(),
            CloseError::Truncate { file, .. }
            | CloseError::CutAgain { file, .. }
            | CloseError::Footer { file, .. } => format!(
                "; `mcap recover {}` may restore the first {kept} messages",
                file.display()
            ),
            CloseError::Metadata { .. } => {
                "; `ros2 bag reindex` rebuilds metadata.yaml".to_string()
            }
        }
    }
}

impl BagError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        BagError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
