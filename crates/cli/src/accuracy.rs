//! `frostdem accuracy`: error against run time (issue 5; being built).

use crate::args::AccuracyArgs;
use crate::progress::Verbosity;
use anyhow::{Result, bail};

/// Runs `frostdem accuracy`.
pub fn run(_a: AccuracyArgs, _v: Verbosity) -> Result<()> {
    bail!("frostdem accuracy is not built yet")
}
