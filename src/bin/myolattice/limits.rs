//! Input limits of every subcommand: what a file or a flag may ask for before the work starts.
//!
//! Every limit has a `--max-…` flag (global: it may follow any subcommand) that lifts it. A
//! request beyond a limit is refused before anything is read or allocated, with a message that
//! names the limit and its flag.
//!
//! | limit | flag | default |
//! |---|---|---|
//! | size of any input file (model, config, CSV, params, muscles file) | `--max-input-mb` | 64 MB |
//! | control points of a model or of a fitted lattice | `--max-control-points` | 20 000 |
//! | lattice size per direction (`fit --lattice`) | `--max-lattice` | 64 |
//! | B-spline degree per direction | `--max-degree` | 7 |
//! | samples along a curve or fibre (`--samples` of measure, curves) | `--max-samples` | 10 000 |
//! | samples per direction of a sampled solid (`export --samples`) | `--max-grid-samples` | 128 |
//! | fibres (`measure --fibres`, `--render-fibres`) | `--max-fibres` | 100 000 |
//! | simulated time (`simulate --duration`) | `--max-duration` | 600 s |
//!
//! Only regular files are read (after following symlinks): a device, FIFO or directory given
//! as an input is refused.
//!
//! `fit` (src/bin/myolattice/fit.rs) calls [`check_file`] for its fibre CSV and
//! [`check_lattice`] for `--lattice` and the degrees before fitting.

use anyhow::{bail, Result};
use clap::Args;
use myolattice::model::MuscleModel;
use std::path::Path;
use std::sync::OnceLock;

/// The `--max-…` flags (global).
#[derive(Debug, Clone, Args)]
pub struct LimitArgs {
    /// Largest input file read, in MB (models, configs, CSVs, params and muscles files).
    #[arg(long, global = true, default_value_t = 64.0, value_name = "MB")]
    pub max_input_mb: f64,
    /// Most control points of a model or a fitted lattice.
    #[arg(long, global = true, default_value_t = 20_000, value_name = "N")]
    pub max_control_points: usize,
    /// Largest lattice size per direction (`fit --lattice`).
    #[arg(long, global = true, default_value_t = 64, value_name = "N")]
    pub max_lattice: usize,
    /// Highest B-spline degree per direction.
    #[arg(long, global = true, default_value_t = 7, value_name = "N")]
    pub max_degree: usize,
    /// Most samples along a curve or a fibre (`measure --samples`, `curves --samples`).
    #[arg(long, global = true, default_value_t = 10_000, value_name = "N")]
    pub max_samples: usize,
    /// Most samples per direction of a sampled solid (`export --samples`).
    #[arg(long, global = true, default_value_t = 128, value_name = "N")]
    pub max_grid_samples: usize,
    /// Most fibres (`measure --fibres`, `measure --render-fibres`).
    #[arg(long, global = true, default_value_t = 100_000, value_name = "N")]
    pub max_fibres: usize,
    /// Longest simulated time in seconds (`simulate --duration`).
    #[arg(long, global = true, default_value_t = 600.0, value_name = "SECONDS")]
    pub max_duration: f64,
}

impl Default for LimitArgs {
    fn default() -> Self {
        Self {
            max_input_mb: 64.0,
            max_control_points: 20_000,
            max_lattice: 64,
            max_degree: 7,
            max_samples: 10_000,
            max_grid_samples: 128,
            max_fibres: 100_000,
            max_duration: 600.0,
        }
    }
}

static LIMITS: OnceLock<LimitArgs> = OnceLock::new();

/// Installs the limits of this run (main, once).
pub fn set(l: LimitArgs) {
    let _ = LIMITS.set(l);
}

/// The limits of this run (the defaults if [`set`] was not called).
pub fn get() -> &'static LimitArgs {
    LIMITS.get_or_init(LimitArgs::default)
}

fn mb(bytes: u64) -> String {
    format!("{:.1} MB", bytes as f64 / 1e6)
}

/// Refuses anything but a regular file of at most `--max-input-mb` (`what`: e.g. "model").
pub fn check_file(path: &Path, what: &str) -> Result<()> {
    let meta = std::fs::metadata(path)
        .map_err(|e| anyhow::anyhow!("cannot read {what} {}: {e}", path.display()))?;
    if !meta.is_file() {
        let kind = if meta.is_dir() {
            "a directory"
        } else {
            use std::os::unix::fs::FileTypeExt;
            let t = meta.file_type();
            if t.is_char_device() || t.is_block_device() {
                "a device"
            } else if t.is_fifo() {
                "a FIFO"
            } else if t.is_socket() {
                "a socket"
            } else {
                "not a regular file"
            }
        };
        bail!(
            "{what} {} is {kind}: only regular files are read",
            path.display()
        );
    }
    let max = get().max_input_mb;
    if (meta.len() as f64) > max * 1e6 {
        bail!(
            "{what} {} is {}, over the input size limit of {max} MB (--max-input-mb lifts it)",
            path.display(),
            mb(meta.len())
        );
    }
    Ok(())
}

/// Refuses `value > limit` for `what`, naming `flag`.
pub fn check_count(what: &str, value: usize, limit: usize, flag: &str) -> Result<()> {
    if value > limit {
        bail!("{what} is {value}, over the limit of {limit} ({flag} lifts it)");
    }
    Ok(())
}

/// Checks a lattice of `sizes` control points per direction and `degrees`: each size at most
/// `--max-lattice`, their product at most `--max-control-points`, each degree at most
/// `--max-degree`. For `fit --lattice` (before any allocation).
pub fn check_lattice(sizes: [usize; 3], degrees: [usize; 3]) -> Result<()> {
    let l = get();
    for (d, &n) in ["u", "v", "w"].iter().zip(&sizes) {
        check_count(
            &format!("lattice size in {d}"),
            n,
            l.max_lattice,
            "--max-lattice",
        )?;
    }
    let total = sizes
        .iter()
        .try_fold(1usize, |a, &n| a.checked_mul(n))
        .unwrap_or(usize::MAX);
    check_count(
        "number of control points",
        total,
        l.max_control_points,
        "--max-control-points",
    )?;
    for (d, &p) in ["u", "v", "w"].iter().zip(&degrees) {
        check_count(&format!("degree in {d}"), p, l.max_degree, "--max-degree")?;
    }
    Ok(())
}

/// Loads a model after [`check_file`], then checks its lattice with [`check_lattice`].
pub fn load_model(path: &Path) -> Result<MuscleModel> {
    check_file(path, "model")?;
    let model = MuscleModel::load(path)?;
    let degrees = model.solid.degrees();
    check_lattice(model.solid.size(), degrees)
        .map_err(|e| anyhow::anyhow!("model {}: {e}", path.display()))?;
    Ok(model)
}

/// Reads a text file after [`check_file`].
pub fn read_text(path: &Path, what: &str) -> Result<String> {
    check_file(path, what)?;
    std::fs::read_to_string(path)
        .map_err(|e| anyhow::anyhow!("cannot read {what} {}: {e}", path.display()))
}

/// Opens a CSV file with a header row (fields trimmed) after [`check_file`]; returns the
/// reader and the header. Errors name the file.
pub fn open_csv(
    path: &Path,
    what: &str,
) -> Result<(csv::Reader<std::fs::File>, csv::StringRecord)> {
    use anyhow::Context as _;
    check_file(path, what)?;
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .with_context(|| format!("cannot open {}", path.display()))?;
    let headers = rdr
        .headers()
        .with_context(|| format!("{}: cannot read header", path.display()))?
        .clone();
    Ok((rdr, headers))
}

/// Refuses a simulated `duration` (s) beyond `--max-duration`.
pub fn check_duration(duration: f64) -> Result<()> {
    let max = get().max_duration;
    if duration > max {
        bail!("--duration {duration} s is over the limit of {max} s (--max-duration lifts it)");
    }
    Ok(())
}

/// Free bytes on the file system holding `dir` (None if unknown).
pub fn free_bytes(dir: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
    let mut s: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: `c` is a valid NUL-terminated path and `s` a valid out-pointer.
    let r = unsafe { libc::statvfs(c.as_ptr(), &mut s) };
    if r != 0 {
        return None;
    }
    Some(s.f_bavail as u64 * s.f_frsize as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_caps_name_their_flags() {
        assert!(check_lattice([8, 6, 6], [3, 3, 3]).is_ok());
        let e = check_lattice([4_294_967_296, 2, 2], [3, 3, 3]).unwrap_err();
        assert!(e.to_string().contains("--max-lattice"), "{e}");
        let e = check_lattice([60, 60, 60], [3, 3, 3]).unwrap_err();
        assert!(e.to_string().contains("--max-control-points"), "{e}");
        let e = check_lattice([8, 6, 6], [3, 30, 3]).unwrap_err();
        assert!(e.to_string().contains("--max-degree"), "{e}");
    }

    #[test]
    fn only_regular_files() {
        let e = check_file(Path::new("/dev/zero"), "model").unwrap_err();
        assert!(e.to_string().contains("a device"), "{e}");
        let e = check_file(Path::new("/"), "model").unwrap_err();
        assert!(e.to_string().contains("a directory"), "{e}");
    }
}
