//! `metadata.yaml` of a rosbag2 bag (version 9, as Jazzy writes it), as serde structs:
//! written with serde-saphyr by [`super::BagWriter`], read back by [`super::BagReader`].
//!
//! Fields follow rosbag2's `rosbag2_storage::BagMetadata` YAML encoding. Reading ignores
//! fields this crate does not use, so bags of newer rosbag2 versions and of `rosbags`
//! open too.
//!
//! # Examples
//! ```
//! use myolattice::bag::metadata::{BagMetadata, MetadataFile};
//! let text = "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  relative_file_paths:\n    - run_0.mcap\n";
//! let m: MetadataFile = serde_saphyr::from_str(text).unwrap();
//! let info: BagMetadata = m.rosbag2_bagfile_information;
//! assert_eq!(info.storage_identifier, "mcap");
//! assert_eq!(info.relative_file_paths, ["run_0.mcap"]);
//! ```

use serde::{Deserialize, Serialize};

use super::qos::{Durability, History, Qos, Reliability};

/// The whole file: one top-level key.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetadataFile {
    /// The bag's metadata.
    pub rosbag2_bagfile_information: BagMetadata,
}

/// `rosbag2_bagfile_information`: what the bag holds. The same map (without the top-level
/// key) is the `serialized_metadata` of the MCAP file's `rosbag2` metadata record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BagMetadata {
    /// Metadata format version (9 on Jazzy).
    pub version: u32,
    /// Storage plugin (`mcap`).
    pub storage_identifier: String,
    /// Latest minus earliest log time.
    #[serde(default)]
    pub duration: Nanoseconds,
    /// Earliest log time.
    #[serde(default)]
    pub starting_time: NanosecondsSinceEpoch,
    /// Messages in the bag.
    #[serde(default)]
    pub message_count: u64,
    /// Every topic with its message count.
    #[serde(default)]
    pub topics_with_message_count: Vec<TopicWithMessageCount>,
    /// Compression format (empty: none).
    #[serde(default)]
    pub compression_format: String,
    /// Compression mode (empty: none).
    #[serde(default)]
    pub compression_mode: String,
    /// The storage files, relative to the bag folder, in order.
    #[serde(default)]
    pub relative_file_paths: Vec<String>,
    /// Per file: path, times and message count.
    #[serde(default)]
    pub files: Vec<FileInformation>,
    /// User data (`~` when none).
    #[serde(default)]
    pub custom_data: Option<std::collections::BTreeMap<String, String>>,
    /// ROS distribution that wrote the bag.
    #[serde(default)]
    pub ros_distro: String,
}

/// The part of `metadata.yaml` a reader needs: the storage plugin and the file list.
/// Everything else is ignored, so metadata of other rosbag2 versions (e.g. QoS profiles
/// stored as one YAML string before version 9) and of `rosbags` reads too.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
pub struct StorageFiles {
    /// Storage plugin (`mcap`, `sqlite3`).
    pub storage_identifier: String,
    /// The storage files, relative to the bag folder, in order.
    #[serde(default)]
    pub relative_file_paths: Vec<String>,
}

/// `metadata.yaml` read for [`StorageFiles`] only.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
pub struct StorageFilesFile {
    /// The bag's metadata.
    pub rosbag2_bagfile_information: StorageFiles,
}

/// One storage file of the bag.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileInformation {
    /// Path relative to the bag folder.
    pub path: String,
    /// Earliest log time in the file.
    pub starting_time: NanosecondsSinceEpoch,
    /// Latest minus earliest log time in the file.
    pub duration: Nanoseconds,
    /// Messages in the file.
    pub message_count: u64,
}

/// A duration in nanoseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Nanoseconds {
    /// Nanoseconds.
    pub nanoseconds: u64,
}

/// A time in nanoseconds since the epoch.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct NanosecondsSinceEpoch {
    /// Nanoseconds since the epoch.
    pub nanoseconds_since_epoch: u64,
}

/// One entry of `topics_with_message_count`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopicWithMessageCount {
    /// The topic.
    pub topic_metadata: TopicMetadata,
    /// Messages on it.
    pub message_count: u64,
}

/// A topic's name, type, serialisation and offered QoS.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopicMetadata {
    /// Topic name.
    pub name: String,
    /// Type (`pkg/msg/Type`).
    #[serde(rename = "type")]
    pub type_name: String,
    /// `cdr`.
    pub serialization_format: String,
    /// QoS profiles of the recorded publishers.
    #[serde(default)]
    pub offered_qos_profiles: Vec<QosProfile>,
    /// RIHS01 type hash (REP 2011).
    #[serde(default)]
    pub type_description_hash: String,
}

/// A QoS profile as rosbag2 version 9 writes it: policy names and `sec`/`nsec` durations.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct QosProfile {
    /// `keep_last` or `keep_all`.
    pub history: String,
    /// Queue depth.
    pub depth: u32,
    /// `reliable` or `best_effort`.
    pub reliability: String,
    /// `volatile` or `transient_local`.
    pub durability: String,
    /// Deadline (infinite).
    pub deadline: SecNsec,
    /// Lifespan (infinite).
    pub lifespan: SecNsec,
    /// `automatic`.
    pub liveliness: String,
    /// Liveliness lease (infinite).
    pub liveliness_lease_duration: SecNsec,
    /// Always false.
    pub avoid_ros_namespace_conventions: bool,
}

/// A ROS duration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SecNsec {
    /// Seconds.
    pub sec: u64,
    /// Nanoseconds.
    pub nsec: u64,
}

/// The "infinite" duration rosbag2 writes (`RMW_DURATION_INFINITE`).
pub const INFINITE: SecNsec = SecNsec {
    sec: 9_223_372_036,
    nsec: 854_775_807,
};

impl From<&Qos> for QosProfile {
    fn from(q: &Qos) -> Self {
        QosProfile {
            history: match q.history {
                History::KeepLast => "keep_last",
                History::KeepAll => "keep_all",
            }
            .into(),
            depth: q.depth,
            reliability: match q.reliability {
                Reliability::Reliable => "reliable",
                Reliability::BestEffort => "best_effort",
            }
            .into(),
            durability: match q.durability {
                Durability::Volatile => "volatile",
                Durability::TransientLocal => "transient_local",
            }
            .into(),
            deadline: INFINITE,
            lifespan: INFINITE,
            liveliness: "automatic".into(),
            liveliness_lease_duration: INFINITE,
            avoid_ros_namespace_conventions: false,
        }
    }
}
