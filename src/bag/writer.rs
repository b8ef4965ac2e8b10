//! rosbag2 bag writer: a folder with `metadata.yaml` (version 9, storage
//! `mcap`) and one MCAP file (profile `ros2`, `ros2msg` schemas, `cdr`
//! channels with `offered_qos_profiles`, summary and statistics).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::qos::Qos;
use super::BagError;
use crate::interfaces::{cdr_payload_header, MsgDef, RosMessage};

/// Handle of a topic added with [`BagWriter::add_topic`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TopicId(pub(crate) usize);

#[derive(Debug, Clone)]
struct TopicEntry {
    name: String,
    type_name: String,
    qos_yaml: String,
    type_hash: String,
    channel_id: u16,
    count: u64,
}

/// What a finished bag holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagSummary {
    /// The bag folder.
    pub dir: PathBuf,
    /// The MCAP file inside it.
    pub mcap_path: PathBuf,
    /// Messages written.
    pub message_count: u64,
    /// Messages per topic name.
    pub topic_counts: BTreeMap<String, u64>,
    /// Earliest log time (ns).
    pub start_ns: u64,
    /// Latest log time (ns).
    pub end_ns: u64,
}

/// Writes a rosbag2 bag (MCAP storage) that `ros2 bag info/play`, Foxglove,
/// `rosbags` and `mcap-ros2-support` open.
///
/// The bag is finished by [`BagWriter::finish`] or, failing that, when the
/// writer is dropped (also during unwinding), so an error or an interrupt that
/// ends the simulation loop still leaves a closed, valid bag with what was
/// written so far.
///
/// # Examples
/// ```
/// use myolattice::bag::{BagWriter, Qos};
/// use myolattice::interfaces::std_msgs::Float64MultiArray;
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("run");
/// let mut bag = BagWriter::create(&path).unwrap();
/// let t = bag.add_topic_for::<Float64MultiArray>("/activation_array", &Qos::reliable(10)).unwrap();
/// let msg = Float64MultiArray { data: vec![0.5], ..Default::default() };
/// bag.write(t, 1_000_000, &msg).unwrap();
/// let summary = bag.finish().unwrap();
/// assert_eq!(summary.message_count, 1);
/// assert!(path.join("metadata.yaml").exists());
/// ```
pub struct BagWriter {
    dir: PathBuf,
    mcap_path: PathBuf,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    topics: Vec<TopicEntry>,
    schemas: BTreeMap<String, u16>,
    buf: Vec<u8>,
    sequence: u32,
    start_ns: u64,
    end_ns: u64,
    count: u64,
    failed: Option<String>,
}

impl std::fmt::Debug for BagWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BagWriter")
            .field("dir", &self.dir)
            .field("topics", &self.topics)
            .field("count", &self.count)
            .finish()
    }
}

fn mcap_err(path: &Path, e: mcap::McapError) -> BagError {
    match e {
        mcap::McapError::Io(source) => BagError::Io {
            path: path.to_path_buf(),
            source,
        },
        other => BagError::Mcap {
            path: path.to_path_buf(),
            message: other.to_string(),
        },
    }
}

impl BagWriter {
    /// Create the bag folder `dir` (it must not exist, or be empty) and its
    /// MCAP file `<dir name>_0.mcap`.
    pub fn create(dir: impl AsRef<Path>) -> Result<Self, BagError> {
        let dir = dir.as_ref().to_path_buf();
        if dir.exists() {
            let non_empty = std::fs::read_dir(&dir)
                .map_err(|e| BagError::io(&dir, e))?
                .next()
                .is_some();
            if non_empty || !dir.is_dir() {
                return Err(BagError::Exists(dir));
            }
        }
        std::fs::create_dir_all(&dir).map_err(|e| BagError::io(&dir, e))?;
        let stem = dir
            .file_name()
            .and_then(|s| s.to_str())
            .filter(|s| !s.is_empty() && *s != "." && *s != "..")
            .unwrap_or("bag")
            .to_string();
        let mcap_path = dir.join(format!("{stem}_0.mcap"));
        let file = File::create(&mcap_path).map_err(|e| BagError::io(&mcap_path, e))?;
        let options = mcap::WriteOptions::new()
            .profile("ros2")
            .library(format!("myolattice-{}", env!("CARGO_PKG_VERSION")))
            .compression(None)
            .chunk_size(Some(256 * 1024))
            .emit_statistics(true)
            .emit_summary_offsets(true)
            .emit_message_indexes(true)
            .emit_chunk_indexes(true);
        let writer = options
            .create(BufWriter::with_capacity(1 << 16, file))
            .map_err(|e| mcap_err(&mcap_path, e))?;
        Ok(Self {
            dir,
            mcap_path,
            writer: Some(writer),
            topics: Vec::new(),
            schemas: BTreeMap::new(),
            buf: Vec::with_capacity(4096),
            sequence: 0,
            start_ns: u64::MAX,
            end_ns: 0,
            count: 0,
            failed: None,
        })
    }

    /// The bag folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.count
    }

    fn writer(&mut self) -> Result<&mut mcap::Writer<BufWriter<File>>, BagError> {
        if let Some(msg) = &self.failed {
            return Err(BagError::Failed {
                path: self.mcap_path.clone(),
                message: msg.clone(),
            });
        }
        self.writer.as_mut().ok_or(BagError::Finished)
    }

    /// Add a topic: `name` (absolute, e.g. `/myolattice/muscle_state`),
    /// `type_name` (`pkg/msg/Type`), `schema_text` (the full `ros2msg`
    /// definition with dependencies), the offered QoS and, if known, the
    /// RIHS01 type hash (may be empty).
    pub fn add_topic(
        &mut self,
        name: &str,
        type_name: &str,
        schema_text: &str,
        qos: &Qos,
        type_hash: &str,
    ) -> Result<TopicId, BagError> {
        if !name.starts_with('/') || name.contains(char::is_whitespace) {
            return Err(BagError::TopicName(name.to_string()));
        }
        if type_name.split('/').count() != 3 {
            return Err(BagError::TypeName(type_name.to_string()));
        }
        if let Some(i) = self.topics.iter().position(|t| t.name == name) {
            if self.topics[i].type_name == type_name {
                return Ok(TopicId(i));
            }
            return Err(BagError::TopicType {
                topic: name.to_string(),
                existing: self.topics[i].type_name.clone(),
                requested: type_name.to_string(),
            });
        }
        let path = self.mcap_path.clone();
        let schema_id = match self.schemas.get(type_name) {
            Some(&id) => id,
            None => {
                let id = self
                    .writer()?
                    .add_schema(type_name, "ros2msg", schema_text.as_bytes())
                    .map_err(|e| mcap_err(&path, e))?;
                self.schemas.insert(type_name.to_string(), id);
                id
            }
        };
        let qos_yaml = qos.to_rosbag2_yaml();
        let mut metadata = BTreeMap::new();
        metadata.insert(
            "offered_qos_profiles".to_string(),
            qos_yaml.trim_end().to_string(),
        );
        if !type_hash.is_empty() {
            metadata.insert("topic_type_hash".to_string(), type_hash.to_string());
        }
        let channel_id = self
            .writer()?
            .add_channel(schema_id, name, "cdr", &metadata)
            .map_err(|e| mcap_err(&path, e))?;
        self.topics.push(TopicEntry {
            name: name.to_string(),
            type_name: type_name.to_string(),
            qos_yaml,
            type_hash: type_hash.to_string(),
            channel_id,
            count: 0,
        });
        Ok(TopicId(self.topics.len() - 1))
    }

    /// [`BagWriter::add_topic`] with the type name, schema and RIHS01 hash of `M`.
    pub fn add_topic_for<M: RosMessage>(
        &mut self,
        name: &str,
        qos: &Qos,
    ) -> Result<TopicId, BagError> {
        self.add_topic_def(name, M::DEF, qos)
    }

    /// [`BagWriter::add_topic`] for a message definition (schema and RIHS01
    /// hash computed from it).
    pub fn add_topic_def(
        &mut self,
        name: &str,
        def: &MsgDef,
        qos: &Qos,
    ) -> Result<TopicId, BagError> {
        let hash = super::type_hash::rihs01(def).unwrap_or_default();
        self.add_topic(name, def.type_name, &def.schema_text(), qos, &hash)
    }

    /// Serialize `msg` as CDR (little endian, with the encapsulation header)
    /// and write it with log and publish time `stamp_ns`.
    pub fn write<M: Serialize>(
        &mut self,
        topic: TopicId,
        stamp_ns: u64,
        msg: &M,
    ) -> Result<(), BagError> {
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        buf.extend_from_slice(&cdr_payload_header());
        let r = cdr_encoding::to_writer::<M, byteorder::LittleEndian, _>(&mut buf, msg);
        let r = match r {
            Ok(()) => self.write_raw(topic, stamp_ns, &buf),
            Err(e) => Err(BagError::Serialize {
                topic: self
                    .topics
                    .get(topic.0)
                    .map_or_else(String::new, |t| t.name.clone()),
                message: e.to_string(),
            }),
        };
        self.buf = buf;
        r
    }

    /// Write an already serialized payload (CDR with encapsulation header).
    pub fn write_raw(
        &mut self,
        topic: TopicId,
        stamp_ns: u64,
        payload: &[u8],
    ) -> Result<(), BagError> {
        let entry = self
            .topics
            .get(topic.0)
            .ok_or(BagError::UnknownTopic(topic.0))?;
        let channel_id = entry.channel_id;
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: stamp_ns,
            publish_time: stamp_ns,
        };
        let path = self.mcap_path.clone();
        let r = self.writer()?.write_to_known_channel(&header, payload);
        if let Err(e) = r {
            let e = mcap_err(&path, e);
            self.failed = Some(e.to_string());
            return Err(e);
        }
        self.sequence = self.sequence.wrapping_add(1);
        self.topics[topic.0].count += 1;
        self.count += 1;
        self.start_ns = self.start_ns.min(stamp_ns);
        self.end_ns = self.end_ns.max(stamp_ns);
        Ok(())
    }

    /// Finish the current chunk and flush it to the file, so a crash after
    /// this point loses nothing before it (recoverable with `mcap recover`).
    pub fn flush(&mut self) -> Result<(), BagError> {
        let path = self.mcap_path.clone();
        self.writer()?.flush().map_err(|e| mcap_err(&path, e))
    }

    fn metadata_yaml(&self, with_key: bool) -> String {
        use std::fmt::Write as _;
        let (start, duration) = if self.count == 0 {
            (0, 0)
        } else {
            (self.start_ns, self.end_ns - self.start_ns)
        };
        let file = self
            .mcap_path
            .file_name()
            .and_then(|s| s.to_str())
            .unwrap_or_default()
            .to_string();
        let ind = if with_key { "  " } else { "" };
        let mut s = String::new();
        if with_key {
            s.push_str("rosbag2_bagfile_information:\n");
        }
        let _ = writeln!(s, "{ind}version: 9");
        let _ = writeln!(s, "{ind}storage_identifier: mcap");
        let _ = writeln!(s, "{ind}duration:\n{ind}  nanoseconds: {duration}");
        let _ = writeln!(
            s,
            "{ind}starting_time:\n{ind}  nanoseconds_since_epoch: {start}"
        );
        let _ = writeln!(s, "{ind}message_count: {}", self.count);
        if self.topics.is_empty() {
            let _ = writeln!(s, "{ind}topics_with_message_count: []");
        } else {
            let _ = writeln!(s, "{ind}topics_with_message_count:");
        }
        for t in &self.topics {
            let _ = writeln!(s, "{ind}  - topic_metadata:");
            let _ = writeln!(s, "{ind}      name: {}", yaml_str(&t.name));
            let _ = writeln!(s, "{ind}      type: {}", yaml_str(&t.type_name));
            let _ = writeln!(s, "{ind}      serialization_format: cdr");
            let _ = writeln!(s, "{ind}      offered_qos_profiles:");
            for line in t.qos_yaml.lines() {
                let _ = writeln!(s, "{ind}        {line}");
            }
            let _ = writeln!(
                s,
                "{ind}      type_description_hash: {}",
                yaml_str(&t.type_hash)
            );
            let _ = writeln!(s, "{ind}    message_count: {}", t.count);
        }
        let _ = writeln!(s, "{ind}compression_format: \"\"");
        let _ = writeln!(s, "{ind}compression_mode: \"\"");
        let _ = writeln!(s, "{ind}relative_file_paths:\n{ind}  - {}", yaml_str(&file));
        let _ = writeln!(s, "{ind}files:");
        let _ = writeln!(s, "{ind}  - path: {}", yaml_str(&file));
        let _ = writeln!(
            s,
            "{ind}    starting_time:\n{ind}      nanoseconds_since_epoch: {start}"
        );
        let _ = writeln!(s, "{ind}    duration:\n{ind}      nanoseconds: {duration}");
        let _ = writeln!(s, "{ind}    message_count: {}", self.count);
        let _ = writeln!(s, "{ind}custom_data: ~");
        let _ = writeln!(s, "{ind}ros_distro: jazzy");
        s
    }

    fn summary(&self) -> BagSummary {
        BagSummary {
            dir: self.dir.clone(),
            mcap_path: self.mcap_path.clone(),
            message_count: self.count,
            topic_counts: self
                .topics
                .iter()
                .map(|t| (t.name.clone(), t.count))
                .collect(),
            start_ns: if self.count == 0 { 0 } else { self.start_ns },
            end_ns: self.end_ns,
        }
    }

    fn close(&mut self) -> Result<BagSummary, BagError> {
        let Some(mut writer) = self.writer.take() else {
            return Err(BagError::Finished);
        };
        let path = self.mcap_path.clone();
        let inner = self.metadata_yaml(false);
        let mut meta = BTreeMap::new();
        meta.insert("serialized_metadata".to_string(), inner);
        let r = (|| -> Result<(), BagError> {
            writer
                .write_metadata(&mcap::records::Metadata {
                    name: "rosbag2".into(),
                    metadata: meta,
                })
                .map_err(|e| mcap_err(&path, e))?;
            writer.finish().map_err(|e| mcap_err(&path, e))?;
            let mut buf = writer.into_inner();
            buf.flush().map_err(|e| BagError::io(&path, e))?;
            let file = buf
                .into_inner()
                .map_err(|e| BagError::io(&path, e.into_error()))?;
            file.sync_all().map_err(|e| BagError::io(&path, e))?;
            Ok(())
        })();
        // metadata.yaml is written even when the MCAP summary failed, so
        // `ros2 bag reindex` / `mcap recover` have something to start from.
        let meta_path = self.dir.join("metadata.yaml");
        let tmp = self.dir.join(".metadata.yaml.tmp");
        let w = std::fs::write(&tmp, self.metadata_yaml(true))
            .and_then(|()| std::fs::rename(&tmp, &meta_path))
            .map_err(|e| BagError::io(&meta_path, e));
        r?;
        w?;
        Ok(self.summary())
    }

    /// Write the summary, statistics and the `rosbag2` metadata record, close
    /// the MCAP file and write `metadata.yaml`.
    pub fn finish(mut self) -> Result<BagSummary, BagError> {
        self.close()
    }
}

impl Drop for BagWriter {
    fn drop(&mut self) {
        if self.writer.is_some() {
            if let Err(e) = self.close() {
                log::error!("closing bag {}: {e}", self.dir.display());
            }
        }
    }
}

/// A YAML scalar: plain when safe, else double-quoted.
fn yaml_str(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '/' | '_' | '-' | '.'))
        && !s.starts_with(['-', '.'])
        && !matches!(
            s,
            "true" | "false" | "null" | "yes" | "no" | "on" | "off" | "~"
        );
    if plain {
        s.to_string()
    } else {
        format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""))
    }
}
