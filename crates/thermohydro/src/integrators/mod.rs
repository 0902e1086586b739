//! Time integrators, separate from the physics: the adaptive monolithic BDF2 integrator of
//! [`adaptive`] (the default; its own module doc), and the two fixed-step schemes (`explicit.rs`,
//! `implicit.rs`; their formulas below), explicit (forward Euler, the paper's) and split
//! implicit (backward Euler or BDF2). Each scheme's parameters are resolved once from the
//! scene's `[time]` table when the [`Stepper`] is built ([`ExplicitParams`], [`ImplicitParams`],
//! [`adaptive::AdaptiveParams`]). The two fixed-step schemes advance one step in the same order
//! — water migration first (with the temperatures at the start of the step), then heat
//! together with phase change — and both update the primary variables (e, W) from
//! antisymmetric pair fluxes, so total water and Σ V e − ∫ plate heat flow are conserved to
//! round-off.
//!
//! Explicit step Δt (sub-step):
//!   W_i' = W_i + Δt/V_i [Σ_j Q_ij(θ, T) + Q_ib],  θ_l,i ← θ_l,i + (W_i' − W_i)
//!   (Q_ib the flow from an open plate, `crate::water::plate_flows`; 0 for a closed one, and
//!   in every formula below)
//!   e_i' = e_i + Δt/V_i [Σ_j h_ij (T_j − T_i) + Σ_b h_ib (T_b − T_i) + Σ_j ρ_w c_w T_up Q_ij]
//!   then the local phase-change closure ([`crate::phase_change::equilibrate`]) gives θ_l', T'.
//!   Stability (Gershgorin bound on the linearised operator, both checked every sub-step):
//!   heat Δt ≤ min_i V_i C_v,i / (Σ_j h_ij + Σ_b h_ib); water Δt ≤ min_i V_i / (φ'_i Σ_j C_ij),
//!   φ' = dφ/dθ_l, C_ij = K_s I_ij G_ij over migrating pairs. Sub-steps are ≤ safety × limit.
//!
//! Implicit step Δt:
//!   water: find θ with V_i (θ_i − θ_i^n)/Δt = Σ_j C_ij (φ_j(θ_j) − φ_i(θ_i)) (C_ij, zones and
//!   impedance at the start of the step) by Newton in the head increment δφ = φ' δθ, whose matrix
//!   diag(V_i/(Δt φ'_i)) + L_C is SPD; converged when max_i |R_i|/V_i ≤ newton_tol; then the
//!   mass-conservative update W^{n+1} = W^n + Δt/V Σ C (φ_j − φ_i) at the final heads.
//!   heat + phase change: find e with V_i (e_i − e_i*)/Δt = Σ_j h_ij (T_j − T_i) + Σ_b h_ib (T_b − T_i),
//!   T = T(e) through the closure (exact exponential relaxation at the end-of-step T), by Newton
//!   in e: (V_i/D_i) δT_i + Δt Σ h (δT_i − δT_j) + Δt h_ib δT_i = −R_i with D = dT/de; plateau
//!   elements (D = 0, isothermal step) have δT_i = 0 and take δe_i from their row. Converged when
//!   max_i |R_i|/(V_i C_v,i) ≤ newton_tol [K]; then the conservative update
//!   e^{n+1} = e* + Δt/V Σ(fluxes at the final T). A step that fails (Newton or CG) is retried
//!   with Δt/2 (counted in the statistics). Both Newton iterations start from the linear
//!   extrapolation of the previous step (e and, for the water, the migration change of W).

pub mod adaptive;
mod checkpoint;
mod explicit;
mod heat_rows;
mod implicit;
pub mod params;
mod plate_heat;

pub use params::{ExplicitParams, ImplicitParams};

use crate::boundary::{add_plate_flows, plate_diag};
use crate::error::SolverError;
use crate::heat::{add_conduction, frozen_factor, harmonic, heat_capacity, temperature};
use crate::linalg::{CgWork, LaplacianSystem, cg_in_place, scatter_pairs};
use crate::model::{Model, State};
use crate::phase_change::{equilibrate, equilibrate_state, relaxation_factor};
use crate::scene::{Scheme, TimeParams};
use crate::water::Migration;

/// Counters of a run.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct StepStats {
    /// Steps of the scene's dt (the last one before an output may be shorter).
    pub steps: u64,
    /// Integrator steps actually taken (explicit sub-steps; implicit steps incl. halved ones).
    pub substeps: u64,
    /// Implicit: step halvings after a failed convergence.
    pub retries: u64,
    /// Implicit: Newton iterations (heat + water).
    pub newton_iterations: u64,
    /// Implicit: Newton iterations of the water solve.
    pub newton_water: u64,
    /// Implicit: CG iterations of the water solve.
    pub cg_water: u64,
    /// Implicit: CG iterations.
    pub cg_iterations: u64,
    /// Implicit: CG solves.
    pub cg_solves: u64,
    /// Phase-change closure iterations (all elements).
    pub closure_iterations: u64,
    /// Explicit: most sub-steps in one scene step.
    pub max_substeps_per_step: u64,
    /// Explicit: smallest heat stability limit seen [s] (∞ if none).
    pub min_heat_limit_s: f64,
    /// Explicit: smallest water stability limit seen [s] (∞ if none).
    pub min_water_limit_s: f64,
    /// Largest number of pore-full elements at any step.
    pub max_pore_full: u64,
    /// Adaptive: steps rejected by the local error test (also counted in `retries`).
    pub error_rejections: u64,
    /// Adaptive: smallest accepted step [s] (∞ if none).
    pub min_step_s: f64,
    /// Adaptive: largest accepted step [s] (0 if none).
    pub max_step_s: f64,
}

/// Reusable work arrays of the fixed-step schemes (allocated once by [`Workspace::new`];
/// nothing is allocated in the step loop). Per element: length n (`model.net.n`); per pair:
/// length n_p (`model.net.h.len()`); per CSR entry: length `model.net.col.len()`. A field that
/// a model does not need (no frozen conductivity, no open plate) is empty. `explicit.rs` and
/// `implicit.rs` write them within a step; none carries meaning from one step to the next
/// except `sum_h` (fixed), `save` (the step's start) and `plate_heat` (running sums).
#[derive(Clone, Debug)]
pub struct Workspace {
    /// Heat flow into each element [W]: the explicit step's rate (conduction, plates,
    /// advection), and the advected heat of the implicit water step (written by the water
    /// pass, `Migration::pass`; read by the enthalpy update).
    rate_e: Vec<f64>,
    /// Water flow into each element [m³/s] (written by the water pass and the open plates;
    /// read by the explicit update and the implicit water residual).
    rate_w: Vec<f64>,
    /// Implicit heat Newton: conductive and plate heat flow into each element [W] at the
    /// iterate (written by `add_conduction` and the plate terms in `implicit_heat`).
    rate_heat: Vec<f64>,
    /// Water migration of the step: zones, half-conductances, pore-full flags, heads and the
    /// pair conductances (`crate::water::Migration`).
    mig: Migration,
    /// Per pair: frozen-conductivity factor of h_ij [-], the harmonic mean of the two
    /// elements' `fk` (MODEL §4, lagged: the state at the start of the step); written by
    /// `update_kfr`, empty without `heat.frozen_conductivity`.
    kfr: Vec<f64>,
    /// Per element: frozen-conductivity factor [-] (`crate::heat::frozen_factor`), for the
    /// plate conductances and `kfr`; written by `update_kfr`, empty without a frozen
    /// conductivity.
    fk: Vec<f64>,
    /// Per element: Σ_j h_ij + Σ_b h_ib [W/K] without frozen-conductivity factors, the explicit
    /// heat stability bound's denominator; fixed, computed by [`Workspace::new`].
    sum_h: Vec<f64>,
    /// Per element: liquid content θ_l [-] at the start of the heat step, the phase-change
    /// closure's starting value (`close_all`); written by both fixed-step schemes after the
    /// water step.
    theta_old: Vec<f64>,
    /// Per element: the implicit water Newton iterate θ_l [-] (written by `implicit_water`).
    theta_it: Vec<f64>,
    /// Per element: the start value e* of the implicit heat step [J/m³] (e^n, or BDF2's
    /// extrapolated start), written by `implicit_heat`.
    e_star: Vec<f64>,
    /// Per element: the Newton residual R_i, water [m³] or heat [J], of the current iterate.
    resid: Vec<f64>,
    /// Per element: the Newton correction, δφ [m] (water) or δT [K] (heat), solved by CG.
    dx: Vec<f64>,
    /// Per element: diagonal of the Newton matrix, V_i/φ'_i (+ h C_ib) [m²] for water or
    /// V_i/D_i + h Σ_b h_ib [J/K] for heat (0 for an element held fixed).
    diag: Vec<f64>,
    /// Per pair: the Newton matrix's off-diagonal coefficient, h C_ij [m²] (water) or
    /// h h_ij [J/K] (heat), h the step's effective implicit step.
    coef: Vec<f64>,
    /// `coef` scattered onto the CSR entries of the element graph (`scatter_pairs`), as the
    /// CG solve reads it.
    coef_csr: Vec<f64>,
    /// Per element: whether it takes part in the Newton correction (water: active and
    /// conducting; heat: dT/de > 0, not on the phase-change plateau).
    free: Vec<bool>,
    /// Per element: right-hand side −R_i of the Newton correction (0 where not `free`).
    rhs: Vec<f64>,
    /// Per element: dT/de [K·m³/J] at the closure's result (0 on the plateau, or when the
    /// temperature is prescribed), written by `close_all` (the explicit water sub-step's closure
    /// leaves it); the heat Newton matrix's D_i.
    dtde: Vec<f64>,
    /// Work vectors of the preconditioned CG solve.
    cg: CgWork,
    /// The state at the start of the implicit step: restored on a failed attempt, and the
    /// Newton predictor's and BDF2's y^n (written by `advance_implicit`).
    save: Option<State>,
    /// Compensated running sums of the plate and side heats and of the open plates' water
    /// (`plate_heat.rs`); kept across steps and in checkpoints.
    plate_heat: plate_heat::PlateHeat,
    /// Per element: (bottom, top) water flow from open plates [m³/s] of the step's last
    /// evaluation (empty for a closed system).
    plate_in: Vec<[f64; 2]>,
    /// Per element: conductance C_ib [m²/s] to the open plates (the water Newton matrix's
    /// diagonal; empty for a closed system).
    plate_c: Vec<f64>,
    /// The explicit scheme's conduction rows and plate couplings (`heat_rows.rs`), built by
    /// its first step when the model conducts heat without water migration and without a
    /// frozen conductivity; `None` otherwise.
    heat_rows: Option<heat_rows::HeatRows>,
    /// The explicit scheme's elements in parts with their pairs, one part per rayon thread, for
    /// its water pass on the threads ([`crate::water::PairParts`]), built by its first step with
    /// water migration on a network of at least `rows_min_elements` elements and more than one
    /// thread; `None` otherwise.
    pair_parts: Option<crate::water::PairParts>,
    /// Fewest elements for which the explicit sub-step's rows and element loops run on rayon's
    /// threads [-] (`heat_rows::PARALLEL_MIN_ELEMENTS`; the crate's tests lower it).
    rows_min_elements: usize,
    /// The elements touching each face, for the plate flows without a scan of every element.
    boundary: crate::boundary::BoundaryElements,
}

impl Workspace {
    /// Work arrays for a model.
    pub fn new(model: &Model) -> Self {
        let n = model.net.n;
        let np = model.net.h.len();
        let mut sum_h = vec![0.0; n];
        for p in 0..np {
            sum_h[model.net.pair_i[p] as usize] += model.net.h[p];
            sum_h[model.net.pair_j[p] as usize] += model.net.h[p];
        }
        let (pv, pc) = (model.plate_values(0.0), model.plate_conductances());
        for (i, s) in sum_h.iter_mut().enumerate() {
            *s += plate_diag(&pv, &pc, None, i);
        }
        Workspace {
            rate_e: vec![0.0; n],
            rate_w: vec![0.0; n],
            rate_heat: vec![0.0; n],
            mig: Migration::new(n, np),
            kfr: if model.kfr_ratio.is_some() {
                vec![1.0; np]
            } else {
                vec![]
            },
            fk: if model.kfr_ratio.is_some() {
                vec![1.0; n]
            } else {
                vec![]
            },
            sum_h,
            theta_old: vec![0.0; n],
            theta_it: vec![0.0; n],
            e_star: vec![0.0; n],
            resid: vec![0.0; n],
            dx: vec![0.0; n],
            diag: vec![0.0; n],
            coef: vec![0.0; np],
            coef_csr: vec![0.0; model.net.col.len()],
            free: vec![true; n],
            rhs: vec![0.0; n],
            dtde: vec![0.0; n],
            cg: CgWork::new(n),
            save: None,
            plate_heat: plate_heat::PlateHeat::default(),
            plate_in: if model.plates.open.is_empty() {
                vec![]
            } else {
                vec![[0.0; 2]; n]
            },
            plate_c: if model.plates.open.is_empty() {
                vec![]
            } else {
                vec![0.0; n]
            },
            heat_rows: None,
            pair_parts: None,
            rows_min_elements: heat_rows::PARALLEL_MIN_ELEMENTS,
            boundary: crate::boundary::BoundaryElements::of(&model.plate_conductances()),
        }
    }
}

/// Elements per parallel block of the per-element loops (water heads, phase-change closure).
pub const PAR_ELEMS: usize = 2048;

/// The parallel block size of the per-element loops for `n` elements (`None`: serial).
#[inline]
fn par_block(n: usize) -> Option<usize> {
    par_enabled(n).then_some(PAR_ELEMS)
}

/// Whether element loops run in parallel: more than two blocks and more than one rayon thread.
#[inline]
fn par_enabled(n: usize) -> bool {
    n > 2 * PAR_ELEMS && rayon::current_num_threads() > 1
}

impl Workspace {
    /// The block size of the explicit sub-step's rows and element loops on rayon's threads for
    /// a network of `n` elements: Some([`PAR_ELEMS`]) from `rows_min_elements` elements with
    /// more than one thread, `None` (serial) otherwise.
    fn rows_block(&self, n: usize) -> Option<usize> {
        (par_enabled(n) && n >= self.rows_min_elements).then_some(PAR_ELEMS)
    }
}

/// Frozen-conductivity element factors `fk` (for the plate conductances) and pair factors `kfr`
/// (lagged: state at the start of the step).
fn update_kfr(model: &Model, s: &State, ws: &mut Workspace) {
    if let Some(ratio) = model.kfr_ratio {
        let net = &model.net;
        for i in 0..net.n {
            ws.fk[i] = frozen_factor(ratio, s.w[i], s.theta_l[i]);
        }
        for p in 0..net.h.len() {
            let (i, j) = (net.pair_i[p] as usize, net.pair_j[p] as usize);
            ws.kfr[p] = harmonic(ws.fk[i], ws.fk[j]);
        }
    }
}

/// The element factors for [`crate::boundary::scaled_plate_conductance`] (`None` without a frozen
/// conductivity).
fn plate_fk<'a>(model: &Model, ws: &'a Workspace) -> Option<&'a [f64]> {
    model.kfr_ratio.map(|_| &ws.fk[..])
}

/// Closure of all elements after the primary variables (e, W) have been updated: θ_l and T
/// from e through the phase-change relation, relaxing from θ_old = `ws.theta_old`; fills
/// `ws.dtde`. Returns closure iterations.
fn close_all(model: &Model, s: &mut State, ws: &mut Workspace, f: f64) -> u64 {
    close_all_from(model, s, ws, f, false)
}

/// [`close_all`], or with `explicit` the explicit sub-step's closure: relaxing from the state's
/// own θ_l (what a copy of it into `ws.theta_old` would give, without the copy), and without
/// dT/de (`ws.dtde` is left as it is: the explicit scheme reads it nowhere; θ_l and T are the
/// same bits, [`crate::phase_change::equilibrate_state`]).
fn close_all_from(model: &Model, s: &mut State, ws: &mut Workspace, f: f64, explicit: bool) -> u64 {
    let m = &model.mat;
    let n = model.net.n;
    if !model.has_water_state() {
        let c = m.c_heat_only;
        for i in 0..n {
            s.t[i] = s.e[i] / c;
            ws.dtde[i] = 1.0 / c;
        }
        return 0;
    }
    if !model.heat {
        // Temperature prescribed (constant): relax the water state at fixed T; keep e consistent.
        for i in 0..n {
            let w = s.w[i];
            if model.phase {
                let (u, _) = m.curve.unfrozen(s.t[i], w);
                let old = if explicit {
                    s.theta_l[i]
                } else {
                    ws.theta_old[i]
                };
                s.theta_l[i] = (u + (old.min(w) - u) * f).clamp(0.0, w);
            } else {
                s.theta_l[i] = w;
            }
            s.e[i] = crate::heat::enthalpy_density(m, s.t[i], w, s.theta_l[i]);
            if !explicit {
                ws.dtde[i] = 0.0;
            }
        }
        return 0;
    }
    if !model.phase {
        for i in 0..n {
            s.theta_l[i] = s.w[i];
            s.t[i] = temperature(m, s.e[i], s.w[i], s.w[i]);
            if !explicit {
                ws.dtde[i] = 1.0 / heat_capacity(m, s.w[i], s.w[i]);
            }
        }
        return 0;
    }
    let (e, w) = (&s.e, &s.w);
    let old = &ws.theta_old[..];
    let body = |start: usize, th: &mut [f64], t: &mut [f64], dd: &mut [f64]| -> u64 {
        let mut its = 0u64;
        for k in 0..th.len() {
            let i = start + k;
            if explicit {
                let c = equilibrate_state(m, e[i], w[i], th[k], f, th[k]);
                (th[k], t[k]) = (c.theta_l, c.t);
                its += c.iterations as u64;
            } else {
                let c = equilibrate(m, e[i], w[i], old[i], f, th[k]);
                (th[k], t[k], dd[k]) = (c.theta_l, c.t, c.dt_de);
                its += c.iterations as u64;
            }
        }
        its
    };
    if par_enabled(n) {
        use rayon::prelude::*;
        s.theta_l
            .par_chunks_mut(PAR_ELEMS)
            .zip(s.t.par_chunks_mut(PAR_ELEMS))
            .zip(ws.dtde.par_chunks_mut(PAR_ELEMS))
            .enumerate()
            .map(|(b, ((th, t), dd))| body(b * PAR_ELEMS, th, t, dd))
            .sum()
    } else {
        body(0, &mut s.theta_l, &mut s.t, &mut ws.dtde)
    }
}

/// Time stepper: explicit, implicit or adaptive, with its resolved parameters and statistics.
#[derive(Clone, Debug)]
pub struct Stepper {
    /// Scheme.
    pub scheme: Scheme,
    /// Counters.
    pub stats: StepStats,
    ws: Workspace,
    hist: History,
    method: Method,
}

/// The scheme a [`Stepper`] runs with its parameters, resolved once from the scene's `[time]`
/// table.
#[derive(Clone, Debug)]
enum Method {
    /// Forward Euler with sub-steps.
    Explicit(ExplicitParams),
    /// Fixed-step split backward Euler or BDF2.
    Implicit(ImplicitParams),
    /// The adaptive monolithic BDF2 integrator (its parameters inside).
    Adaptive(Box<adaptive::Adaptive>),
}

/// The previous step (BDF2's second level and the Newton predictor of both implicit methods):
/// e^{n−1}, W^{n−1}, its step, plate heat increments and open-plate water increments.
#[derive(Clone, Debug, Default)]
struct History {
    valid: bool,
    e: Vec<f64>,
    w: Vec<f64>,
    h: f64,
    db_bottom: f64,
    db_top: f64,
    db_side: f64,
    dv_bottom: f64,
    dv_top: f64,
}

/// Variable-step BDF2 coefficients for step h after step h_prev (ω = h/h_prev):
/// y^{n+1} = a1 y^n − a2 y^{n−1} + h b f^{n+1}, a1 = (1+ω)²/(1+2ω), a2 = ω²/(1+2ω),
/// b = (1+ω)/(1+2ω). a1 − a2 = 1, so Σ V y is conserved when f is antisymmetric.
pub fn bdf2_coefficients(h: f64, h_prev: f64) -> (f64, f64, f64) {
    let w = h / h_prev;
    let d = 1.0 + 2.0 * w;
    ((1.0 + w) * (1.0 + w) / d, w * w / d, (1.0 + w) / d)
}

/// Largest step ratio at which BDF2 is used (zero-stability needs ω < 1 + √2).
pub const BDF2_MAX_RATIO: f64 = 2.4;

/// A step is finished when the time left is below this fraction of it [-]: the remainder is
/// then the rounding of the sum of its sub-steps (≈ 1e-16 relative per sub-step, at most
/// `time.max_substeps` = 1e5 of them), not time still to integrate.
pub const STEP_END_REL_TOL: f64 = 1e-12;

impl Stepper {
    /// A stepper for a model, running the scheme of `params` (`time.scheme`) with its
    /// parameters resolved from them ([`ExplicitParams`], [`ImplicitParams`],
    /// [`adaptive::AdaptiveParams`]).
    pub fn new(model: &Model, params: &TimeParams) -> Self {
        Stepper {
            scheme: params.scheme,
            stats: StepStats {
                min_heat_limit_s: f64::INFINITY,
                min_water_limit_s: f64::INFINITY,
                min_step_s: f64::INFINITY,
                ..Default::default()
            },
            ws: Workspace::new(model),
            hist: History::default(),
            method: match params.scheme {
                Scheme::Explicit => Method::Explicit(ExplicitParams::from_time(params)),
                Scheme::Implicit => Method::Implicit(ImplicitParams::from_time(params)),
                Scheme::Adaptive => Method::Adaptive(Box::new(adaptive::Adaptive::new(
                    model,
                    adaptive::AdaptiveParams::from_time(params),
                ))),
            },
        }
    }

    /// Advances `s` by `dt` [s] (explicit: in sub-steps below the stability limit, or an error in
    /// strict mode; implicit: one step, halved on failure).
    pub fn advance(&mut self, model: &Model, s: &mut State, dt: f64) -> Result<(), SolverError> {
        self.advance_or_stop(model, s, dt, None)
    }

    /// [`Stepper::advance`], watching `stop`: the adaptive scheme reads it before every
    /// attempted step and Newton iteration and, once it is set, abandons the attempt and returns
    /// [`SolverError::Interrupted`] with `s` at its last completed step
    /// ([`adaptive::Adaptive::advance_or_stop`]); the fixed-step schemes finish their step (a
    /// bounded one: `time.max_substeps`, `time.max_retries`), and the caller reads the flag after
    /// it.
    pub fn advance_or_stop(
        &mut self,
        model: &Model,
        s: &mut State,
        dt: f64,
        stop: Option<&std::sync::atomic::AtomicBool>,
    ) -> Result<(), SolverError> {
        self.stats.steps += 1;
        let t_end = s.time_s + dt;
        match &mut self.method {
            Method::Explicit(p) => {
                let p = *p;
                self.advance_explicit(model, s, dt, &p)?
            }
            Method::Implicit(p) => {
                let p = *p;
                self.advance_implicit(model, s, dt, t_end, &p)?
            }
            Method::Adaptive(a) => a.advance_or_stop(model, s, dt, &mut self.stats, stop)?,
        }
        // Every scheme ends the step at t_end itself, not at the sum of its sub-steps (which
        // differs from it by round-off).
        s.time_s = t_end;
        Ok(())
    }
}
