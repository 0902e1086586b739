//! `frostdem plot`: overlay figures of finished runs, read back from their directories.

use crate::args::PlotArgs;
use crate::progress::{Verbosity, log};
use anyhow::{Context, Result};

/// `frostdem plot DIR [DIR...]`.
pub fn run(a: PlotArgs, v: Verbosity) -> Result<()> {
    let mut runs = Vec::new();
    for dir in &a.runs {
        let label = dir.file_name().map_or_else(
            || dir.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        runs.push(crate::run_files::read_run(dir, &label)?);
    }
    // Two runs of the same directory name (e.g. `a/run b/run`): label by the whole path.
    let mut names: Vec<&str> = runs.iter().map(|r| r.label.as_str()).collect();
    names.sort_unstable();
    if names.windows(2).any(|w| w[0] == w[1]) {
        for (r, dir) in runs.iter_mut().zip(&a.runs) {
            r.label = dir.display().to_string();
        }
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("--out {}", a.out.display()))?;
    let stems = crate::figures::write_overlay_figures(&a.out, &runs)?;
    log(
        v,
        format!(
            "{} figures of {} runs in {} ({})",
            stems.len(),
            runs.len(),
            a.out.display(),
            stems.join(", ")
        ),
    );
    Ok(())
}
