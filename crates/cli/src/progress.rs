//! Progress on stderr: a bar on a terminal, a periodic log line otherwise, nothing with `-q`.

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// How chatty the command is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verbosity {
    /// Errors only.
    Quiet,
    /// Progress and summaries.
    Normal,
    /// Also per-stage and per-interval log lines.
    Verbose,
}

/// Logs a line to stderr unless quiet (and to the run's transcript, `crate::run_log`, if one
/// is kept, whatever the verbosity).
pub fn log(v: Verbosity, msg: impl AsRef<str>) {
    crate::run_log::line(msg.as_ref());
    if v != Verbosity::Quiet {
        eprintln!("{}", msg.as_ref());
    }
}

/// A progress reporter for one long step: `update(done, total, message)`.
pub struct Progress {
    bar: Option<ProgressBar>,
    /// The group the bar is drawn in, for lines printed above the group.
    multi: Option<MultiProgress>,
    verbosity: Verbosity,
    label: String,
    last_log: Instant,
    log_every: Duration,
    started: Instant,
}

impl Progress {
    /// A reporter for a step named `label` measured in `total` units of `unit`.
    pub fn new(verbosity: Verbosity, label: &str, total: u64, unit: &str) -> Progress {
        Progress::new_in(None, verbosity, label, total, unit)
    }

    /// A reporter whose bar is one of several shown together (`multi`), for steps that run at
    /// the same time.
    pub fn new_in(
        multi: Option<&MultiProgress>,
        verbosity: Verbosity,
        label: &str,
        total: u64,
        unit: &str,
    ) -> Progress {
        let on_terminal = std::io::stderr().is_terminal();
        let bar = (verbosity != Verbosity::Quiet && on_terminal).then(|| {
            // Styled while hidden, then shown: a bar in a group gets the group's draw target
            // only once it is complete (drawn earlier, alone or with the default style, it
            // would show twice).
            let bar = ProgressBar::hidden();
            bar.set_length(total);
            let template =
                format!("{{prefix:>12}} [{{bar:30}}] {{pos}}/{{len}} {unit} {{msg}} (ETA {{eta}})");
            bar.set_style(
                ProgressStyle::with_template(&template)
                    .unwrap_or_else(|_| ProgressStyle::default_bar())
                    .progress_chars("=> "),
            );
            bar.set_prefix(label.to_string());
            match multi {
                Some(m) => m.add(bar),
                None => {
                    bar.set_draw_target(ProgressDrawTarget::stderr());
                    bar
                }
            }
        });
        Progress {
            bar,
            multi: multi.cloned(),
            verbosity,
            label: label.to_string(),
            last_log: Instant::now(),
            log_every: Duration::from_secs(10),
            started: Instant::now(),
        }
    }

    /// Reports that `done` of `total` units are done.
    pub fn update(&mut self, done: u64, total: u64, message: &str) {
        if let Some(bar) = &self.bar {
            bar.set_length(total);
            bar.set_position(done);
            bar.set_message(message.to_string());
        } else if self.verbosity != Verbosity::Quiet && self.last_log.elapsed() >= self.log_every {
            self.last_log = Instant::now();
            let pct = if total > 0 {
                100.0 * done as f64 / total as f64
            } else {
                0.0
            };
            eprintln!(
                "{}: {pct:5.1} % {message} ({:.0} s elapsed)",
                self.label,
                self.started.elapsed().as_secs_f64()
            );
        }
    }

    /// Prints a log line (unless quiet): above the group of bars when the bar is drawn in one,
    /// so that the group's redraw does not overwrite it, else on stderr; and keeps it in the
    /// run's transcript (`crate::run_log`), if any.
    pub fn println(&self, msg: impl AsRef<str>) {
        crate::run_log::line(msg.as_ref());
        if self.verbosity == Verbosity::Quiet {
            return;
        }
        match (&self.bar, &self.multi) {
            (Some(_), Some(m)) if m.println(msg.as_ref()).is_ok() => {}
            _ => eprintln!("{}", msg.as_ref()),
        }
    }

    /// Ends the bar: a bar alone is cleared; a bar in a group is removed from it (the group
    /// redraws the others in place, so no line is lost or doubled).
    pub fn finish(self) {
        if let Some(bar) = self.bar {
            match &self.multi {
                Some(m) => {
                    bar.finish_and_clear();
                    m.remove(&bar);
                }
                None => bar.finish_and_clear(),
            }
        }
    }
}
