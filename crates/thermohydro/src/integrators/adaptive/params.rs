//! The adaptive integrator's parameters: the scene's tolerances and limits
//! ([`AdaptiveParams`]) and the fixed constants of its Newton test and step-size controller,
//! each with its unit and the measurement behind it.

use crate::linalg::gmres::GmresParams;
use crate::scene::{BlockPreconditionerKind, TimeParams};

/// Parameters of the adaptive integrator (resolved from the scene's `[time]` table).
#[derive(Clone, Debug, PartialEq)]
pub struct AdaptiveParams {
    /// Relative tolerance of the local error [-].
    pub rtol: f64,
    /// Absolute tolerance of temperatures [K].
    pub atol_t: f64,
    /// Absolute tolerance of water and ice contents [-].
    pub atol_w: f64,
    /// First step [s].
    pub dt_initial: f64,
    /// Smallest step [s] before the run stops with an error.
    pub dt_min: f64,
    /// Largest step [s].
    pub dt_max: f64,
    /// Newton iterations per step before the step is retried at h/4.
    pub max_newton: u32,
    /// Newton stops when its estimated iteration error, times the method's error constant, is
    /// below this fraction of the error tolerance (WRMS) [-]; default [`NEWTON_FRACTION`].
    pub newton_frac: f64,
    /// Consecutive failed attempts (Newton, linear solver, error test) before the run stops.
    pub max_failures: u32,
    /// Attempted steps (accepted and failed) allowed in one call of [`Adaptive::advance`]
    /// (one record interval) before the run stops with [`crate::error::StepCause::TooMuchWork`].
    pub max_steps_per_call: u32,
    /// Linear solver parameters (their `abs_tol` is set per step from `linear_abs_frac`).
    pub gmres: GmresParams,
    /// Absolute FGMRES tolerance as a fraction of the Newton tolerance [-]
    /// (`time.linear_abs_fraction`, default 0.8): each Newton correction's solve stops once
    /// ‖r‖₂/√(2n) ≤ `linear_abs_frac` · `newton_frac`/max(c, [`NEWTON_CERR_MIN`]) in the scaled
    /// units, or at the relative tolerance, whichever comes first; 0: the relative one alone.
    pub linear_abs_frac: f64,
    /// Whether FGMRES is preconditioned by the aggregation AMG (else block SGS).
    pub amg: bool,
    /// End of the run [s]: steps are not taken beyond it (earlier output times are reached by
    /// interpolation, see [`Adaptive::advance`]).
    pub t_stop: f64,
}

impl AdaptiveParams {
    /// From the scene's time parameters.
    pub fn from_time(t: &TimeParams) -> Self {
        AdaptiveParams {
            rtol: t.rtol,
            atol_t: t.atol_temperature_k,
            atol_w: t.atol_water,
            dt_initial: t.dt_initial_s,
            dt_min: t.dt_min_s,
            dt_max: t.dt_max_s,
            max_newton: t.max_newton.min(ADAPTIVE_MAX_NEWTON),
            newton_frac: NEWTON_FRACTION,
            max_failures: t.max_retries.max(1) * 2,
            max_steps_per_call: t.max_steps_per_record,
            gmres: GmresParams {
                tol: t.linear_tol,
                abs_tol: 0.0,
                restart: GMRES_RESTART,
                max_iter: t.linear_max_iter as usize,
            },
            linear_abs_frac: t.linear_abs_fraction,
            amg: t.block_preconditioner == BlockPreconditionerKind::Amg,
            t_stop: t.duration_s(),
        }
    }
}

impl Default for AdaptiveParams {
    /// The parameters of a default scene's `[time]` table (`TimeParams::default()`, 40 h).
    fn default() -> Self {
        AdaptiveParams::from_time(&TimeParams::default())
    }
}

impl Default for GmresParams {
    /// What the adaptive integrator runs with on a default scene: `time.linear_tol`,
    /// [`GMRES_RESTART`] and `time.linear_max_iter` of `TimeParams::default()`.
    fn default() -> Self {
        AdaptiveParams::default().gmres
    }
}

/// Newton iterations of one adaptive step before it is retried with h/4 (a step that needs more
/// is better taken smaller).
pub const ADAPTIVE_MAX_NEWTON: u32 = 8;
/// Newton converges when its estimated iteration error (WRMS, in units of the error weights),
/// times the method's error constant c, is below this fraction of the local error tolerance
/// [-]: the iteration error then adds at most a tenth to the local error estimate
/// c ‖y − y_pred‖, as in CVODE (its `nlscoef`). On the paper's −7 °C scene (40 h) 0.1 without
/// the factor 1/c (≈ 5.5 for BDF2) took 489 Newton iterations, with it 436, for the same
/// answer (docs/solver.md).
pub const NEWTON_FRACTION: f64 = 0.1;
/// Smallest error constant the Newton tolerance is divided by [-] (so the test never asks less
/// than one error-weight unit of the iteration).
pub const NEWTON_CERR_MIN: f64 = 0.1;
/// Largest contraction rate the Newton convergence test extrapolates with [-].
pub const NEWTON_RATE_MAX: f64 = 0.9;
/// Flips of an element's sharp migration activity allowed in one attempted step before it is
/// locked (see `locked_activity`).
pub const ACTIVITY_MAX_FLIPS: u8 = 2;
/// After a step of size h fails in Newton or its linear solve, the following steps are capped
/// at this fraction of h [-] (the cap growing by [`NEWTON_LIMIT_GROWTH`] per accepted step), so
/// the step size does not climb straight back to where Newton failed. Measured with a temporary
/// switch in a development build, before the pore-full hand-back (docs/solver.md †): on the
/// stability matrix's K_s = 1e-5 m/s case (2 h on the tiny packing) 3,345 steps with 1,041
/// retries without the cap, 2,701 with 452 with it; on the paper's −7 °C scene with k_ph = ∞,
/// 40 h, 449 steps (11 retries) → 448 (6), 5,041 → 4,535 FGMRES iterations.
pub const NEWTON_FAILURE_LIMIT: f64 = 0.5;
/// Growth of the cap of [`NEWTON_FAILURE_LIMIT`] per accepted step [-].
pub const NEWTON_LIMIT_GROWTH: f64 = 1.1;
/// FGMRES directions before a restart.
pub const GMRES_RESTART: usize = 40;
/// Largest factor by which one Newton update may change W of an element, relative to its
/// liquid content (keeps θ_l > 0 in a drying element).
pub const NEWTON_WATER_DAMPING: f64 = 0.5;
/// Step-size factor after a failed Newton or linear solve.
pub const FAILURE_SHRINK: f64 = 0.25;
/// Bounds of the step-size factor after an error test.
pub const GROWTH_MIN: f64 = 0.2;
/// Upper bound of the step-size factor (and so of ω, below BDF2's zero-stability bound 2.41).
pub const GROWTH_MAX: f64 = 2.0;
/// Safety factor of the step-size controller.
pub const SAFETY: f64 = 0.9;
/// Remaining time below this fraction of the interval counts as arrived [-].
pub const TIME_EPS_REL: f64 = 1e-12;
