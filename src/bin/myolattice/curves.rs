//! `myolattice curves` (under construction).
use clap::Args;

/// Arguments of `myolattice curves`.
#[derive(Debug, Args)]
pub struct CurvesArgs {}

/// Runs `myolattice curves`.
pub fn run(_args: CurvesArgs) -> anyhow::Result<()> {
    anyhow::bail!("'curves' is not implemented yet")
}
