//! Watching a run: the [`RunObserver`] told about every record and asked after every step
//! whether to write a checkpoint or stop, and how the run ended ([`RunOutcome`]).

use super::{Progress, RunResult};
use crate::diagnostics::DiagnosticsRow;
use crate::error::SolverError;

/// What the run loop does after a step, as its [`RunObserver`] asks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    /// Go on.
    Continue,
    /// Write a checkpoint and go on.
    Checkpoint,
    /// Write a checkpoint and return [`RunOutcome::Stopped`].
    Stop,
}

/// The records of a run so far, handed to [`RunObserver::on_record`] after every record.
#[derive(Clone, Copy, Debug)]
pub struct Series<'a> {
    /// The progress of the record just made.
    pub progress: &'a Progress,
    /// Record times [s].
    pub times_s: &'a [f64],
    /// Sensor temperatures [°C], `[sensor][record]`.
    pub sensor_temps_c: &'a [Vec<f64>],
    /// Freezing-front height per record [m] (NaN = no front).
    pub front_height_m: &'a [f64],
    /// Diagnostics per record.
    pub diagnostics: &'a [DiagnosticsRow],
}

/// Watches a run ([`Simulation::run_observed`]): its records, checkpoints and stop.
pub trait RunObserver {
    /// After every record (the series up to it). An error stops the run.
    fn on_record(&mut self, _series: &Series<'_>) -> Result<(), SolverError> {
        Ok(())
    }
    /// After every step (at simulated time `time_s` [s]): go on, write a checkpoint, or write
    /// one and stop.
    fn after_step(&mut self, _time_s: f64) -> Control {
        Control::Continue
    }
    /// A flag that, once set, stops the run as [`Control::Stop`] does, but also in the middle
    /// of an adaptive step (the attempt under way is abandoned and the checkpoint holds the
    /// last completed step; a signal handler may set it). `None` (the default): no such flag.
    fn stop_flag(&self) -> Option<&std::sync::atomic::AtomicBool> {
        None
    }
    /// Stores a checkpoint's whole file image (write it atomically). An error stops the run.
    fn save_checkpoint(&mut self, _image: &[u8], _time_s: f64) -> Result<(), SolverError> {
        Ok(())
    }
}

/// How [`Simulation::run_observed`] ended.
#[derive(Debug)]
pub enum RunOutcome {
    /// The run reached its duration.
    Finished(Box<RunResult>),
    /// The observer stopped it after writing a checkpoint at `time_s` [s].
    Stopped {
        /// Simulated time of the checkpoint [s].
        time_s: f64,
    },
}
