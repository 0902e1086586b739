//! The monolithic, adaptive, variable-step BDF2 integrator (`scheme = "adaptive"`).
//!
//! State per sample element: enthalpy density e, liquid-equivalent water W and liquid-equivalent
//! ice I = W − θ_l. One step of size h from t_n solves, for all elements together,
//!
//!   V_i (e_i − ê_i) = γ [Σ_j h_ij φ^K_ij (T_j − T_i) + Σ_b h_ib (T_b − T_i) + Σ_j ρ_w c_w T_up Q_ij]
//!   V_i (W_i − Ŵ_i) = γ [Σ_j Q_ij + Q_ib],   Q_ij = K_s a_i a_j I_ij G_ij (φ_j − φ_i)
//!   I_i − Î_i      = γ k_ph (W_i − I_i − u(T_i, W_i))
//!
//! (Q_ib the flow from an open plate, `crate::water::plate_flows`, 0 for a closed one), with
//! every coefficient (zones a(T), impedance, heads, frozen-conductivity factors φ^K,
//! upwind temperature) at the end of the step: no splitting, no lagged coefficient except the
//! pore-full flags (start of step, as in the other schemes). BDF2 with ω = h/h_{n−1}:
//! ŷ = y_n + a2 (y_n − y_{n−1}), γ = b h, a2 = ω²/(1+2ω), b = (1+ω)/(1+2ω); backward Euler
//! (a2 = 0, b = 1) for the first two steps and after a step-size jump ω > 2.4. The ice equation
//! is eliminated per element ([`crate::phase_change::equilibrate_coupled`]: θ = f (W − Î) +
//! (1 − f) u, f = 1/(1 + γ k_ph), f = 0 for k_ph = ∞), so Newton runs on (e, W) only, with the
//! analytic Jacobian of conduction, migration and the closure (the two-field block matrix of
//! [`crate::linalg::block`], solved by FGMRES with block symmetric Gauss–Seidel).
//! After Newton the balances are projected ([`project_balances`]): the residuals' sums
//! R_e = Σ_i [V_i (e_i − ê_i) − γ F_e,i] and R_W = Σ_i [V_i (W_i − Ŵ_i) − γ F_W,i] are taken
//! out of the iterate in proportion to the error weights, and the plate heat is accumulated with
//! the same quadrature (ΔB_{n+1} = a2 ΔB_n + γ Q_plates): the energy and water balances close to
//! round-off whatever the Newton tolerance, and no element is moved by more than its share of a
//! sum (setting each element from its own fluxes, e = ê + γ F_e/V, would multiply the iteration
//! error of the stiff modes by γλ ≈ 10²).
//!
//! Local error: the corrector minus a predictor (quadratic extrapolation through the last three
//! levels for BDF2, linear for backward Euler), scaled by the method's error constant,
//! err = ‖c (y − y_pred)‖ in the weighted RMS norm with weights w = atol + rtol |y| per
//! component (T in K, W and I in volume fraction). A step is accepted when err ≤ 1; the next
//! step is h · clamp(0.9 err^(−1/(p+1)), 0.2, 2), p the order. Steps do not stop at output
//! times: a step that passes one hands the caller the linear interpolant between the step's
//! two levels there ([`Adaptive::advance`]); only the run's end and the breakpoints of the
//! plates' temperature programs are landed on (the last steps before each stretched or split).
//!
//! Newton: the update test extrapolates the contraction rate and asks the remaining iteration
//! error, times the error constant, to be a tenth of the tolerance (CVODE's test); a sharp
//! migration switch that flips back and forth is locked (`locked_activity`).

use super::plate_heat::PlateHeat;
use super::{BDF2_MAX_RATIO, StepStats, bdf2_coefficients};
use crate::boundary::{PlateValues, plate_diag};
use crate::error::{AdaptiveRetries, SolverError, StepCause};
use crate::heat::enthalpy_density;
use crate::linalg::amg::{Amg, AmgParams};
use crate::linalg::block::BlockSystem;
use crate::linalg::gmres::{GmresError, GmresParams, GmresWork};
use crate::model::Model;
use crate::model::State;
use std::sync::atomic::{AtomicBool, Ordering};

pub use crate::error::StepFailure;
pub use params::*;

/// One level of the solution history.
#[derive(Clone, Debug, Default)]
struct Level {
    t: f64,
    e: Vec<f64>,
    w: Vec<f64>,
    ice: Vec<f64>,
    /// Cumulative boundary heats (bottom, top, side) [J].
    heat: [f64; 3],
    /// Cumulative water through open plates (bottom, top) [m³].
    water: [f64; 2],
}

/// The pore-full and ice-lens flags (full, lens) of element i at the state `s` (the start of a
/// step; frozen over it): full = θ_l + θ_i ≥ φ (`water::pore_full`) and not a lens; lens =
/// `water::lens_grows` (only with water migration and `mechanics.segregation = "lens"`).
fn step_flags(model: &Model, s: &State, i: usize) -> (bool, bool) {
    let m = &model.mat;
    let (th, ice) = (s.theta_l[i], m.ice(s.w[i], s.theta_l[i]));
    let lens = model.water && crate::water::lens_grows(m, th, ice, s.t[i]);
    (!lens && crate::water::pore_full(m, th, ice), lens)
}

/// Work arrays (allocated once).
#[derive(Clone, Debug, Default)]
struct Work {
    e_hat: Vec<f64>,
    w_hat: Vec<f64>,
    i_hat: Vec<f64>,
    e_p: Vec<f64>,
    w_p: Vec<f64>,
    i_p: Vec<f64>,
    e_it: Vec<f64>,
    w_it: Vec<f64>,
    th: Vec<f64>,
    t: Vec<f64>,
    cl: Vec<[f64; 4]>,
    t_fixed: Vec<f64>,
    phi: Vec<f64>,
    dphi: Vec<f64>,
    half: Vec<f64>,
    /// ∂ ln ĥ/∂T of each element [1/K] (the migration zone's smoothstep; 0 when sharp).
    dlh_t: Vec<f64>,
    /// ∂ ln ĥ/∂(W − θ_l) of each element [-] (the ice impedance; 0 without ice).
    dlh_i: Vec<f64>,
    /// ∂ ln ĥ/∂θ_l of each element [-] (Mualem's √k_r(θ_l); only read with Mualem).
    dlh_l: Vec<f64>,
    /// Pore-full flag of each element at the start of the step (its inflow closed), false for
    /// an element that grows an ice lens.
    full: Vec<bool>,
    /// Ice-lens flag of each element at the start of the step (`water::lens_grows`): its inflow
    /// stays open and its suction is shifted (`water::lens_suction`).
    lens: Vec<bool>,
    /// Sharp migration activity of each element at the last iterate of this attempt (0, 1;
    /// [`ACT_UNSET`] before the first), and how often it has flipped in this attempt.
    act: Vec<u8>,
    flips: Vec<u8>,
    fk: Vec<f64>,
    rate_e: Vec<f64>,
    rate_w: Vec<f64>,
    rhs: Vec<f64>,
    /// Connected component of each element in the contact network, and per component the
    /// residual sums and weight sums of [`project_balances`].
    comp: Vec<u32>,
    comp_sums: Vec<[f64; 4]>,
    /// θ_l of each element at the projected iterate, linearised from `th` (the pore-full
    /// hand-back's starting point), and whether the water projection left the element out
    /// (it would have put it above θ_s).
    th_proj: Vec<f64>,
    capped: Vec<bool>,
    dx: Vec<f64>,
    wt: Vec<f64>,
    ww: Vec<f64>,
    cap: Vec<f64>,
    sys: BlockSystem,
    amg: Option<Amg>,
    gw: GmresWork,
    plate_q: [f64; 3],
    /// The open plates' water totals (bottom, top) [m³/s] the balance projection booked.
    plate_v: [f64; 2],
    /// Per element: (bottom, top) water flow from open plates [m³/s] as the projection took it
    /// (empty for a closed system).
    plate_in: Vec<[f64; 2]>,
    /// The plate temperatures the attempt takes its plate flows at (the step's end; the
    /// step's start for the first step's initial rates).
    plate_now: PlateValues,
    have_f0: bool,
    f0_e: Vec<f64>,
    f0_w: Vec<f64>,
    f0_i: Vec<f64>,
    /// The elements touching each face (for the plate flows).
    boundary: crate::boundary::BoundaryElements,
}

/// Why an attempted step produced no result.
enum AttemptError {
    /// It failed (it is retried smaller, or ends the run).
    Failed(StepFailure),
    /// The stop flag was set: the attempt was abandoned.
    Stopped,
}

impl From<StepFailure> for AttemptError {
    fn from(f: StepFailure) -> Self {
        AttemptError::Failed(f)
    }
}

/// Whether the stop flag is given and set.
#[inline]
fn stop_requested(stop: Option<&AtomicBool>) -> bool {
    stop.is_some_and(|f| f.load(Ordering::Relaxed))
}

/// What an attempted step produced (held in the work arrays until accepted).
struct Attempt {
    err: f64,
    order: u32,
    db: [f64; 3],
    /// The step's water through open plates (bottom, top) [m³].
    dv: [f64; 2],
}

/// The adaptive integrator and its history.
#[derive(Clone, Debug)]
pub struct Adaptive {
    /// Its parameters.
    pub params: AdaptiveParams,
    prev: [Level; 2],
    nprev: usize,
    h_next: f64,
    /// Cap on the next steps after a Newton or linear-solver failure [s] (∞ until one).
    newton_limit: f64,
    failed_last: bool,
    started: bool,
    db_last: [f64; 3],
    dv_last: [f64; 2],
    ice: Vec<f64>,
    /// The integrator's own state when its last step went past the caller's output time
    /// (the caller then holds an interpolated state at that time).
    ahead: Option<State>,
    plate_heat: PlateHeat,
    ws: Work,
}

impl Adaptive {
    /// An integrator for a model, starting from `s`.
    pub fn new(model: &Model, params: AdaptiveParams) -> Self {
        let n = model.net.n;
        let nnz = model.net.col.len();
        let z = || vec![0.0; n];
        let (comp, ncomp) = components(&model.net.row_ptr, &model.net.col);
        let ws = Work {
            e_hat: z(),
            w_hat: z(),
            i_hat: z(),
            e_p: z(),
            w_p: z(),
            i_p: z(),
            e_it: z(),
            w_it: z(),
            th: z(),
            t: z(),
            cl: vec![[0.0; 4]; n],
            t_fixed: z(),
            phi: z(),
            dphi: z(),
            half: z(),
            dlh_t: z(),
            dlh_i: z(),
            dlh_l: z(),
            full: vec![false; n],
            lens: vec![false; n],
            act: vec![ACT_UNSET; n],
            flips: vec![0; n],
            fk: vec![1.0; n],
            rate_e: z(),
            rate_w: z(),
            rhs: vec![0.0; 2 * n],
            comp,
            comp_sums: vec![[0.0; 4]; ncomp],
            th_proj: z(),
            capped: vec![false; n],
            dx: vec![0.0; 2 * n],
            wt: z(),
            ww: z(),
            cap: z(),
            sys: BlockSystem::new(&model.net.row_ptr),
            amg: params
                .amg
                .then(|| Amg::new(&model.net.row_ptr, &model.net.col, AmgParams::default())),
            gw: GmresWork::default(),
            plate_q: [0.0; 3],
            plate_v: [0.0; 2],
            plate_in: if model.plates.open.is_empty() {
                vec![]
            } else {
                vec![[0.0; 2]; n]
            },
            plate_now: model.plate_values(0.0),
            have_f0: false,
            f0_e: z(),
            f0_w: z(),
            f0_i: z(),
            boundary: crate::boundary::BoundaryElements::of(&model.plate_conductances()),
        };
        let mut ws = ws;
        if !model.plates.open.is_empty() {
            ws.sys.plate_water = vec![[0.0; 2]; n];
        }
        if model.heat {
            let (pv, pc) = (model.plate_values(0.0), model.plate_conductances());
            for i in 0..n {
                ws.sys.plate[i] = plate_diag(&pv, &pc, None, i);
            }
            for k in 0..nnz {
                ws.sys.coef[k][0] = model.net.h[model.net.csr_pair[k] as usize];
            }
        }
        let lvl = || Level {
            t: 0.0,
            e: z(),
            w: z(),
            ice: z(),
            heat: [0.0; 3],
            water: [0.0; 2],
        };
        Adaptive {
            h_next: params.dt_initial,
            newton_limit: f64::INFINITY,
            params,
            prev: [lvl(), lvl()],
            nprev: 0,
            failed_last: false,
            started: false,
            db_last: [0.0; 3],
            dv_last: [0.0; 2],
            ice: z(),
            ahead: None,
            plate_heat: PlateHeat::default(),
            ws,
        }
    }

    /// Advances `s` by exactly `dt` [s] in adaptive steps. When the last step passes
    /// t + dt, `s` receives the interpolated state at t + dt and the integrator keeps its own
    /// state for the next call, which must continue from the `s` it was handed (a caller that
    /// edits `s` between calls has its edit overwritten).
    pub fn advance(
        &mut self,
        model: &Model,
        s: &mut State,
        dt: f64,
        stats: &mut StepStats,
    ) -> Result<(), SolverError> {
        self.advance_or_stop(model, s, dt, stats, None)
    }

    /// [`Adaptive::advance`], watching `stop`: it is read before every attempted step and every
    /// Newton iteration, and once it is set the attempt under way is abandoned and
    /// [`SolverError::Interrupted`] returned, with `s` at the last completed step and the
    /// integrator's history intact (a checkpoint taken then resumes exactly where an
    /// uninterrupted run would have gone on). Every attempt is bounded (Newton by
    /// `max_newton`, each linear solve by its iteration limit, the balance projection's cap
    /// and the pore-full hand-back by the element count), and so is their number: more than
    /// `max_failures` failures in a row, a step below `dt_min`, a failed step from a state with
    /// a nearly dry migrating element (suction ≥ [`crate::failure::DRY_SUCTION_PA`], where the
    /// fixed-step implicit scheme also gives up), or more than `max_steps_per_call` attempts
    /// in this call end it with [`SolverError::NoConvergence`].
    pub fn advance_or_stop(
        &mut self,
        model: &Model,
        s: &mut State,
        dt: f64,
        stats: &mut StepStats,
        stop: Option<&AtomicBool>,
    ) -> Result<(), SolverError> {
        let _team = crate::linalg::team::session();
        let t_start = s.time_s;
        let t_end = s.time_s + dt;
        let scale = dt.max(1.0);
        if let Some(a) = self.ahead.take() {
            if a.time_s >= t_end - TIME_EPS_REL * scale {
                self.interpolate_into(model, &a, s, t_end);
                self.ahead = Some(a);
                return Ok(());
            }
            *s = a;
        }
        let t_stop = self.params.t_stop.max(t_end);
        let has_w = model.has_water_state();
        if !self.started {
            self.started = true;
            // I of the initial state
            for i in 0..model.net.n {
                self.ice[i] = if has_w { s.w[i] - s.theta_l[i] } else { 0.0 };
            }
            self.ws.t_fixed.copy_from_slice(&s.t);
        }
        let mut failures = 0u32;
        let (mut attempts, mut accepted_s, mut accepted) = (0u32, 0.0f64, 0u32);
        loop {
            if t_end - s.time_s <= TIME_EPS_REL * scale {
                break;
            }
            if stop_requested(stop) {
                return Err(SolverError::Interrupted { time_s: s.time_s });
            }
            if attempts >= self.params.max_steps_per_call {
                return Err(SolverError::NoConvergence {
                    time_s: s.time_s,
                    retries: attempts,
                    dt_s: self.h_next,
                    adaptive: Some(AdaptiveRetries {
                        failures,
                        next_dt_s: self.h_next,
                        dt_min_s: self.params.dt_min,
                    }),
                    cause: StepCause::TooMuchWork {
                        attempts,
                        from_s: t_start,
                        to_s: t_end,
                        mean_step_s: if accepted > 0 {
                            accepted_s / accepted as f64
                        } else {
                            0.0
                        },
                    },
                    likely: None,
                });
            }
            attempts += 1;
            // steps land on the run's end and on every breakpoint of a plate's or the
            // ambient's temperature program (where its slope changes), as on the end
            let land = model
                .plates
                .next_breakpoint_s(s.time_s)
                .map_or(t_stop, |b| b.min(t_stop));
            let remaining = land - s.time_s;
            let hp = self.h_next.min(self.params.dt_max);
            let h = if hp >= remaining * (1.0 - 1e-9) {
                remaining
            } else if 2.0 * hp > remaining {
                0.5 * remaining
            } else {
                hp
            };
            let clipped = h < hp;
            let outcome = self.attempt(model, s, h, stats, stop);
            let fail_cause;
            let mut dry = false;
            match outcome {
                Ok(a) if a.err <= 1.0 => {
                    self.accept(model, s, h, &a);
                    accepted += 1;
                    accepted_s += h;
                    stats.substeps += 1;
                    stats.min_step_s = stats.min_step_s.min(h);
                    stats.max_step_s = stats.max_step_s.max(h);
                    let mut fac = if a.err > 0.0 {
                        SAFETY * a.err.powf(-1.0 / (a.order as f64 + 1.0))
                    } else {
                        GROWTH_MAX
                    };
                    fac = fac.clamp(GROWTH_MIN, GROWTH_MAX);
                    if self.failed_last {
                        fac = fac.min(1.0);
                    }
                    self.failed_last = false;
                    failures = 0;
                    self.h_next = if clipped && fac >= 1.0 {
                        (h * fac).max(hp)
                    } else {
                        h * fac
                    };
                    // after a Newton failure, steps grow back to its size only slowly
                    self.h_next = self.h_next.min(self.newton_limit);
                    self.newton_limit *= NEWTON_LIMIT_GROWTH;
                    if s.time_s > t_end + TIME_EPS_REL * scale {
                        // past the output time: keep the step's state, hand back the
                        // interpolant at t_end
                        let a = s.clone();
                        self.interpolate_into(model, &a, s, t_end);
                        self.ahead = Some(a);
                        return Ok(());
                    }
                    continue;
                }
                Ok(a) => {
                    stats.error_rejections += 1;
                    let fac = (SAFETY * a.err.powf(-1.0 / (a.order as f64 + 1.0)))
                        .clamp(GROWTH_MIN, SAFETY);
                    self.h_next = h * fac;
                    fail_cause = StepCause::LocalError { ratio: a.err };
                }
                Err(AttemptError::Stopped) => {
                    return Err(SolverError::Interrupted { time_s: s.time_s });
                }
                Err(AttemptError::Failed(f)) => {
                    self.h_next = h * FAILURE_SHRINK;
                    self.newton_limit = h * NEWTON_FAILURE_LIMIT;
                    fail_cause = StepCause::Adaptive(f);
                    // smaller steps only crawl on from a nearly dry state (module doc of
                    // `crate::failure`, rule 4): the run ends here as the implicit scheme's does
                    dry = model.water && crate::failure::nearly_dry_element(model, s).is_some();
                }
            }
            stats.retries += 1;
            self.failed_last = true;
            failures += 1;
            if dry || failures > self.params.max_failures || self.h_next < self.params.dt_min {
                return Err(SolverError::NoConvergence {
                    time_s: s.time_s,
                    retries: failures,
                    dt_s: h,
                    adaptive: Some(AdaptiveRetries {
                        failures,
                        next_dt_s: self.h_next,
                        dt_min_s: self.params.dt_min,
                    }),
                    cause: fail_cause,
                    likely: None,
                });
            }
        }
        s.time_s = t_end;
        Ok(())
    }

    /// Whether BDF2's history term alone, θ_l + a2 (W_n − W_{n−1}), would put an element that is
    /// at most saturated (θ_l ≤ θ_s) above saturation. The water the step adds then has no room,
    /// and the pore-full hand-back could only return it upstream in part (at w0 = 38.85 % the
    /// run ended 3.9e-8 above θ_s).
    fn history_overfills(&self, model: &Model, s: &State, a2: f64) -> bool {
        let m = &model.mat;
        let w1 = &self.prev[0].w;
        (0..model.net.n)
            .any(|i| s.theta_l[i] <= m.theta_s && s.theta_l[i] + a2 * (s.w[i] - w1[i]) > m.theta_s)
    }

    /// The rates de/dt, dW/dt and dI/dt of the initial state (for the first step's predictor).
    fn initial_rates(&mut self, model: &Model, s: &State, stats: &mut StepStats) {
        let ws = &mut self.ws;
        let m = &model.mat;
        let has_w = model.has_water_state();
        let n = model.net.n;
        ws.plate_now = model.plate_values(s.time_s);
        ws.e_it.copy_from_slice(&s.e);
        if has_w {
            ws.w_it.copy_from_slice(&s.w);
            ws.th.copy_from_slice(&s.theta_l);
            for i in 0..n {
                ws.i_hat[i] = self.ice[i];
                (ws.full[i], ws.lens[i]) = step_flags(model, s, i);
            }
        }
        // f = 1: the closure at the state itself (θ_old = W − I)
        stats.closure_iterations += close(model, ws, 1.0);
        fluxes(model, ws);
        for i in 0..n {
            let v = model.net.volume[i];
            ws.f0_e[i] = if model.heat { ws.rate_e[i] / v } else { 0.0 };
            ws.f0_w[i] = if model.water { ws.rate_w[i] / v } else { 0.0 };
            ws.f0_i[i] = if has_w && model.phase && !m.k_ph.is_infinite() {
                let (u, _, _) = m.curve.unfrozen_smooth(ws.t[i], s.w[i], m.onset_width);
                m.k_ph * (s.theta_l[i] - u)
            } else {
                0.0
            };
        }
        ws.have_f0 = true;
    }

    /// One attempted step of size h from `s` (left unchanged); the result is in the work arrays.
    /// `stop` is read before every Newton iteration ([`AttemptError::Stopped`] once set).
    fn attempt(
        &mut self,
        model: &Model,
        s: &State,
        h: f64,
        stats: &mut StepStats,
        stop: Option<&AtomicBool>,
    ) -> Result<Attempt, AttemptError> {
        let m = &model.mat;
        if self.nprev == 0 && !self.ws.have_f0 {
            self.initial_rates(model, s, stats);
        }
        let h1 = if self.nprev >= 1 {
            s.time_s - self.prev[0].t
        } else {
            0.0
        };
        let h2 = if self.nprev >= 2 {
            self.prev[0].t - self.prev[1].t
        } else {
            0.0
        };
        let mut k = StepCoefficients::new(h, h1, h2, self.nprev);
        if k.order == 2 && model.water && self.history_overfills(model, s, k.a2) {
            // as in the fixed-step BDF2: a history term that alone would put an element above
            // saturation makes the step backward Euler
            k = StepCoefficients::new(h, h1, h2, 1);
        }
        self.predict(model, s, h, &k, stats);
        self.ws.plate_now = model.plate_values(s.time_s + h);
        let f = if m.k_ph.is_infinite() {
            0.0
        } else {
            1.0 / (1.0 + k.gamma * m.k_ph)
        };
        let p = &self.params;
        let ws = &mut self.ws;
        ws.weights(model, s, p);
        let newton_tol = p.newton_frac / k.cerr.max(NEWTON_CERR_MIN);
        // each correction's solve may stop once its scaled residual's RMS over the 2n unknowns
        // is a fraction of the Newton tolerance (the scaled matrix is I + γ L Ã, so the
        // correction's error is about the residual's size)
        let gmres = GmresParams {
            abs_tol: p.linear_abs_frac * newton_tol * ((2 * model.net.n) as f64).sqrt(),
            ..p.gmres
        };
        let mut conv = false;
        let mut norm = f64::INFINITY;
        let mut prev_norm = f64::INFINITY;
        let mut it = 0u32;
        while !conv {
            if stop_requested(stop) {
                return Err(AttemptError::Stopped);
            }
            stats.closure_iterations += close(model, ws, f);
            fluxes(model, ws);
            let rmax = ws.residual(model, k.gamma);
            if !rmax.is_finite() {
                return Err(StepFailure::Newton {
                    iterations: it,
                    norm: rmax,
                }
                .into());
            }
            if it >= p.max_newton {
                return Err(StepFailure::Newton {
                    iterations: it,
                    norm,
                }
                .into());
            }
            it += 1;
            stats.newton_iterations += 1;
            stats.cg_solves += 1;
            let info = match ws.solve(model, k.gamma, &gmres, stop) {
                Ok(info) => info,
                Err(GmresError::Stopped { .. }) => return Err(AttemptError::Stopped),
                Err(e) => {
                    // a failed solve's iterations are work done: counted too
                    stats.cg_iterations += e.iterations() as u64;
                    return Err(StepFailure::from(e).into());
                }
            };
            stats.cg_iterations += info.iterations as u64;
            norm = ws.update(model);
            if !norm.is_finite() {
                return Err(StepFailure::Newton {
                    iterations: it,
                    norm,
                }
                .into());
            }
            conv = newton_converged(norm, prev_norm, newton_tol);
            prev_norm = norm;
        }
        // the balances projected at the final iterate (its plate flows at the linearised
        // temperatures: no flux evaluation after the last update), then the closure
        project_balances(model, ws, k.gamma);
        let q = ws.plate_q;
        let db = [0, 1, 2].map(|j| k.a2 * self.db_last[j] + k.gamma * q[j]);
        let v = ws.plate_v;
        let dv = [0, 1].map(|j| k.a2 * self.dv_last[j] + k.gamma * v[j]);
        stats.closure_iterations += close(model, ws, f);
        ws.check_liquid(model)?;
        if !model.heat && model.has_water_state() {
            for i in 0..model.net.n {
                ws.e_it[i] = enthalpy_density(m, ws.t[i], ws.w_it[i], ws.th[i]);
            }
        }
        Ok(Attempt {
            err: ws.local_error(model, k.cerr),
            order: k.order,
            db,
            dv,
        })
    }
}

mod bdf;
mod checkpoint;
mod elements;
mod levels;
mod newton;
mod params;

use bdf::StepCoefficients;
use elements::{ACT_UNSET, close, components, fluxes, project_balances};
use newton::newton_converged;
