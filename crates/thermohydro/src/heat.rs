//! Heat (MODEL §4): enthalpy form of the element energy balance.
//!
//! Enthalpy density (liquid water at 0 °C as reference, T in °C), per unit element volume:
//!
//! e_i = C_v,i T_i − ρ_w L_f (W_i − θ_l,i),  C_v = ρ_d c_s + ρ_w c_w θ_l + ρ_w c_ice (W − θ_l)
//!
//! (ρ_w (W − θ_l) = ρ_i θ_i, so this is MODEL's C_v = ρ_d c_s + ρ_w c_w θ_l + ρ_i c_ice θ_i and
//! H_i = V_i e_i = V_i [C_v T − ρ_i L_f θ_i]).
//!
//! Balance, discrete in space:
//!
//! V_i de_i/dt = Σ_j h_ij (T_j − T_i) + Σ_plates h_ib (T_b − T_i) + Σ_j ρ_w c_w T_up,ij Q_ij,
//!
//! with Q_ij [m³/s] the water flux from j into i (positive = into i) and T_up the upwind temperature (T_j if Q_ij > 0, else T_i). Every exchange term is
//! antisymmetric in (i, j), so Σ_i V_i e_i changes only by the plate heat flow.
//! Sign convention throughout: a flow is positive INTO element i.

use crate::material::Material;

/// Volumetric heat capacity C_v [J/(m³·K)] of an element with liquid θ_l and total W.
/// Formula: C_v = ρ_d c_s + ρ_w c_w θ_l + ρ_w c_ice (W − θ_l).
#[inline]
pub fn heat_capacity(m: &Material, w: f64, theta_l: f64) -> f64 {
    m.c_dry + m.c_liq * theta_l + m.c_ice_eq * (w - theta_l)
}

/// Enthalpy density e [J/m³] = C_v T − ρ_w L_f (W − θ_l).
#[inline]
pub fn enthalpy_density(m: &Material, t: f64, w: f64, theta_l: f64) -> f64 {
    heat_capacity(m, w, theta_l) * t - m.latent * (w - theta_l)
}

/// Temperature [°C] from enthalpy density e and the water state: T = (e + ρ_w L_f (W − θ_l))/C_v.
#[inline]
pub fn temperature(m: &Material, e: f64, w: f64, theta_l: f64) -> f64 {
    (e + m.latent * (w - theta_l)) / heat_capacity(m, w, theta_l)
}

/// Adds the conduction exchange of every internal pair to `rate` [W]:
/// rate_i += h_p (T_j − T_i), rate_j −= h_p (T_j − T_i) for pair p = (i, j).
/// `scale` (per pair, optional) multiplies h_p (frozen-conductivity factor).
#[inline]
pub fn add_conduction(
    pi: &[u32],
    pj: &[u32],
    h: &[f64],
    scale: Option<&[f64]>,
    t: &[f64],
    rate: &mut [f64],
) {
    match scale {
        None => {
            for p in 0..h.len() {
                let (i, j) = (pi[p] as usize, pj[p] as usize);
                let f = h[p] * (t[j] - t[i]);
                rate[i] += f;
                rate[j] -= f;
            }
        }
        Some(s) => {
            for p in 0..h.len() {
                let (i, j) = (pi[p] as usize, pj[p] as usize);
                let f = h[p] * s[p] * (t[j] - t[i]);
                rate[i] += f;
                rate[j] -= f;
            }
        }
    }
}

/// Frozen-conductivity factor of one element: 1 + (K_fr/K − 1) · (ice share of the pore water),
/// ice share = ρ_w (W − θ_l)/(ρ_w W) = (W − θ_l)/W by mass.
#[inline]
pub fn frozen_factor(ratio: f64, w: f64, theta_l: f64) -> f64 {
    if w <= 0.0 {
        1.0
    } else {
        1.0 + (ratio - 1.0) * ((w - theta_l) / w).clamp(0.0, 1.0)
    }
}

/// Pair factor from the two element factors: harmonic mean 2 f_i f_j/(f_i + f_j).
#[inline]
pub fn harmonic(a: f64, b: f64) -> f64 {
    2.0 * a * b / (a + b)
}

/// Conduction into the rows `lo .. lo + rate.len()` of the contact graph, row by row (each pair
/// is evaluated from both of its ends, with exactly opposite values, so the rows can be computed
/// on different threads):
///
///   F_i = Σ_{k ∈ row i} h̃_k (T_col(k) − T_i) [W],   h̃_k = h_p · harmonic(f_i, f_col(k)),
///
/// p = `csr_pair[k]`, f the elements' frozen-conductivity factors `fk` (h̃_k = h_p without them);
/// positive into i, written (not added) into `rate[i − lo]`, and h̃_k [W/K] into
/// `cond[k − row_ptr[lo]]` (the heat conductances of the Newton matrix).
#[allow(clippy::too_many_arguments)]
pub fn conduction_rows(
    row_ptr: &[u32],
    col: &[u32],
    csr_pair: &[u32],
    h: &[f64],
    fk: Option<&[f64]>,
    t: &[f64],
    lo: usize,
    rate: &mut [f64],
    mut cond: impl FnMut(usize, f64),
) {
    let k0 = row_ptr[lo] as usize;
    for (r, out) in rate.iter_mut().enumerate() {
        let i = lo + r;
        let mut a = 0.0;
        let (k1, k2) = (row_ptr[i] as usize, row_ptr[i + 1] as usize);
        let ti = t[i];
        // the row's entries as slices (no bounds check per entry on them)
        for (k, (&j, &p)) in (k1..k2).zip(col[k1..k2].iter().zip(&csr_pair[k1..k2])) {
            let j = j as usize;
            let hp = h[p as usize];
            // the factor in pair order, so both ends get the same bits
            let hk = match fk {
                Some(f) if i < j => hp * harmonic(f[i], f[j]),
                Some(f) => hp * harmonic(f[j], f[i]),
                None => hp,
            };
            cond(k - k0, hk);
            a += hk * (t[j] - ti);
        }
        *out = a;
    }
}

/// Element frozen-conductivity factors φ_i ([`frozen_factor`]) of a state, for
/// [`crate::boundary::scaled_plate_conductance`]; empty without a frozen conductivity (`ratio` = K_fr/K).
pub fn element_factors(ratio: Option<f64>, w: &[f64], theta_l: &[f64]) -> Vec<f64> {
    match ratio {
        Some(r) if !w.is_empty() => w
            .iter()
            .zip(theta_l)
            .map(|(&wi, &li)| frozen_factor(r, wi, li))
            .collect(),
        _ => Vec::new(),
    }
}
