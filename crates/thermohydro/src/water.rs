//! Water migration (MODEL §6).
//!
//! Suction from the Fredlund–Xing curve inverted in closed form:
//! s(θ_l) = a (exp((θ_s/θ_l)^(1/m)) − e)^(1/n) [Pa] for θ_l < θ_s, 0 otherwise.
//! Total head φ_i = −s_i/(ρ_w g) + z_i [m]. Flux from j into i (positive = into i):
//!
//! Q_ij = K_s I_ij G_ij (φ_j − φ_i) [m³/s],  I_ij = 10^(F (θ_i,i + θ_i,j)/2),  G_ij = h_ij/K [m].
//!
//! Zones (frozen fringe, per particle): a pair exchanges nothing if either end is colder than
//! T_s. An element whose pore space is full (θ_l + θ_i ≥ φ) takes no inflow (the flux of a pair
//! that would fill it is set to 0). Balance: V_i dW_i/dt = Σ_j Q_ij; the fluxes are antisymmetric,
//! so Σ_i V_i W_i (and the water mass ρ_w Σ V W) is conserved to round-off.

use crate::model::Material;

/// Liquid content [-] below which the suction is evaluated at this floor instead: the
/// Fredlund–Xing inverse grows as exp((θ_s/θ)^(1/m)) and overflows to ∞ as θ → 0; the schemes
/// keep a migrating element's θ_l above 1e-4 (the scene refuses a smaller initial content
/// with water migration on), so the floor only guards iterates.
pub const SUCTION_THETA_FLOOR: f64 = 1e-6;

/// Suction s [Pa] and ds/dθ_l [Pa] at liquid content `theta` (Fredlund–Xing inverted), from
/// the material's curve, the liquid content floored at [`SUCTION_THETA_FLOOR`].
#[inline]
pub fn suction(m: &Material, theta: f64) -> (f64, f64) {
    // (0, 0) at or above θ_s: the floor lies far below θ_s, so it cannot cross it
    fredlund_xing_suction(
        m.theta_s,
        m.fx_a,
        m.fx_n,
        m.fx_m,
        theta.max(SUCTION_THETA_FLOOR),
    )
}

/// The inverted Fredlund–Xing curve itself: suction s = a (E − e)^(1/n) [Pa] and
/// ds/dθ = (a/n)(E − e)^(1/n − 1) E · (−x/(m θ)) [Pa] at liquid content `theta` < θ_s, with
/// E = exp(x), x = (θ_s/θ)^(1/m); (0, 0) at or above θ_s or where E ≤ e. `a_pa` in Pa, `n`,
/// `m` dimensionless. Shared by [`suction`] and the scene's up-front check at θ0.
#[inline]
pub fn fredlund_xing_suction(theta_s: f64, a_pa: f64, n: f64, m: f64, theta: f64) -> (f64, f64) {
    if theta >= theta_s {
        return (0.0, 0.0);
    }
    // powers as exp(y ln x): two ln + two exp instead of two pow + one exp (faster in libm)
    let x = ((theta_s / theta).ln() / m).exp();
    let ex = x.exp();
    let d = (ex - std::f64::consts::E).max(0.0);
    if d == 0.0 {
        return (0.0, 0.0);
    }
    let s = a_pa * (d.ln() / n).exp();
    let ds = s / (n * d) * ex * (-x / (m * theta));
    (s, ds)
}

/// Total head φ [m] = −s/(ρ_w g) + z and dφ/dθ_l [m] (≥ 0).
#[inline]
pub fn head(m: &Material, theta: f64, z: f64) -> (f64, f64) {
    let (s, ds) = suction(m, theta);
    (-s / m.rho_w_g + z, -ds / m.rho_w_g)
}

/// Half-impedance of an element, 10^(F θ_ice/2), so that I_ij = half_i · half_j = 10^(F θ̄_ice).
#[inline]
pub fn half_impedance(m: &Material, theta_ice: f64) -> f64 {
    (0.5 * m.imp_f * theta_ice * std::f64::consts::LN_10).exp()
}

/// Migration activity of an element at temperature `t` [°C] (the frozen-fringe switch of MODEL
/// §6) and its derivative [1/K]: a = 1 (migrates) for T ≥ T_s and 0 below when `width` = 0 (the
/// sharp rule); with `width` δ > 0 [K] the C¹ smoothstep a = 3x² − 2x³,
/// x = clamp((T − T_s + δ/2)/δ, 0, 1), centred on T_s. A pair's water conductance carries the
/// product a_i a_j, so it vanishes as soon as either end is frozen.
#[inline]
pub fn activity(t: f64, t_seg: f64, width: f64) -> (f64, f64) {
    if width <= 0.0 {
        return (if t >= t_seg { 1.0 } else { 0.0 }, 0.0);
    }
    let x = (t - t_seg) / width + 0.5;
    if x <= 0.0 {
        (0.0, 0.0)
    } else if x >= 1.0 {
        (1.0, 0.0)
    } else {
        (x * x * (3.0 - 2.0 * x), 6.0 * x * (1.0 - x) / width)
    }
}

/// Migration into the rows `lo .. lo + rate_w.len()` of the contact graph, row by row (each
/// pair is evaluated from both of its ends, with exactly opposite flows, so the rows can be
/// computed on different threads):
///
///   Q_k = C_k (φ_j − φ_i) [m³/s],   C_k = K_s ĥ_i ĥ_j G_p [m²/s],   j = col(k), p = csr_pair(k),
///
/// with ĥ the elements' half-conductances `half` (activity times half-impedance; a pair with
/// ĥ_i ĥ_j = 0 exchanges nothing) and C_k = 0 when the flow would enter a pore-full element
/// (`full`; for equal heads the pair's orientation decides, the same from both ends). Writes
/// rate_w[i − lo] = Σ_k Q_k (positive into i), adds the heat the water carries,
/// ρ_w c_w T_up Q_k with T_up = T_j for a flow into i and T_i otherwise (`advect` = (ρ_w c_w
/// [J/(m³ K)], T [°C])), to rate_e[i − lo] [W], and hands each entry's (C_k, Q_k) to `jac`
/// (entry index k − row_ptr[lo]) for the Newton matrix.
#[allow(clippy::too_many_arguments)]
pub fn migration_rows(
    row_ptr: &[u32],
    col: &[u32],
    csr_pair: &[u32],
    k_s: f64,
    g: &[f64],
    half: &[f64],
    phi: &[f64],
    full: Option<&[bool]>,
    advect: Option<(f64, &[f64])>,
    lo: usize,
    rate_w: &mut [f64],
    rate_e: &mut [f64],
    mut jac: impl FnMut(usize, f64, f64),
) {
    let k0 = row_ptr[lo] as usize;
    for r in 0..rate_w.len() {
        let i = lo + r;
        let (mut qi, mut ei) = (0.0, 0.0);
        for k in row_ptr[i] as usize..row_ptr[i + 1] as usize {
            let j = col[k] as usize;
            let hh = half[i] * half[j];
            if hh <= 0.0 {
                jac(k - k0, 0.0, 0.0);
                continue;
            }
            let (phi_i, phi_j) = (phi[i], phi[j]);
            let into_i = phi_j > phi_i || (phi_j == phi_i && i > j);
            let blocked = full.is_some_and(|f| if into_i { f[i] } else { f[j] });
            let c = if blocked {
                0.0
            } else {
                k_s * hh * g[csr_pair[k] as usize]
            };
            let q = c * (phi_j - phi_i);
            jac(k - k0, c, q);
            qi += q;
            if let Some((cl, t)) = advect {
                ei += cl * if into_i { t[j] } else { t[i] } * q;
            }
        }
        rate_w[r] = qi;
        rate_e[r] += ei;
    }
}
