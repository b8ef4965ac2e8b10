//! `myolattice make`: a parametric muscle architecture (a `myolattice-spec` file) turned into
//! a digitized fibre set and its fitted models, through the same fit as `myolattice fit`.
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use myolattice::architecture::parametric::MuscleSpec;
use myolattice::io::spec::write_make_inputs;
use myolattice::model::{Face, MuscleModel};

use crate::fit::{Faces, FitArgs, LatticeArg};

/// Arguments of `myolattice make`.
#[derive(Debug, Args)]
pub struct MakeArgs {
    /// Spec file (`format: myolattice-spec`, version 1; docs/spec-format.md).
    pub spec: PathBuf,
    /// Output directory (created): fibres.csv, REGION.yaml (fitted model),
    /// mechanics/REGION.yaml (attachments) per compartment, and architecture.json.
    #[arg(short, long)]
    pub output: PathBuf,
}

/// Runs `myolattice make`.
pub fn run(args: MakeArgs) -> Result<()> {
    crate::limits::check_file(&args.spec, "spec file")?;
    let spec = MuscleSpec::load(&args.spec)?;
    let file = args.spec.display().to_string();
    let muscle = spec
        .build()
        .map_err(|error| myolattice::io::spec::SpecFileError::Invalid {
            file: file.clone(),
            error,
        })?;
    let sets = muscle.digitised();
    let files = write_make_inputs(&args.output, &muscle, &sets, &file)?;
    println!(
        "{} muscle '{}': {} compartment(s), closed-form volume {:.2} cm^3; wrote {}",
        format!("{:?}", muscle.kind).to_lowercase(),
        muscle.name,
        muscle.compartments.len(),
        muscle.volume().unwrap_or(f64::NAN) * 1e6,
        files.fibres.display()
    );
    for ((region, model_path, mech), c) in files.compartments.iter().zip(&muscle.compartments) {
        println!("--- fitting region '{region}' (as `myolattice fit`)");
        crate::fit::run(FitArgs {
            fibres: files.fibres.clone(),
            lattice: LatticeArg::Size(muscle.fit.lattice),
            noise: "auto".into(),
            degree: muscle.fit.degree,
            output: model_path.clone(),
            units: myolattice::architecture::LengthUnit::Metre,
            region: Some(region.clone()),
            name: Some(region.clone()),
            aponeuroses: Faces(vec![Face::U0, Face::U1]),
            report: None,
        })
        .with_context(|| format!("{file}: fitting region '{region}'"))?;
        // the origin and insertion faces of the spec (fit writes U0 / U1)
        let a = &c.attachments;
        if a.origin_face != Face::U0 {
            let mut model = MuscleModel::load(model_path)?;
            model.origin = a.origin_face;
            model.insertion = a.insertion_face;
            model.save(model_path)?;
        }
        let summary = c.summary();
        let fibres: Vec<String> = summary
            .fibres
            .iter()
            .map(|f| {
                format!(
                    "{}: {:.2} mm, {:.2}° to U0, {:.2}° to U1",
                    f.label,
                    f.truth.length * 1e3,
                    f.truth.start.to_degrees(),
                    f.truth.end.to_degrees()
                )
            })
            .collect();
        println!(
            "region '{region}' closed form: {}; volume {:.3} cm^3; mechanics config {}",
            fibres.join("; "),
            c.volume().unwrap_or(f64::NAN) * 1e6,
            mech.display()
        );
    }
    println!("wrote {}", files.architecture.display());
    Ok(())
}
