//! Reading input files with limits: only regular files, up to a size cap.
//!
//! A symlink to `/dev/zero`, a FIFO or a directory given as a model, config, params or
//! muscles file would otherwise be read until memory runs out (or block forever).

use std::io;
use std::path::Path;

/// Largest input file the node (and the EMG reader) reads: 64 MB. The bundled models are
/// about 30 kB; a digitized fibre set of 10⁵ points is about 10 MB.
pub const MAX_INPUT_BYTES: u64 = 64_000_000;

/// Checks that `path` is a regular file (after following symlinks) of at most `max` bytes;
/// returns its size.
///
/// # Failures
/// An [`io::Error`] (kind `InvalidInput` for a non-regular file or one over the cap) whose
/// message says what is wrong.
///
/// # Examples
/// ```
/// use myolattice::io::files::check_regular_file;
/// assert!(check_regular_file(std::path::Path::new("/dev/zero"), 1 << 20).is_err());
/// assert!(check_regular_file(std::path::Path::new("Cargo.toml"), 1 << 20).is_ok());
/// assert!(check_regular_file(std::path::Path::new("Cargo.toml"), 10).is_err());
/// ```
pub fn check_regular_file(path: &Path, max: u64) -> io::Result<u64> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        let kind = if meta.is_dir() {
            "a directory"
        } else {
            "not a regular file (a device, FIFO or socket)"
        };
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{kind}: only regular files are read"),
        ));
    }
    if meta.len() > max {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!(
                "{:.1} MB, over the input size limit of {:.1} MB",
                meta.len() as f64 / 1e6,
                max as f64 / 1e6
            ),
        ));
    }
    Ok(meta.len())
}

/// [`check_regular_file`] with [`MAX_INPUT_BYTES`], then the whole file as text.
///
/// # Failures
/// As [`check_regular_file`], or the read's own error.
///
/// # Examples
/// ```
/// use myolattice::io::files::read_text;
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("note.txt");
/// std::fs::write(&path, "u runs along the fibres\n").unwrap();
/// // a round trip of what was written
/// assert_eq!(read_text(&path).unwrap(), "u runs along the fibres\n");
/// // a directory is refused with InvalidInput, not read
/// let err = read_text(dir.path()).unwrap_err();
/// assert_eq!(err.kind(), std::io::ErrorKind::InvalidInput);
/// assert!(err.to_string().contains("a directory"));
/// ```
pub fn read_text(path: &Path) -> io::Result<String> {
    check_regular_file(path, MAX_INPUT_BYTES)?;
    std::fs::read_to_string(path)
}
