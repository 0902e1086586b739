//! The Newton iteration of one adaptive step on the work arrays: error weights, the scaled
//! residual, the block Newton matrix and its FGMRES solve, the damped update and its norm, the
//! convergence test, and the step's local error estimate.

use super::{AdaptiveParams, NEWTON_RATE_MAX, NEWTON_WATER_DAMPING, StepFailure, Work};
use crate::boundary::plate_diag;
use crate::heat::heat_capacity;
use crate::linalg::block::{BlockOperator, Graph};
use crate::linalg::gmres::{GmresError, GmresInfo, GmresParams, gmres_in_place};
use crate::model::{Model, State};

impl Work {
    /// Error weights at the start of the step: w_T = atol_T + rtol |T| [K] and
    /// w_W = atol_W + rtol |W| [-] per element (1 without a water state).
    pub(super) fn weights(&mut self, model: &Model, s: &State, p: &AdaptiveParams) {
        let has_w = model.has_water_state();
        for i in 0..model.net.n {
            self.wt[i] = p.atol_t + p.rtol * s.t[i].abs();
            self.ww[i] = if has_w {
                p.atol_w + p.rtol * s.w[i].abs()
            } else {
                1.0
            };
        }
    }

    /// The scaled Newton right-hand side −r at the iterate, r_i = (V_i (e_i − ê_i) − γ F_e,i)
    /// / (V_i C_i w_T,i) and (V_i (W_i − Ŵ_i) − γ F_W,i) / (V_i w_W,i) (the fluxes of the last
    /// [`super::fluxes`] call), into `rhs`; returns max |r| (non-finite if the iterate is).
    pub(super) fn residual(&mut self, model: &Model, gamma: f64) -> f64 {
        let net = &model.net;
        let mut rmax = 0.0f64;
        for i in 0..net.n {
            let v = net.volume[i];
            let re = if model.heat {
                v * (self.e_it[i] - self.e_hat[i]) - gamma * self.rate_e[i]
            } else {
                0.0
            };
            let rw = if model.water {
                v * (self.w_it[i] - self.w_hat[i]) - gamma * self.rate_w[i]
            } else {
                0.0
            };
            self.rhs[2 * i] = -re / (v * self.cap[i] * self.wt[i]);
            self.rhs[2 * i + 1] = -rw / (v * self.ww[i]);
            rmax = rmax
                .max(self.rhs[2 * i].abs())
                .max(self.rhs[2 * i + 1].abs());
        }
        rmax
    }

    /// Completes the block Newton matrix at the iterate (row scales, the elements' local maps
    /// Ã from the closure derivatives and the zones; the conductances and flows came with the
    /// fluxes) and solves it for the scaled correction `dx` by FGMRES.
    pub(super) fn solve(
        &mut self,
        model: &Model,
        gamma: f64,
        params: &GmresParams,
    ) -> Result<GmresInfo, GmresError> {
        let net = &model.net;
        for i in 0..net.n {
            let v = net.volume[i];
            let c = self.cap[i];
            let (wt, ww) = (self.wt[i], self.ww[i]);
            let cl = self.cl[i];
            self.dx[2 * i] = 0.0;
            self.dx[2 * i + 1] = 0.0;
            let sh = if model.heat {
                gamma / (v * c * wt)
            } else {
                0.0
            };
            let sw = if model.water { gamma / (v * ww) } else { 0.0 };
            self.sys.scale[i] = [sh, sw];
            let dp = if model.water { self.dphi[i] } else { 0.0 };
            // δ ln ĥ = ∂lnĥ/∂T δT + ∂lnĥ/∂(W−θ) (δW − δθ)
            let (lt, li) = if model.water {
                (self.dlh_t[i], self.dlh_i[i])
            } else {
                (0.0, 0.0)
            };
            self.sys.amap[i] = [
                cl[0] * c * wt,
                cl[1] * ww,
                dp * cl[2] * c * wt,
                dp * cl[3] * ww,
                (lt * cl[0] - li * cl[2]) * c * wt,
                (lt * cl[1] + li * (1.0 - cl[3])) * ww,
            ];
        }
        // the plate diagonal is constant (set in `Adaptive::new`) unless frozen-conductivity
        // factors move it
        if model.kfr_ratio.is_some() {
            for i in 0..net.n {
                self.sys.plate[i] = plate_diag(
                    &model.plates,
                    &net.hb_bottom,
                    &net.hb_top,
                    Some(&self.fk),
                    i,
                );
            }
        }
        let graph = Graph {
            row_ptr: &net.row_ptr,
            col: &net.col,
        };
        self.sys.factor(&graph);
        if let Some(amg) = self.amg.as_mut() {
            self.sys.to_bsr(&graph, &mut amg.levels[0]);
            amg.update();
        }
        let mut op = BlockOperator {
            sys: &mut self.sys,
            graph,
            amg: self.amg.as_mut(),
        };
        gmres_in_place(&mut op, &self.rhs, &mut self.dx, params, &mut self.gw)
    }

    /// Applies the correction: δe = dx_T C w_T, δW = dx_W w_W clamped to ±
    /// [`NEWTON_WATER_DAMPING`] θ_l; returns the WRMS norm of (δT, δW) with
    /// δT = ∂T/∂e δe + ∂T/∂W δW (in units of the error weights).
    pub(super) fn update(&mut self, model: &Model) -> f64 {
        let n = model.net.n;
        let has_w = model.has_water_state();
        let mut acc = 0.0;
        for i in 0..n {
            let de = self.dx[2 * i] * self.cap[i] * self.wt[i];
            let dw = if model.water {
                let cap = NEWTON_WATER_DAMPING * self.th[i].max(0.0);
                (self.dx[2 * i + 1] * self.ww[i]).clamp(-cap, cap)
            } else {
                0.0
            };
            let cl = self.cl[i];
            let dt = cl[0] * de + cl[1] * dw;
            acc += (dt / self.wt[i]).powi(2) + (dw / self.ww[i]).powi(2);
            self.e_it[i] += de;
            if has_w {
                self.w_it[i] += dw;
            }
        }
        (acc / (2 * n) as f64).sqrt()
    }

    /// Refuses a step that leaves an element with θ_l < 0 or W < 0, or a migrating element
    /// with no liquid (θ_l = 0 is a legal frozen state of the step and linear curves, but a
    /// migrating element's suction is unbounded there).
    pub(super) fn check_liquid(&self, model: &Model) -> Result<(), StepFailure> {
        if !model.has_water_state() {
            return Ok(());
        }
        for i in 0..model.net.n {
            let dry = model.water && !(self.th[i] > 0.0) && self.half[i] > 0.0;
            if dry || !(self.th[i] >= 0.0) || !(self.w_it[i] >= 0.0) {
                return Err(StepFailure::NegativeLiquid {
                    particle: model.net.particle[i] as usize,
                    theta: self.th[i],
                });
            }
        }
        Ok(())
    }

    /// The local error estimate err = ‖c_err (y − y_pred)‖ (WRMS over T, W and, for a finite
    /// k_ph, I, with the error weights; T_pred from the predicted e, W, I by the enthalpy
    /// definition).
    pub(super) fn local_error(&self, model: &Model, cerr: f64) -> f64 {
        let m = &model.mat;
        let has_w = model.has_water_state();
        let finite_k = model.phase && !m.k_ph.is_infinite();
        let mut acc = 0.0;
        let mut cnt = 0usize;
        for i in 0..model.net.n {
            if model.heat {
                let tp = if has_w {
                    let (w, ic) = (self.w_p[i], self.i_p[i]);
                    (self.e_p[i] + m.latent * ic) / heat_capacity(m, w, w - ic)
                } else {
                    self.e_p[i] / m.c_heat_only
                };
                acc += (cerr * (self.t[i] - tp) / self.wt[i]).powi(2);
                cnt += 1;
            }
            if model.water {
                acc += (cerr * (self.w_it[i] - self.w_p[i]) / self.ww[i]).powi(2);
                cnt += 1;
            }
            if finite_k {
                let ic = self.w_it[i] - self.th[i];
                acc += (cerr * (ic - self.i_p[i]) / self.ww[i]).powi(2);
                cnt += 1;
            }
        }
        if cnt > 0 {
            (acc / cnt as f64).sqrt()
        } else {
            0.0
        }
    }
}

/// The Newton convergence test on the WRMS update norms of this and the previous iteration (in
/// units of the error tolerance): from the second iteration on, with the contraction rate
/// ρ = min(‖δ_m‖/‖δ_{m−1}‖, [`NEWTON_RATE_MAX`]), the remaining iteration error is estimated as
/// ‖δ_m‖ ρ/(1 − ρ) (as in CVODE's BDF Newton test) and compared with `frac`; the first iteration
/// needs ‖δ_1‖ ≤ `frac` itself.
#[inline]
pub(super) fn newton_converged(norm: f64, prev: f64, frac: f64) -> bool {
    if prev.is_finite() && prev > 0.0 {
        let rho = (norm / prev).min(NEWTON_RATE_MAX);
        norm * rho / (1.0 - rho) <= frac || norm <= 0.1 * frac
    } else {
        norm <= frac
    }
}
