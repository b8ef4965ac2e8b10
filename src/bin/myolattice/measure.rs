//! `myolattice measure` (under construction).
use clap::Args;

/// Arguments of `myolattice measure`.
#[derive(Debug, Args)]
pub struct MeasureArgs {}

/// Runs `myolattice measure`.
pub fn run(_args: MeasureArgs) -> anyhow::Result<()> {
    anyhow::bail!("'measure' is not implemented yet")
}
