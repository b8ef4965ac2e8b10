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
///
/// # Examples
/// ```
/// use myolattice::bag::metadata::MetadataFile;
/// # use myolattice::bag::{BagWriter, Qos};
/// # use myolattice::interfaces::std_msgs::Float64MultiArray;
/// # let dir = tempfile::tempdir().unwrap();
/// # let path = dir.path().join("run");
/// # let mut bag = BagWriter::create(&path).unwrap();
/// # let t = bag.add_topic_for::<Float64MultiArray>("/x", &Qos::reliable(10)).unwrap();
/// // three messages at 1, 4 and 9 µs
/// for ns in [1_000u64, 4_000, 9_000] {
///     bag.write(t, ns, &Float64MultiArray { data: vec![ns as f64], ..Default::default() }).unwrap();
/// }
/// bag.finish().unwrap();
/// let text = std::fs::read_to_string(path.join("metadata.yaml")).unwrap();
/// let file: MetadataFile = serde_saphyr::from_str(&text).unwrap();
/// let info = &file.rosbag2_bagfile_information;
/// assert_eq!((info.version, info.message_count), (9, 3));
/// // the written YAML reads back into the same value
/// let again: MetadataFile = serde_saphyr::from_str(&serde_saphyr::to_string(&file).unwrap()).unwrap();
/// assert_eq!(again, file);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetadataFile {
    /// The bag's metadata.
    pub rosbag2_bagfile_information: BagMetadata,
}

/// `rosbag2_bagfile_information`: what the bag holds. The same map (without the top-level
/// key) is the `serialized_metadata` of the MCAP file's `rosbag2` metadata record.
///
/// # Examples
/// ```
/// use myolattice::bag::metadata::{BagMetadata, MetadataFile};
/// # use myolattice::bag::{BagWriter, Qos};
/// # use myolattice::interfaces::std_msgs::Float64MultiArray;
/// # let dir = tempfile::tempdir().unwrap();
/// # let path = dir.path().join("run");
/// # let mut bag = BagWriter::create(&path).unwrap();
/// # let t = bag.add_topic_for::<Float64MultiArray>("/x", &Qos::reliable(10)).unwrap();
/// // three messages at 1, 4 and 9 µs
/// for ns in [1_000u64, 4_000, 9_000] {
///     bag.write(t, ns, &Float64MultiArray { data: vec![ns as f64], ..Default::default() }).unwrap();
/// }
/// bag.finish().unwrap();
/// let text = std::fs::read_to_string(path.join("metadata.yaml")).unwrap();
/// let info: BagMetadata = serde_saphyr::from_str::<MetadataFile>(&text).unwrap().rosbag2_bagfile_information;
/// assert_eq!(info.storage_identifier, "mcap");
/// // the topic counts and the file counts add up to the bag's count
/// let per_topic: u64 = info.topics_with_message_count.iter().map(|t| t.message_count).sum();
/// let per_file: u64 = info.files.iter().map(|f| f.message_count).sum();
/// assert_eq!((per_topic, per_file), (info.message_count, info.message_count));
/// assert_eq!(info.relative_file_paths, ["run_0.mcap"]);
/// assert!(path.join(&info.relative_file_paths[0]).is_file());
/// ```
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
///
/// # Examples
/// ```
/// use myolattice::bag::metadata::{StorageFiles, StorageFilesFile};
/// // version 5 metadata: QoS profiles as one string, fields this crate does not know
/// let text = concat!(
///     "rosbag2_bagfile_information:\n",
///     "  version: 5\n",
///     "  storage_identifier: sqlite3\n",
///     "  relative_file_paths: [a_0.db3]\n",
///     "  topics_with_message_count:\n",
///     "    - topic_metadata:\n",
///     "        name: /x\n",
///     "        offered_qos_profiles: \"- history: 3\\n\"\n",
///     "      message_count: 2\n",
/// );
/// let m: StorageFilesFile = serde_saphyr::from_str(text).unwrap();
/// assert_eq!(
///     m.rosbag2_bagfile_information,
///     StorageFiles { storage_identifier: "sqlite3".into(), relative_file_paths: vec!["a_0.db3".into()] }
/// );
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
pub struct StorageFiles {
    /// Storage plugin (`mcap`, `sqlite3`).
    pub storage_identifier: String,
    /// The storage files, relative to the bag folder, in order.
    #[serde(default)]
    pub relative_file_paths: Vec<String>,
}

/// `metadata.yaml` read for [`StorageFiles`] only.
///
/// # Examples
/// ```
/// use myolattice::bag::metadata::StorageFilesFile;
/// # use myolattice::bag::{BagWriter, Qos};
/// # use myolattice::interfaces::std_msgs::Float64MultiArray;
/// # let dir = tempfile::tempdir().unwrap();
/// # let path = dir.path().join("run");
/// # let mut bag = BagWriter::create(&path).unwrap();
/// # let t = bag.add_topic_for::<Float64MultiArray>("/x", &Qos::reliable(10)).unwrap();
/// // three messages at 1, 4 and 9 µs
/// for ns in [1_000u64, 4_000, 9_000] {
///     bag.write(t, ns, &Float64MultiArray { data: vec![ns as f64], ..Default::default() }).unwrap();
/// }
/// bag.finish().unwrap();
/// let text = std::fs::read_to_string(path.join("metadata.yaml")).unwrap();
/// let m: StorageFilesFile = serde_saphyr::from_str(&text).unwrap();
/// let files = m.rosbag2_bagfile_information;
/// assert_eq!(files.storage_identifier, "mcap");
/// // the listed file is the MCAP file the writer made, and it starts with the MCAP magic
/// let bytes = std::fs::read(path.join(&files.relative_file_paths[0])).unwrap();
/// assert!(bytes.starts_with(b"\x89MCAP0\r\n"));
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
pub struct StorageFilesFile {
    /// The bag's metadata.
    pub rosbag2_bagfile_information: StorageFiles,
}

/// One storage file of the bag.
///
/// # Examples
/// ```
/// use myolattice::bag::metadata::{FileInformation, MetadataFile};
/// # use myolattice::bag::{BagWriter, Qos};
/// # use myolattice::interfaces::std_msgs::Float64MultiArray;
/// # let dir = tempfile::tempdir().unwrap();
/// # let path = dir.path().join("run");
/// # let mut bag = BagWriter::create(&path).unwrap();
/// # let t = bag.add_topic_for::<Float64MultiArray>("/x", &Qos::reliable(10)).unwrap();
/// // three messages at 1, 4 and 9 µs
/// for ns in [1_000u64, 4_000, 9_000] {
///     bag.write(t, ns, &Float64MultiArray { data: vec![ns as f64], ..Default::default() }).unwrap();
/// }
/// bag.finish().unwrap();
/// let text = std::fs::read_to_string(path.join("metadata.yaml")).unwrap();
/// let m: MetadataFile = serde_saphyr::from_str(&text).unwrap();
/// let f: &FileInformation = &m.rosbag2_bagfile_information.files[0];
/// assert_eq!(f.path, "run_0.mcap");
/// assert_eq!(f.message_count, 3);
/// // the file's time span is the first to the last log time
/// assert_eq!(f.starting_time.nanoseconds_since_epoch, 1_000);
/// assert_eq!(f.duration.nanoseconds, 9_000 - 1_000);
/// ```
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
///
/// # Examples
/// ```
/// use myolattice::bag::metadata::{MetadataFile, Nanoseconds};
/// # use myolattice::bag::{BagWriter, Qos};
/// # use myolattice::interfaces::std_msgs::Float64MultiArray;
/// # let dir = tempfile::tempdir().unwrap();
/// # let path = dir.path().join("run");
/// # let mut bag = BagWriter::create(&path).unwrap();
/// # let t = bag.add_topic_for::<Float64MultiArray>("/x", &Qos::reliable(10)).unwrap();
/// // three messages at 1, 4 and 9 µs
/// for ns in [1_000u64, 4_000, 9_000] {
///     bag.write(t, ns, &Float64MultiArray { data: vec![ns as f64], ..Default::default() }).unwrap();
/// }
/// bag.finish().unwrap();
/// let text = std::fs::read_to_string(path.join("metadata.yaml")).unwrap();
/// let m: MetadataFile = serde_saphyr::from_str(&text).unwrap();
/// // latest minus earliest log time
/// assert_eq!(m.rosbag2_bagfile_information.duration, Nanoseconds { nanoseconds: 8_000 });
/// assert_eq!(Nanoseconds::default().nanoseconds, 0);
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Nanoseconds {
    /// Nanoseconds.
    pub nanoseconds: u64,
}

/// A time in nanoseconds since the epoch.
///
/// # Examples
/// ```
/// use myolattice::bag::metadata::{MetadataFile, NanosecondsSinceEpoch};
/// # use myolattice::bag::{BagWriter, Qos};
/// # use myolattice::interfaces::std_msgs::Float64MultiArray;
/// # let dir = tempfile::tempdir().unwrap();
/// # let path = dir.path().join("run");
/// # let mut bag = BagWriter::create(&path).unwrap();
/// # let t = bag.add_topic_for::<Float64MultiArray>("/x", &Qos::reliable(10)).unwrap();
/// // three messages at 1, 4 and 9 µs
/// for ns in [1_000u64, 4_000, 9_000] {
///     bag.write(t, ns, &Float64MultiArray { data: vec![ns as f64], ..Default::default() }).unwrap();
/// }
/// bag.finish().unwrap();
/// let text = std::fs::read_to_string(path.join("metadata.yaml")).unwrap();
/// let m: MetadataFile = serde_saphyr::from_str(&text).unwrap();
/// // the earliest log time
/// let start = m.rosbag2_bagfile_information.starting_time;
/// assert_eq!(start, NanosecondsSinceEpoch { nanoseconds_since_epoch: 1_000 });
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct NanosecondsSinceEpoch {
    /// Nanoseconds since the epoch.
    pub nanoseconds_since_epoch: u64,
}

/// One entry of `topics_with_message_count`.
///
/// # Examples
/// ```
/// use myolattice::bag::metadata::{MetadataFile, TopicWithMessageCount};
/// # use myolattice::bag::{BagWriter, Qos};
/// # use myolattice::interfaces::std_msgs::Float64MultiArray;
/// # let dir = tempfile::tempdir().unwrap();
/// # let path = dir.path().join("run");
/// # let mut bag = BagWriter::create(&path).unwrap();
/// # let t = bag.add_topic_for::<Float64MultiArray>("/x", &Qos::reliable(10)).unwrap();
/// // three messages at 1, 4 and 9 µs
/// for ns in [1_000u64, 4_000, 9_000] {
///     bag.write(t, ns, &Float64MultiArray { data: vec![ns as f64], ..Default::default() }).unwrap();
/// }
/// bag.finish().unwrap();
/// let text = std::fs::read_to_string(path.join("metadata.yaml")).unwrap();
/// let m: MetadataFile = serde_saphyr::from_str(&text).unwrap();
/// let t: &TopicWithMessageCount = &m.rosbag2_bagfile_information.topics_with_message_count[0];
/// assert_eq!((t.topic_metadata.name.as_str(), t.message_count), ("/x", 3));
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopicWithMessageCount {
    /// The topic.
    pub topic_metadata: TopicMetadata,
    /// Messages on it.
    pub message_count: u64,
}

/// A topic's name, type, serialisation and offered QoS.
///
/// # Examples
/// ```
/// use myolattice::bag::metadata::{MetadataFile, QosProfile, TopicMetadata};
/// use myolattice::bag::type_hash::rihs01;
/// use myolattice::interfaces::RosMessage;
/// # use myolattice::bag::{BagWriter, Qos};
/// # use myolattice::interfaces::std_msgs::Float64MultiArray;
/// # let dir = tempfile::tempdir().unwrap();
/// # let path = dir.path().join("run");
/// # let mut bag = BagWriter::create(&path).unwrap();
/// # let t = bag.add_topic_for::<Float64MultiArray>("/x", &Qos::reliable(10)).unwrap();
/// // three messages at 1, 4 and 9 µs
/// for ns in [1_000u64, 4_000, 9_000] {
///     bag.write(t, ns, &Float64MultiArray { data: vec![ns as f64], ..Default::default() }).unwrap();
/// }
/// bag.finish().unwrap();
/// let text = std::fs::read_to_string(path.join("metadata.yaml")).unwrap();
/// let m: MetadataFile = serde_saphyr::from_str(&text).unwrap();
/// let t: &TopicMetadata = &m.rosbag2_bagfile_information.topics_with_message_count[0].topic_metadata;
/// assert_eq!(t.type_name, Float64MultiArray::TYPE_NAME);
/// assert_eq!(t.serialization_format, "cdr");
/// // the offered profile and the type hash are those the topic was added with
/// assert_eq!(t.offered_qos_profiles, [QosProfile::from(&Qos::reliable(10))]);
/// assert_eq!(t.type_description_hash, rihs01(Float64MultiArray::DEF).unwrap());
/// ```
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
///
/// # Examples
/// ```
/// use myolattice::bag::metadata::{QosProfile, INFINITE};
/// use myolattice::bag::Qos;
/// let p = QosProfile::from(&Qos::sensor_data());
/// assert_eq!((p.history.as_str(), p.depth), ("keep_last", 5));
/// assert_eq!((p.reliability.as_str(), p.durability.as_str()), ("best_effort", "volatile"));
/// assert_eq!(p.deadline, INFINITE);
/// // the same text as Qos::to_rosbag2_yaml writes
/// let listed: Vec<QosProfile> = serde_saphyr::from_str(&Qos::sensor_data().to_rosbag2_yaml()).unwrap();
/// assert_eq!(listed, [p]);
/// ```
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
///
/// # Examples
/// ```
/// use myolattice::bag::metadata::{SecNsec, INFINITE};
/// // rosbag2's "infinite" is i64::MAX nanoseconds split into seconds and nanoseconds
/// let max = i64::MAX as u64;
/// assert_eq!(INFINITE, SecNsec { sec: max / 1_000_000_000, nsec: max % 1_000_000_000 });
/// ```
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
