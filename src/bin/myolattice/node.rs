//! `myolattice node` (under construction).
use clap::Args;

/// Arguments of `myolattice node`.
#[derive(Debug, Args)]
pub struct NodeArgs {}

/// Runs `myolattice node`.
pub fn run(_args: NodeArgs) -> anyhow::Result<()> {
    anyhow::bail!("'node' is not implemented yet")
}
