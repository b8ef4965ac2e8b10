//! `myolattice simulate` (under construction).
use clap::Args;

/// Arguments of `myolattice simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {}

/// Runs `myolattice simulate`.
pub fn run(_args: SimulateArgs) -> anyhow::Result<()> {
    anyhow::bail!("'simulate' is not implemented yet")
}
