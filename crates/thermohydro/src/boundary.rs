//! Boundaries (MODEL §1, §4.4.3): plates of fixed temperature carrying no water; side walls
//! insulated and impermeable (nothing to compute: no term).
//!
//! Plate heat flow into sample element i: q_i = h̃_ib (T_b − T_i) [W] (positive into the sample),
//! with h̃_ib the plate conductance of [`scaled_plate_conductance`]: the sum h_ib of the
//! conductances of i's contacts with plate b, times i's frozen-conductivity factor when the scene
//! sets a frozen conductivity. Water never crosses a plate.

/// Fixed plate temperatures [°C].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PlateValues {
    /// Bottom plate temperature, if there is a bottom plate.
    pub bottom_c: Option<f64>,
    /// Top plate temperature, if there is a top plate.
    pub top_c: Option<f64>,
}

/// Plate conductance of sample element i as every integrator uses it [W/K]:
/// h̃_ib = φ_i h_ib, where h_ib [W/K] is the sum of i's (network-scaled) contact conductances
/// with plate b and φ_i = 1 + (K_fr/K − 1)(W_i − θ_l,i)/W_i is i's frozen-conductivity factor
/// ([`crate::heat::frozen_factor`], lagged like the pair factors), given in `fk` (`None`: no
/// frozen conductivity, φ_i = 1).
///
/// The plate holds no soil state of its own, so the contact takes the factor of the one soil
/// element it touches (the harmonic pair mean with both ends at φ_i is φ_i): a frozen element
/// against the cold plate conducts at K_fr all the way to the plate. Sign convention: h̃_ib ≥ 0;
/// the heat flow into i is h̃_ib (T_b − T_i).
#[inline]
pub fn scaled_plate_conductance(h_ib: &[f64], fk: Option<&[f64]>, i: usize) -> f64 {
    match fk {
        Some(f) => h_ib[i] * f[i],
        None => h_ib[i],
    }
}

/// Adds the plate heat flows to `rate` [W] and returns (bottom, top) totals [W].
/// rate_i += h̃_ib (T_b − T_i) + h̃_it (T_t − T_i), h̃ from [`scaled_plate_conductance`] with the
/// element factors `fk`.
#[inline]
pub fn add_plate_flows(
    pv: &PlateValues,
    hb: &[f64],
    ht: &[f64],
    fk: Option<&[f64]>,
    t: &[f64],
    rate: &mut [f64],
) -> (f64, f64) {
    let (mut qb, mut qt) = (0.0, 0.0);
    if let Some(tb) = pv.bottom_c {
        for i in 0..t.len() {
            if hb[i] != 0.0 {
                let q = scaled_plate_conductance(hb, fk, i) * (tb - t[i]);
                rate[i] += q;
                qb += q;
            }
        }
    }
    if let Some(tt) = pv.top_c {
        for i in 0..t.len() {
            if ht[i] != 0.0 {
                let q = scaled_plate_conductance(ht, fk, i) * (tt - t[i]);
                rate[i] += q;
                qt += q;
            }
        }
    }
    (qb, qt)
}

/// Total plate heat flows (bottom, top) [W] into the sample at temperatures `t`, with the
/// element factors `fk` of [`scaled_plate_conductance`].
pub fn plate_flows(
    pv: &PlateValues,
    hb: &[f64],
    ht: &[f64],
    fk: Option<&[f64]>,
    t: &[f64],
) -> (f64, f64) {
    let sum = |h: &[f64], tp: f64| -> f64 {
        (0..t.len())
            .map(|i| scaled_plate_conductance(h, fk, i) * (tp - t[i]))
            .sum()
    };
    let qb = pv.bottom_c.map_or(0.0, |tb| sum(hb, tb));
    let qt = pv.top_c.map_or(0.0, |tt| sum(ht, tt));
    (qb, qt)
}

/// Diagonal plate coupling of element i [W/K]: Σ_b h̃_ib over the plates that exist
/// ([`scaled_plate_conductance`] with the element factors `fk`).
#[inline]
pub fn plate_diag(pv: &PlateValues, hb: &[f64], ht: &[f64], fk: Option<&[f64]>, i: usize) -> f64 {
    (if pv.bottom_c.is_some() {
        scaled_plate_conductance(hb, fk, i)
    } else {
        0.0
    }) + (if pv.top_c.is_some() {
        scaled_plate_conductance(ht, fk, i)
    } else {
        0.0
    })
}

/// Element frozen-conductivity factors φ_i ([`crate::heat::frozen_factor`]) of a state, for
/// [`scaled_plate_conductance`]; empty without a frozen conductivity (`ratio` = K_fr/K).
pub fn element_factors(ratio: Option<f64>, w: &[f64], theta_l: &[f64]) -> Vec<f64> {
    match ratio {
        Some(r) if !w.is_empty() => w
            .iter()
            .zip(theta_l)
            .map(|(&wi, &li)| crate::heat::frozen_factor(r, wi, li))
            .collect(),
        _ => Vec::new(),
    }
}
