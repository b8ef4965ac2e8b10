//! `myolattice import-osim`: what an OpenSim model's muscle is (architecture, path, r(θ)).
use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Args;
use myolattice::io::osim::{OsimModel, OsimMuscle, PathPointKind, WrapPolicy};
use serde_json::{json, Value};

/// Arguments of `myolattice import-osim`.
#[derive(Debug, Args)]
pub struct ImportOsimArgs {
    /// The OpenSim model file (.osim, OpenSim 4 format, lengths in metres).
    pub model: PathBuf,
    /// The muscle to import; without it (and without --all) the muscles are listed.
    #[arg(long)]
    pub muscle: Option<String>,
    /// Import every muscle of the model: for each, what was read or why it failed.
    #[arg(long, conflicts_with = "muscle")]
    pub all: bool,
    /// Print what was read as JSON on stdout: parameters, path points (in their frames and
    /// in ground at the default pose), the spanned coordinates and length and moment-arm
    /// samples over each coordinate's range.
    #[arg(long)]
    pub info: bool,
    /// Samples over each spanned coordinate's range (end points included).
    #[arg(long, default_value_t = 11)]
    pub samples: usize,
    /// Evaluate paths without their wrapping surfaces (straight segments; a warning names
    /// each PathWrap) instead of refusing the muscle.
    #[arg(long)]
    pub ignore_wrapping: bool,
    /// Output directory for the volumetric muscle (needs the parametric builder; use --info).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

/// Runs `myolattice import-osim`.
pub fn run(args: ImportOsimArgs) -> Result<()> {
    let l = crate::limits::get();
    crate::limits::check_count("--samples", args.samples, l.max_samples, "--max-samples")?;
    if args.output.is_some() && !args.info {
        bail!(
            "-o: building a volumetric muscle from an OpenSim muscle needs the parametric \
             muscle builder, which this build does not have yet; --info prints what was read"
        );
    }
    let model = OsimModel::load(&args.model)?;
    let wrap = if args.ignore_wrapping {
        WrapPolicy::Ignore
    } else {
        WrapPolicy::Refuse
    };
    let out = if args.all {
        let mut rows = Vec::new();
        for name in model.muscle_names() {
            let row = match model.muscle(name, wrap) {
                Ok(m) => match info(&model, &m, args.samples, args.info) {
                    Ok(v) => json!({"name": name, "ok": true, "error": null, "muscle": v}),
                    Err(e) => json!({"name": name, "ok": false, "error": format!("{e:#}")}),
                },
                Err(e) => json!({"name": name, "ok": false, "error": myolattice::error_chain(&e)}),
            };
            rows.push(row);
        }
        let failed = rows.iter().filter(|r| r["ok"] == false).count();
        json!({
            "file": model.file(),
            "model": model.name(),
            "muscles": rows.len(),
            "imported": rows.len() - failed,
            "failed": failed,
            "results": rows,
        })
    } else if let Some(name) = &args.muscle {
        let m = model.muscle(name, wrap)?;
        for w in &m.warnings {
            log::warn!("{}: muscle '{}': {w}", model.file(), m.name);
        }
        if !args.info {
            bail!("import-osim --muscle: only --info is available (the builder comes with `make`)");
        }
        info(&model, &m, args.samples, true)?
    } else {
        json!({"file": model.file(), "model": model.name(), "muscles": model.muscle_names()})
    };
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}

/// The JSON description of a muscle; with `samples_too`, its r(θ) samples.
fn info(model: &OsimModel, m: &OsimMuscle, samples: usize, samples_too: bool) -> Result<Value> {
    let ground: Vec<Value> = model
        .point_positions(m, &[])?
        .into_iter()
        .map(|(n, p)| json!({"name": n, "ground": p}))
        .collect();
    let path: Vec<Value> = m
        .path
        .iter()
        .map(|p| {
            let kind = match &p.kind {
                PathPointKind::Fixed => json!({"type": "PathPoint"}),
                PathPointKind::Conditional { coordinate, range } => {
                    json!({"type": "ConditionalPathPoint", "coordinate": coordinate, "range": range})
                }
                PathPointKind::Moving { axes } => json!({
                    "type": "MovingPathPoint",
                    "coordinates": axes.iter().map(|(c, _)| c.clone()).collect::<Vec<_>>(),
                }),
            };
            json!({"name": p.name, "frame": p.frame, "location": p.location, "kind": kind})
        })
        .collect();
    let mut coords = Vec::new();
    for c in &m.coordinates {
        let mut v = json!({
            "name": c.name, "joint": c.joint, "range": c.range, "default": c.default,
            "locked": c.locked, "clamped": c.clamped,
        });
        if samples_too {
            let s = model.sample(m, &c.name, samples)?;
            v["q"] = json!(s.iter().map(|s| s.q).collect::<Vec<_>>());
            v["length"] = json!(s.iter().map(|s| s.length).collect::<Vec<_>>());
            v["moment_arm"] = json!(s.iter().map(|s| s.moment_arm).collect::<Vec<_>>());
        }
        coords.push(v);
    }
    Ok(json!({
        "name": m.name,
        "type": m.kind,
        "max_isometric_force": m.max_isometric_force,
        "optimal_fiber_length": m.optimal_fiber_length,
        "pennation_angle_at_optimal": m.pennation_angle_at_optimal,
        "tendon_slack_length": m.tendon_slack_length,
        "tendon_strain_at_one_norm_force": m.tendon_strain_at_one_norm_force,
        "tendon_strain_source": m.tendon_strain_source,
        "length_at_default": model.path_length(m, &[])?,
        "path": path,
        "active_points_at_default": ground,
        "wrapping_ignored": m.wrapping.iter().map(|w| json!({"name": w.name, "wrap_object": w.wrap_object, "surface": w.surface})).collect::<Vec<_>>(),
        "coordinates": coords,
        "warnings": m.warnings,
    }))
}
