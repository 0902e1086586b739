//! Phase change (MODEL §5): ice grows or melts towards the freezing curve, solved together with
//! the energy balance of the element.
//!
//! Kinetics dθ_l/dt = −k_ph (θ_l − u(T)) with u = min(θ_u(T), W) (liquid falls by ρ_i/ρ_w times
//! the ice gained; in the liquid-equivalent variable W − θ_l that is exact). Over a step Δt the
//! relaxation is integrated exactly at the end-of-step temperature T':
//!
//! θ_l' = u(T') + (θ_l − u(T')) f,   f = exp(−k_ph Δt)   (f = 0 for k_ph = ∞, equilibrium),
//!
//! and T' is the temperature of the end-of-step enthalpy e' with that water state,
//! T' = (e' + ρ_w L_f (W − θ_l'))/C_v(θ_l'). [`equilibrate`] solves the pair of relations as one
//! scalar equation in θ_l' (monotone, bracketed in [f θ_l, W], safeguarded Newton + bisection), so
//! it is unconditionally stable, keeps 0 ≤ θ_l' ≤ W (ice never below zero, melting never makes
//! more water than exists) and returns T' consistent with e' to round-off — energy is conserved
//! by construction because e is the primary variable.

use crate::model::Material;

/// Result of the local phase-change / energy closure of one element.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Closure {
    /// Liquid content θ_l' [-].
    pub theta_l: f64,
    /// Temperature T' [°C].
    pub t: f64,
    /// dT'/de' [K m³/J] along the closure (0 on an isothermal plateau); used by the implicit
    /// Newton iteration. Equals 1/(C_v + (ρ_w L_f + (ρ_w c_w − ρ_w c_ice) T) dθ_l'/dT).
    pub dt_de: f64,
    /// Iterations of the scalar solve (0 on the fast path).
    pub iterations: u32,
}

/// Relaxation factor f = exp(−k_ph Δt) (0 for k_ph = ∞).
#[inline]
pub fn relaxation_factor(k_ph: f64, dt: f64) -> f64 {
    if k_ph.is_infinite() {
        0.0
    } else {
        (-k_ph * dt).exp()
    }
}

/// Solves the end-of-step water state and temperature of one element from its enthalpy density
/// `e` [J/m³], liquid-equivalent water `w` [-], liquid content at the start of the step
/// `theta_old` [-] and relaxation factor `f` (see the module doc for the formula).
/// `guess` is a starting value for θ_l' (for example last step's θ_l').
pub fn equilibrate(m: &Material, e: f64, w: f64, theta_old: f64, f: f64, guess: f64) -> Closure {
    if w <= 0.0 {
        let c = m.c_dry;
        return Closure {
            theta_l: 0.0,
            t: e / c,
            dt_de: 1.0 / c,
            iterations: 0,
        };
    }
    let dc = m.c_liq - m.c_ice_eq;
    let c_w = m.c_dry + m.c_ice_eq * w;
    // Fast path: no ice and the all-liquid temperature is above the curve's onset.
    if theta_old >= w {
        let c = m.c_dry + m.c_liq * w;
        let t = e / c;
        let liquid = match m.curve {
            crate::model::Curve::AndersonTice { t0, .. } if t >= t0 => true,
            _ => m.curve.unfrozen(t, w).0 >= w,
        };
        if liquid {
            return Closure {
                theta_l: w,
                t,
                dt_de: 1.0 / c,
                iterations: 0,
            };
        }
    }
    let theta_old = theta_old.min(w);
    let mut lo = f * theta_old;
    let mut hi = w;
    let t_of = |th: f64| (e + m.latent * (w - th)) / (c_w + dc * th);
    let mut th = guess.clamp(lo, hi);
    let mut it = 0u32;
    let mut q_last;
    loop {
        it += 1;
        let c = c_w + dc * th;
        let t = (e + m.latent * (w - th)) / c;
        let (u, du) = m.curve.unfrozen(t, w);
        let q = u * (1.0 - f) + f * theta_old - th;
        q_last = q;
        if q.abs() < 1e-15 {
            break;
        }
        if q > 0.0 {
            lo = th
        } else {
            hi = th
        }
        if hi - lo <= 1e-15 * w.max(1e-300) || it >= 200 {
            break;
        }
        let dtdth = -(m.latent + dc * t) / c;
        let dq = (1.0 - f) * du * dtdth - 1.0;
        let newton = th - q / dq;
        let next = if newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if (next - th).abs() <= 1e-16 {
            break;
        }
        th = next;
    }
    let c = c_w + dc * th;
    let t = t_of(th);
    // On a jump of the curve (isothermal step) the bracket collapses with q ≠ 0: a plateau.
    let dt_de = if q_last.abs() > 1e-10 {
        0.0
    } else {
        let (_, du) = m.curve.unfrozen(t, w);
        1.0 / (c + (m.latent + dc * t) * (1.0 - f) * du)
    };
    Closure {
        theta_l: th,
        t,
        dt_de,
        iterations: it,
    }
}
