//! The fixed-step split implicit scheme (backward Euler or variable-step BDF2): water
//! migration by a mass-conservative Newton iteration, then heat with phase change by Newton in
//! the enthalpy (formulas in the parent module's doc).

use super::*;
use crate::boundary::PlateValues;
use crate::error::StepCause;
use crate::linalg::CgParams;

use crate::error::ImplicitFailure as StepError;

/// Lowest liquid content a water Newton iterate may take [-]: keeps the suction head of the
/// iterate finite (the Fredlund–Xing suction rises super-exponentially as θ_l → 0); far below
/// any content the model reaches (θ0 ≈ 0.26 by default, the residual content of MODEL §6 ≫ 1e-4).
pub const THETA_L_ITERATE_FLOOR: f64 = 1e-4;

/// Floor of the head slope φ' = dφ/dθ_l [m] where the water Newton matrix divides by it
/// (diagonal V_i/φ'_i and the update δθ = δφ/φ'): near saturation φ' → 0 and the row would be
/// unbounded; 1e-3 m per unit content is far below the slope anywhere on the default curve.
pub const DPHI_FLOOR_M: f64 = 1e-3;

/// Solves a Newton correction (diag(`ws.diag`) + L(`ws.coef_csr`)) `ws.dx` = `ws.rhs` over the
/// `ws.free` elements by preconditioned CG from `ws.dx` = 0; returns the CG iterations. The same
/// symmetric positive definite structure serves the heat and the water Newton iterations.
fn solve_newton_correction(
    ws: &mut Workspace,
    row_ptr: &[u32],
    col: &[u32],
    cgp: &CgParams,
    what: &'static str,
) -> Result<u64, StepError> {
    let sys = LaplacianSystem {
        diag: &ws.diag,
        coef: &ws.coef_csr,
        row_ptr,
        col,
        free: Some(&ws.free),
    };
    let info = cg_in_place(&sys, &ws.rhs, &mut ws.dx, cgp, &mut ws.cg)
        .map_err(|source| StepError::Cg { what, source })?;
    Ok(info.iterations as u64)
}

/// What the water and the heat solve of one implicit step share.
#[derive(Clone, Copy)]
struct StepSetup {
    /// CG parameters of the Newton corrections.
    cgp: CgParams,
    /// `time.newton_tol` (K for heat, - for water).
    tol: f64,
    /// `time.max_newton`.
    max_newton: u32,
    /// BDF2's a2 (0 for backward Euler).
    a2: f64,
    /// Effective step of the implicit flux term h b [s].
    hb: f64,
    /// BDF2 (a2 ≠ 0) rather than backward Euler.
    bdf: bool,
    /// Predictor factor ω − a2 of the Newton start (0: start from the start state).
    predict: f64,
    /// The plate temperatures at the step's end (where backward Euler and BDF2 take the flux).
    pv: PlateValues,
}

impl Stepper {
    pub(super) fn advance_implicit(
        &mut self,
        model: &Model,
        s: &mut State,
        dt: f64,
        t_end: f64,
        p: &ImplicitParams,
    ) -> Result<(), SolverError> {
        let mut remaining = dt;
        let mut h = dt;
        let mut halvings = 0u32;
        while remaining > STEP_END_REL_TOL * dt {
            h = h.min(remaining);
            // Save the state for a retry (reusing the allocation).
            match &mut self.ws.save {
                Some(sv) => sv.clone_from(s),
                None => self.ws.save = Some(s.clone()),
            }
            match self.implicit_step(model, s, h, p) {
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
                        hist.db_side = s.heat_in_side_j - sv.heat_in_side_j;
                        hist.dv_bottom = s.water_in_bottom_m3 - sv.water_in_bottom_m3;
                        hist.dv_top = s.water_in_top_m3 - sv.water_in_top_m3;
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
                Err(failure) => {
                    s.clone_from(self.ws.save.as_ref().expect("saved"));
                    self.stats.retries += 1;
                    halvings += 1;
                    if halvings > p.max_retries {
                        return Err(SolverError::NoConvergence {
                            time_s: s.time_s,
                            retries: halvings - 1,
                            dt_s: h,
                            adaptive: None,
                            cause: StepCause::Implicit(failure),
                            likely: None,
                        });
                    }
                    h *= 0.5;
                }
            }
        }
        Ok(())
    }

    /// One backward-Euler (or BDF2) step of size h: water migration, then heat with phase
    /// change; Err if Newton or CG fails (the state is then invalid).
    fn implicit_step(
        &mut self,
        model: &Model,
        s: &mut State,
        h: f64,
        p: &ImplicitParams,
    ) -> Result<(), StepError> {
        let (cgp, tol, max_newton) = (p.cg, p.newton_tol, p.max_newton);
        let net = &model.net;
        let m = &model.mat;
        let n = net.n;
        let use_bdf2 = p.bdf2();
        let ws = &mut self.ws;
        // BDF2 (variable step) or backward Euler: y^{n+1} = a1 y^n − a2 y^{n−1} + h b f^{n+1}.
        let hist = &self.hist;
        let (a2, b) = if use_bdf2 && hist.valid && h / hist.h <= BDF2_MAX_RATIO {
            let (_, a2, b) = bdf2_coefficients(h, hist.h);
            // The extrapolated start W* = W^n + a2 (W^n − W^{n−1}) must not put an element
            // above saturation (the water Newton holds its iterate ≤ θ_s, so the step could only
            // end there, 1.5e-5 above θ_s at w0 = 38.5 %): such a step is backward Euler.
            let overfills = model.water
                && (0..n).any(|i| {
                    s.theta_l[i] <= m.theta_s
                        && s.theta_l[i] + a2 * (s.w[i] - hist.w[i]) > m.theta_s
                });
            if overfills { (0.0, 1.0) } else { (a2, b) }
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
                add_liquid(s, i, dw, "BDF2 extrapolation", net.particle[i])?;
            }
        }
        ws.rate_e.iter_mut().for_each(|x| *x = 0.0);
        let k = StepSetup {
            cgp,
            tol,
            max_newton,
            a2,
            hb,
            bdf,
            predict,
            pv: model.plate_values(s.time_s + h),
        };
        if model.water {
            self.implicit_water(model, s, &k)?;
        }
        let ws = &mut self.ws;
        if model.has_water_state() {
            ws.theta_old.copy_from_slice(&s.theta_l);
        }
        let f = relaxation_factor(m.k_ph, h);
        if !model.heat {
            self.stats.closure_iterations += close_all(model, s, ws, f);
            return Ok(());
        }
        self.implicit_heat(model, s, &k, f)
    }

    /// The water migration of an implicit step: Newton in the heads from the start state (or
    /// the predictor), then the mass-conservative update at the final heads (which also adds
    /// the advected heat to `s.e`).
    fn implicit_water(
        &mut self,
        model: &Model,
        s: &mut State,
        k: &StepSetup,
    ) -> Result<(), StepError> {
        let net = &model.net;
        let m = &model.mat;
        let n = net.n;
        let ws = &mut self.ws;
        let hist = &self.hist;
        let nfull = ws.mig.zones(m, &s.t, &s.w, &s.theta_l);
        self.stats.max_pore_full = self.stats.max_pore_full.max(nfull);
        let open = !model.plates.open.is_empty();
        ws.theta_it.copy_from_slice(&s.theta_l);
        if k.predict != 0.0 {
            // migration alone changes W, so W^n − W^{n−1} is the migration part of Δθ_l
            let sv = ws.save.as_ref().expect("the step's start state is saved");
            for i in 0..n {
                let hi = m.theta_s.max(s.theta_l[i]);
                let g = s.theta_l[i] + k.predict * (sv.w[i] - hist.w[i]);
                ws.theta_it[i] = g.clamp(THETA_L_ITERATE_FLOOR, hi);
            }
        }
        let mut converged = false;
        for _ in 0..k.max_newton {
            self.stats.newton_iterations += 1;
            self.stats.newton_water += 1;
            ws.mig.heads(m, &net.center, &ws.theta_it, par_block(n));
            // residual R_i = V_i (θ_i − θ_i^n) − h Σ C (φ_j − φ_i)
            let (rw, re) = (&mut ws.rate_w, &mut ws.rate_e);
            ws.mig.pass(net, m.k_sat, &s.t, None, None, rw, re);
            if open {
                // the open plates after the pairs: their flows, and their conductances for the
                // free test and the matrix's diagonal
                let mig = &mut ws.mig;
                let pc = &mut ws.plate_c;
                pc.iter_mut().for_each(|x| *x = 0.0);
                model.add_plate_water(
                    &k.pv,
                    &mig.half,
                    &mig.phi,
                    Some(&mig.full),
                    &s.t,
                    &mut ws.rate_w,
                    Some(&mut mig.c_sum),
                    None,
                    |_, i, c, _| pc[i] += c,
                );
            }
            let mut rmax = 0.0f64;
            for i in 0..n {
                let r = net.volume[i] * (ws.theta_it[i] - s.theta_l[i]) - k.hb * ws.rate_w[i];
                ws.resid[i] = r;
                let free = ws.mig.active[i] && ws.mig.c_sum[i] > 0.0;
                ws.free[i] = free;
                if free {
                    // The residual cannot be computed more exactly than the round-off of
                    // its flux terms, h Σ_j C_ij (φ_j − φ_i) with heads |φ| up to 1e8 m in a
                    // dry soil: measure it against tol plus that floor (64 ε h Σ C |φ_i| / V_i;
                    // the conservative update below keeps the water balance exact anyway).
                    let floor = 64.0 * f64::EPSILON * k.hb * ws.mig.c_sum[i] * ws.mig.phi[i].abs();
                    rmax = rmax.max((r.abs() - floor).max(0.0) / net.volume[i]);
                }
            }
            // θ_l ≤ θ_s as an active-set constraint (`close_full_inflows`)
            if close_full_inflows(model, ws, k.tol) {
                continue;
            }
            if rmax <= k.tol {
                converged = true;
                break;
            }
            for i in 0..n {
                ws.diag[i] = if ws.free[i] {
                    let d = net.volume[i] / ws.mig.dphi[i].max(DPHI_FLOOR_M);
                    if open { d + k.hb * ws.plate_c[i] } else { d }
                } else {
                    0.0
                };
                ws.rhs[i] = if ws.free[i] { -ws.resid[i] } else { 0.0 };
                ws.dx[i] = 0.0;
            }
            for p in 0..ws.mig.c.len() {
                ws.coef[p] = k.hb * ws.mig.c[p];
            }
            scatter_pairs(&ws.coef, &net.csr_pair, &mut ws.coef_csr);
            let its = solve_newton_correction(ws, &net.row_ptr, &net.col, &k.cgp, "water")?;
            self.stats.cg_iterations += its;
            self.stats.cg_water += its;
            self.stats.cg_solves += 1;
            apply_water_correction(model, ws, &s.theta_l);
        }
        if !converged {
            return Err(StepError::WaterNewton {
                tol: k.tol,
                max_newton: k.max_newton,
            });
        }
        // Conservative update with the final heads (computed in the last iteration).
        ws.rate_w.iter_mut().for_each(|x| *x = 0.0);
        let advect = model.heat.then_some(m.c_liq);
        ws.mig
            .add_fluxes(net, &s.t, advect, &mut ws.rate_w, &mut ws.rate_e);
        if open {
            // the open plates at the final heads, booked with the scheme's own quadrature:
            // ΔV^{n+1} = a2 ΔV^n + h b Q_b^{n+1} (the water balance's counterpart of the plate
            // heat); the heat their water carries joins the plate heat
            let mig = &ws.mig;
            let (q, adv) = model.add_plate_water(
                &k.pv,
                &mig.half,
                &mig.phi,
                Some(&mig.full),
                &s.t,
                &mut ws.rate_w,
                None,
                Some(&mut ws.rate_e),
                |_, _, _, _| {},
            );
            let dv = if k.bdf {
                [hist.dv_bottom, hist.dv_top]
            } else {
                [0.0; 2]
            };
            ws.plate_heat
                .add_water(s, [0, 1].map(|b| k.a2 * dv[b] + k.hb * q[b]));
            if model.heat {
                ws.plate_heat.add(s, [k.hb * adv[0], k.hb * adv[1], 0.0]);
            }
        }
        for i in 0..n {
            let dw = k.hb * ws.rate_w[i] / net.volume[i];
            add_liquid(s, i, dw, "water step", net.particle[i])?;
        }
        if model.heat {
            for i in 0..n {
                s.e[i] += k.hb * ws.rate_e[i] / net.volume[i];
            }
        }
        Ok(())
    }

    /// Heat with phase change of an implicit step: Newton in the enthalpy with the closure at
    /// every iterate, then the conservative update from the fluxes at the converged
    /// temperatures; `f` is the phase-change relaxation factor of the step.
    fn implicit_heat(
        &mut self,
        model: &Model,
        s: &mut State,
        k: &StepSetup,
        f: f64,
    ) -> Result<(), StepError> {
        let net = &model.net;
        let m = &model.mat;
        let n = net.n;
        let ws = &mut self.ws;
        let e_n = &ws.save.as_ref().expect("the step's start state is saved").e;
        if k.bdf {
            // e* = a1 e^n − a2 e^{n−1} (+ advected heat, already added to s.e)
            add_last_change(&mut s.e, k.a2, e_n, &self.hist.e);
        }
        ws.e_star.copy_from_slice(&s.e);
        if k.predict != 0.0 {
            add_last_change(&mut s.e, k.predict, e_n, &self.hist.e);
        }
        self.stats.closure_iterations += close_all(model, s, ws, f);
        let kfr_on = model.kfr_ratio.is_some();
        for p in 0..net.h.len() {
            ws.coef[p] = k.hb * net.h[p] * if kfr_on { ws.kfr[p] } else { 1.0 };
        }
        scatter_pairs(&ws.coef, &net.csr_pair, &mut ws.coef_csr);
        let mut converged = false;
        for _ in 0..k.max_newton {
            self.stats.newton_iterations += 1;
            // flux rates at the current iterate
            ws.rate_heat.iter_mut().for_each(|x| *x = 0.0);
            let kfr = if kfr_on { Some(&ws.kfr[..]) } else { None };
            add_conduction(
                &net.pair_i,
                &net.pair_j,
                &net.h,
                kfr,
                &s.t,
                &mut ws.rate_heat,
            );
            add_plate_flows(
                &k.pv,
                &model.plate_conductances(),
                model.kfr_ratio.map(|_| &ws.fk[..]),
                &s.t,
                &mut ws.rate_heat,
                &ws.boundary,
            );
            let mut rmax = 0.0f64;
            for i in 0..n {
                let r = net.volume[i] * (s.e[i] - ws.e_star[i]) - k.hb * ws.rate_heat[i];
                ws.resid[i] = r;
                let c = if model.has_water_state() {
                    heat_capacity(m, s.w[i], s.theta_l[i])
                } else {
                    m.c_heat_only
                };
                rmax = rmax.max(r.abs() / (net.volume[i] * c));
            }
            if rmax <= k.tol {
                converged = true;
                break;
            }
            let pc = model.plate_conductances();
            for i in 0..n {
                let d = ws.dtde[i];
                ws.free[i] = d > 0.0;
                let pd = k.hb * plate_diag(&k.pv, &pc, plate_fk(model, ws), i);
                ws.diag[i] = if d > 0.0 { net.volume[i] / d + pd } else { 0.0 };
                ws.rhs[i] = if d > 0.0 { -ws.resid[i] } else { 0.0 };
                ws.dx[i] = 0.0;
            }
            let its = solve_newton_correction(ws, &net.row_ptr, &net.col, &k.cgp, "heat")?;
            self.stats.cg_iterations += its;
            self.stats.cg_solves += 1;
            // δe_i = (−R_i − Σ_k coef (δT_i − δT_j) − h h_ib δT_i)/V_i
            for i in 0..n {
                let dti = ws.dx[i];
                let mut a =
                    -ws.resid[i] - k.hb * plate_diag(&k.pv, &pc, plate_fk(model, ws), i) * dti;
                for k in net.row_ptr[i] as usize..net.row_ptr[i + 1] as usize {
                    a -= ws.coef_csr[k] * (dti - ws.dx[net.col[k] as usize]);
                }
                s.e[i] += a / net.volume[i];
            }
            self.stats.closure_iterations += close_all(model, s, ws, f);
        }
        if !converged {
            return Err(StepError::HeatNewton {
                tol: k.tol,
                max_newton: k.max_newton,
            });
        }
        self.heat_conservative_update(model, s, k, f);
        Ok(())
    }

    /// The conservative end of an implicit heat step: e^{n+1} = e* + h b Σ(fluxes at the
    /// converged temperatures, in `ws.rate_heat`)/V, the plate heat with the scheme's own
    /// quadrature, then the closure at the final enthalpy.
    fn heat_conservative_update(&mut self, model: &Model, s: &mut State, k: &StepSetup, f: f64) {
        let StepSetup { a2, hb, bdf, .. } = *k;
        let net = &model.net;
        let n = net.n;
        let ws = &mut self.ws;
        let hist = &self.hist;
        // Conservative update from the fluxes at the converged temperatures (in ws.rate_heat).
        let q = crate::boundary::plate_flows(
            &k.pv,
            &model.plate_conductances(),
            plate_fk(model, ws),
            &s.t,
        );
        // plate heat with the scheme's own quadrature: ΔB^{n+1} = a2 ΔB^n + h b Q^{n+1}
        let db = if bdf {
            [hist.db_bottom, hist.db_top, hist.db_side]
        } else {
            [0.0; 3]
        };
        // compensated: the running sums grow without bound at a steady state (plate_heat.rs)
        ws.plate_heat
            .add(s, [0, 1, 2].map(|k| a2 * db[k] + hb * q[k]));
        for i in 0..n {
            s.e[i] = ws.e_star[i] + hb * ws.rate_heat[i] / net.volume[i];
        }
        self.stats.closure_iterations += close_all(model, s, ws, f);
    }
}

/// W_i += δW and θ_l,i += δW (the liquid carries a change of water); a θ_l that is then not
/// positive is a [`StepError::NonPositiveWater`] at `stage`.
fn add_liquid(
    s: &mut State,
    i: usize,
    dw: f64,
    stage: &'static str,
    particle: u32,
) -> Result<(), StepError> {
    s.w[i] += dw;
    s.theta_l[i] += dw;
    if s.theta_l[i] > 0.0 {
        Ok(())
    } else {
        Err(StepError::NonPositiveWater {
            stage,
            theta_l: s.theta_l[i],
            particle,
        })
    }
}

/// θ_l ≤ θ_s as a constraint of the implicit water Newton (an active set, only ever growing
/// within the step): an element whose iterate is held at θ_s while its inflow still exceeds
/// what it can store (residual below −tol V) becomes pore-full now, as the lagged rule of
/// `Migration::zones` would flag it at the next step, and its inflow closes. Without this, Newton
/// stalls at a fixed residual: an unfrozen element 8e-9 below θ_s at the start of a step
/// (w0 = 38.5 %, θ0 = 0.991 θ_s) failed every halving. It binds only where the run could not
/// converge before, so converging runs are unchanged. Returns whether an element closed.
fn close_full_inflows(model: &Model, ws: &mut Workspace, tol: f64) -> bool {
    let (net, m) = (&model.net, &model.mat);
    let mut closed = false;
    for i in 0..net.n {
        if ws.free[i]
            && !ws.mig.full[i]
            && ws.theta_it[i] >= m.theta_s
            && ws.resid[i] < -tol * net.volume[i]
        {
            ws.mig.full[i] = true;
            closed = true;
        }
    }
    closed
}

/// The damped water Newton update of the free elements: θ_l += clamp(δφ/φ', ±θ_l/2), within
/// [`THETA_L_ITERATE_FLOOR`, max(θ_s, θ_l at the step's start `theta0`)].
///
/// Damped: a Newton update may change θ_l by at most half of itself. The suction of a dry soil
/// rises super-exponentially as θ_l falls, so an undamped linearised step overshoots by orders
/// of magnitude there (it failed at t = 0 for θ0 = 0.02 even at dt/2¹²); near θ0 ≈ 0.26 the cap
/// never binds. Only θ_l ≤ θ_s bounds the iterate. The pore-full rule is applied as it is in the
/// explicit scheme, lagged: `Migration::zones` flags elements full at the start of the step and their
/// inflow conductances are zero. Clamping the iterate to the free pore space as well
/// contradicts that flag for an element just short of full (its inflow stays open but its
/// content cannot rise), and Newton then stalls at a fixed residual (seen at T = T_s).
fn apply_water_correction(model: &Model, ws: &mut Workspace, theta0: &[f64]) {
    let m = &model.mat;
    for i in 0..model.net.n {
        if ws.free[i] {
            let d = ws.dx[i] / ws.mig.dphi[i].max(DPHI_FLOOR_M);
            let cap = 0.5 * ws.theta_it[i];
            let d = d.clamp(-cap, cap);
            let hi = m.theta_s.max(theta0[i]);
            ws.theta_it[i] = (ws.theta_it[i] + d).clamp(THETA_L_ITERATE_FLOOR, hi);
        }
    }
}

/// y_i ← y_i + c (y_i^n − y_i^{n−1}) for every element: the start state's change over the
/// previous step, `now` = y^n (the saved start state), `before` = y^{n−1} (the history), scaled
/// by BDF2's a2 (the extrapolated start) or by the predictor factor ω − a2 (Newton's start).
fn add_last_change(y: &mut [f64], c: f64, now: &[f64], before: &[f64]) {
    for ((y, a), b) in y.iter_mut().zip(now).zip(before) {
        *y += c * (a - b);
    }
}
