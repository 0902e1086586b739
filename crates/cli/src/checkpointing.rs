//! Runs that write their series and checkpoints into their output directory as they go
//! (`freeze`, `freeze --resume`, `sweep`), and Ctrl-C.
//!
//! While a run runs, its directory holds `INCOMPLETE` (what the run is and how to resume it),
//! `scene.toml`, the series so far (`sensors.csv`, `front.csv`, `diagnostics.csv`, flushed at
//! every record) and `checkpoint.bin` (written atomically at the first step after every
//! `output.checkpoint_min` minutes of wall clock, and on Ctrl-C). The finished run's outputs
//! then replace the directory whole (`output::write_run_with`), so the marker goes with it.
//!
//! Ctrl-C (or SIGTERM) during such a run sets a flag ([`on_interrupt`]); the run abandons the
//! adaptive step it is in (a fixed-step scheme finishes its step), writes a checkpoint of the
//! last completed step and the command exits with 130 saying how to resume. A second
//! Ctrl-C, or one outside such a run, stops at once.

use anyhow::{Context, Result};
use frostdem_thermohydro::checkpoint::FILE_NAME;
use frostdem_thermohydro::output::{INCOMPLETE_FILE, SeriesFiles};
use frostdem_thermohydro::{
    Control, PackingSource, RunObserver, Scene, Series, SolverError, output,
};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicI32, AtomicUsize, Ordering};
use std::time::Instant;

/// Set by the first Ctrl-C while a checkpointing run is active.
pub static INTERRUPTED: AtomicBool = AtomicBool::new(false);
/// Checkpointing runs in progress (they watch [`INTERRUPTED`]).
pub static ACTIVE_RUNS: AtomicUsize = AtomicUsize::new(0);
/// The signal that set [`INTERRUPTED`] (0: none yet), for the messages ([`signal_name`]).
pub static SIGNAL: AtomicI32 = AtomicI32::new(0);

/// How the messages name the signal that interrupted the run: `Ctrl-C` (SIGINT) or `SIGTERM`
/// (`None` before one, or for a stop by `--stop-after`).
pub fn signal_name() -> Option<&'static str> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        libc::SIGTERM => Some("SIGTERM"),
        _ => Some("Ctrl-C"),
    }
}

/// Ctrl-C (SIGINT) or SIGTERM, named as such in its messages. During a checkpointing run (the
/// first time): record the signal in [`SIGNAL`] and set [`INTERRUPTED`], so that
/// the run writes a checkpoint and the command exits with 130. Otherwise (nothing resumable
/// runs, or a second Ctrl-C): stop at once with 130; a run's outputs are written through a
/// staging directory (`output::write_run`), so no half-written run is left. Only
/// async-signal-safe calls (atomics, `write`, `_exit`).
pub extern "C" fn on_interrupt(signal: libc::c_int) {
    const SOFT: &[u8] = b"\nfrostdem: interrupted (Ctrl-C): writing a checkpoint of the last completed step (Ctrl-C again stops at once, without one)\n";
    const HARD: &[u8] = b"\nfrostdem: interrupted (Ctrl-C); stopped at once (a run writes its finished outputs only once it has finished; an unfinished one keeps its last checkpoint)\n";
    const SOFT_TERM: &[u8] = b"\nfrostdem: interrupted (SIGTERM): writing a checkpoint of the last completed step (a second signal stops at once, without one)\n";
    const HARD_TERM: &[u8] = b"\nfrostdem: interrupted (SIGTERM); stopped at once (a run writes its finished outputs only once it has finished; an unfinished one keeps its last checkpoint)\n";
    let (soft, hard) = if signal == libc::SIGTERM {
        (SOFT_TERM, HARD_TERM)
    } else {
        (SOFT, HARD)
    };
    if ACTIVE_RUNS.load(Ordering::SeqCst) > 0 && !INTERRUPTED.swap(true, Ordering::SeqCst) {
        SIGNAL.store(signal, Ordering::SeqCst);
        // SAFETY: write(2) is async-signal-safe; `soft` is a static buffer.
        unsafe {
            libc::write(2, soft.as_ptr().cast(), soft.len());
        }
        return;
    }
    // SAFETY: write(2) and _exit(2) are async-signal-safe; `hard` is a static buffer.
    unsafe {
        libc::write(2, hard.as_ptr().cast(), hard.len());
        libc::_exit(130);
    }
}

/// A command stopped by Ctrl-C, SIGTERM (or `--stop-after`) after writing checkpoints: exit
/// code 130.
#[derive(Debug)]
pub struct Interrupted(pub String);

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Interrupted {}

/// The identity of a run, stored in its checkpoint and checked on resume: the SHA-256 of the
/// resolved scene's documented TOML with the packing source replaced by the SHA-256 of the
/// packing file's bytes (so a scene moved elsewhere, or a packing file copied, still matches;
/// another scene value or another packing does not).
pub fn identity(scene: &Scene, packing_path: &Path) -> Result<String> {
    let bytes = std::fs::read(packing_path)
        .with_context(|| format!("{}: cannot read the packing file", packing_path.display()))?;
    let mut hashed = scene.clone();
    hashed.packing = PackingSource::Path(PathBuf::from(format!(
        "sha256:{}",
        frostdem_format::sha256_hex(&bytes)
    )));
    Ok(frostdem_format::sha256_hex(
        hashed.to_documented_toml().as_bytes(),
    ))
}

/// How a checkpointing run starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Start {
    /// From the scene's initial state: the directory is emptied first.
    Fresh,
    /// From the directory's checkpoint (already loaded into the simulation).
    Resumed,
}

/// Makes `dir` the directory of a running run: emptied (a fresh start) or kept (a resumed
/// one, whose checkpoint is at `checkpoint_s` [s]), with `scene.toml` (the saved scene) and the
/// `INCOMPLETE` marker. A fresh start that cannot write those two (a full disk) removes the
/// directory it emptied: it leaves no run rather than a directory no reader can tell from a
/// finished one (`freeze` and every run of a sweep alike).
pub fn begin(
    dir: &Path,
    saved: &Scene,
    start: Start,
    checkpoint_s: Option<f64>,
    how: &str,
) -> Result<()> {
    if start == Start::Fresh {
        output::clear_run_dir(dir).context("--out")?;
    } else {
        std::fs::create_dir_all(dir).with_context(|| format!("{}", dir.display()))?;
        remove_stale_temp_files(dir);
    }
    let p = dir.join("scene.toml");
    let written = frostdem_format::write_atomic(&p, saved.to_documented_toml().as_bytes())
        .with_context(|| format!("{}: cannot write", p.display()))
        .and_then(|()| write_marker(dir, how, checkpoint_s).map_err(anyhow::Error::from));
    if written.is_err() && start == Start::Fresh {
        // emptied above: it held a previous run's outputs only (`clear_run_dir`)
        let _ = std::fs::remove_dir_all(dir);
    }
    written
}

/// Removes the temporary files (`.NAME.PID.NANOS.tmp`, `frostdem_format::write_atomic`) that a
/// killed writer left in `dir`, those whose process no longer runs.
fn remove_stale_temp_files(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let n = entry.file_name().to_string_lossy().into_owned();
        let Some(rest) = n.strip_prefix('.').and_then(|r| r.strip_suffix(".tmp")) else {
            continue;
        };
        let parts: Vec<&str> = rest.rsplitn(3, '.').collect();
        if let [_, pid, _] = parts[..]
            && pid.bytes().all(|b| b.is_ascii_digit())
            && !Path::new("/proc").join(pid).exists()
        {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Writes the `INCOMPLETE` marker of `dir` (with the checkpoint's time [s], if any).
fn write_marker(dir: &Path, how: &str, checkpoint_s: Option<f64>) -> Result<(), SolverError> {
    let ck = match checkpoint_s {
        Some(t) => format!(
            "{FILE_NAME} holds the run's whole state at t = {} min; {how} continues the run from it.",
            t / 60.0
        ),
        None => format!(
            "No checkpoint yet (one is written every output.checkpoint_min minutes of wall clock and on Ctrl-C); {how} starts the run again."
        ),
    };
    let text = format!(
        "This run has NOT finished: this directory holds its series so far, not its results.\n\
         sensors.csv, front.csv and diagnostics.csv hold the records made so far (flushed at every record).\n\
         {ck}\n\
         When the run finishes, its complete outputs (summary.json, profiles, ParaView files, plots) replace this directory whole.\n"
    );
    let p = dir.join(INCOMPLETE_FILE);
    frostdem_format::write_atomic(&p, text.as_bytes()).map_err(|source| SolverError::Io {
        path: p.clone(),
        source,
    })
}

/// Rewrites the `INCOMPLETE` marker of `dir` for a run that failed (a solver error): its
/// series up to the failure stay for diagnosis; running it again starts from t = 0.
pub fn mark_failed(dir: &Path, error: &anyhow::Error) {
    let text = format!(
        "This run FAILED and has NOT finished: this directory holds its series up to the failure, not its results.\n\
         sensors.csv, front.csv and diagnostics.csv hold the records made before it.\n\
         error: {error:#}\n"
    );
    let _ = frostdem_format::write_atomic(&dir.join(INCOMPLETE_FILE), text.as_bytes());
}

/// The observer of a run writing into its directory: series at every record, checkpoints
/// every `output.checkpoint_min` of wall clock, on Ctrl-C and after `stop_after` records.
pub struct DirObserver {
    dir: PathBuf,
    how: String,
    every_s: Option<f64>,
    last: Instant,
    stop_after: Option<u64>,
    records: u64,
    series: SeriesFiles,
    /// Checkpoints written, and the last one's size [bytes] and write time [s].
    pub written: (u64, usize, f64),
    /// Whether the run was stopped (Ctrl-C or `stop_after`).
    pub stopped: bool,
}

impl DirObserver {
    /// An observer for the run in `dir` of `scene` on a sample whose bottom face is at `z0`;
    /// `how` is the command that resumes it (for the marker).
    pub fn new(
        dir: &Path,
        scene: &Scene,
        z0: f64,
        how: &str,
        stop_after: Option<u64>,
    ) -> DirObserver {
        let m = scene.output.checkpoint_min;
        DirObserver {
            dir: dir.to_path_buf(),
            how: how.to_string(),
            every_s: (m > 0.0).then_some(m * 60.0),
            last: Instant::now(),
            stop_after,
            records: 0,
            series: SeriesFiles::new(dir, scene, z0),
            written: (0, 0, 0.0),
            stopped: false,
        }
    }
}

impl RunObserver for DirObserver {
    fn on_record(&mut self, series: &Series<'_>) -> Result<(), SolverError> {
        self.records = series.times_s.len() as u64;
        self.series.append(series)
    }

    fn after_step(&mut self, _time_s: f64) -> Control {
        if INTERRUPTED.load(Ordering::SeqCst) || self.stop_after.is_some_and(|n| self.records >= n)
        {
            self.stopped = true;
            return Control::Stop;
        }
        match self.every_s {
            Some(s) if self.last.elapsed().as_secs_f64() >= s => Control::Checkpoint,
            _ => Control::Continue,
        }
    }

    fn stop_flag(&self) -> Option<&AtomicBool> {
        Some(&INTERRUPTED)
    }

    fn save_checkpoint(&mut self, image: &[u8], time_s: f64) -> Result<(), SolverError> {
        let t0 = Instant::now();
        let p = self.dir.join(FILE_NAME);
        frostdem_format::write_atomic(&p, image).map_err(|source| SolverError::Io {
            path: p.clone(),
            source,
        })?;
        write_marker(&self.dir, &self.how, Some(time_s))?;
        self.written = (self.written.0 + 1, image.len(), t0.elapsed().as_secs_f64());
        self.last = Instant::now();
        Ok(())
    }
}

/// Counts a checkpointing run as active while it lives (Ctrl-C then asks for a checkpoint).
pub struct ActiveGuard;

impl ActiveGuard {
    /// Marks one more run active.
    pub fn new() -> ActiveGuard {
        ACTIVE_RUNS.fetch_add(1, Ordering::SeqCst);
        ActiveGuard
    }
}

impl Drop for ActiveGuard {
    fn drop(&mut self) {
        ACTIVE_RUNS.fetch_sub(1, Ordering::SeqCst);
    }
}
