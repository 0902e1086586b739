//! `frostdem`: the command line. A thin binary: parse raw arguments, turn them into validated
//! configurations, call the library crates (`frostdem-packing`, `frostdem-thermohydro`,
//! `frostdem-report`). Data go to files or stdout, logs to stderr.
//!
//! Exit codes: 0 ok; 1 a comparison found a difference beyond its tolerance; 2 an error (bad
//! input, failed run), reported as one line naming the file, the field and what is allowed.

mod accuracy;
mod args;
mod commands;
mod commands_run;
mod overrides;
mod progress;
mod reproduce;
mod slurm;
mod stats_cmd;
mod sweep;
mod sweep_args;

use clap::Parser;
use std::process::ExitCode;

/// An outcome that is not an error but must exit with code 1 (a comparison beyond tolerance).
#[derive(Debug)]
pub struct ComparisonFailed(pub String);

impl std::fmt::Display for ComparisonFailed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ComparisonFailed {}

fn main() -> ExitCode {
    let cli = match args::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match commands::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if let Some(cmp) = e.downcast_ref::<ComparisonFailed>() {
                eprintln!("comparison: {cmp}");
                return ExitCode::from(1);
            }
            // One line: the chain of causes, outermost first.
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
