//! `eval`, `volume` and `export`.
use clap::Args;
use std::path::PathBuf;

/// Arguments of `myolattice eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Model file (YAML or JSON).
    pub model: PathBuf,
    /// CSV with header `u,v,w`.
    #[arg(long)]
    pub params: PathBuf,
}
/// Arguments of `myolattice volume`.
#[derive(Debug, Args)]
pub struct VolumeArgs {
    /// Model file (YAML or JSON).
    pub model: PathBuf,
}
/// Arguments of `myolattice export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// Model file (YAML or JSON).
    pub model: PathBuf,
    /// Output stem for the VTK files.
    #[arg(long)]
    pub vtk: PathBuf,
}
pub fn run_eval(_a: EvalArgs) -> anyhow::Result<()> { anyhow::bail!("not yet") }
pub fn run_volume(_a: VolumeArgs) -> anyhow::Result<()> { anyhow::bail!("not yet") }
pub fn run_export(_a: ExportArgs) -> anyhow::Result<()> { anyhow::bail!("not yet") }
