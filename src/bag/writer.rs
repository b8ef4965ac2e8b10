//! rosbag2 bag writer: a folder with `metadata.yaml` (version 9, storage
//! `mcap`) and one MCAP file (profile `ros2`, `ros2msg` schemas, `cdr`
//! channels with `offered_qos_profiles`, summary and statistics).
//!
//! Write failures (disk full, I/O errors): messages are gathered in memory
//! chunks of about [`CHUNK_SIZE`] bytes, and each chunk is written to the file
//! (with its message indexes) as soon as it is full, so the file always holds
//! complete chunks followed by at most one partial write. When a write fails,
//! the file is cut back to the end of the last complete chunk and closed there
//! (a `rosbag2` metadata record, data end, a summary with schemas, channels,
//! statistics and chunk indexes, footer), and `metadata.yaml` is written with
//! the message counts kept. A reserve file ([`RESERVE_FILE`], removed when the
//! bag is closed) keeps the space this needs on a full disk.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use serde::Serialize;

use super::qos::Qos;
use super::{BagError, CloseError};
use crate::interfaces::{cdr_payload_header, MsgDef, RosMessage};

/// Size (bytes of records) at which a chunk is written to the file: a crash or
/// a write failure loses at most the chunk being filled.
pub const CHUNK_SIZE: u64 = 256 * 1024;

/// Name of the file in the bag folder that keeps disk space for closing the
/// bag after a write failure (at least 64 KiB, growing with the chunk count);
/// removed when the bag is closed. It is left behind only if the process is
/// killed, and may then be deleted.
pub const RESERVE_FILE: &str = ".myolattice-reserve";

const RESERVE_STEP: u64 = 64 * 1024;

/// Where a [`BagWriter`] writes its MCAP file: a [`File`] (what
/// [`BagWriter::create`] opens), or any other sink given to
/// [`BagWriter::create_with_sink`] (tests use sinks that fail on purpose).
///
/// The sink starts empty at position 0. `Read` and `set_len` are used only
/// after a failed write, to cut the file back to its last complete chunk and
/// index the chunks kept.
///
/// # Examples
/// ```
/// use std::cell::Cell;
/// use std::fs::File;
/// use std::io::{self, Read, Seek, SeekFrom, Write};
/// use std::rc::Rc;
/// use myolattice::bag::{BagReader, BagSink, BagWriter, Qos};
/// use myolattice::interfaces::std_msgs::Float64MultiArray;
///
/// /// A file that counts the bytes written to it.
/// struct Counted { file: File, written: Rc<Cell<u64>> }
/// impl Read for Counted {
///     fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> { self.file.read(buf) }
/// }
/// impl Write for Counted {
///     fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
///         let n = self.file.write(buf)?;
///         self.written.set(self.written.get() + n as u64);
///         Ok(n)
///     }
///     fn flush(&mut self) -> io::Result<()> { self.file.flush() }
/// }
/// impl Seek for Counted {
///     fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> { self.file.seek(pos) }
/// }
/// impl BagSink for Counted {
///     fn set_len(&mut self, len: u64) -> io::Result<()> { self.file.set_len(len) }
///     fn sync_all(&mut self) -> io::Result<()> { self.file.sync_all() }
/// }
///
/// let dir = tempfile::tempdir().unwrap();
/// let written = Rc::new(Cell::new(0));
/// let w = written.clone();
/// let mut bag = BagWriter::create_with_sink(dir.path().join("b"), |path| {
///     let file = File::options().read(true).write(true).create_new(true).open(path)?;
///     Ok(Counted { file, written: w })
/// })
/// .unwrap();
/// let t = bag.add_topic_for::<Float64MultiArray>("/x", &Qos::reliable(10)).unwrap();
/// bag.write(t, 1, &Float64MultiArray { data: vec![2.0], ..Default::default() }).unwrap();
/// let summary = bag.finish().unwrap();
/// // every byte of the MCAP file went through the sink, and the bag reads back
/// let len = std::fs::metadata(&summary.mcap_path).unwrap().len();
/// assert!(len > 0 && written.get() >= len);
/// let back: Vec<(u64, Float64MultiArray)> = BagReader::open(dir.path().join("b")).unwrap().decode("/x").unwrap();
/// assert_eq!(back[0].1.data, [2.0]);
/// ```
pub trait BagSink: Read + Write + Seek {
    /// Truncate (or extend) to `len` bytes, like [`File::set_len`].
    fn set_len(&mut self, len: u64) -> io::Result<()>;
    /// Flush to stable storage, like [`File::sync_all`].
    fn sync_all(&mut self) -> io::Result<()>;
}

impl BagSink for File {
    fn set_len(&mut self, len: u64) -> io::Result<()> {
        File::set_len(self, len)
    }

    fn sync_all(&mut self) -> io::Result<()> {
        File::sync_all(self)
    }
}

/// The sink with the stream position the MCAP writer asks for, shared with
/// the [`BagWriter`] (which records it after each chunk written).
struct Tracked<S> {
    inner: S,
    pos: Arc<AtomicU64>,
}

impl<S: Write> Write for Tracked<S> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.pos.fetch_add(n as u64, Ordering::Relaxed);
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

impl<S: Seek> Seek for Tracked<S> {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        let p = self.inner.seek(pos)?;
        self.pos.store(p, Ordering::Relaxed);
        Ok(p)
    }

    fn stream_position(&mut self) -> io::Result<u64> {
        Ok(self.pos.load(Ordering::Relaxed))
    }
}

/// Handle of a topic added with [`BagWriter::add_topic`].
///
/// # Examples
/// ```
/// use myolattice::bag::{BagError, BagWriter, Qos};
/// use myolattice::interfaces::{myolattice::ActivationCommand, std_msgs::Float64MultiArray};
/// let dir = tempfile::tempdir().unwrap();
/// let mut bag = BagWriter::create(dir.path().join("b")).unwrap();
/// let a = bag.add_topic_for::<Float64MultiArray>("/a", &Qos::reliable(10)).unwrap();
/// let b = bag.add_topic_for::<Float64MultiArray>("/b", &Qos::reliable(10)).unwrap();
/// assert_ne!(a, b);
/// // adding a topic again with its type gives the same handle; another type is an error
/// assert_eq!(bag.add_topic_for::<Float64MultiArray>("/a", &Qos::reliable(10)).unwrap(), a);
/// let e = bag.add_topic_for::<ActivationCommand>("/a", &Qos::reliable(10)).unwrap_err();
/// assert!(matches!(e, BagError::TopicType { ref topic, .. } if topic == "/a"));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TopicId(pub(crate) usize);

#[derive(Debug, Clone)]
struct TopicEntry {
    name: String,
    type_name: String,
    qos: Qos,
    type_hash: String,
    channel_id: u16,
    schema_id: u16,
    channel_metadata: BTreeMap<String, String>,
    count: u64,
}

#[derive(Debug, Clone)]
struct SchemaEntry {
    id: u16,
    name: String,
    data: Vec<u8>,
}

/// What is in the file for sure: the state after the last chunk written.
#[derive(Debug, Clone, Default)]
struct Committed {
    /// End of the last complete record (bytes).
    pos: u64,
    count: u64,
    topic_counts: Vec<u64>,
    start_ns: u64,
    end_ns: u64,
    chunks: u32,
}

/// A chunk found in the file after a failure (for the summary's chunk index).
#[derive(Debug, Clone, Default)]
struct ChunkFound {
    start_time: u64,
    end_time: u64,
    offset: u64,
    length: u64,
    index_offsets: BTreeMap<u16, u64>,
    index_length: u64,
    compression: String,
    compressed_size: u64,
    uncompressed_size: u64,
}

/// What a finished bag holds.
///
/// # Examples
/// ```
/// use myolattice::bag::{BagWriter, Qos};
/// use myolattice::interfaces::std_msgs::Float64MultiArray;
/// let dir = tempfile::tempdir().unwrap();
/// let mut bag = BagWriter::create(dir.path().join("b")).unwrap();
/// let a = bag.add_topic_for::<Float64MultiArray>("/a", &Qos::reliable(10)).unwrap();
/// let b = bag.add_topic_for::<Float64MultiArray>("/b", &Qos::sensor_data()).unwrap();
/// let m = Float64MultiArray::default();
/// for (t, ns) in [(a, 300), (b, 100), (a, 700)] {
///     bag.write(t, ns, &m).unwrap();
/// }
/// let s = bag.finish().unwrap();
/// assert_eq!((s.topic_counts["/a"], s.topic_counts["/b"]), (2, 1));
/// assert_eq!(s.message_count, s.topic_counts.values().sum::<u64>());
/// // earliest and latest log time, whatever the write order
/// assert_eq!((s.start_ns, s.end_ns), (100, 700));
/// assert_eq!(s.mcap_path, s.dir.join("b_0.mcap"));
/// ```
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
/// When writing the file fails (no space left on device, I/O error), the call
/// that hit it returns [`BagError::WriteFailed`], naming the bag, the file and
/// the OS error: by then the bag has been closed with the complete chunks
/// written before (at most [`CHUNK_SIZE`] bytes of messages are lost) and
/// `metadata.yaml` counts what was kept. Later calls return
/// [`BagError::Failed`].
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
pub struct BagWriter<S: BagSink = File> {
    dir: PathBuf,
    mcap_path: PathBuf,
    reserve_path: PathBuf,
    writer: Option<mcap::Writer<Tracked<S>>>,
    pos: Arc<AtomicU64>,
    reserve: Option<File>,
    reserve_len: u64,
    topics: Vec<TopicEntry>,
    schemas: BTreeMap<String, u16>,
    schema_entries: Vec<SchemaEntry>,
    buf: Vec<u8>,
    sequence: u32,
    start_ns: u64,
    end_ns: u64,
    count: u64,
    /// Bytes of records in the chunk being filled.
    chunk_bytes: u64,
    /// Records were added to the chunk being filled.
    dirty: bool,
    chunks: u32,
    committed: Committed,
    failed: Option<String>,
}

impl<S: BagSink> std::fmt::Debug for BagWriter<S> {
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

/// The OS error of an MCAP error (other MCAP errors wrapped).
fn io_of(e: mcap::McapError) -> io::Error {
    match e {
        mcap::McapError::Io(e) => e,
        other => io::Error::other(other.to_string()),
    }
}

fn write_zeros(f: &mut File, mut n: u64) -> io::Result<()> {
    let zeros = [0u8; 8192];
    while n > 0 {
        let k = n.min(zeros.len() as u64) as usize;
        f.write_all(&zeros[..k])?;
        n -= k as u64;
    }
    f.flush()
}

impl BagWriter<File> {
    /// Create the bag folder `dir` (it must not exist, or be empty) and its
    /// MCAP file `<dir name>_0.mcap`. An unwritable place (read-only file
    /// system, a file in the way, no space) is an error naming the path and
    /// the reason, and leaves nothing behind.
    pub fn create(dir: impl AsRef<Path>) -> Result<Self, BagError> {
        Self::create_with_sink(dir, |p| {
            File::options()
                .read(true)
                .write(true)
                .create(true)
                .truncate(true)
                .open(p)
        })
    }
}

impl<S: BagSink> BagWriter<S> {
    /// [`BagWriter::create`] with the MCAP file written to the sink `open`
    /// returns for its path (the folder, the reserve file and `metadata.yaml`
    /// are still files in `dir`).
    pub fn create_with_sink(
        dir: impl AsRef<Path>,
        open: impl FnOnce(&Path) -> io::Result<S>,
    ) -> Result<Self, BagError> {
        let dir = dir.as_ref().to_path_buf();
        let existed = dir.exists();
        if existed {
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
        let reserve_path = dir.join(RESERVE_FILE);
        let r = Self::open_files(&dir, &mcap_path, &reserve_path, open);
        if r.is_err() {
            // The folder was empty or new: what is in it now is ours.
            let _ = std::fs::remove_file(&mcap_path);
            let _ = std::fs::remove_file(&reserve_path);
            if !existed {
                let _ = std::fs::remove_dir(&dir);
            }
        }
        r
    }

    fn open_files(
        dir: &Path,
        mcap_path: &Path,
        reserve_path: &Path,
        open: impl FnOnce(&Path) -> io::Result<S>,
    ) -> Result<Self, BagError> {
        let mut reserve = File::create(reserve_path).map_err(|e| BagError::io(reserve_path, e))?;
        write_zeros(&mut reserve, RESERVE_STEP).map_err(|e| BagError::io(reserve_path, e))?;
        let sink = open(mcap_path).map_err(|e| BagError::io(mcap_path, e))?;
        let pos = Arc::new(AtomicU64::new(0));
        // Chunks are buffered in memory (`disable_seeking`) and closed by
        // `commit` at CHUNK_SIZE, so each reaches the file in one piece.
        let options = mcap::WriteOptions::new()
            .profile("ros2")
            .library(format!("myolattice-{}", env!("CARGO_PKG_VERSION")))
            .compression(None)
            .chunk_size(None)
            .disable_seeking(true)
            .emit_statistics(true)
            .emit_summary_offsets(true)
            .emit_message_indexes(true)
            .emit_chunk_indexes(true);
        let writer = options
            .create(Tracked {
                inner: sink,
                pos: Arc::clone(&pos),
            })
            .map_err(|e| mcap_err(mcap_path, e))?;
        let committed = Committed {
            pos: pos.load(Ordering::Relaxed),
            ..Default::default()
        };
        Ok(Self {
            dir: dir.to_path_buf(),
            mcap_path: mcap_path.to_path_buf(),
            reserve_path: reserve_path.to_path_buf(),
            writer: Some(writer),
            pos,
            reserve: Some(reserve),
            reserve_len: RESERVE_STEP,
            topics: Vec::new(),
            schemas: BTreeMap::new(),
            schema_entries: Vec::new(),
            buf: Vec::with_capacity(4096),
            sequence: 0,
            start_ns: u64::MAX,
            end_ns: 0,
            count: 0,
            chunk_bytes: 0,
            dirty: false,
            chunks: 0,
            committed,
            failed: None,
        })
    }

    /// The bag folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The MCAP file.
    pub fn mcap_path(&self) -> &Path {
        &self.mcap_path
    }

    /// Messages written so far (after a write failure: the messages kept).
    pub fn message_count(&self) -> u64 {
        self.count
    }

    /// Messages that are in the file for sure (in chunks written out).
    pub fn committed_message_count(&self) -> u64 {
        self.committed.count
    }

    fn writer(&mut self) -> Result<&mut mcap::Writer<Tracked<S>>, BagError> {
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
    ///
    /// # Examples
    /// ```
    /// use myolattice::bag::{BagError, BagReader, BagWriter, Qos};
    /// use myolattice::interfaces::{std_msgs::Float64MultiArray, RosMessage};
    /// let dir = tempfile::tempdir().unwrap();
    /// let mut bag = BagWriter::create(dir.path().join("b")).unwrap();
    /// let def = Float64MultiArray::DEF;
    /// let t = bag.add_topic("/emg", def.type_name, &def.schema_text(), &Qos::sensor_data(), "").unwrap();
    /// bag.write(t, 1, &Float64MultiArray::default()).unwrap();
    /// // a type name that is not pkg/msg/Type is refused
    /// let e = bag.add_topic("/y", "Float64MultiArray", "", &Qos::sensor_data(), "");
    /// assert!(matches!(e, Err(BagError::TypeName(n)) if n == "Float64MultiArray"));
    /// bag.finish().unwrap();
    /// let r = BagReader::open(dir.path().join("b")).unwrap();
    /// assert_eq!(r.topic_type("/emg").unwrap(), def.type_name);
    /// ```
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
                // Schema and channel records go into the chunk in memory: no I/O here.
                let id = self
                    .writer()?
                    .add_schema(type_name, "ros2msg", schema_text.as_bytes())
                    .map_err(|e| mcap_err(&path, e))?;
                self.schemas.insert(type_name.to_string(), id);
                self.schema_entries.push(SchemaEntry {
                    id,
                    name: type_name.to_string(),
                    data: schema_text.as_bytes().to_vec(),
                });
                self.chunk_bytes += 32 + (type_name.len() + schema_text.len()) as u64;
                self.dirty = true;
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
        self.chunk_bytes += 64 + (name.len() + qos_yaml.len() + type_hash.len()) as u64;
        self.dirty = true;
        self.topics.push(TopicEntry {
            name: name.to_string(),
            type_name: type_name.to_string(),
            qos: *qos,
            type_hash: type_hash.to_string(),
            channel_id,
            schema_id,
            channel_metadata: metadata,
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
    ///
    /// # Examples
    /// ```
    /// use myolattice::bag::{BagReader, BagWriter, Qos};
    /// use myolattice::interfaces::{cdr_payload_header, std_msgs::Float64MultiArray};
    /// let dir = tempfile::tempdir().unwrap();
    /// let mut bag = BagWriter::create(dir.path().join("b")).unwrap();
    /// let t = bag.add_topic_for::<Float64MultiArray>("/x", &Qos::reliable(10)).unwrap();
    /// // a payload serialized elsewhere goes in byte for byte
    /// let msg = Float64MultiArray { data: vec![0.5, 0.25], ..Default::default() };
    /// let body = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&msg).unwrap();
    /// let payload = [&cdr_payload_header()[..], &body[..]].concat();
    /// bag.write_raw(t, 7, &payload).unwrap();
    /// bag.finish().unwrap();
    /// let r = BagReader::open(dir.path().join("b")).unwrap();
    /// assert_eq!(r.raw("/x").unwrap()[0].data, payload);
    /// assert_eq!(r.decode::<Float64MultiArray>("/x").unwrap(), [(7, msg)]);
    /// ```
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
        let r = self.writer()?.write_to_known_channel(&header, payload);
        if let Err(e) = r {
            return Err(self.fail(self.mcap_path.clone(), io_of(e)));
        }
        self.sequence = self.sequence.wrapping_add(1);
        self.topics[topic.0].count += 1;
        self.count += 1;
        self.start_ns = self.start_ns.min(stamp_ns);
        self.end_ns = self.end_ns.max(stamp_ns);
        // Message record: opcode, length, 22 header bytes; index entry 16 bytes.
        self.chunk_bytes += payload.len() as u64 + 9 + 22 + 16;
        self.dirty = true;
        if self.chunk_bytes >= CHUNK_SIZE {
            self.commit(true)?;
        }
        Ok(())
    }

    /// Finish the current chunk and write it to the file (done by itself
    /// every [`CHUNK_SIZE`] bytes), so a crash after this point loses nothing
    /// before it (recoverable with `mcap recover`).
    ///
    /// # Examples
    /// ```
    /// use myolattice::bag::{BagWriter, Qos};
    /// use myolattice::interfaces::std_msgs::Float64MultiArray;
    /// let dir = tempfile::tempdir().unwrap();
    /// let mut bag = BagWriter::create(dir.path().join("b")).unwrap();
    /// let t = bag.add_topic_for::<Float64MultiArray>("/x", &Qos::reliable(10)).unwrap();
    /// bag.write(t, 1, &Float64MultiArray::default()).unwrap();
    /// // written, but still in the chunk being filled (far below CHUNK_SIZE)
    /// assert_eq!((bag.message_count(), bag.committed_message_count()), (1, 0));
    /// bag.flush().unwrap();
    /// assert_eq!(bag.committed_message_count(), 1);
    /// ```
    pub fn flush(&mut self) -> Result<(), BagError> {
        self.writer()?;
        self.commit(true)
    }

    /// Write the chunk being filled to the file and record what is now safe
    /// there; then grow the reserve if the summary outgrew it. A failure
    /// closes the bag at the previous chunk (`fail`).
    fn commit(&mut self, grow_reserve: bool) -> Result<(), BagError> {
        let Some(writer) = self.writer.as_mut() else {
            return Err(BagError::Finished);
        };
        if let Err(e) = writer.flush() {
            return Err(self.fail(self.mcap_path.clone(), io_of(e)));
        }
        if self.dirty {
            self.chunks += 1;
        }
        self.dirty = false;
        self.chunk_bytes = 0;
        self.committed = Committed {
            pos: self.pos.load(Ordering::Relaxed),
            count: self.count,
            topic_counts: self.topics.iter().map(|t| t.count).collect(),
            start_ns: self.start_ns,
            end_ns: self.end_ns,
            chunks: self.chunks,
        };
        if grow_reserve {
            let need = self.reserve_needed();
            if need > self.reserve_len {
                if let Some(f) = self.reserve.as_mut() {
                    if let Err(e) = write_zeros(f, need - self.reserve_len) {
                        return Err(self.fail(self.reserve_path.clone(), e));
                    }
                    self.reserve_len = need;
                }
            }
        }
        Ok(())
    }

    /// Space closing the bag takes at most (summary, metadata record,
    /// metadata.yaml and its temporary copy, file system blocks), rounded up
    /// to 64 KiB.
    fn reserve_needed(&self) -> u64 {
        let schemas: u64 = self
            .schema_entries
            .iter()
            .map(|s| 64 + (s.name.len() + s.data.len()) as u64)
            .sum();
        let topics = self.topics.len() as u64;
        let channels: u64 = self
            .topics
            .iter()
            .map(|t| {
                let meta: usize = t
                    .channel_metadata
                    .iter()
                    .map(|(k, v)| k.len() + v.len() + 8)
                    .sum();
                64 + (t.name.len() + meta) as u64
            })
            .sum();
        let yaml = 2048 + 1024 * topics;
        let chunk_index = 128 + 10 * topics;
        let need =
            schemas + channels + 3 * yaml + (u64::from(self.chunks) + 1) * chunk_index + 32 * 1024;
        need.div_ceil(RESERVE_STEP).max(1) * RESERVE_STEP
    }

    fn release_reserve(&mut self) {
        if self.reserve.take().is_some() {
            if let Err(e) = std::fs::remove_file(&self.reserve_path) {
                log::warn!("removing {}: {e}", self.reserve_path.display());
            }
        }
    }

    /// A write to `file` failed with `error`: go back to the last chunk
    /// written, close the bag there and describe it all in one error. The
    /// writer accepts nothing after this.
    fn fail(&mut self, file: PathBuf, error: io::Error) -> BagError {
        let lost = self.count.saturating_sub(self.committed.count);
        self.count = self.committed.count;
        for (t, &n) in self.topics.iter_mut().zip(&self.committed.topic_counts) {
            t.count = n;
        }
        for t in self
            .topics
            .iter_mut()
            .skip(self.committed.topic_counts.len())
        {
            t.count = 0;
        }
        self.start_ns = self.committed.start_ns;
        self.end_ns = self.committed.end_ns;
        self.chunks = self.committed.chunks;
        let close_error = self.recover().err().map(Box::new);
        let err = BagError::WriteFailed {
            dir: self.dir.clone(),
            file,
            error,
            kept: self.count,
            lost,
            kept_until_ns: if self.count == 0 { 0 } else { self.end_ns },
            close_error,
        };
        self.failed = Some(err.to_string());
        err
    }

    /// Cut the MCAP file back to the last complete chunk and close it there;
    /// then write metadata.yaml. Frees the reserve first.
    fn recover(&mut self) -> Result<(), CloseError> {
        self.release_reserve();
        let Some(writer) = self.writer.take() else {
            return Err(CloseError::AlreadyClosed);
        };
        // into_inner hands back the sink without writing anything more.
        let mut sink = writer.into_inner().inner;
        let end = self.committed.pos;
        let file = self.mcap_path.clone();
        sink.set_len(end).map_err(|source| CloseError::Truncate {
            file: file.clone(),
            end,
            source,
        })?;
        let chunks = match scan_chunks(&mut sink, end) {
            Ok(c) => c,
            Err(e) => {
                // The error says the bag was closed; this detail is for debugging.
                log::debug!(
                    "{}: indexing the chunks kept failed ({e}); the summary has no chunk index",
                    file.display()
                );
                Vec::new()
            }
        };
        if let Err(summary_error) =
            write_tail(&mut sink, end, &self.closing_records(end, &chunks, true))
        {
            // The smallest valid ending: data end and a footer without summary.
            log::debug!(
                "{}: writing the summary after a failed write failed ({summary_error}); writing a footer only",
                file.display()
            );
            if let Err(source) = sink.set_len(end) {
                return Err(CloseError::CutAgain {
                    file,
                    summary_error,
                    source,
                });
            }
            write_tail(&mut sink, end, &self.closing_records(end, &[], false)).map_err(
                |source| CloseError::Footer {
                    file: file.clone(),
                    source,
                },
            )?;
        }
        self.write_metadata_yaml()
            .map_err(|e| CloseError::Metadata {
                file,
                source: Box::new(e),
            })
    }

    /// The records that end the file after its data at `end`: with `full`, the
    /// `rosbag2` metadata record, data end, summary (schemas, channels,
    /// statistics, `chunks` indexes, metadata index), summary offsets, footer;
    /// else data end and a footer without summary. CRCs are 0 (not computed,
    /// as the MCAP specification allows).
    fn closing_records(&self, end: u64, chunks: &[ChunkFound], full: bool) -> Vec<u8> {
        let mut b = Vec::with_capacity(16 * 1024);
        let mut metadata_at = None;
        if full {
            let yaml = self.metadata_yaml(false);
            let start = b.len();
            record(&mut b, 0x0C, |r| {
                put_str(r, "rosbag2");
                put_map(r, |m| {
                    put_str(m, "serialized_metadata");
                    put_str(m, &yaml);
                });
            });
            metadata_at = Some((end + start as u64, (b.len() - start) as u64));
        }
        record(&mut b, 0x0F, |r| put_u32(r, 0));
        let mut summary_start = 0;
        let mut offsets_start = 0;
        if full {
            summary_start = end + b.len() as u64;
            let mut groups: Vec<(u8, u64, u64)> = Vec::new();
            let mut group = |b: &mut Vec<u8>, op: u8, f: &mut dyn FnMut(&mut Vec<u8>)| {
                let s = b.len();
                f(b);
                if b.len() > s {
                    groups.push((op, end + s as u64, (b.len() - s) as u64));
                }
            };
            group(&mut b, 0x03, &mut |b: &mut Vec<u8>| {
                for s in &self.schema_entries {
                    record(b, 0x03, |r| {
                        put_u16(r, s.id);
                        put_str(r, &s.name);
                        put_str(r, "ros2msg");
                        put_u32(r, s.data.len() as u32);
                        r.extend_from_slice(&s.data);
                    });
                }
            });
            group(&mut b, 0x04, &mut |b: &mut Vec<u8>| {
                for t in &self.topics {
                    record(b, 0x04, |r| {
                        put_u16(r, t.channel_id);
                        put_u16(r, t.schema_id);
                        put_str(r, &t.name);
                        put_str(r, "cdr");
                        put_map(r, |m| {
                            for (k, v) in &t.channel_metadata {
                                put_str(m, k);
                                put_str(m, v);
                            }
                        });
                    });
                }
            });
            group(&mut b, 0x0B, &mut |b: &mut Vec<u8>| {
                record(b, 0x0B, |r| {
                    put_u64(r, self.count);
                    put_u16(r, self.schema_entries.len() as u16);
                    put_u32(r, self.topics.len() as u32);
                    put_u32(r, 0);
                    put_u32(r, 1);
                    put_u32(r, self.chunks);
                    let (s, e) = if self.count == 0 {
                        (0, 0)
                    } else {
                        (self.start_ns, self.end_ns)
                    };
                    put_u64(r, s);
                    put_u64(r, e);
                    put_map(r, |m| {
                        let mut counts: BTreeMap<u16, u64> = BTreeMap::new();
                        for t in self.topics.iter().filter(|t| t.count > 0) {
                            *counts.entry(t.channel_id).or_default() += t.count;
                        }
                        for (id, n) in counts {
                            put_u16(m, id);
                            put_u64(m, n);
                        }
                    });
                });
            });
            group(&mut b, 0x08, &mut |b: &mut Vec<u8>| {
                for c in chunks {
                    record(b, 0x08, |r| {
                        put_u64(r, c.start_time);
                        put_u64(r, c.end_time);
                        put_u64(r, c.offset);
                        put_u64(r, c.length);
                        put_map(r, |m| {
                            for (&id, &off) in &c.index_offsets {
                                put_u16(m, id);
                                put_u64(m, off);
                            }
                        });
                        put_u64(r, c.index_length);
                        put_str(r, &c.compression);
                        put_u64(r, c.compressed_size);
                        put_u64(r, c.uncompressed_size);
                    });
                }
            });
            group(&mut b, 0x0D, &mut |b: &mut Vec<u8>| {
                if let Some((offset, length)) = metadata_at {
                    record(b, 0x0D, |r| {
                        put_u64(r, offset);
                        put_u64(r, length);
                        put_str(r, "rosbag2");
                    });
                }
            });
            offsets_start = end + b.len() as u64;
            for (op, start, length) in groups {
                record(&mut b, 0x0E, |r| {
                    r.push(op);
                    put_u64(r, start);
                    put_u64(r, length);
                });
            }
        }
        record(&mut b, 0x02, |r| {
            put_u64(r, summary_start);
            put_u64(r, offsets_start);
            put_u32(r, 0);
        });
        b.extend_from_slice(mcap::MAGIC);
        b
    }

    fn write_metadata_yaml(&self) -> Result<(), BagError> {
        let meta_path = self.dir.join("metadata.yaml");
        let tmp = self.dir.join(".metadata.yaml.tmp");
        let r = std::fs::write(&tmp, self.metadata_yaml(true))
            .and_then(|()| std::fs::rename(&tmp, &meta_path));
        if r.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        r.map_err(|e| BagError::io(&meta_path, e))
    }

    fn metadata_yaml(&self, with_key: bool) -> String {
        use super::metadata::{
            BagMetadata, FileInformation, MetadataFile, Nanoseconds, NanosecondsSinceEpoch,
            TopicMetadata, TopicWithMessageCount,
        };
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
        let info = BagMetadata {
            version: 9,
            storage_identifier: "mcap".into(),
            duration: Nanoseconds {
                nanoseconds: duration,
            },
            starting_time: NanosecondsSinceEpoch {
                nanoseconds_since_epoch: start,
            },
            message_count: self.count,
            topics_with_message_count: self
                .topics
                .iter()
                .map(|t| TopicWithMessageCount {
                    topic_metadata: TopicMetadata {
                        name: t.name.clone(),
                        type_name: t.type_name.clone(),
                        serialization_format: "cdr".into(),
                        offered_qos_profiles: vec![(&t.qos).into()],
                        type_description_hash: t.type_hash.clone(),
                    },
                    message_count: t.count,
                })
                .collect(),
            compression_format: String::new(),
            compression_mode: String::new(),
            relative_file_paths: vec![file.clone()],
            files: vec![FileInformation {
                path: file,
                starting_time: NanosecondsSinceEpoch {
                    nanoseconds_since_epoch: start,
                },
                duration: Nanoseconds {
                    nanoseconds: duration,
                },
                message_count: self.count,
            }],
            custom_data: None,
            ros_distro: "jazzy".into(),
        };
        // Plain data (strings, integers, lists, maps): serialising cannot fail.
        let text = if with_key {
            serde_saphyr::to_string(&MetadataFile {
                rosbag2_bagfile_information: info,
            })
        } else {
            serde_saphyr::to_string(&info)
        };
        text.expect("bag metadata serialises to YAML")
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
        if let Some(msg) = &self.failed {
            return Err(BagError::Failed {
                path: self.mcap_path.clone(),
                message: msg.clone(),
            });
        }
        if self.writer.is_none() {
            return Err(BagError::Finished);
        }
        // The last chunk first: if it does not fit, the bag closes at the one before.
        self.commit(false)?;
        // Its space is for the summary and metadata.yaml.
        self.release_reserve();
        let path = self.mcap_path.clone();
        let inner = self.metadata_yaml(false);
        let mut meta = BTreeMap::new();
        meta.insert("serialized_metadata".to_string(), inner);
        let Some(writer) = self.writer.as_mut() else {
            return Err(BagError::Finished);
        };
        let r = writer
            .write_metadata(&mcap::records::Metadata {
                name: "rosbag2".into(),
                metadata: meta,
            })
            .and_then(|()| writer.finish().map(drop));
        if let Err(e) = r {
            // Everything up to the last chunk is in the file: close it there by hand.
            return Err(self.fail(path, io_of(e)));
        }
        let Some(writer) = self.writer.take() else {
            return Err(BagError::Finished);
        };
        let mut sink = writer.into_inner().inner;
        let synced = sink
            .flush()
            .and_then(|()| sink.sync_all())
            .map_err(|e| BagError::io(&path, e));
        drop(sink);
        // metadata.yaml is written even when syncing failed, so `ros2 bag
        // reindex` / `mcap recover` have something to start from.
        let w = self.write_metadata_yaml();
        synced?;
        w?;
        Ok(self.summary())
    }

    /// Write the summary, statistics and the `rosbag2` metadata record, close
    /// the MCAP file and write `metadata.yaml`.
    pub fn finish(mut self) -> Result<BagSummary, BagError> {
        self.close()
    }
}

impl<S: BagSink> Drop for BagWriter<S> {
    fn drop(&mut self) {
        if self.writer.is_some() && self.failed.is_none() {
            if let Err(e) = self.close() {
                log::error!(
                    "closing bag {}: {}",
                    self.dir.display(),
                    crate::error_chain(&e)
                );
            }
        }
    }
}

fn write_tail<S: BagSink>(sink: &mut S, end: u64, tail: &[u8]) -> io::Result<()> {
    sink.seek(SeekFrom::Start(end))?;
    sink.write_all(tail)?;
    sink.flush()?;
    sink.sync_all()
}

/// Append a record: opcode, little-endian u64 length, body.
fn record(b: &mut Vec<u8>, op: u8, body: impl FnOnce(&mut Vec<u8>)) {
    b.push(op);
    let at = b.len();
    b.extend_from_slice(&[0; 8]);
    body(b);
    let len = (b.len() - at - 8) as u64;
    b[at..at + 8].copy_from_slice(&len.to_le_bytes());
}

fn put_u16(b: &mut Vec<u8>, v: u16) {
    b.extend_from_slice(&v.to_le_bytes());
}

fn put_u32(b: &mut Vec<u8>, v: u32) {
    b.extend_from_slice(&v.to_le_bytes());
}

fn put_u64(b: &mut Vec<u8>, v: u64) {
    b.extend_from_slice(&v.to_le_bytes());
}

fn put_str(b: &mut Vec<u8>, s: &str) {
    put_u32(b, s.len() as u32);
    b.extend_from_slice(s.as_bytes());
}

/// An MCAP map: u32 byte length, then the entries `entries` appends.
fn put_map(b: &mut Vec<u8>, entries: impl FnOnce(&mut Vec<u8>)) {
    let at = b.len();
    put_u32(b, 0);
    entries(b);
    let len = (b.len() - at - 4) as u32;
    b[at..at + 4].copy_from_slice(&len.to_le_bytes());
}

/// The chunks (and their message indexes) of the first `end` bytes of an MCAP file, read
/// with the `mcap` crate's linear reader (chunks whole, not decompressed).
///
/// What the reader cannot do here is done around it: after a failed write the file ends
/// at its last complete chunk, with no data end, summary or footer, so the scan feeds it
/// the first `end` bytes only and does not expect the end magic; a record that runs past
/// them is an error (the bag is then closed without a chunk index). The reader yields
/// record bodies, not where they stand, so the offsets are counted here (1 opcode byte,
/// 8 length bytes, the body).
fn scan_chunks<R: Read + Seek>(r: &mut R, end: u64) -> io::Result<Vec<ChunkFound>> {
    use mcap::records::Record;
    use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
    r.seek(SeekFrom::Start(0))?;
    let mut input = r.take(end);
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_emit_chunks(true)
            .with_skip_end_magic(true)
            // no record is longer than the data kept: a corrupt length cannot allocate more
            .with_record_length_limit(usize::try_from(end).unwrap_or(usize::MAX)),
    );
    let mut out: Vec<ChunkFound> = Vec::new();
    let mut pos = mcap::MAGIC.len() as u64;
    while let Some(event) = reader.next_event() {
        match event.map_err(io_of)? {
            LinearReadEvent::ReadRequest(need) => {
                let n = input.read(reader.insert(need))?;
                reader.notify_read(n);
            }
            LinearReadEvent::Record { opcode, data } => {
                let next = pos + 9 + data.len() as u64;
                match mcap::parse_record(opcode, data).map_err(io_of)? {
                    Record::Chunk { header, .. } => out.push(ChunkFound {
                        start_time: header.message_start_time,
                        end_time: header.message_end_time,
                        offset: pos,
                        length: next - pos,
                        index_offsets: BTreeMap::new(),
                        index_length: 0,
                        compression: header.compression,
                        compressed_size: header.compressed_size,
                        uncompressed_size: header.uncompressed_size,
                    }),
                    Record::MessageIndex(index) => {
                        // the indexes that follow a chunk directly belong to it
                        if let Some(c) = out.last_mut() {
                            if c.offset + c.length + c.index_length == pos {
                                c.index_offsets.insert(index.channel_id, pos);
                                c.index_length += next - pos;
                            }
                        }
                    }
                    _ => {}
                }
                pos = next;
            }
        }
    }
    Ok(out)
}
