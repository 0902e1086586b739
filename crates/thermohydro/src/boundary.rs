//! Boundaries (MODEL §1, §4.4.3): plates of fixed temperature carrying no water; side walls
//! insulated and impermeable (nothing to compute: no term).
//!
//! Plate heat flow into sample element i: q_i = h_ib (T_b − T_i) [W] (positive into the sample),
//! with h_ib the sum of the conductances of i's contacts with plate b. Water never crosses a plate.

/// Fixed plate temperatures [°C].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PlateValues {
    /// Bottom plate temperature, if there is a bottom plate.
    pub bottom_c: Option<f64>,
    /// Top plate temperature, if there is a top plate.
    pub top_c: Option<f64>,
}

/// Adds the plate heat flows to `rate` [W] and returns (bottom, top) totals [W].
/// rate_i += hb_i (T_b − T_i) + ht_i (T_t − T_i).
#[inline]
pub fn add_plate_flows(
    pv: &PlateValues,
    hb: &[f64],
    ht: &[f64],
    t: &[f64],
    rate: &mut [f64],
) -> (f64, f64) {
    let (mut qb, mut qt) = (0.0, 0.0);
    if let Some(tb) = pv.bottom_c {
        for i in 0..t.len() {
            if hb[i] != 0.0 {
                let q = hb[i] * (tb - t[i]);
                rate[i] += q;
                qb += q;
            }
        }
    }
    if let Some(tt) = pv.top_c {
        for i in 0..t.len() {
            if ht[i] != 0.0 {
                let q = ht[i] * (tt - t[i]);
                rate[i] += q;
                qt += q;
            }
        }
    }
    (qb, qt)
}

/// Total plate heat flows (bottom, top) [W] into the sample at temperatures `t`.
pub fn plate_flows(pv: &PlateValues, hb: &[f64], ht: &[f64], t: &[f64]) -> (f64, f64) {
    let qb = pv.bottom_c.map_or(0.0, |tb| {
        hb.iter().zip(t).map(|(h, ti)| h * (tb - ti)).sum()
    });
    let qt = pv.top_c.map_or(0.0, |tt| {
        ht.iter().zip(t).map(|(h, ti)| h * (tt - ti)).sum()
    });
    (qb, qt)
}

/// Diagonal plate coupling of element i [W/K]: Σ_b h_ib over the plates that exist.
#[inline]
pub fn plate_diag(pv: &PlateValues, hb: &[f64], ht: &[f64], i: usize) -> f64 {
    (if pv.bottom_c.is_some() { hb[i] } else { 0.0 })
        + (if pv.top_c.is_some() { ht[i] } else { 0.0 })
}
