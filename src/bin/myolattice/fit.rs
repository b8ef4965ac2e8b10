//! `myolattice fit` (under construction).
use clap::Args;

/// Arguments of `myolattice fit`.
#[derive(Debug, Args)]
pub struct FitArgs {}

/// Runs `myolattice fit`.
pub fn run(_args: FitArgs) -> anyhow::Result<()> {
    anyhow::bail!("'fit' is not implemented yet")
}
