//! `eval`, `volume` and `export`.
use anyhow::{bail, Context, Result};
use clap::Args;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Arguments of `myolattice eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Model file (.yaml/.yml or .json).
    pub model: PathBuf,
    /// CSV with header `u,v,w` (parameters in [0,1]).
    #[arg(long)]
    pub params: PathBuf,
    /// Output CSV (default: standard output).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

/// Arguments of `myolattice volume`.
#[derive(Debug, Args)]
pub struct VolumeArgs {
    /// Model file (.yaml/.yml or .json).
    pub model: PathBuf,
}

/// Arguments of `myolattice export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// Model file (.yaml/.yml or .json).
    pub model: PathBuf,
    /// Output stem: writes STEM_lattice.vtk (control lattice) and STEM_solid.vts (sampled solid with det J).
    #[arg(long)]
    pub vtk: PathBuf,
    /// Samples per direction of the solid.
    #[arg(long, default_value_t = 16)]
    pub samples: usize,
}

/// Reads `u,v,w` rows; errors name the file, row and column.
fn read_params(path: &Path) -> Result<Vec<[f64; 3]>> {
    let (mut rdr, headers) = crate::limits::open_csv(path, "params CSV")?;
    let mut cols = [0usize; 3];
    for (c, name) in ["u", "v", "w"].iter().enumerate() {
        cols[c] = headers.iter().position(|h| h == *name).with_context(|| {
            format!(
                "{}: missing column `{name}` (header must contain u,v,w; got `{}`)",
                path.display(),
                headers.iter().collect::<Vec<_>>().join(",")
            )
        })?;
    }
    let mut out = Vec::new();
    for (r, rec) in rdr.records().enumerate() {
        let row = r + 2; // 1-based, after the header
        let rec = rec.with_context(|| format!("{}: row {row}: malformed CSV", path.display()))?;
        let mut p = [0.0; 3];
        for (c, name) in ["u", "v", "w"].iter().enumerate() {
            let text = rec.get(cols[c]).with_context(|| {
                format!("{}: row {row}: missing field `{name}`", path.display())
            })?;
            let v: f64 = text.parse().with_context(|| {
                format!(
                    "{}: row {row}, column `{name}`: `{text}` is not a number",
                    path.display()
                )
            })?;
            if !(0.0..=1.0).contains(&v) {
                bail!(
                    "{}: row {row}, column `{name}`: {v} is outside the parameter domain [0, 1]",
                    path.display()
                );
            }
            p[c] = v;
        }
        out.push(p);
    }
    Ok(out)
}

/// Runs `myolattice eval`.
pub fn run_eval(a: EvalArgs) -> Result<()> {
    let model = crate::limits::load_model(&a.model)?;
    let params = read_params(&a.params)?;
    let mut out: Box<dyn Write> = match &a.output {
        Some(p) => Box::new(std::io::BufWriter::new(
            std::fs::File::create(p).with_context(|| format!("cannot create {}", p.display()))?,
        )),
        None => Box::new(std::io::BufWriter::new(std::io::stdout().lock())),
    };
    writeln!(
        out,
        "u,v,w,x,y,z,dx_du,dx_dv,dx_dw,dy_du,dy_dv,dy_dw,dz_du,dz_dv,dz_dw"
    )?;
    let mut results = vec![Default::default(); params.len()];
    model.solid.eval_batch(&params, &mut results);
    for (p, (x, j)) in params.iter().zip(&results) {
        write!(
            out,
            "{},{},{},{:.17e},{:.17e},{:.17e}",
            p[0], p[1], p[2], x.x, x.y, x.z
        )?;
        for r in 0..3 {
            for c in 0..3 {
                write!(out, ",{:.17e}", j[(r, c)])?;
            }
        }
        writeln!(out)?;
    }
    out.flush()?;
    Ok(())
}

/// Runs `myolattice volume`.
pub fn run_volume(a: VolumeArgs) -> Result<()> {
    let model = crate::limits::load_model(&a.model)?;
    println!("{:.12e}", model.solid.volume());
    Ok(())
}

/// Runs `myolattice export`.
pub fn run_export(a: ExportArgs) -> Result<()> {
    if a.samples < 2 {
        bail!("--samples must be at least 2, got {}", a.samples);
    }
    let l = crate::limits::get();
    crate::limits::check_count(
        "--samples (per direction of the solid)",
        a.samples,
        l.max_grid_samples,
        "--max-grid-samples",
    )?;
    let model = crate::limits::load_model(&a.model)?;
    let stem = a.vtk.to_string_lossy().to_string();
    let lattice = PathBuf::from(format!("{stem}_lattice.vtk"));
    let solid = PathBuf::from(format!("{stem}_solid.vts"));
    if let Some(dir) = lattice.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    myolattice::export::write_lattice_vtk(&model.solid, &lattice)?;
    myolattice::export::write_solid_vtk(&model.solid, [a.samples; 3], &solid)?;
    println!("wrote {} and {}", lattice.display(), solid.display());
    Ok(())
}
