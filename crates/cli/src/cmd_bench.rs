//! `jawcad bench`: times the hot paths (placeholder while the kernels land).

use crate::Ctx;
use anyhow::Result;
use clap::Args;

/// `bench`.
#[derive(Args)]
pub struct BenchArgs {
    /// Which benchmark.
    #[arg(default_value = "all")]
    pub which: String,
}

/// Runs `bench`.
pub fn run(_a: BenchArgs, _ctx: &Ctx) -> Result<()> {
    Ok(())
}
