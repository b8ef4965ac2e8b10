//! Bag write failures: an unwritable output path is a clear error before
//! anything is written; a failed write (disk full, I/O error) is a clear error
//! naming the bag, the file and the OS error, and the bag keeps its complete
//! chunks as a valid, readable bag whose metadata counts what was kept.
//!
//! * Library level, with injected sinks ([`BagWriter::create_with_sink`]): a
//!   quota sink that runs out of space like a file system, one that fails with
//!   EIO, one whose truncation fails too.
//! * Binary level, on real full file systems: `myolattice simulate --bag` on a
//!   small tmpfs in a private mount namespace (`unshare --mount`; skipped with
//!   a message where that is not permitted), and on a read-only tmpfs.

#[path = "support/require.rs"]
mod require;

use std::fs::File;
use std::io::{self, Read, Seek, SeekFrom, Write};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use myolattice::bag::{BagError, BagReader, BagSink, BagWriter, Qos, TopicId, RESERVE_FILE};
use myolattice::interfaces::myolattice::MuscleState;
use myolattice::interfaces::std_msgs::Float64MultiArray;

const BIN: &str = env!("CARGO_BIN_EXE_myolattice");
const ENOSPC: i32 = 28;
const EIO: i32 = 5;

/// A file with a size limit (like a small file system: writes past it are cut
/// short, then fail with ENOSPC), optionally failing with EIO past a position,
/// and optionally failing `set_len`.
struct QuotaFile {
    file: File,
    pos: u64,
    limit: Arc<AtomicU64>,
    eio_from: Option<u64>,
    fail_set_len: bool,
}

impl QuotaFile {
    fn open(path: &Path, limit: Arc<AtomicU64>) -> io::Result<Self> {
        Ok(Self {
            file: File::options()
                .read(true)
                .write(true)
                .create(true)
                .truncate(true)
                .open(path)?,
            pos: 0,
            limit,
            eio_from: None,
            fail_set_len: false,
        })
    }
}

impl Write for QuotaFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if let Some(at) = self.eio_from {
            if self.pos + buf.len() as u64 > at {
                return Err(io::Error::from_raw_os_error(EIO));
            }
        }
        let room = self.limit.load(Ordering::SeqCst).saturating_sub(self.pos);
        let n = (buf.len() as u64).min(room) as usize;
        if n == 0 && !buf.is_empty() {
            return Err(io::Error::from_raw_os_error(ENOSPC));
        }
        let n = self.file.write(&buf[..n])?;
        self.pos += n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.file.flush()
    }
}

impl Read for QuotaFile {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.file.read(buf)?;
        self.pos += n as u64;
        Ok(n)
    }
}

impl Seek for QuotaFile {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.pos = self.file.seek(pos)?;
        Ok(self.pos)
    }
}

impl BagSink for QuotaFile {
    fn set_len(&mut self, len: u64) -> io::Result<()> {
        if self.fail_set_len {
            return Err(io::Error::from_raw_os_error(EIO));
        }
        self.file.set_len(len)
    }

    fn sync_all(&mut self) -> io::Result<()> {
        self.file.sync_all()
    }
}

/// Two topics, as a recorder has them.
fn topics<S: BagSink>(w: &mut BagWriter<S>) -> (TopicId, TopicId) {
    let a = w
        .add_topic_for::<Float64MultiArray>("/block", &Qos::sensor_data())
        .unwrap();
    let b = w
        .add_topic_for::<MuscleState>("/muscle_state", &Qos::sensor_data())
        .unwrap();
    (a, b)
}

/// Message `i`: a 1 KiB block, and every 4th a muscle state.
fn write_msg<S: BagSink>(
    w: &mut BagWriter<S>,
    (a, b): (TopicId, TopicId),
    i: u64,
) -> Result<(), BagError> {
    let t = 1_000_000 * (i + 1);
    if i % 4 == 3 {
        let m = MuscleState {
            step: i,
            time: t as f64 * 1e-9,
            ..Default::default()
        };
        w.write(b, t, &m)
    } else {
        let m = Float64MultiArray {
            data: (0..128).map(|k| (i * 128 + k) as f64).collect(),
            ..Default::default()
        };
        w.write(a, t, &m)
    }
}

/// Write messages until a write fails; the failing index and its error.
fn fill<S: BagSink>(w: &mut BagWriter<S>, t: (TopicId, TopicId), from: u64) -> (u64, BagError) {
    for i in from..from + 100_000 {
        if let Err(e) = write_msg(w, t, i) {
            return (i, e);
        }
    }
    panic!("no write failed");
}

fn metadata_count(dir: &Path) -> u64 {
    let text = std::fs::read_to_string(dir.join("metadata.yaml")).expect("metadata.yaml");
    let v: serde_json::Value = serde_saphyr::from_str(&text).expect("metadata.yaml parses");
    v["rosbag2_bagfile_information"]["message_count"]
        .as_u64()
        .expect("message_count")
}

/// Messages our reader finds (every topic), checked against metadata.yaml,
/// the MCAP statistics and, when there is a summary, its chunk indexes.
fn check_kept(dir: &Path, mcap: &Path) -> u64 {
    let r = BagReader::open(dir).expect("the kept bag opens");
    let topics = r.topics().expect("topics");
    let n: u64 = topics.iter().map(|t| t.count).sum();
    let blocks: Vec<(u64, Float64MultiArray)> = r.decode("/block").unwrap_or_default();
    for (k, (t, m)) in blocks.iter().enumerate() {
        let i = t / 1_000_000 - 1;
        assert_eq!(m.data.len(), 128, "block {k}");
        assert_eq!(m.data[5], (i * 128 + 5) as f64, "block {k}");
    }
    assert_eq!(metadata_count(dir), n, "metadata.yaml counts what was kept");
    let bytes = std::fs::read(mcap).unwrap();
    assert!(bytes.ends_with(mcap::MAGIC), "closed with the end magic");
    if let Some(summary) = mcap::Summary::read(&bytes).expect("summary parses") {
        let stats = summary.stats.clone().expect("statistics");
        assert_eq!(stats.message_count, n);
        // The chunk indexes lead to every message, and the message indexes agree.
        let mut via_index = 0;
        for ci in &summary.chunk_indexes {
            via_index += summary.stream_chunk(&bytes, ci).unwrap().count() as u64;
            let idx = summary.read_message_indexes(&bytes, ci).unwrap();
            for entries in idx.values() {
                for e in entries {
                    let m = summary.seek_message(&bytes, ci, e).unwrap();
                    assert_eq!(m.log_time, e.log_time);
                }
            }
        }
        assert_eq!(via_index, n, "messages through the chunk indexes");
        assert_eq!(stats.chunk_count as usize, summary.chunk_indexes.len());
    }
    assert!(!dir.join(RESERVE_FILE).exists(), "reserve file removed");
    n
}

#[test]
fn full_disk_keeps_the_complete_chunks() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("full");
    let limit = Arc::new(AtomicU64::new(700_000));
    let l = Arc::clone(&limit);
    let mut w = BagWriter::create_with_sink(&dir, |p| QuotaFile::open(p, l)).unwrap();
    assert!(dir.join(RESERVE_FILE).exists(), "space kept for closing");
    let t = topics(&mut w);
    let (i, e) = fill(&mut w, t, 0);
    let text = e.to_string();
    println!("{text}");
    let BagError::WriteFailed {
        kept,
        lost,
        ref error,
        ref close_error,
        ..
    } = e
    else {
        panic!("expected WriteFailed, got {e:?}");
    };
    assert_eq!(error.raw_os_error(), Some(ENOSPC));
    assert!(close_error.is_none(), "{text}");
    assert!(kept > 0 && lost > 0 && kept + lost == i + 1, "{text}");
    let mcap_path = dir.join("full_0.mcap");
    assert!(
        text.contains(&format!("bag {}", dir.display()))
            && text.contains(&mcap_path.display().to_string())
            && text.contains("No space left on device (os error 28)")
            && text.contains(&format!("closed with the {kept} messages")),
        "{text}"
    );
    assert!(!text.contains('\n'));
    assert_eq!(w.message_count(), kept);
    // Nothing more goes in; finishing and dropping report and do not touch the file.
    let again = write_msg(&mut w, t, i + 1).unwrap_err().to_string();
    assert!(again.contains("earlier error"), "{again}");
    let before = std::fs::read(&mcap_path).unwrap();
    assert!(w.finish().is_err());
    assert_eq!(std::fs::read(&mcap_path).unwrap(), before);
    assert!(before.len() as u64 <= limit.load(Ordering::SeqCst));
    assert_eq!(check_kept(&dir, &mcap_path), kept);

    // The same messages, finished normally: the recovered file is the same
    // bag (data section byte for byte, same summary content).
    let ref_dir = tmp.path().join("full_ref");
    let mut r = BagWriter::create(&ref_dir).unwrap();
    let t = topics(&mut r);
    for i in 0..kept {
        write_msg(&mut r, t, i).unwrap();
    }
    r.finish().unwrap();
    let reference = std::fs::read(ref_dir.join("full_ref_0.mcap")).unwrap();
    let (a, b) = (
        mcap::Summary::read(&before).unwrap().unwrap(),
        mcap::Summary::read(&reference).unwrap().unwrap(),
    );
    assert_eq!(a.stats, b.stats);
    assert_eq!(a.chunk_indexes, b.chunk_indexes);
    assert_eq!(a.channels, b.channels);
    assert_eq!(a.schemas, b.schemas);
    let data_end = a
        .chunk_indexes
        .last()
        .map(|c| (c.chunk_start_offset + c.chunk_length + c.message_index_length) as usize);
    let data_end = data_end.expect("chunks kept");
    assert_eq!(before[..data_end], reference[..data_end]);
}

#[test]
fn io_error_in_a_later_chunk() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("eio");
    let limit = Arc::new(AtomicU64::new(u64::MAX));
    let mut w = BagWriter::create_with_sink(&dir, |p| {
        let mut f = QuotaFile::open(p, limit)?;
        f.eio_from = Some(1_200_000);
        Ok(f)
    })
    .unwrap();
    let t = topics(&mut w);
    let (_, e) = fill(&mut w, t, 0);
    let text = e.to_string();
    assert!(
        text.contains("Input/output error (os error 5)") && text.contains("eio_0.mcap"),
        "{text}"
    );
    let BagError::WriteFailed { kept, .. } = e else {
        panic!("{e:?}");
    };
    // At least four chunks of ~256 KiB fit below 1.2 MB.
    assert!(kept > 800, "{text}");
    assert_eq!(check_kept(&dir, &dir.join("eio_0.mcap")), kept);
}

#[test]
fn no_room_for_the_summary_leaves_a_footer_only_bag() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("tight");
    let limit = Arc::new(AtomicU64::new(u64::MAX));
    let l = Arc::clone(&limit);
    let mut w = BagWriter::create_with_sink(&dir, |p| QuotaFile::open(p, l)).unwrap();
    let t = topics(&mut w);
    for i in 0..300 {
        write_msg(&mut w, t, i).unwrap();
    }
    w.flush().unwrap();
    let kept = w.committed_message_count();
    assert_eq!(kept, 300);
    // 100 bytes left after the data: enough for data end + footer (50 bytes), not for a summary.
    let size = std::fs::metadata(dir.join("tight_0.mcap")).unwrap().len();
    limit.store(size + 100, Ordering::SeqCst);
    let (_, e) = fill(&mut w, t, 300);
    let BagError::WriteFailed {
        kept: k,
        ref close_error,
        ..
    } = e
    else {
        panic!("{e:?}");
    };
    assert_eq!(k, kept);
    assert!(close_error.is_none(), "{e}");
    let mcap_path = dir.join("tight_0.mcap");
    let bytes = std::fs::read(&mcap_path).unwrap();
    assert!(mcap::Summary::read(&bytes).unwrap().is_none(), "no summary");
    assert_eq!(check_kept(&dir, &mcap_path), kept);
}

#[test]
fn failure_to_close_is_reported_too() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("broken");
    let limit = Arc::new(AtomicU64::new(400_000));
    let mut w = BagWriter::create_with_sink(&dir, |p| {
        let mut f = QuotaFile::open(p, limit)?;
        f.fail_set_len = true;
        Ok(f)
    })
    .unwrap();
    let t = topics(&mut w);
    let (_, e) = fill(&mut w, t, 0);
    let text = e.to_string();
    assert!(
        text.contains("No space left on device")
            && text.contains("closing the bag after it failed too")
            && text.contains("Input/output error")
            && text.contains("mcap recover"),
        "{text}"
    );
    assert!(matches!(
        e,
        BagError::WriteFailed {
            close_error: Some(_),
            ..
        }
    ));
    drop(w); // no panic, no second attempt
}

#[test]
fn no_space_at_creation_leaves_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("new");
    let limit = Arc::new(AtomicU64::new(4));
    let err = BagWriter::create_with_sink(&dir, |p| QuotaFile::open(p, limit)).unwrap_err();
    // the message names the file, its source the OS error
    let text = myolattice::error_chain(&err);
    assert!(
        text.contains("new_0.mcap") && text.contains("No space left on device"),
        "{text}"
    );
    assert!(!dir.exists(), "the folder it made is removed again");
}

#[test]
fn unwritable_paths_are_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    // A file in the way (ENOTDIR; chmod would not stop root).
    let file = tmp.path().join("file");
    std::fs::write(&file, "keep").unwrap();
    let err = myolattice::error_chain(&BagWriter::create(file.join("bag")).unwrap_err());
    assert!(
        err.contains(&file.display().to_string()) && err.contains("Not a directory"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep");
    // The file itself as the bag folder.
    let err = myolattice::error_chain(&BagWriter::create(&file).unwrap_err());
    assert!(
        err.starts_with(&file.display().to_string()) && err.contains("Not a directory"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep");
    // procfs refuses new files.
    let err = BagWriter::create("/proc/self/myolattice-bag")
        .unwrap_err()
        .to_string();
    assert!(err.starts_with("/proc/self/myolattice-bag"), "{err}");
}

/// Run a command with a bounded wait (killed after `limit`).
fn run_bounded(cmd: &mut Command, limit: Duration) -> Output {
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    // Drain the pipes on threads so a chatty child cannot block.
    let mut out = child.stdout.take().unwrap();
    let mut err = child.stderr.take().unwrap();
    let t_out = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = out.read_to_end(&mut v);
        v
    });
    let t_err = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = err.read_to_end(&mut v);
        v
    });
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{cmd:?} did not finish within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Output {
        status,
        stdout: t_out.join().unwrap(),
        stderr: t_err.join().unwrap(),
    }
}

fn sh_quote(p: &Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', "'\\''"))
}

/// Whether this process may mount a private tmpfs (`unshare --mount`, root).
fn can_mount(tmp: &Path) -> bool {
    let m = tmp.join("probe");
    std::fs::create_dir_all(&m).unwrap();
    let script = format!("mount -t tmpfs -o size=64k tmpfs {}", sh_quote(&m));
    let out = Command::new("timeout")
        .args(["-k", "5", "30", "unshare", "--mount", "sh", "-c", &script])
        .output();
    match out {
        Ok(o) if o.status.success() => true,
        Ok(o) => {
            require::missing(
                "bag fault test",
                &format!(
                    "cannot mount a private tmpfs (unshare --mount): {}",
                    String::from_utf8_lossy(&o.stderr).trim()
                ),
            );
            false
        }
        Err(e) => {
            require::missing(
                "bag fault test",
                &format!("unshare/timeout not available: {e}"),
            );
            false
        }
    }
}

/// `myolattice simulate … --bag MNT/bag` on a tmpfs mounted with `mount_opts`
/// at MNT in a private mount namespace; the bag (if any) is copied to
/// `tmp/kept` before the namespace goes. Exit status and output of simulate. It passes
/// `--force` to get past the up-front disk estimate, so the write errors themselves are tested.
fn simulate_on_tmpfs(tmp: &Path, mount_opts: &str, duration: &str) -> Output {
    let mnt = tmp.join("mnt");
    let kept = tmp.join("kept");
    let out = tmp.join("out");
    std::fs::create_dir_all(&mnt).unwrap();
    std::fs::create_dir_all(&kept).unwrap();
    let script = format!(
        "mount -t tmpfs -o {mount_opts} tmpfs {m} || exit 90\n\
         timeout -k 5 240 {bin} simulate --constant 0.5 --duration {duration} --lattice-every 0 --force -o {o} --bag {m}/bag\n\
         rc=$?\n\
         if [ -d {m}/bag ]; then cp -a {m}/bag {k}/ || exit 91; fi\n\
         exit $rc",
        m = sh_quote(&mnt),
        k = sh_quote(&kept),
        o = sh_quote(&out),
        bin = sh_quote(Path::new(BIN)),
    );
    run_bounded(
        Command::new("unshare").args(["--mount", "sh", "-c", &script]),
        Duration::from_secs(300),
    )
}

#[test]
fn simulate_on_a_full_disk_stops_with_a_clear_error_and_a_valid_bag() {
    let tmp = tempfile::tempdir().unwrap();
    if !can_mount(tmp.path()) {
        return;
    }
    // 1.5 MiB: a few chunks of ~256 KiB, then no space.
    let o = simulate_on_tmpfs(tmp.path(), "size=1536k", "2");
    let stderr = String::from_utf8_lossy(&o.stderr);
    let code = o.status.code();
    assert!(
        !matches!(code, Some(0 | 90 | 91 | 124 | 137) | None),
        "exit {code:?}\n{stderr}"
    );
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    let last = *lines.last().expect("an error message");
    println!("{last}");
    assert!(
        !stderr.contains("panicked") && !stderr.contains("backtrace"),
        "{stderr}"
    );
    let mnt = tmp.path().join("mnt");
    assert!(
        last.starts_with(&format!("error: bag {}/bag: writing {}/bag/bag_0.mcap failed: No space left on device (os error 28); the bag was closed with the ", mnt.display(), mnt.display())),
        "{stderr}"
    );
    let bag = tmp.path().join("kept").join("bag");
    let n = check_kept(&bag, &bag.join("bag_0.mcap"));
    assert!(n > 0);
    assert!(
        last.contains(&format!("closed with the {n} messages")),
        "{last}"
    );
    // Every step recorded has all its topics, the latest one possibly cut.
    let r = BagReader::open(&bag).unwrap();
    let ms: Vec<(u64, myolattice::interfaces::myolattice::MuscleState)> =
        r.decode("/muscle_state").unwrap();
    assert!(!ms.is_empty());
    for w in ms.windows(2) {
        assert!(w[0].0 < w[1].0);
    }
    // The CSV outputs (on another disk) are complete up to where the run stopped.
    let csv = std::fs::read_to_string(tmp.path().join("out").join("state.csv")).unwrap();
    assert!(csv.lines().count() as u64 > ms.len() as u64);
}

#[test]
fn simulate_on_a_read_only_disk_fails_before_writing() {
    let tmp = tempfile::tempdir().unwrap();
    if !can_mount(tmp.path()) {
        return;
    }
    let out = tmp.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("state.csv"), "keep").unwrap();
    let o = simulate_on_tmpfs(tmp.path(), "ro,size=64k", "0.01");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    let mnt = tmp.path().join("mnt");
    assert!(
        stderr.trim_end().lines().count() == 1
            && stderr.contains(&format!("cannot create bag {}/bag", mnt.display()))
            && stderr.contains("Read-only file system"),
        "{stderr}"
    );
    // Nothing was simulated or overwritten.
    assert_eq!(
        std::fs::read_to_string(out.join("state.csv")).unwrap(),
        "keep"
    );
    assert!(!tmp.path().join("kept").join("bag").exists());
}

#[test]
fn simulate_with_a_file_in_the_way_fails_before_writing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let file = tmp.path().join("file");
    std::fs::write(&file, "x").unwrap();
    let o = run_bounded(
        Command::new(BIN)
            .args(["simulate", "--constant", "0.5", "--duration", "0.01", "-o"])
            .arg(&out)
            .arg("--bag")
            .arg(file.join("bag")),
        Duration::from_secs(120),
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.trim_end().lines().count() == 1
            && stderr.contains(&format!("cannot create bag {}/bag", file.display()))
            && stderr.contains("Not a directory"),
        "{stderr}"
    );
    assert!(!out.join("state.csv").exists(), "nothing written");
}
