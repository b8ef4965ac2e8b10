//! `myolattice fit`: fit a B-spline solid to a digitized fibre set.
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use myolattice::architecture::{fit_fibre_set, FibreSet, LengthUnit};
use myolattice::model::{Face, MuscleModel};

/// Arguments of `myolattice fit`.
#[derive(Debug, Args)]
pub struct FitArgs {
    /// Fibre CSV: header `layer,fibre,point,x,y,z` and optional `region`; rows in any order.
    pub fibres: PathBuf,
    /// Lattice size NUxNVxNW (control points along fibres, across fibres, across layers).
    #[arg(long, default_value = "6x6x10", value_parser = parse_lattice)]
    pub lattice: [usize; 3],
    /// B-spline degree (all directions).
    #[arg(long, default_value_t = 3)]
    pub degree: usize,
    /// Output model file (.yaml/.yml or .json).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Unit of the coordinates in the CSV: m (default) or mm.
    #[arg(long, default_value = "m")]
    pub units: LengthUnit,
    /// Region to fit when the file holds several (default: the only one).
    #[arg(long)]
    pub region: Option<String>,
    /// Model name (default: the file stem of the output).
    #[arg(long)]
    pub name: Option<String>,
    /// Faces carrying an aponeurosis, comma-separated (U0,U1,V0,V1,W0,W1), or `none`.
    #[arg(long, default_value = "U0,U1", value_parser = parse_faces)]
    pub aponeuroses: Faces,
    /// Also write the fit report (errors, conditioning, volume) as JSON here.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// A list of faces (clap value).
#[derive(Debug, Clone)]
pub struct Faces(pub Vec<Face>);

fn parse_lattice(s: &str) -> Result<[usize; 3], String> {
    let parts: Vec<&str> = s.split(['x', 'X', ',']).collect();
    if parts.len() != 3 {
        return Err(format!("expected NUxNVxNW, e.g. 6x6x10, got '{s}'"));
    }
    let mut out = [0; 3];
    for (i, p) in parts.iter().enumerate() {
        out[i] = p
            .trim()
            .parse()
            .map_err(|_| format!("'{p}' in '{s}' is not a positive integer"))?;
        if out[i] < 2 {
            return Err(format!(
                "lattice size {} along {} must be at least 2",
                out[i],
                ['u', 'v', 'w'][i]
            ));
        }
    }
    Ok(out)
}

fn parse_faces(s: &str) -> Result<Faces, String> {
    if s.trim().eq_ignore_ascii_case("none") || s.trim().is_empty() {
        return Ok(Faces(Vec::new()));
    }
    let mut out = Vec::new();
    for f in s.split(',') {
        let face = match f.trim().to_ascii_uppercase().as_str() {
            "U0" => Face::U0,
            "U1" => Face::U1,
            "V0" => Face::V0,
            "V1" => Face::V1,
            "W0" => Face::W0,
            "W1" => Face::W1,
            other => {
                return Err(format!(
                    "unknown face '{other}' (use U0,U1,V0,V1,W0,W1 or none)"
                ))
            }
        };
        if !out.contains(&face) {
            out.push(face);
        }
    }
    Ok(Faces(out))
}

/// Runs `myolattice fit`.
pub fn run(args: FitArgs) -> Result<()> {
    let sets = FibreSet::read_csv(&args.fibres, args.units)?;
    let set = match &args.region {
        Some(r) => sets.iter().find(|s| &s.region == r).with_context(|| {
            format!(
                "{}: no region '{r}' (regions: {})",
                args.fibres.display(),
                sets.iter()
                    .map(|s| s.region.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })?,
        None if sets.len() == 1 => &sets[0],
        None => bail!(
            "{}: the file holds {} regions ({}); choose one with --region",
            args.fibres.display(),
            sets.len(),
            sets.iter()
                .map(|s| s.region.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let degrees = [args.degree; 3];
    for a in 0..3 {
        if args.degree < 1 || args.lattice[a] < args.degree + 1 {
            bail!(
                "--degree {} needs at least {} control points along {} (--lattice has {})",
                args.degree,
                args.degree + 1,
                ['u', 'v', 'w'][a],
                args.lattice[a]
            );
        }
    }
    let fit = fit_fibre_set(set, args.lattice, degrees)
        .with_context(|| format!("fitting {}", args.fibres.display()))?;
    let name = args.name.clone().unwrap_or_else(|| {
        args.output
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "muscle".into())
    });
    let volume = fit.solid.volume();
    let mut model = MuscleModel::new(&name, &set.region, fit.solid.clone());
    model.aponeuroses = args.aponeuroses.0.clone();
    model.description = format!(
        "Fitted by `myolattice fit` to {} (region '{}', {} layers, {} fibres, {} points); \
         lattice {}x{}x{}, degree {}; fit error RMS {:.4} mm, max {:.4} mm.",
        args.fibres.display(),
        set.region,
        set.layers.len(),
        set.fibre_count(),
        set.point_count(),
        args.lattice[0],
        args.lattice[1],
        args.lattice[2],
        args.degree,
        fit.residual.rms * 1e3,
        fit.residual.max * 1e3
    );
    // Validate (det J > 0 etc.) through the model's own loader before writing.
    let text = model.to_yaml_string();
    MuscleModel::from_yaml_str(&text, &args.output.display().to_string())
        .context("the fitted solid is not a valid model")?;
    model
        .save(&args.output)
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    println!(
        "fitted region '{}' ({} layers, {} fibres, {} points) with a {}x{}x{} lattice of degree {}",
        set.region,
        set.layers.len(),
        set.fibre_count(),
        set.point_count(),
        args.lattice[0],
        args.lattice[1],
        args.lattice[2],
        args.degree
    );
    println!(
        "fit error: RMS {:.4} mm, max {:.4} mm (row {}) over {} digitized points",
        fit.residual.rms * 1e3,
        fit.residual.max * 1e3,
        fit.residual.max_row,
        fit.residual.points
    );
    println!(
        "collocation condition number {:.3e}; volume {:.6e} m^3 ({:.2} cm^3); wrote {}",
        fit.report.condition_number,
        volume,
        volume * 1e6,
        args.output.display()
    );
    if let Some(path) = &args.report {
        let json = serde_json::json!({
            "fibres": args.fibres.display().to_string(),
            "region": set.region,
            "lattice": args.lattice,
            "degree": args.degree,
            "layers": set.layers.len(),
            "fibre_count": set.fibre_count(),
            "points": set.point_count(),
            "fit_error_rms_m": fit.residual.rms,
            "fit_error_max_m": fit.residual.max,
            "fit_error_max_row": fit.residual.max_row,
            "condition_number": fit.report.condition_number,
            "volume_m3": volume,
            "model": args.output.display().to_string(),
        });
        std::fs::write(path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}
