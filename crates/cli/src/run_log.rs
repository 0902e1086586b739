//! `frostdem.log`: the transcript of a `freeze` run, kept with its outputs.
//!
//! Once a run has begun in its output directory ([`start`], [`begun`]), every log line of the command
//! (whatever the verbosity: `-q` silences stderr, not the transcript), one line per output
//! record and the summary line are kept, after a header with the version, the working directory
//! and the command line as given. The transcript is written into the directory at every record
//! ([`flush`]), committed with the finished run's outputs ([`write_into`] on the staging
//! directory) and, when the command ends with an error or a stop, written with that message
//! ([`finish`]): into the directory if it is still there (an unfinished run), else beside it as
//! `NAME.frostdem.log` (a run that failed before its first checkpoint, whose directory is
//! removed). A resumed run's transcript continues the one in its directory. Commands refused
//! before a run begins (bad input) write none.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The transcript's file name in a run directory.
pub use frostdem_thermohydro::output::LOG_FILE as FILE_NAME;

/// Least wall time between two writes of the transcript by [`flush`]: each write is a whole
/// atomic file (temporary file, fsync, rename), and a write at every record was a measurable
/// share of a short run's time (docs/benchmarks.md). A run killed outright loses at most this
/// much of its last lines; a finished, stopped or failed run and a checkpoint write the
/// transcript whole at once.
pub const FLUSH_EVERY: Duration = Duration::from_secs(1);

/// A transcript: the run's directory, the text so far, whether the run has begun in the
/// directory (before, nothing is written: a refused command leaves no file), and when
/// [`flush`] last wrote it.
struct Transcript {
    dir: PathBuf,
    text: String,
    begun: bool,
    written: Option<Instant>,
}

/// The transcript of the `freeze` in progress, if any.
static LOG: Mutex<Option<Transcript>> = Mutex::new(None);

/// The command line as given, each argument quoted when it holds a space or a quote.
fn command_line() -> String {
    std::env::args()
        .map(|a| {
            if a.is_empty() || a.contains([' ', '\'', '"']) {
                format!("'{}'", a.replace('\'', "'\\''"))
            } else {
                a
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Starts the transcript of a `freeze` into `dir` (`resumed`: continuing the transcript already
/// there, if any); kept in memory until [`begun`].
pub fn start(dir: &Path, resumed: bool) {
    let mut text = if resumed {
        std::fs::read_to_string(dir.join(FILE_NAME))
            .map(|t| t + "\n")
            .unwrap_or_default()
    } else {
        String::new()
    };
    let cwd = std::env::current_dir().map_or_else(|_| "?".into(), |d| d.display().to_string());
    text.push_str(&format!(
        "frostdem {} ({})\ncwd: {cwd}\ncommand: {}\n",
        env!("CARGO_PKG_VERSION"),
        if resumed { "resumed" } else { "started" },
        command_line()
    ));
    if let Ok(mut log) = LOG.lock() {
        *log = Some(Transcript {
            dir: dir.to_path_buf(),
            text,
            begun: false,
            written: None,
        });
    }
}

/// The run has begun in its directory: from now on the transcript is written there.
pub fn begun() {
    if let Ok(mut log) = LOG.lock()
        && let Some(t) = log.as_mut()
    {
        t.begun = true;
    }
}

/// Adds a line to the transcript (nothing when no run is logged).
pub fn line(msg: &str) {
    if let Ok(mut log) = LOG.lock()
        && let Some(t) = log.as_mut()
    {
        t.text.push_str(msg.trim_start_matches('\n'));
        t.text.push('\n');
    }
}

/// Writes the transcript into `dir` (the run's staging directory, so that it is committed with
/// the outputs); nothing when no run is logged.
pub fn write_into(dir: &Path) -> std::io::Result<()> {
    let text = match LOG.lock() {
        Ok(log) => log.as_ref().map(|t| t.text.clone()),
        Err(_) => None,
    };
    match text {
        Some(t) => frostdem_format::write_atomic(&dir.join(FILE_NAME), t.as_bytes()),
        None => Ok(()),
    }
}

/// Writes the transcript so far into the run's directory if [`FLUSH_EVERY`] has passed since
/// the last write (or none was made); best effort: a transcript that cannot be written does not
/// stop the run.
pub fn flush() {
    flush_at(Instant::now(), false);
}

/// Writes the transcript so far into the run's directory now (a checkpoint's), best effort.
pub fn flush_now() {
    flush_at(Instant::now(), true);
}

/// [`flush`] (`force`: [`flush_now`]) at the wall-clock time `now`.
fn flush_at(now: Instant, force: bool) {
    let dir = match LOG.lock() {
        Ok(mut log) => log.as_mut().filter(|t| t.begun).and_then(|t| {
            let due = force
                || t.written
                    .is_none_or(|w| now.saturating_duration_since(w) >= FLUSH_EVERY);
            due.then(|| {
                t.written = Some(now);
                t.dir.clone()
            })
        }),
        Err(_) => None,
    };
    if let Some(d) = dir
        && d.is_dir()
    {
        let _ = write_into(&d);
    }
}

/// Ends the transcript: with `error` (the command's last message), writes it into the run's
/// directory, or beside it as `NAME.frostdem.log` when the directory is gone; without one (the
/// run's outputs, transcript included, are written), only ends it.
pub fn finish(error: Option<&str>) {
    let taken = match LOG.lock() {
        Ok(mut log) => log.take(),
        Err(_) => None,
    };
    let (
        Some(Transcript {
            dir,
            mut text,
            begun: true,
            ..
        }),
        Some(e),
    ) = (taken, error)
    else {
        return;
    };
    text.push_str(e);
    text.push('\n');
    let path = if dir.is_dir() {
        dir.join(FILE_NAME)
    } else {
        let name = dir
            .file_name()
            .map_or_else(|| "run".into(), |n| n.to_string_lossy().into_owned());
        dir.with_file_name(format!("{name}.{FILE_NAME}"))
    };
    let _ = frostdem_format::write_atomic(&path, text.as_bytes());
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A record's flush writes the transcript at once the first time, then not again until
    /// [`FLUSH_EVERY`] has passed; a checkpoint's [`flush_now`] writes it regardless.
    #[test]
    fn the_transcript_is_written_at_most_once_a_flush_interval() {
        let tmp = tempfile::tempdir().unwrap();
        let read = || std::fs::read_to_string(tmp.path().join(FILE_NAME)).unwrap_or_default();
        start(tmp.path(), false);
        line("before the run");
        flush_at(Instant::now(), false);
        assert_eq!(read(), "", "nothing is written before the run has begun");
        begun();
        line("record one");
        let t0 = Instant::now();
        flush_at(t0, false);
        assert!(read().contains("record one"), "{}", read());
        line("record two");
        flush_at(t0 + FLUSH_EVERY / 2, false);
        assert!(!read().contains("record two"), "{}", read());
        flush_at(t0 + FLUSH_EVERY, false);
        assert!(read().contains("record two"), "{}", read());
        line("checkpoint");
        flush_at(t0 + FLUSH_EVERY + FLUSH_EVERY / 4, true);
        assert!(read().contains("checkpoint"), "{}", read());
        assert!(read().starts_with("frostdem "), "{}", read());
        *LOG.lock().unwrap() = None;
    }
}
