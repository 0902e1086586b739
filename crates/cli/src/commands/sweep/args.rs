//! Arguments of `frostdem sweep` (raw; `super` turns them into a plan).

use crate::args::CacheArgs;
use clap::{Args, Subcommand};
use std::path::PathBuf;

/// `frostdem sweep`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    /// `collect DIR`: gather the results of a sweep directory, whatever ran where.
    #[command(subcommand)]
    pub action: Option<SweepAction>,
    /// Sweep file (TOML): a base scene, parameters and how to combine them (docs/sweeps.md).
    #[arg(value_name = "SWEEP", required = true)]
    pub sweep: Option<PathBuf>,
    /// Sweep directory: `sweep.json` (the run list), `runs/<hash>/` (one per run, named by the
    /// content hash of its resolved scene), `results.csv`, `plots/` [default: SWEEP's file name
    /// without `.toml`, plus `-sweep`, in the current directory].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Runs executed at the same time on this machine [default: the number of CPUs].
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Threads of each run's solver (rayon).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub threads_per_run: usize,
    /// Run again the runs that failed before (a complete run is never rerun; delete its
    /// directory to force it).
    #[arg(long)]
    pub retry_failed: bool,
    /// Write the run list and the run directories' scenes, print the runs, and run nothing.
    #[arg(long, conflicts_with_all = ["slurm", "task"])]
    pub plan_only: bool,
    /// Run on a Slurm cluster: write an sbatch job-array script (one array task per run) and
    /// submit it when `sbatch` is on the PATH (else print the command). The sweep directory must
    /// be on a file system the compute nodes share.
    #[arg(long, conflicts_with = "task")]
    pub slurm: bool,
    /// Slurm partition (`sbatch --partition`) [default: the cluster's default].
    #[arg(long, value_name = "P", requires = "slurm")]
    pub partition: Option<String>,
    /// Slurm time limit of each run (`sbatch --time`, e.g. `30:00` or `1-00:00:00`) [default:
    /// the partition's].
    #[arg(long, value_name = "T", requires = "slurm")]
    pub time: Option<String>,
    /// Slurm memory of each run (`sbatch --mem`, e.g. `2G`) [default: the partition's].
    #[arg(long, value_name = "M", requires = "slurm")]
    pub mem: Option<String>,
    /// Slurm: most array tasks running at once (the `%K` of `--array=0-N%K`).
    #[arg(long, value_name = "K", default_value_t = 16, requires = "slurm")]
    pub max_running: usize,
    /// Run only the run of this index in the sweep directory's run list (what each Slurm array
    /// task does: `--task $SLURM_ARRAY_TASK_ID`); skipped if already complete.
    #[arg(long, value_name = "INDEX")]
    pub task: Option<usize>,
    /// Do not draw each run's figures (`runs/<id>/plots/`, as `freeze` draws them: about
    /// 0.4 s per run, more than a run of the tiny fixture takes; `frostdem plot runs/<id>` draws
    /// them later).
    #[arg(long)]
    pub no_plots: bool,
    /// Stop every run after N output records as Ctrl-C would (a checkpoint in its directory,
    /// no `run.json`; exit 130), so that the next `frostdem sweep` resumes it (for testing).
    #[arg(long, value_name = "N")]
    pub stop_after: Option<u64>,
    #[command(flatten)]
    pub cache: CacheArgs,
}

/// Sub-commands of `frostdem sweep`.
#[derive(Debug, Subcommand)]
pub enum SweepAction {
    /// Gather a sweep directory's runs into `results.csv` and `plots/` (runs not yet complete
    /// are rows with status `pending`).
    #[command(after_help = crate::help::SWEEP_COLLECT)]
    Collect {
        /// The sweep directory.
        #[arg(value_name = "DIR")]
        dir: PathBuf,
    },
}
