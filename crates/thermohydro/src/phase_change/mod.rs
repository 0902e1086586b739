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

pub mod curve;

use crate::material::Material;
pub use curve::Curve;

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

/// The closure of a dry element (W = 0): θ_l' = 0, T' = e'/C_dry, dT'/de' = 1/C_dry, with
/// C_dry = ρ_d c_s [J/(m³·K)].
fn dry_closure(m: &Material, e: f64) -> Closure {
    let c = m.c_dry;
    Closure {
        theta_l: 0.0,
        t: e / c,
        dt_de: 1.0 / c,
        iterations: 0,
    }
}

/// The end-of-step state of one element's closure without its slope dT'/de'
/// ([`equilibrate_state`]: what the explicit sub-step needs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Equilibrium {
    /// Liquid content θ_l' [-].
    pub theta_l: f64,
    /// Temperature T' [°C].
    pub t: f64,
    /// Iterations of the scalar solve (0 on the fast path).
    pub iterations: u32,
}

/// What dT'/de' of a closure is formed from: 1/C on the all-liquid and dry paths; on the
/// curve, C, the solve's last residual (a plateau when it did not vanish) and the curve's slope
/// where the solve stopped.
enum Slope {
    /// dT'/de' = 1/C, C [J/(m³ K)].
    Capacity(f64),
    /// On the curve: C_v(θ_l') [J/(m³ K)], the last residual of the scalar solve [-] and
    /// du/dT [1/K] at its last evaluation (θ_l', T').
    Curve(f64, f64, f64),
}

/// The closure's state and what its slope is formed from: the one body of [`equilibrate`] and
/// [`equilibrate_state`] (inlined into each, so that the second computes no slope).
#[inline(always)]
fn equilibrate_parts(
    m: &Material,
    e: f64,
    w: f64,
    theta_old: f64,
    f: f64,
    guess: f64,
) -> (Equilibrium, Slope) {
    if w <= 0.0 {
        let d = dry_closure(m, e);
        let state = Equilibrium {
            theta_l: d.theta_l,
            t: d.t,
            iterations: d.iterations,
        };
        return (state, Slope::Capacity(m.c_dry));
    }
    let dc = m.c_liq - m.c_ice_eq;
    let c_w = m.c_dry + m.c_ice_eq * w;
    // Fast path: no ice and the all-liquid temperature is above the curve's onset.
    if theta_old >= w {
        let c = m.c_dry + m.c_liq * w;
        let t = e / c;
        let liquid = match m.curve {
            crate::material::Curve::AndersonTice { t0, .. } if t >= t0 => true,
            _ => m.curve.unfrozen(t, w).0 >= w,
        };
        if liquid {
            let state = Equilibrium {
                theta_l: w,
                t,
                iterations: 0,
            };
            return (state, Slope::Capacity(c));
        }
    }
    let theta_old = theta_old.min(w);
    let sol = solve_liquid(m, 0.0, e, w, theta_old, f, guess);
    // the solve's last evaluation is at this θ and T (the same expression), with the sharp cap
    // (ε = 0): its du/dT is [`crate::material::Curve::unfrozen`]'s here
    let state = Equilibrium {
        theta_l: sol.theta,
        t: sol.t,
        iterations: sol.iterations,
    };
    (
        state,
        Slope::Curve(c_w + dc * sol.theta, sol.residual, sol.du_dt),
    )
}

/// Solves the end-of-step water state and temperature of one element from its enthalpy density
/// `e` [J/m³], liquid-equivalent water `w` [-], liquid content at the start of the step
/// `theta_old` [-] and relaxation factor `f` (see the module doc for the formula).
/// `guess` is a starting value for θ_l' (for example last step's θ_l'). A dry element (W ≤ 0):
/// θ_l' = 0, T' = e'/C_dry, dT'/de' = 1/C_dry, C_dry = ρ_d c_s [J/(m³·K)].
pub fn equilibrate(m: &Material, e: f64, w: f64, theta_old: f64, f: f64, guess: f64) -> Closure {
    let (state, slope) = equilibrate_parts(m, e, w, theta_old, f, guess);
    let dt_de = match slope {
        Slope::Capacity(c) => 1.0 / c,
        // On a jump of the curve (isothermal step) the bracket collapses with q ≠ 0: a plateau.
        Slope::Curve(_, q_last, _) if q_last.abs() > CLOSURE_PLATEAU_RESIDUAL => 0.0,
        Slope::Curve(c, _, du) => {
            1.0 / (c + (m.latent + (m.c_liq - m.c_ice_eq) * state.t) * (1.0 - f) * du)
        }
    };
    Closure {
        theta_l: state.theta_l,
        t: state.t,
        dt_de,
        iterations: state.iterations,
    }
}

/// [`equilibrate`]'s θ_l' and T' (the same bits) without dT'/de', which the explicit sub-step
/// does not read.
pub fn equilibrate_state(
    m: &Material,
    e: f64,
    w: f64,
    theta_old: f64,
    f: f64,
    guess: f64,
) -> Equilibrium {
    equilibrate_parts(m, e, w, theta_old, f, guess).0
}

/// Result of [`equilibrate_coupled`]: the end-of-step water state and temperature of one
/// element with the partial derivatives the monolithic Newton iteration needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoupledClosure {
    /// Liquid content θ_l [-].
    pub theta_l: f64,
    /// Temperature T [°C].
    pub t: f64,
    /// ∂T/∂e [K m³/J] at fixed W.
    pub dt_de: f64,
    /// ∂T/∂W [K] at fixed e.
    pub dt_dw: f64,
    /// ∂θ_l/∂e [m³/J] at fixed W.
    pub dth_de: f64,
    /// ∂θ_l/∂W [-] at fixed e.
    pub dth_dw: f64,
    /// Iterations of the scalar solve (0 on the fast path).
    pub iterations: u32,
}

/// The phase-change closure of the monolithic implicit step: solves
///
/// θ = f θ_old + (1 − f) u(T(θ), W),   T(θ) = (e + ρ_w L_f (W − θ))/C_v(W, θ),
///
/// for θ in [f θ_old, W] (u the curve with its cap smoothed over `eps`, see
/// [`crate::material::Curve::unfrozen_smooth`]). For the BDF step of the ice equation
/// dI/dt = k_ph (θ − u) with I = W − θ (liquid-equivalent ice), I = Î + γ k_ph (W − I − u), this is
/// the relation with θ_old = W − Î and f = 1/(1 + γ k_ph) (f = 0: equilibrium, k_ph = ∞).
/// `dold_dw` = ∂θ_old/∂W (1 when θ_old = W − Î, 0 where θ_old was clamped).
///
/// Derivatives (implicit differentiation; C = C_v, Δc = ρ_w (c_w − c_ice), g = 1 − f):
/// T_e = 1/C, T_θ = −(ρ_w L_f + Δc T)/C, T_W = (ρ_w L_f − ρ_w c_ice T)/C,
/// D = 1 − g u_T T_θ, θ_e = g u_T T_e/D, θ_W = (f dold_dw + g (u_W + u_T T_W))/D,
/// ∂T/∂e = T_e + T_θ θ_e = 1/(C D), ∂T/∂W = T_W + T_θ θ_W. On an isothermal plateau (a jump of
/// the curve: the bracket collapses with a residual) T is pinned: ∂T/∂e = ∂T/∂W = 0,
/// θ_e = 1/(ρ_w L_f + Δc T), θ_W = (ρ_w L_f − ρ_w c_ice T)/(ρ_w L_f + Δc T).
// the element's state, the step's factors and a guess: scalars of the per-element hot loop
#[allow(clippy::too_many_arguments)]
pub fn equilibrate_coupled(
    m: &Material,
    eps: f64,
    e: f64,
    w: f64,
    theta_old: f64,
    dold_dw: f64,
    f: f64,
    guess: f64,
) -> CoupledClosure {
    let dc = m.c_liq - m.c_ice_eq;
    if w.is_nan() || theta_old.is_nan() {
        // A NaN state is the caller's to report (finite-state checks, Newton failure); the
        // clamps below would panic on it.
        return CoupledClosure {
            theta_l: f64::NAN,
            t: f64::NAN,
            dt_de: f64::NAN,
            dt_dw: f64::NAN,
            dth_de: f64::NAN,
            dth_dw: f64::NAN,
            iterations: 0,
        };
    }
    if w <= 0.0 {
        // Water added to a dry element is liquid (∂θ_l/∂W = 1) and leaves T = e/C_dry alone.
        let d = dry_closure(m, e);
        return CoupledClosure {
            theta_l: d.theta_l,
            t: d.t,
            dt_de: d.dt_de,
            dt_dw: 0.0,
            dth_de: 0.0,
            dth_dw: 1.0,
            iterations: d.iterations,
        };
    }
    let c_w = m.c_dry + m.c_ice_eq * w;
    let g = 1.0 - f;
    let derivs = |th: f64, t: f64, u_t: f64, u_w: f64, its: u32| {
        let c = c_w + dc * th;
        let t_e = 1.0 / c;
        let t_th = -(m.latent + dc * t) / c;
        let t_w = (m.latent - m.c_ice_eq * t) / c;
        let d = 1.0 - g * u_t * t_th;
        let th_e = g * u_t * t_e / d;
        let th_w = (f * dold_dw + g * (u_w + u_t * t_w)) / d;
        CoupledClosure {
            theta_l: th,
            t,
            dt_de: t_e / d,
            dt_dw: t_w + t_th * th_w,
            dth_de: th_e,
            dth_dw: th_w,
            iterations: its,
        }
    };
    // Fast path: no ice history and the all-liquid temperature above the (smoothed) onset.
    if theta_old >= w {
        let c = m.c_dry + m.c_liq * w;
        let t = e / c;
        let (u, _, _) = m.curve.unfrozen_smooth(t, w, eps);
        if u >= w {
            return derivs(w, t, 0.0, 1.0, 0);
        }
    }
    let theta_old = theta_old.clamp(0.0, w);
    let sol = solve_liquid(m, eps, e, w, theta_old, f, guess);
    let (th, it, t) = (sol.theta, sol.iterations, sol.t);
    if sol.residual.abs() > CLOSURE_PLATEAU_RESIDUAL {
        // isothermal plateau: T pinned at the jump, e moves θ
        let den = m.latent + dc * t;
        return CoupledClosure {
            theta_l: th,
            t,
            dt_de: 0.0,
            dt_dw: 0.0,
            dth_de: 1.0 / den,
            dth_dw: (m.latent - m.c_ice_eq * t) / den,
            iterations: it,
        };
    }
    // the solve's last evaluation is at this θ and T: its slopes are the curve's here
    derivs(th, t, sol.du_dt, sol.du_dw, it)
}

/// The last evaluation of [`solve_liquid`]: the θ it stopped at and what was evaluated there,
/// so that a caller forms the closure's derivatives without evaluating the curve again.
#[derive(Clone, Copy, Debug)]
struct LiquidSolve {
    /// θ [-] the solve stopped at.
    theta: f64,
    /// The residual q(θ) [-] (nonzero after the bracket collapsed on a jump of the curve).
    residual: f64,
    /// Iterations (curve evaluations).
    iterations: u32,
    /// T(θ) [°C], by the formula of [`solve_liquid`]'s doc.
    t: f64,
    /// ∂u/∂T [1/K] of the curve at (T(θ), W).
    du_dt: f64,
    /// ∂u/∂W [-] of the curve at (T(θ), W).
    du_dw: f64,
}

/// Absolute residual [-] of the closure equation at which the scalar solve stops.
pub const CLOSURE_ABS_TOL: f64 = 1e-15;
/// Bracket width, relative to W, at which the scalar solve stops.
pub const CLOSURE_REL_TOL: f64 = 1e-15;
/// Smallest Newton step [-] of the scalar solve before it stops.
pub const CLOSURE_STEP_TOL: f64 = 1e-16;
/// Iteration limit of the scalar solve (bisection halves the bracket; 200 is far beyond what a
/// double needs).
pub const CLOSURE_MAX_ITER: u32 = 200;
/// A closure residual [-] above this after the bracket collapsed marks a jump of the curve (an
/// isothermal plateau).
pub const CLOSURE_PLATEAU_RESIDUAL: f64 = 1e-10;

/// The scalar solve both closures share: θ in [f θ_old, W] with
/// q(θ) = (1 − f) u(T(θ), W) + f θ_old − θ = 0, T(θ) = (e + ρ_w L_f (W − θ))/C_v(W, θ), u the curve
/// with its cap smoothed over `eps` (0 = sharp); q is strictly decreasing, so safeguarded Newton
/// (bisection where a Newton step leaves the bracket) converges. Returns its last evaluation
/// (every exit stops at an evaluated θ). Needs W > 0 and 0 ≤ θ_old ≤ W.
fn solve_liquid(
    m: &Material,
    eps: f64,
    e: f64,
    w: f64,
    theta_old: f64,
    f: f64,
    guess: f64,
) -> LiquidSolve {
    let dc = m.c_liq - m.c_ice_eq;
    let c_w = m.c_dry + m.c_ice_eq * w;
    let mut lo = f * theta_old;
    let mut hi = w;
    let mut th = guess.clamp(lo, hi);
    let mut it = 0u32;
    let mut last;
    loop {
        it += 1;
        let c = c_w + dc * th;
        let t = (e + m.latent * (w - th)) / c;
        let (u, du, duw) = m.curve.unfrozen_smooth(t, w, eps);
        let q = u * (1.0 - f) + f * theta_old - th;
        last = LiquidSolve {
            theta: th,
            residual: q,
            iterations: it,
            t,
            du_dt: du,
            du_dw: duw,
        };
        if q.abs() < CLOSURE_ABS_TOL {
            break;
        }
        if q > 0.0 {
            lo = th
        } else {
            hi = th
        }
        if hi - lo <= CLOSURE_REL_TOL * w.max(1e-300) || it >= CLOSURE_MAX_ITER {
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
        if (next - th).abs() <= CLOSURE_STEP_TOL {
            break;
        }
        th = next;
    }
    last
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Scene;

    /// [`equilibrate_coupled`]'s four partial derivatives against central differences of its
    /// own T and θ_l (relative 1e-5), on the paper's material below the freezing point: in
    /// equilibrium (f = 0) and relaxing (f = 0.4, θ_old = W − Î with Î fixed, so
    /// ∂θ_old/∂W = 1), with the sharp cap and with the cap smoothed (ε = 0.01), also inside
    /// the smoothing's blend.
    #[test]
    fn the_coupled_closures_derivatives_match_central_differences() {
        let m = Material::from_scene(&Scene::paper(-7.0));
        let dc = m.c_liq - m.c_ice_eq;
        let w = 0.28;
        // the temperature at which the uncapped curve holds θ = W + 0.005: inside the smoothed
        // cap's blend for ε = 0.01, where ∂u/∂W is neither 0 nor 1
        let (mut lo, mut hi) = (-20.0, 0.0);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if m.curve.unfrozen(mid, 10.0).0 < w + 0.005 {
                lo = mid
            } else {
                hi = mid
            }
        }
        let t_blend = 0.5 * (lo + hi);
        let mut checked = 0;
        for t_target in [-0.8, -3.0, -6.5, t_blend] {
            for (f, ice_old, eps) in [(0.0, 0.0, 0.0), (0.4, 0.06, 0.0), (0.0, 0.0, 0.01)] {
                if t_target == t_blend && eps == 0.0 {
                    continue;
                }
                // the enthalpy of the equilibrium state at t_target
                let u = m.curve.unfrozen_smooth(t_target, w, eps).0;
                let e = (m.c_dry + m.c_ice_eq * w + dc * u) * t_target - m.latent * (w - u);
                let at =
                    |e: f64, w: f64| equilibrate_coupled(&m, eps, e, w, w - ice_old, 1.0, f, u);
                let c = at(e, w);
                assert!(c.theta_l > 0.0 && c.theta_l < w, "frozen: {c:?}");
                let (he, hw) = (1e-6 * e.abs(), 1e-7);
                let (ep, em) = (at(e + he, w), at(e - he, w));
                let (wp, wm) = (at(e, w + hw), at(e, w - hw));
                let pairs = [
                    ("∂T/∂e", c.dt_de, (ep.t - em.t) / (2.0 * he)),
                    ("∂T/∂W", c.dt_dw, (wp.t - wm.t) / (2.0 * hw)),
                    ("∂θ/∂e", c.dth_de, (ep.theta_l - em.theta_l) / (2.0 * he)),
                    ("∂θ/∂W", c.dth_dw, (wp.theta_l - wm.theta_l) / (2.0 * hw)),
                ];
                for (name, analytic, fd) in pairs {
                    let rel = (analytic - fd).abs() / fd.abs().max(1e-300);
                    assert!(
                        rel < 1e-5,
                        "{name} at T = {t_target} °C, f = {f}, ε = {eps}: {analytic:e} against {fd:e}"
                    );
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 40);
    }
}
