//! rosbag2 MCAP bag reader (a bag folder with metadata.yaml, or a bare `.mcap`).

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

use super::BagError;

/// One topic of a bag.
///
/// # Examples
/// ```
/// use myolattice::bag::{BagReader, BagWriter, Qos, TopicInfo};
/// use myolattice::interfaces::{RosMessage, std_msgs::Float64MultiArray};
/// let dir = tempfile::tempdir().unwrap();
/// let mut bag = BagWriter::create(dir.path().join("b")).unwrap();
/// let t = bag.add_topic_for::<Float64MultiArray>("/x", &Qos::reliable(10)).unwrap();
/// for ns in [10, 20, 30] {
///     bag.write(t, ns, &Float64MultiArray::default()).unwrap();
/// }
/// bag.finish().unwrap();
/// let topics = BagReader::open(dir.path().join("b")).unwrap().topics().unwrap();
/// assert_eq!(topics, [TopicInfo {
///     name: "/x".into(),
///     type_name: Float64MultiArray::TYPE_NAME.into(),
///     encoding: "cdr".into(),
///     count: 3,
/// }]);
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    /// Topic name.
    pub name: String,
    /// ROS type name (`pkg/msg/Type`, from the schema).
    pub type_name: String,
    /// Message encoding (`cdr` for ROS 2).
    pub encoding: String,
    /// Messages on the topic.
    pub count: u64,
}

/// One raw message.
///
/// # Examples
/// ```
/// use myolattice::bag::{decode_cdr, BagReader, BagWriter, Qos};
/// use myolattice::interfaces::{cdr_payload_header, std_msgs::Float64MultiArray};
/// let dir = tempfile::tempdir().unwrap();
/// let mut bag = BagWriter::create(dir.path().join("b")).unwrap();
/// let t = bag.add_topic_for::<Float64MultiArray>("/x", &Qos::reliable(10)).unwrap();
/// let msg = Float64MultiArray { data: vec![0.25, 0.75], ..Default::default() };
/// bag.write(t, 42, &msg).unwrap();
/// bag.finish().unwrap();
/// let raw = BagReader::open(dir.path().join("b")).unwrap().raw("/x").unwrap();
/// assert_eq!((raw[0].topic.as_str(), raw[0].log_time), ("/x", 42));
/// // CDR with its encapsulation header, decoding to the message written
/// assert!(raw[0].data.starts_with(&cdr_payload_header()));
/// assert_eq!(decode_cdr::<Float64MultiArray>(&raw[0].data).unwrap(), msg);
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawMessage {
    /// Topic name.
    pub topic: String,
    /// Log time (ns).
    pub log_time: u64,
    /// Payload: CDR with the 4-byte encapsulation header.
    pub data: Vec<u8>,
}

/// A rosbag2 bag opened for reading; the MCAP files are read into memory.
///
/// # Examples
/// ```
/// use myolattice::bag::{BagReader, BagWriter, Qos};
/// use myolattice::interfaces::std_msgs::Float64MultiArray;
/// let dir = tempfile::tempdir().unwrap();
/// let mut bag = BagWriter::create(dir.path().join("b")).unwrap();
/// let t = bag.add_topic_for::<Float64MultiArray>("/x", &Qos::reliable(10)).unwrap();
/// bag.write(t, 5, &Float64MultiArray { data: vec![1.5], ..Default::default() }).unwrap();
/// bag.finish().unwrap();
/// let r = BagReader::open(dir.path().join("b")).unwrap();
/// let msgs: Vec<(u64, Float64MultiArray)> = r.decode("/x").unwrap();
/// assert_eq!(msgs[0].1.data, vec![1.5]);
/// ```
#[derive(Debug, Clone)]
pub struct BagReader {
    path: PathBuf,
    files: Vec<(PathBuf, Vec<u8>)>,
}

fn mcap_err(path: &Path, e: mcap::McapError) -> BagError {
    BagError::Mcap {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

impl BagReader {
    /// Open a bag folder (its `*.mcap` files in `metadata.yaml` order, or
    /// sorted by name without one) or a single `.mcap` file.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, BagError> {
        let path = path.as_ref().to_path_buf();
        let mut paths = Vec::new();
        if path.is_dir() {
            let meta = path.join("metadata.yaml");
            if meta.exists() {
                let text = std::fs::read_to_string(&meta).map_err(|e| BagError::io(&meta, e))?;
                let info = serde_saphyr::from_str::<super::metadata::StorageFilesFile>(&text)
                    .map_err(|e| BagError::Metadata {
                        path: meta.clone(),
                        message: e.to_string(),
                    })?
                    .rosbag2_bagfile_information;
                if info.storage_identifier != "mcap" {
                    return Err(BagError::NotMcap(meta));
                }
                paths.extend(info.relative_file_paths.iter().map(|name| path.join(name)));
            }
            if paths.is_empty() {
                let mut found: Vec<PathBuf> = std::fs::read_dir(&path)
                    .map_err(|e| BagError::io(&path, e))?
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
                    .collect();
                found.sort();
                paths = found;
            }
            if paths.is_empty() {
                return Err(BagError::NotMcap(path));
            }
        } else {
            paths.push(path.clone());
        }
        let mut files = Vec::with_capacity(paths.len());
        for p in paths {
            let bytes = std::fs::read(&p).map_err(|e| BagError::io(&p, e))?;
            if !bytes.starts_with(mcap::MAGIC) {
                return Err(BagError::NotMcap(p));
            }
            files.push((p, bytes));
        }
        Ok(Self { path, files })
    }

    /// The path opened.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Iterate every message of every file in log-time order per file
    /// (`f(topic, log_time, payload, type_name)`).
    fn for_each(
        &self,
        mut f: impl FnMut(&str, u64, &[u8], &str) -> Result<(), BagError>,
    ) -> Result<(), BagError> {
        for (p, bytes) in &self.files {
            let stream = mcap::MessageStream::new(bytes).map_err(|e| mcap_err(p, e))?;
            for m in stream {
                let m = m.map_err(|e| mcap_err(p, e))?;
                let type_name = m.channel.schema.as_ref().map_or("", |s| s.name.as_str());
                f(&m.channel.topic, m.log_time, &m.data, type_name)?;
            }
        }
        Ok(())
    }

    /// Topics with their types and message counts.
    pub fn topics(&self) -> Result<Vec<TopicInfo>, BagError> {
        let mut out: Vec<TopicInfo> = Vec::new();
        for (p, bytes) in &self.files {
            let stream = mcap::MessageStream::new(bytes).map_err(|e| mcap_err(p, e))?;
            for m in stream {
                let m = m.map_err(|e| mcap_err(p, e))?;
                match out.iter_mut().find(|t| t.name == m.channel.topic) {
                    Some(t) => t.count += 1,
                    None => out.push(TopicInfo {
                        name: m.channel.topic.clone(),
                        type_name: m
                            .channel
                            .schema
                            .as_ref()
                            .map_or_else(String::new, |s| s.name.clone()),
                        encoding: m.channel.message_encoding.clone(),
                        count: 1,
                    }),
                }
            }
            // Topics declared but without messages.
            if let Ok(Some(summary)) = mcap::Summary::read(bytes) {
                for ch in summary.channels.values() {
                    if !out.iter().any(|t| t.name == ch.topic) {
                        out.push(TopicInfo {
                            name: ch.topic.clone(),
                            type_name: ch
                                .schema
                                .as_ref()
                                .map_or_else(String::new, |s| s.name.clone()),
                            encoding: ch.message_encoding.clone(),
                            count: 0,
                        });
                    }
                }
            }
        }
        Ok(out)
    }

    /// Type name of `topic`, or an error listing the topics there are.
    pub fn topic_type(&self, topic: &str) -> Result<String, BagError> {
        let topics = self.topics()?;
        topics
            .iter()
            .find(|t| t.name == topic)
            .map(|t| t.type_name.clone())
            .ok_or_else(|| BagError::NoTopic {
                path: self.path.clone(),
                topic: topic.to_string(),
                available: topics
                    .iter()
                    .map(|t| format!("{} ({})", t.name, t.type_name))
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    /// Every raw message of `topic`, in file order.
    pub fn raw(&self, topic: &str) -> Result<Vec<RawMessage>, BagError> {
        let mut out = Vec::new();
        self.for_each(|t, time, data, _| {
            if t == topic {
                out.push(RawMessage {
                    topic: t.to_string(),
                    log_time: time,
                    data: data.to_vec(),
                });
            }
            Ok(())
        })?;
        Ok(out)
    }

    /// Decode every message of `topic` as `M` (log time in ns, message),
    /// sorted by log time.
    pub fn decode<M: DeserializeOwned>(&self, topic: &str) -> Result<Vec<(u64, M)>, BagError> {
        let mut out = Vec::new();
        let mut index = 0usize;
        self.for_each(|t, time, data, _| {
            if t == topic {
                let m = decode_cdr::<M>(data).map_err(|source| BagError::Decode {
                    topic: topic.to_string(),
                    index,
                    source,
                })?;
                out.push((time, m));
                index += 1;
            }
            Ok(())
        })?;
        out.sort_by_key(|(t, _)| *t);
        Ok(out)
    }
}

/// Why a CDR payload cannot be decoded.
///
/// # Examples
/// ```
/// use myolattice::bag::{decode_cdr, CdrDecodeError};
/// let e = decode_cdr::<f64>(&[0x00, 0x07, 0, 0]).unwrap_err();
/// assert!(matches!(e, CdrDecodeError::Encapsulation { .. }));
/// assert!(e.to_string().contains("[00, 07, 00, 00]"));
/// ```
#[derive(Debug, thiserror::Error)]
pub enum CdrDecodeError {
    /// The first 4 bytes are no CDR encapsulation header.
    #[error("unsupported encapsulation header {header:02x?} (expected CDR, 00 01 or 00 00)")]
    Encapsulation {
        /// The first (up to 4) bytes.
        header: Vec<u8>,
    },
    /// The body does not decode as the message type.
    #[error("CDR body does not decode as the message type")]
    Body(#[source] cdr_encoding::Error),
}

/// Decode a CDR payload with its encapsulation header (little or big endian).
///
/// # Failures
/// [`CdrDecodeError`]: an unknown encapsulation header, or a body that is not an `M`.
///
/// # Examples
/// ```
/// use myolattice::bag::decode_cdr;
/// // a float64 after the CDR header: 00 01 = little endian, 00 00 = big endian
/// let x = 0.1_f64;
/// let le = [&[0u8, 1, 0, 0][..], &x.to_le_bytes()[..]].concat();
/// let be = [&[0u8, 0, 0, 0][..], &x.to_be_bytes()[..]].concat();
/// assert_eq!(decode_cdr::<f64>(&le).unwrap(), x);
/// assert_eq!(decode_cdr::<f64>(&be).unwrap(), x);
/// // a body too short for the type is an error, not a guess
/// assert!(decode_cdr::<f64>(&le[..8]).is_err());
/// ```
pub fn decode_cdr<M: DeserializeOwned>(data: &[u8]) -> Result<M, CdrDecodeError> {
    match data {
        [0x00, 0x01, _, _, body @ ..] => {
            cdr_encoding::from_bytes::<M, byteorder::LittleEndian>(body)
                .map(|(m, _)| m)
                .map_err(CdrDecodeError::Body)
        }
        [0x00, 0x00, _, _, body @ ..] => cdr_encoding::from_bytes::<M, byteorder::BigEndian>(body)
            .map(|(m, _)| m)
            .map_err(CdrDecodeError::Body),
        _ => Err(CdrDecodeError::Encapsulation {
            header: data[..data.len().min(4)].to_vec(),
        }),
    }
}
