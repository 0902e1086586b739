//! `frostdem sweep --slurm`: the sweep as a Slurm job array (one array task per run), plus a
//! collect job that runs after it. The sweep directory (on a file system the nodes share) is the
//! only state: each task runs `frostdem sweep SWEEP --out DIR --task $SLURM_ARRAY_TASK_ID`,
//! which reads the run list from `DIR/sweep.json`, skips a complete run and writes the run's
//! directory; `frostdem sweep collect DIR` gathers whatever ran where. docs/cluster.md.

use super::{Sweep, run_state};
use crate::args::SweepArgs;
use crate::progress::{Verbosity, log};
use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Quotes a word for a POSIX shell.
fn sh(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn check_option(name: &str, value: &Option<String>) -> Result<()> {
    if let Some(v) = value
        && (v.is_empty() || v.chars().any(|c| c.is_whitespace() || c.is_control()))
    {
        bail!(
            "{name}: is {v:?}; must be one word (as sbatch takes it, e.g. --time 30:00, --mem 2G)"
        );
    }
    Ok(())
}

/// Finds a program on the PATH.
pub fn on_path(program: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(program))
        .find(|p| p.is_file())
}

/// The array script for `n` runs.
pub fn array_script(sweep: &Sweep, out: &Path, a: &SweepArgs, exe: &Path) -> String {
    let n = sweep.runs.len();
    let stem = sweep
        .file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut s = String::new();
    s.push_str("#!/bin/bash\n");
    s.push_str(&format!(
        "# Written by `frostdem sweep --slurm` (version {}): one array task per run of\n# {} ({} runs); each task runs one run of {}/sweep.json.\n",
        env!("CARGO_PKG_VERSION"),
        sweep.file.display(),
        n,
        out.display()
    ));
    s.push_str(&format!(
        "#SBATCH --job-name=frostdem-{}\n",
        stem.replace(char::is_whitespace, "_")
    ));
    s.push_str(&format!(
        "#SBATCH --array=0-{}%{}\n",
        n - 1,
        a.max_running.max(1)
    ));
    s.push_str("#SBATCH --ntasks=1\n");
    s.push_str(&format!("#SBATCH --cpus-per-task={}\n", a.threads_per_run));
    s.push_str(&format!(
        "#SBATCH --output={}/slurm/task-%A_%a.log\n",
        out.display()
    ));
    if let Some(p) = &a.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(t) = &a.time {
        s.push_str(&format!("#SBATCH --time={t}\n"));
    }
    if let Some(m) = &a.mem {
        s.push_str(&format!("#SBATCH --mem={m}\n"));
    }
    s.push_str("set -euo pipefail\n");
    let mut cmd = format!(
        "exec {} sweep {} --out {} --task \"$SLURM_ARRAY_TASK_ID\" --threads-per-run {}",
        sh(&exe.to_string_lossy()),
        sh(&sweep.file.to_string_lossy()),
        sh(&out.to_string_lossy()),
        a.threads_per_run
    );
    if let Some(d) = &a.cache.cache_dir {
        let d = std::fs::canonicalize(d).unwrap_or_else(|_| d.clone());
        cmd.push_str(&format!(" --cache-dir {}", sh(&d.to_string_lossy())));
    }
    if a.cache.no_cache {
        cmd.push_str(" --no-cache");
    }
    if a.retry_failed {
        cmd.push_str(" --retry-failed");
    }
    s.push_str(&cmd);
    s.push('\n');
    s
}

/// The collect script (run after the array, `--dependency=afterany:JOB`).
fn collect_script(out: &Path, exe: &Path, a: &SweepArgs) -> String {
    let mut s = String::from(
        "#!/bin/bash\n# Written by `frostdem sweep --slurm`: gathers the sweep's results after its array job.\n",
    );
    s.push_str(
        "#SBATCH --job-name=frostdem-collect\n#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=1\n",
    );
    s.push_str(&format!(
        "#SBATCH --output={}/slurm/collect-%j.log\n",
        out.display()
    ));
    if let Some(p) = &a.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    s.push_str(&format!(
        "set -euo pipefail\nexec {} sweep collect {}\n",
        sh(&exe.to_string_lossy()),
        sh(&out.to_string_lossy())
    ));
    s
}

fn sbatch(sbatch: &Path, args: &[&str]) -> Result<String> {
    let o = Command::new(sbatch)
        .args(args)
        .output()
        .with_context(|| format!("{}: cannot run", sbatch.display()))?;
    if !o.status.success() {
        bail!(
            "sbatch {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&o.stderr).trim()
        );
    }
    // `--parsable` prints `JOBID` or `JOBID;CLUSTER`.
    let out = String::from_utf8_lossy(&o.stdout);
    let id = out.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        bail!(
            "sbatch {}: printed {:?}, not a job id",
            args.join(" "),
            out.trim()
        );
    }
    Ok(id)
}

/// Writes the scripts and submits them (or prints how to).
pub fn submit(sweep: &Sweep, out: &Path, a: &SweepArgs, v: Verbosity) -> Result<()> {
    check_option("--partition", &a.partition)?;
    check_option("--time", &a.time)?;
    check_option("--mem", &a.mem)?;
    let exe = std::env::current_exe()
        .and_then(std::fs::canonicalize)
        .context("cannot find the frostdem binary's path for the job script")?;
    let dir = out.join("slurm");
    std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    let script = dir.join("sweep.sbatch");
    frostdem_format::write_atomic(&script, array_script(sweep, out, a, &exe).as_bytes())
        .with_context(|| format!("{}: cannot write", script.display()))?;
    let collect = dir.join("collect.sbatch");
    frostdem_format::write_atomic(&collect, collect_script(out, &exe, a).as_bytes())
        .with_context(|| format!("{}: cannot write", collect.display()))?;
    let pending = sweep
        .runs
        .iter()
        .filter(|r| run_state(&out.join("runs").join(&r.id)) != Some(true))
        .count();
    if pending == 0 {
        log(
            v,
            format!(
                "sweep: all {} runs are complete; nothing to submit",
                sweep.runs.len()
            ),
        );
        super::collect(out, v)?;
        return Ok(());
    }
    let script_s = script.to_string_lossy().into_owned();
    let collect_s = collect.to_string_lossy().into_owned();
    match on_path("sbatch") {
        Some(sb) => {
            let job = sbatch(&sb, &["--parsable", &script_s])?;
            let dep = format!("--dependency=afterany:{job}");
            let cjob = sbatch(&sb, &["--parsable", &dep, &collect_s])?;
            frostdem_format::write_atomic(
                &dir.join("job-id"),
                format!("{job}\n{cjob}\n").as_bytes(),
            )
            .with_context(|| format!("{}: cannot write", dir.join("job-id").display()))?;
            log(
                v,
                format!(
                    "sweep: submitted job array {job} ({} tasks, {pending} to run) and collect job {cjob}; logs in {}",
                    sweep.runs.len(),
                    dir.display()
                ),
            );
            println!("{job}");
        }
        None => {
            log(
                v,
                "sweep: sbatch is not on the PATH; submit on the cluster with the commands below",
            );
            println!("job=$(sbatch --parsable {})", sh(&script_s));
            println!("sbatch --dependency=afterany:$job {}", sh(&collect_s));
        }
    }
    Ok(())
}
