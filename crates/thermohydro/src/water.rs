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

/// Suction s [Pa] and ds/dθ_l [Pa] at liquid content `theta` (Fredlund–Xing inverted).
/// ds/dθ = (a/n)(E − e)^(1/n − 1) E · (−x/(m θ)), E = exp(x), x = (θ_s/θ)^(1/m).
#[inline]
pub fn suction(m: &Material, theta: f64) -> (f64, f64) {
    if theta >= m.theta_s {
        return (0.0, 0.0);
    }
    let th = theta.max(1e-6);
    // powers as exp(y ln x): two ln + two exp instead of two pow + one exp (faster in libm)
    let x = ((m.theta_s / th).ln() / m.fx_m).exp();
    let ex = x.exp();
    let d = (ex - std::f64::consts::E).max(0.0);
    if d == 0.0 {
        return (0.0, 0.0);
    }
    let s = m.fx_a * (d.ln() / m.fx_n).exp();
    let ds = s / (m.fx_n * d) * ex * (-x / (m.fx_m * th));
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
