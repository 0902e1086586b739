//! Time integrators, separate from the physics: the adaptive monolithic BDF2 integrator of
//! [`adaptive`] (the default; its own module doc), and below the two fixed-step schemes,
//! explicit (forward Euler, the paper's) and split implicit (backward Euler or BDF2). The two fixed-step schemes advance one step in the same order — water migration first (with the
//! temperatures at the start of the step), then heat together with phase change — and both
//! update the primary variables (e, W) from antisymmetric pair fluxes, so total water and
//! Σ V e − ∫ plate heat flow are conserved to round-off.
//!
//! Explicit step Δt (sub-step):
//!   W_i' = W_i + Δt/V_i Σ_j Q_ij(θ, T),  θ_l,i ← θ_l,i + (W_i' − W_i)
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

use crate::boundary::{add_plate_flows, plate_diag};
use crate::error::SolverError;
use crate::heat::{add_conduction, frozen_factor, harmonic, heat_capacity, temperature};
use crate::linalg::{CgParams, CgWork, LaplacianSystem, cg_in_place, scatter_pairs};
use crate::model::{Model, State};
use crate::phase_change::{equilibrate, relaxation_factor};
use crate::scene::{Scheme, TimeParams};
use crate::water::{half_impedance, head};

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

/// Reusable work arrays (allocated once; nothing is allocated in the step loop).
#[derive(Clone, Debug)]
pub struct Workspace {
    rate_e: Vec<f64>,
    rate_w: Vec<f64>,
    active: Vec<bool>,
    half_imp: Vec<f64>,
    full: Vec<bool>,
    phi: Vec<f64>,
    dphi: Vec<f64>,
    cw: Vec<f64>,
    csum: Vec<f64>,
    kfr: Vec<f64>,
    sum_h: Vec<f64>,
    theta_old: Vec<f64>,
    theta_it: Vec<f64>,
    e_star: Vec<f64>,
    resid: Vec<f64>,
    dx: Vec<f64>,
    diag: Vec<f64>,
    coef: Vec<f64>,
    coef_csr: Vec<f64>,
    free: Vec<bool>,
    rhs: Vec<f64>,
    dtde: Vec<f64>,
    cg: CgWork,
    save: Option<State>,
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
        for (i, s) in sum_h.iter_mut().enumerate() {
            *s += plate_diag(&model.plates, &model.net.hb_bottom, &model.net.hb_top, i);
        }
        Workspace {
            rate_e: vec![0.0; n],
            rate_w: vec![0.0; n],
            active: vec![false; n],
            half_imp: vec![1.0; n],
            full: vec![false; n],
            phi: vec![0.0; n],
            dphi: vec![0.0; n],
            cw: vec![0.0; np],
            csum: vec![0.0; n],
            kfr: if model.kfr_ratio.is_some() {
                vec![1.0; np]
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
        }
    }
}

/// Per-element water prerequisites at the start of a step: migrating zone (T ≥ T_s), half
/// impedances, pore-full flags; returns the number of pore-full elements.
fn water_prep(model: &Model, s: &State, ws: &mut Workspace) -> u64 {
    let m = &model.mat;
    let mut nfull = 0;
    for i in 0..model.net.n {
        let ice = m.ice(s.w[i], s.theta_l[i]);
        ws.active[i] = s.t[i] >= m.t_seg;
        // 0 for an element that does not migrate, so that C_p = K_s half_i half_j G_p vanishes
        // for every pair with such an end
        ws.half_imp[i] = if !ws.active[i] {
            0.0
        } else if ice > 0.0 {
            half_impedance(m, ice)
        } else {
            1.0
        };
        ws.full[i] = s.theta_l[i] + ice >= m.porosity;
        nfull += ws.full[i] as u64;
    }
    nfull
}

/// Heads φ_i and φ'_i of the migrating elements at liquid contents `theta` (element-parallel
/// in blocks of [`PAR_ELEMS`]: the suction costs two powers and an exponential per element).
fn water_heads(model: &Model, theta: &[f64], ws: &mut Workspace) {
    use rayon::prelude::*;
    let m = &model.mat;
    let c = &model.net.center;
    let act = &ws.active;
    let body = |start: usize, phi: &mut [f64], dphi: &mut [f64]| {
        for k in 0..phi.len() {
            let i = start + k;
            if act[i] {
                let (p, dp) = head(m, theta[i], c[i][2]);
                phi[k] = p;
                dphi[k] = dp;
            }
        }
    };
    if par_enabled(model.net.n) {
        ws.phi
            .par_chunks_mut(PAR_ELEMS)
            .zip(ws.dphi.par_chunks_mut(PAR_ELEMS))
            .enumerate()
            .for_each(|(b, (p, d))| body(b * PAR_ELEMS, p, d));
    } else {
        body(0, &mut ws.phi, &mut ws.dphi);
    }
}

/// Elements per parallel block of the per-element loops (water heads, phase-change closure).
pub const PAR_ELEMS: usize = 2048;

/// Whether element loops run in parallel: more than two blocks and more than one rayon thread.
#[inline]
fn par_enabled(n: usize) -> bool {
    n > 2 * PAR_ELEMS && rayon::current_num_threads() > 1
}

/// One pass over the pairs: water conductances C_p = K_s I_p G_p [m²/s] (0 unless both ends
/// migrate; 0 if the flow would enter a pore-full element) into `cw` with their per-element sums
/// `csum`, and the water fluxes Q_p = C_p (φ_j − φ_i) [m³/s] (positive into i) into `rate_w`
/// (which this zeroes first). With `advect`, the advected sensible heat ρ_w c_w T_up Q
/// (T_up = upwind temperature) and with `conduct` the conduction h_p (T_j − T_i) are added to
/// `rate_e` [W] in the same pass (the caller zeroes `rate_e`). Needs [`water_prep`] and
/// [`water_heads`] for this state.
fn water_pass(model: &Model, t: &[f64], ws: &mut Workspace, advect: bool, conduct: bool) {
    let net = &model.net;
    let ks = model.mat.k_sat;
    let cl = model.mat.c_liq;
    ws.csum.iter_mut().for_each(|x| *x = 0.0);
    ws.rate_w.iter_mut().for_each(|x| *x = 0.0);
    let kfr = model.kfr_ratio.is_some();
    for p in 0..net.g.len() {
        let (i, j) = (net.pair_i[p] as usize, net.pair_j[p] as usize);
        let (phi_i, phi_j) = (ws.phi[i], ws.phi[j]);
        let into_i = phi_j > phi_i;
        let blocked = if into_i { ws.full[i] } else { ws.full[j] };
        let c = if blocked {
            0.0
        } else {
            ks * ws.half_imp[i] * ws.half_imp[j] * net.g[p]
        };
        ws.cw[p] = c;
        ws.csum[i] += c;
        ws.csum[j] += c;
        let q = c * (phi_j - phi_i);
        ws.rate_w[i] += q;
        ws.rate_w[j] -= q;
        if advect || conduct {
            let mut a = 0.0;
            if advect {
                a = cl * if into_i { t[j] } else { t[i] } * q;
            }
            if conduct {
                let h = if kfr { net.h[p] * ws.kfr[p] } else { net.h[p] };
                a += h * (t[j] - t[i]);
            }
            ws.rate_e[i] += a;
            ws.rate_e[j] -= a;
        }
    }
}

/// Adds the water fluxes Q_ij = C_p (φ_j − φ_i) to `rate_w` [m³/s] and, if heat runs, their
/// advected sensible heat ρ_w c_w T_up Q to `rate_e` [W] (T_up = upwind temperature).
fn water_flux_rates(model: &Model, t: &[f64], ws: &mut Workspace, heat: bool) {
    let net = &model.net;
    let cl = model.mat.c_liq;
    for p in 0..net.g.len() {
        let c = ws.cw[p];
        if c == 0.0 {
            continue;
        }
        let (i, j) = (net.pair_i[p] as usize, net.pair_j[p] as usize);
        let q = c * (ws.phi[j] - ws.phi[i]);
        ws.rate_w[i] += q;
        ws.rate_w[j] -= q;
        if heat {
            let tup = if q > 0.0 { t[j] } else { t[i] };
            let a = cl * tup * q;
            ws.rate_e[i] += a;
            ws.rate_e[j] -= a;
        }
    }
}

/// Solves a Newton correction (diag(`ws.diag`) + L(`ws.coef_csr`)) `ws.dx` = `ws.rhs` over the
/// `ws.free` elements by preconditioned CG from `ws.dx` = 0; returns the CG iterations. The same
/// symmetric positive definite structure serves the heat and the water Newton iterations.
fn solve_newton_correction(
    ws: &mut Workspace,
    row_ptr: &[u32],
    col: &[u32],
    cgp: &CgParams,
    what: &str,
) -> Result<u64, String> {
    let sys = LaplacianSystem {
        diag: &ws.diag,
        coef: &ws.coef_csr,
        row_ptr,
        col,
        free: Some(&ws.free),
    };
    let info = cg_in_place(&sys, &ws.rhs, &mut ws.dx, cgp, &mut ws.cg)
        .map_err(|e| format!("{what}: {e}"))?;
    Ok(info.iterations as u64)
}

/// Frozen-conductivity pair factors (lagged: state at the start of the step).
fn update_kfr(model: &Model, s: &State, ws: &mut Workspace) {
    if let Some(ratio) = model.kfr_ratio {
        let net = &model.net;
        for p in 0..net.h.len() {
            let (i, j) = (net.pair_i[p] as usize, net.pair_j[p] as usize);
            let fi = frozen_factor(ratio, s.w[i], s.theta_l[i]);
            let fj = frozen_factor(ratio, s.w[j], s.theta_l[j]);
            ws.kfr[p] = harmonic(fi, fj);
        }
    }
}

/// Closure of all elements after the primary variables (e, W) have been updated: θ_l and T
/// from e through the phase-change relation; fills `ws.dtde`. Returns closure iterations.
fn close_all(model: &Model, s: &mut State, ws: &mut Workspace, f: f64) -> u64 {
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
                s.theta_l[i] = (u + (ws.theta_old[i].min(w) - u) * f).clamp(0.0, w);
            } else {
                s.theta_l[i] = w;
            }
            s.e[i] = crate::heat::enthalpy_density(m, s.t[i], w, s.theta_l[i]);
            ws.dtde[i] = 0.0;
        }
        return 0;
    }
    if !model.phase {
        for i in 0..n {
            s.theta_l[i] = s.w[i];
            s.t[i] = temperature(m, s.e[i], s.w[i], s.w[i]);
            ws.dtde[i] = 1.0 / heat_capacity(m, s.w[i], s.w[i]);
        }
        return 0;
    }
    let (e, w, old) = (&s.e, &s.w, &ws.theta_old);
    let body = |start: usize, th: &mut [f64], t: &mut [f64], dd: &mut [f64]| -> u64 {
        let mut its = 0u64;
        for k in 0..th.len() {
            let i = start + k;
            let c = equilibrate(m, e[i], w[i], old[i], f, th[k]);
            th[k] = c.theta_l;
            t[k] = c.t;
            dd[k] = c.dt_de;
            its += c.iterations as u64;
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

/// Explicit stability limits (heat, water) [s] with the element that sets each (sample index).
/// Water limits need `water_prep`, `water_heads` and [`water_pass`] done for this state.
fn explicit_limits(model: &Model, s: &State, ws: &Workspace) -> ((f64, usize), (f64, usize)) {
    let m = &model.mat;
    let net = &model.net;
    let mut heat = (f64::INFINITY, 0usize);
    if model.heat {
        for i in 0..net.n {
            let c = if model.has_water_state() {
                heat_capacity(m, s.w[i], s.theta_l[i])
            } else {
                m.c_heat_only
            };
            let sh = if model.kfr_ratio.is_some() {
                f64::NAN
            } else {
                ws.sum_h[i]
            };
            let sh = if sh.is_nan() {
                // frozen conductivity: Σ h·factor
                let mut x = plate_diag(&model.plates, &net.hb_bottom, &net.hb_top, i);
                for k in net.row_ptr[i] as usize..net.row_ptr[i + 1] as usize {
                    let p = net.csr_pair[k] as usize;
                    x += net.h[p] * ws.kfr[p];
                }
                x
            } else {
                sh
            };
            if sh > 0.0 {
                let lim = net.volume[i] * c / sh;
                if lim < heat.0 {
                    heat = (lim, i);
                }
            }
        }
    }
    let mut water = (f64::INFINITY, 0usize);
    if model.water {
        for i in 0..net.n {
            let d = ws.dphi[i] * ws.csum[i];
            if ws.active[i] && d > 0.0 {
                let lim = net.volume[i] / d;
                if lim < water.0 {
                    water = (lim, i);
                }
            }
        }
    }
    (heat, water)
}

/// Time stepper: explicit or implicit, with its parameters and statistics.
#[derive(Clone, Debug)]
pub struct Stepper {
    /// Scheme.
    pub scheme: Scheme,
    /// Time parameters (dt, safety, strict, Newton/CG tolerances).
    pub params: TimeParams,
    /// Counters.
    pub stats: StepStats,
    ws: Workspace,
    hist: History,
    adaptive: Option<Box<adaptive::Adaptive>>,
}

/// The previous step (BDF2's second level and the Newton predictor of both implicit methods):
/// e^{n−1}, W^{n−1}, its step and plate heat increments.
#[derive(Clone, Debug, Default)]
struct History {
    valid: bool,
    e: Vec<f64>,
    w: Vec<f64>,
    h: f64,
    db_bottom: f64,
    db_top: f64,
}

/// Variable-step BDF2 coefficients for step h after step h_prev (ω = h/h_prev):
/// y^{n+1} = a1 y^n − a2 y^{n−1} + h b f^{n+1}, a1 = (1+ω)²/(1+2ω), a2 = ω²/(1+2ω),
/// b = (1+ω)/(1+2ω). a1 − a2 = 1, so Σ V y is conserved when f is antisymmetric.
pub(crate) fn bdf2_coefficients(h: f64, h_prev: f64) -> (f64, f64, f64) {
    let w = h / h_prev;
    let d = 1.0 + 2.0 * w;
    ((1.0 + w) * (1.0 + w) / d, w * w / d, (1.0 + w) / d)
}

/// Largest step ratio at which BDF2 is used (zero-stability needs ω < 1 + √2).
pub const BDF2_MAX_RATIO: f64 = 2.4;

impl Stepper {
    /// A stepper for a model.
    pub fn new(model: &Model, params: &TimeParams) -> Self {
        Stepper {
            scheme: params.scheme,
            params: params.clone(),
            stats: StepStats {
                min_heat_limit_s: f64::INFINITY,
                min_water_limit_s: f64::INFINITY,
                min_step_s: f64::INFINITY,
                ..Default::default()
            },
            ws: Workspace::new(model),
            hist: History::default(),
            adaptive: (params.scheme == Scheme::Adaptive).then(|| {
                Box::new(adaptive::Adaptive::new(
                    model,
                    adaptive::AdaptiveParams::from_time(params),
                ))
            }),
        }
    }

    fn bdf2(&self) -> bool {
        self.scheme == Scheme::Implicit
            && self.params.implicit_method == crate::scene::ImplicitMethod::Bdf2
    }

    /// Advances `s` by `dt` [s] (explicit: in sub-steps below the stability limit, or an error in
    /// strict mode; implicit: one step, halved on failure).
    pub fn advance(&mut self, model: &Model, s: &mut State, dt: f64) -> Result<(), SolverError> {
        self.stats.steps += 1;
        match self.scheme {
            Scheme::Explicit => self.advance_explicit(model, s, dt),
            Scheme::Implicit => self.advance_implicit(model, s, dt),
            Scheme::Adaptive => {
                let a = self.adaptive.as_mut().expect("adaptive stepper");
                a.advance(model, s, dt, &mut self.stats)
            }
        }
    }

    fn advance_explicit(
        &mut self,
        model: &Model,
        s: &mut State,
        dt: f64,
    ) -> Result<(), SolverError> {
        let t_end = s.time_s + dt;
        let mut remaining = dt;
        let mut nsub = 0u64;
        let mut first = true;
        while remaining > 0.0 {
            let ws = &mut self.ws;
            if model.has_water_state() {
                update_kfr(model, s, ws);
            }
            // Rates first (they do not depend on the sub-step), then the limits from the
            // conductances of the same pass, then the sub-step.
            ws.rate_e.iter_mut().for_each(|x| *x = 0.0);
            if model.water {
                let nfull = water_prep(model, s, ws);
                self.stats.max_pore_full = self.stats.max_pore_full.max(nfull);
                water_heads(model, &s.theta_l, ws);
                water_pass(model, &s.t, ws, model.heat, model.heat);
            } else if model.heat {
                let kfr = model.kfr_ratio.map(|_| &ws.kfr[..]);
                let net = &model.net;
                add_conduction(&net.pair_i, &net.pair_j, &net.h, kfr, &s.t, &mut ws.rate_e);
            }
            let plate_w = if model.heat {
                let net = &model.net;
                add_plate_flows(
                    &model.plates,
                    &net.hb_bottom,
                    &net.hb_top,
                    &s.t,
                    &mut ws.rate_e,
                )
            } else {
                (0.0, 0.0)
            };
            let ((lh, ih), (lw, iw)) = explicit_limits(model, s, ws);
            self.stats.min_heat_limit_s = self.stats.min_heat_limit_s.min(lh);
            self.stats.min_water_limit_s = self.stats.min_water_limit_s.min(lw);
            let (lim, who, proc_) = if lh <= lw {
                (lh, ih, "heat")
            } else {
                (lw, iw, "water")
            };
            let allowed = self.params.safety * lim;
            if first && self.params.strict && dt > allowed {
                return Err(SolverError::Stability {
                    process: proc_,
                    dt_s: dt,
                    limit_s: lim,
                    allowed_s: allowed,
                    particle: model.net.particle[who] as usize,
                    time_s: s.time_s,
                });
            }
            first = false;
            let h = if remaining <= allowed {
                remaining
            } else {
                let k = (remaining / allowed).ceil();
                if nsub as f64 + k > self.params.max_substeps as f64 {
                    return Err(SolverError::TooManySubsteps {
                        process: proc_,
                        dt_s: dt,
                        limit_s: lim,
                        needed: nsub as f64 + k,
                        max: self.params.max_substeps,
                        particle: model.net.particle[who] as usize,
                        time_s: s.time_s,
                    });
                }
                remaining / k
            };
            self.explicit_substep(model, s, h, plate_w)?;
            nsub += 1;
            remaining -= h;
            if remaining < 1e-12 * dt {
                break;
            }
        }
        s.time_s = t_end;
        self.stats.substeps += nsub;
        self.stats.max_substeps_per_step = self.stats.max_substeps_per_step.max(nsub);
        Ok(())
    }

    /// One forward-Euler sub-step of size h from the rates in the workspace (computed for this
    /// state by `advance_explicit`); `plate_w` = the plate heat flows (bottom, top) [W].
    fn explicit_substep(
        &mut self,
        model: &Model,
        s: &mut State,
        h: f64,
        plate_w: (f64, f64),
    ) -> Result<(), SolverError> {
        let ws = &mut self.ws;
        let net = &model.net;
        if model.heat {
            s.heat_in_bottom_j += h * plate_w.0;
            s.heat_in_top_j += h * plate_w.1;
            for i in 0..net.n {
                s.e[i] += h * ws.rate_e[i] / net.volume[i];
            }
        }
        if model.water {
            for i in 0..net.n {
                let dw = h * ws.rate_w[i] / net.volume[i];
                s.w[i] += dw;
                s.theta_l[i] += dw;
                if !(s.theta_l[i] > 0.0) {
                    return Err(SolverError::OutOfRange {
                        time_s: s.time_s,
                        particle: net.particle[i] as usize,
                        message: format!("explicit water step made θ_l = {} ≤ 0", s.theta_l[i]),
                    });
                }
            }
        }
        // the phase change relaxes from the liquid content after migration
        if model.has_water_state() {
            ws.theta_old.copy_from_slice(&s.theta_l);
        }
        let f = relaxation_factor(model.mat.k_ph, h);
        self.stats.closure_iterations += close_all(model, s, ws, f);
        Ok(())
    }

    fn advance_implicit(
        &mut self,
        model: &Model,
        s: &mut State,
        dt: f64,
    ) -> Result<(), SolverError> {
        let t_end = s.time_s + dt;
        let mut remaining = dt;
        let mut h = dt;
        let mut halvings = 0u32;
        while remaining > 1e-12 * dt {
            h = h.min(remaining);
            // Save the state for a retry (reusing the allocation).
            match &mut self.ws.save {
                Some(sv) => sv.clone_from(s),
                None => self.ws.save = Some(s.clone()),
            }
            match self.implicit_step(model, s, h) {
                Ok(()) => {
                    // The previous step: BDF2's second level and the Newton predictor.
                    {
                        let sv = self.ws.save.as_ref().expect("saved");
                        let hist = &mut self.hist;
                        hist.e.clone_from(&sv.e);
                        hist.w.clone_from(&sv.w);
                        hist.h = h;
                        hist.db_bottom = s.heat_in_bottom_j - sv.heat_in_bottom_j;
                        hist.db_top = s.heat_in_top_j - sv.heat_in_top_j;
                        hist.valid = true;
                    }
                    self.stats.substeps += 1;
                    remaining -= h;
                    s.time_s = t_end - remaining;
                    if halvings > 0 && h < dt {
                        // grow back towards dt after a success
                        h = (2.0 * h).min(dt);
                        halvings = halvings.saturating_sub(1);
                    }
                }
                Err(msg) => {
                    s.clone_from(self.ws.save.as_ref().expect("saved"));
                    self.stats.retries += 1;
                    halvings += 1;
                    if halvings > self.params.max_retries {
                        return Err(SolverError::NoConvergence {
                            time_s: s.time_s,
                            retries: halvings - 1,
                            dt_s: h,
                            message: msg,
                        });
                    }
                    h *= 0.5;
                }
            }
        }
        s.time_s = t_end;
        Ok(())
    }

    /// One backward-Euler step of size h; Err(message) if Newton or CG fails (state then invalid).
    fn implicit_step(&mut self, model: &Model, s: &mut State, h: f64) -> Result<(), String> {
        let precond = match self.params.preconditioner {
            crate::scene::PreconditionerKind::Jacobi => crate::linalg::Preconditioner::Jacobi,
            crate::scene::PreconditionerKind::Sgs => {
                crate::linalg::Preconditioner::SymmetricGaussSeidel
            }
        };
        let cgp = CgParams {
            tol: self.params.cg_tol,
            max_iter: self.params.cg_max_iter as usize,
            precond,
        };
        let tol = self.params.newton_tol;
        let max_newton = self.params.max_newton;
        let net = &model.net;
        let m = &model.mat;
        let n = net.n;
        let use_bdf2 = self.bdf2();
        let ws = &mut self.ws;
        // BDF2 (variable step) or backward Euler: y^{n+1} = a1 y^n − a2 y^{n−1} + h b f^{n+1}.
        let hist = &self.hist;
        let (a2, b) = if use_bdf2 && hist.valid && h / hist.h <= BDF2_MAX_RATIO {
            let (_, a2, b) = bdf2_coefficients(h, hist.h);
            (a2, b)
        } else {
            (0.0, 1.0)
        };
        let bdf = a2 != 0.0;
        let hb = h * b; // effective step of the implicit flux term
        // Newton starts from the linear extrapolation of the last step,
        // y_guess = y* + (ω − a2)(y^n − y^{n−1}), ω = h/h_prev (y* = the start value the scheme
        // uses: y^n, or BDF2's y^n + a2 (y^n − y^{n−1})); it changes where Newton starts, not
        // the equations it solves.
        let predict = if hist.valid { h / hist.h - a2 } else { 0.0 };
        if model.has_water_state() {
            update_kfr(model, s, ws);
        }
        if bdf && model.water {
            // W* = a1 W^n − a2 W^{n−1} = W^n + a2 (W^n − W^{n−1}); the liquid carries the change.
            for i in 0..n {
                let dw = a2 * (s.w[i] - hist.w[i]);
                s.w[i] += dw;
                s.theta_l[i] += dw;
                if !(s.theta_l[i] > 0.0) {
                    return Err(format!(
                        "BDF2 extrapolation made θ_l = {} ≤ 0 at particle {}",
                        s.theta_l[i], net.particle[i]
                    ));
                }
            }
        }
        ws.rate_e.iter_mut().for_each(|x| *x = 0.0);
        // ---- water ----
        if model.water {
            let nfull = water_prep(model, s, ws);
            self.stats.max_pore_full = self.stats.max_pore_full.max(nfull);
            ws.theta_it.copy_from_slice(&s.theta_l);
            if predict != 0.0 {
                // migration alone changes W, so W^n − W^{n−1} is the migration part of Δθ_l
                let sv = ws.save.as_ref().expect("the step's start state is saved");
                for i in 0..n {
                    let hi = m.theta_s.max(s.theta_l[i]);
                    let g = s.theta_l[i] + predict * (sv.w[i] - hist.w[i]);
                    ws.theta_it[i] = g.clamp(1e-4, hi);
                }
            }
            let mut converged = false;
            for _ in 0..max_newton {
                self.stats.newton_iterations += 1;
                self.stats.newton_water += 1;
                let th = std::mem::take(&mut ws.theta_it);
                water_heads(model, &th, ws);
                ws.theta_it = th;
                // residual R_i = V_i (θ_i − θ_i^n) − h Σ C (φ_j − φ_i)
                water_pass(model, &s.t, ws, false, false);
                let mut rmax = 0.0f64;
                for i in 0..n {
                    let r = net.volume[i] * (ws.theta_it[i] - s.theta_l[i]) - hb * ws.rate_w[i];
                    ws.resid[i] = r;
                    let free = ws.active[i] && ws.csum[i] > 0.0;
                    ws.free[i] = free;
                    if free {
                        // The residual cannot be computed more exactly than the round-off of
                        // its flux terms, h Σ_j C_ij (φ_j − φ_i) with heads |φ| up to 1e8 m in a
                        // dry soil: measure it against tol plus that floor (64 ε h Σ C |φ_i| / V_i;
                        // the conservative update below keeps the water balance exact anyway).
                        let floor = 64.0 * f64::EPSILON * hb * ws.csum[i] * ws.phi[i].abs();
                        rmax = rmax.max((r.abs() - floor).max(0.0) / net.volume[i]);
                    }
                }
                if rmax <= tol {
                    converged = true;
                    break;
                }
                for i in 0..n {
                    ws.diag[i] = if ws.free[i] {
                        net.volume[i] / ws.dphi[i].max(1e-3)
                    } else {
                        0.0
                    };
                    ws.rhs[i] = if ws.free[i] { -ws.resid[i] } else { 0.0 };
                    ws.dx[i] = 0.0;
                }
                for p in 0..ws.cw.len() {
                    ws.coef[p] = hb * ws.cw[p];
                }
                scatter_pairs(&ws.coef, &net.csr_pair, &mut ws.coef_csr);
                let its = solve_newton_correction(ws, &net.row_ptr, &net.col, &cgp, "water")?;
                self.stats.cg_iterations += its;
                self.stats.cg_water += its;
                self.stats.cg_solves += 1;
                for i in 0..n {
                    if ws.free[i] {
                        // Damped: a Newton update may change θ_l by at most half of itself. The
                        // suction of a dry soil rises super-exponentially as θ_l falls, so an
                        // undamped linearised step overshoots by orders of magnitude there (it
                        // failed at t = 0 for θ0 = 0.02 even at dt/2¹²); near θ0 ≈ 0.26 the cap
                        // never binds.
                        let d = ws.dx[i] / ws.dphi[i].max(1e-3);
                        let cap = 0.5 * ws.theta_it[i];
                        let d = d.clamp(-cap, cap);
                        // Only θ_l ≤ θ_s bounds the iterate. The pore-full rule is applied as
                        // it is in the explicit scheme, lagged: `water_prep` flags elements full at
                        // the start of the step and their inflow conductances are zero. Clamping
                        // the iterate to the free pore space as well contradicts that flag for an
                        // element just short of full (its inflow stays open but its content cannot
                        // rise), and Newton then stalls at a fixed residual (seen at T = T_s).
                        let hi = m.theta_s.max(s.theta_l[i]);
                        ws.theta_it[i] = (ws.theta_it[i] + d).clamp(1e-4, hi);
                    }
                }
            }
            if !converged {
                return Err(format!(
                    "water Newton did not reach {tol:e} in {max_newton} iterations"
                ));
            }
            // Conservative update with the final heads (computed in the last iteration).
            ws.rate_w.iter_mut().for_each(|x| *x = 0.0);
            water_flux_rates(model, &s.t, ws, model.heat);
            for i in 0..n {
                let dw = hb * ws.rate_w[i] / net.volume[i];
                s.w[i] += dw;
                s.theta_l[i] += dw;
                if !(s.theta_l[i] > 0.0) {
                    return Err(format!(
                        "water step made θ_l = {} ≤ 0 at particle {}",
                        s.theta_l[i], net.particle[i]
                    ));
                }
            }
            if model.heat {
                for i in 0..n {
                    s.e[i] += hb * ws.rate_e[i] / net.volume[i];
                }
            }
        }
        if model.has_water_state() {
            ws.theta_old.copy_from_slice(&s.theta_l);
        }
        let f = relaxation_factor(m.k_ph, h);
        if !model.heat {
            self.stats.closure_iterations += close_all(model, s, ws, f);
            return Ok(());
        }
        // ---- heat + phase change ----
        if bdf {
            // e* = a1 e^n − a2 e^{n−1} (+ advected heat, already added to s.e)
            let sv = ws.save.as_ref().expect("the step's start state is saved");
            for i in 0..n {
                s.e[i] += a2 * (sv.e[i] - hist.e[i]);
            }
        }
        ws.e_star.copy_from_slice(&s.e);
        if predict != 0.0 {
            let sv = ws.save.as_ref().expect("the step's start state is saved");
            for i in 0..n {
                s.e[i] += predict * (sv.e[i] - hist.e[i]);
            }
        }
        self.stats.closure_iterations += close_all(model, s, ws, f);
        let kfr_on = model.kfr_ratio.is_some();
        for p in 0..net.h.len() {
            ws.coef[p] = hb * net.h[p] * if kfr_on { ws.kfr[p] } else { 1.0 };
        }
        scatter_pairs(&ws.coef, &net.csr_pair, &mut ws.coef_csr);
        let mut converged = false;
        for _ in 0..max_newton {
            self.stats.newton_iterations += 1;
            // flux rates at the current iterate
            ws.rate_w.iter_mut().for_each(|x| *x = 0.0); // reuse as heat rate
            let kfr = if kfr_on { Some(&ws.kfr[..]) } else { None };
            add_conduction(&net.pair_i, &net.pair_j, &net.h, kfr, &s.t, &mut ws.rate_w);
            add_plate_flows(
                &model.plates,
                &net.hb_bottom,
                &net.hb_top,
                &s.t,
                &mut ws.rate_w,
            );
            let mut rmax = 0.0f64;
            for i in 0..n {
                let r = net.volume[i] * (s.e[i] - ws.e_star[i]) - hb * ws.rate_w[i];
                ws.resid[i] = r;
                let c = if model.has_water_state() {
                    heat_capacity(m, s.w[i], s.theta_l[i])
                } else {
                    m.c_heat_only
                };
                rmax = rmax.max(r.abs() / (net.volume[i] * c));
            }
            if rmax <= tol {
                converged = true;
                break;
            }
            for i in 0..n {
                let d = ws.dtde[i];
                ws.free[i] = d > 0.0;
                let pd = hb * plate_diag(&model.plates, &net.hb_bottom, &net.hb_top, i);
                ws.diag[i] = if d > 0.0 { net.volume[i] / d + pd } else { 0.0 };
                ws.rhs[i] = if d > 0.0 { -ws.resid[i] } else { 0.0 };
                ws.dx[i] = 0.0;
            }
            let its = solve_newton_correction(ws, &net.row_ptr, &net.col, &cgp, "heat")?;
            self.stats.cg_iterations += its;
            self.stats.cg_solves += 1;
            // δe_i = (−R_i − Σ_k coef (δT_i − δT_j) − h h_ib δT_i)/V_i
            for i in 0..n {
                let dti = ws.dx[i];
                let mut a = -ws.resid[i]
                    - hb * plate_diag(&model.plates, &net.hb_bottom, &net.hb_top, i) * dti;
                for k in net.row_ptr[i] as usize..net.row_ptr[i + 1] as usize {
                    a -= ws.coef_csr[k] * (dti - ws.dx[net.col[k] as usize]);
                }
                s.e[i] += a / net.volume[i];
            }
            self.stats.closure_iterations += close_all(model, s, ws, f);
        }
        if !converged {
            return Err(format!(
                "heat Newton did not reach {tol:e} K in {max_newton} iterations"
            ));
        }
        // Conservative update from the fluxes at the converged temperatures (in ws.rate_w).
        let (qb, qt) =
            crate::boundary::plate_flows(&model.plates, &net.hb_bottom, &net.hb_top, &s.t);
        // plate heat with the scheme's own quadrature: ΔB^{n+1} = a2 ΔB^n + h b Q^{n+1}
        let (db_b, db_t) = if bdf {
            (hist.db_bottom, hist.db_top)
        } else {
            (0.0, 0.0)
        };
        s.heat_in_bottom_j += a2 * db_b + hb * qb;
        s.heat_in_top_j += a2 * db_t + hb * qt;
        for i in 0..n {
            s.e[i] = ws.e_star[i] + hb * ws.rate_w[i] / net.volume[i];
        }
        self.stats.closure_iterations += close_all(model, s, ws, f);
        Ok(())
    }
}
