//! Boundaries (MODEL §1, §4.4.3): plates of prescribed temperature carrying no water; side walls
//! insulated and impermeable (nothing to compute: no term).
//!
//! Plate heat flow into sample element i: q_i = h̃_ib (T_b(t) − T_i) [W] (positive into the
//! sample), with h̃_ib the plate conductance of [`scaled_plate_conductance`]: the sum h_ib of the
//! conductances of i's contacts with plate b, times i's frozen-conductivity factor when the scene
//! sets a frozen conductivity, and, when the plate has a heat-transfer coefficient, in series
//! with that coefficient's share of the face. Water never crosses a plate.
//!
//! Extensions beyond the paper (which holds both plates at constant temperatures in ideal
//! contact):
//! - T_b(t) follows the plate's [`TemperatureProgram`] (constant, a table, a logged CSV, or
//!   freeze–thaw cycles: `crate::scene::PlateTemperature`), evaluated by each scheme at the time
//!   its step treats the plate flow at (explicit: the sub-step's start; implicit and adaptive:
//!   the step's end).
//! - A heat-transfer coefficient h [W/(m²·K)] puts a resistance 1/(h A_i) in series with i's
//!   contacts: h̃_ib = c g/(c + g), c = φ_i h_ib, g = h A_i, where A_i = A h_ib / Σ_j h_jb is
//!   element i's share of the face area A (the sample's cross-section): the face divided among
//!   the elements touching the plate in proportion to their contact conductance with it. For a
//!   plate whose contacts conduct far better than h A, the face then passes h A (T_b − T̄) with
//!   T̄ the conductance-weighted face temperature.

use crate::scene::TemperatureProgram;

/// Plate temperatures at one instant [°C].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PlateValues {
    /// Bottom plate temperature, if there is a bottom plate.
    pub bottom_c: Option<f64>,
    /// Top plate temperature, if there is a top plate.
    pub top_c: Option<f64>,
}

/// One plate of the model: its temperature program and its series conductances.
#[derive(Clone, Debug, PartialEq)]
pub struct PlateFace {
    /// T_b(t).
    pub program: TemperatureProgram,
    /// g_i = h A_i [W/K] of each sample element touching the plate (0 elsewhere); empty: ideal
    /// contact (no series resistance).
    pub robin: Vec<f64>,
}

/// The model's plates (`None`: no plate on that face, an insulated face).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Plates {
    /// The bottom plate.
    pub bottom: Option<PlateFace>,
    /// The top plate.
    pub top: Option<PlateFace>,
}

impl Plates {
    /// The plate temperatures at time `t` [s].
    pub fn values_at(&self, t: f64) -> PlateValues {
        PlateValues {
            bottom_c: self.bottom.as_ref().map(|f| f.program.value_c(t)),
            top_c: self.top.as_ref().map(|f| f.program.value_c(t)),
        }
    }

    /// The first breakpoint of either program later than `t` [s] (where a plate's temperature
    /// changes slope), if any.
    pub fn next_breakpoint_s(&self, t: f64) -> Option<f64> {
        [&self.bottom, &self.top]
            .into_iter()
            .flatten()
            .filter_map(|f| f.program.next_breakpoint_s(t))
            .reduce(f64::min)
    }

    /// Whether a plate's temperature changes over time.
    pub fn vary(&self) -> bool {
        [&self.bottom, &self.top]
            .into_iter()
            .flatten()
            .any(|f| !f.program.is_constant())
    }

    /// The series conductances of both faces, for [`PlateConductances`].
    fn robin(&self) -> (&[f64], &[f64]) {
        fn r(f: &Option<PlateFace>) -> &[f64] {
            f.as_ref().map_or(&[][..], |f| &f.robin[..])
        }
        (r(&self.bottom), r(&self.top))
    }

    /// The plate conductances of a network's contact sums `hb`, `ht` with these plates' series
    /// conductances.
    pub fn conductances<'a>(&'a self, hb: &'a [f64], ht: &'a [f64]) -> PlateConductances<'a> {
        let (rb, rt) = self.robin();
        PlateConductances {
            bottom: hb,
            top: ht,
            robin_bottom: rb,
            robin_top: rt,
        }
    }
}

/// Per element: the contact conductance sums with each plate [W/K] and the series conductances
/// g_i = h A_i [W/K] (empty: ideal contact).
#[derive(Clone, Copy, Debug)]
pub struct PlateConductances<'a> {
    /// h_ib of the bottom plate.
    pub bottom: &'a [f64],
    /// h_it of the top plate.
    pub top: &'a [f64],
    /// g_i of the bottom plate (empty: ideal contact).
    pub robin_bottom: &'a [f64],
    /// g_i of the top plate (empty: ideal contact).
    pub robin_top: &'a [f64],
}

/// g_i = h A_i [W/K] for every element: A_i = A h_ib / Σ_j h_jb (module doc), `area` = A [m²],
/// `h` [W/(m²·K)], `h_ib` the contact conductance sums with the plate [W/K].
pub fn robin_conductances(h: f64, area: f64, h_ib: &[f64]) -> Vec<f64> {
    let total: f64 = h_ib.iter().sum();
    h_ib.iter()
        .map(|&x| {
            if total > 0.0 {
                h * area * x / total
            } else {
                0.0
            }
        })
        .collect()
}

/// Plate conductance of sample element i as every integrator uses it [W/K]:
/// c = φ_i h_ib, where h_ib [W/K] is the sum of i's (network-scaled) contact conductances
/// with plate b and φ_i = 1 + (K_fr/K − 1)(W_i − θ_l,i)/W_i is i's frozen-conductivity factor
/// ([`crate::heat::frozen_factor`], lagged like the pair factors), given in `fk` (`None`: no
/// frozen conductivity, φ_i = 1); with a series conductance g_i (`robin` not empty) the plate
/// conductance is h̃_ib = c g_i/(c + g_i), else c.
///
/// The plate holds no soil state of its own, so the contact takes the factor of the one soil
/// element it touches (the harmonic pair mean with both ends at φ_i is φ_i): a frozen element
/// against the cold plate conducts at K_fr all the way to the plate. Sign convention: h̃_ib ≥ 0;
/// the heat flow into i is h̃_ib (T_b − T_i).
#[inline]
pub fn scaled_plate_conductance(h_ib: &[f64], robin: &[f64], fk: Option<&[f64]>, i: usize) -> f64 {
    let c = match fk {
        Some(f) => h_ib[i] * f[i],
        None => h_ib[i],
    };
    if robin.is_empty() || c == 0.0 {
        c
    } else {
        let g = robin[i];
        c * g / (c + g)
    }
}

/// Adds the plate heat flows to `rate` [W] and returns (bottom, top) totals [W].
/// rate_i += h̃_ib (T_b − T_i) + h̃_it (T_t − T_i), h̃ from [`scaled_plate_conductance`] with the
/// element factors `fk`.
#[inline]
pub fn add_plate_flows(
    pv: &PlateValues,
    pc: &PlateConductances<'_>,
    fk: Option<&[f64]>,
    t: &[f64],
    rate: &mut [f64],
) -> (f64, f64) {
    let (mut qb, mut qt) = (0.0, 0.0);
    if let Some(tb) = pv.bottom_c {
        let hb = pc.bottom;
        for i in 0..t.len() {
            if hb[i] != 0.0 {
                let q = scaled_plate_conductance(hb, pc.robin_bottom, fk, i) * (tb - t[i]);
                rate[i] += q;
                qb += q;
            }
        }
    }
    if let Some(tt) = pv.top_c {
        let ht = pc.top;
        for i in 0..t.len() {
            if ht[i] != 0.0 {
                let q = scaled_plate_conductance(ht, pc.robin_top, fk, i) * (tt - t[i]);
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
    pc: &PlateConductances<'_>,
    fk: Option<&[f64]>,
    t: &[f64],
) -> (f64, f64) {
    let sum = |h: &[f64], g: &[f64], tp: f64| -> f64 {
        (0..t.len())
            .map(|i| scaled_plate_conductance(h, g, fk, i) * (tp - t[i]))
            .sum()
    };
    let qb = pv
        .bottom_c
        .map_or(0.0, |tb| sum(pc.bottom, pc.robin_bottom, tb));
    let qt = pv.top_c.map_or(0.0, |tt| sum(pc.top, pc.robin_top, tt));
    (qb, qt)
}

/// Diagonal plate coupling of element i [W/K]: Σ_b h̃_ib over the plates that exist
/// ([`scaled_plate_conductance`] with the element factors `fk`).
#[inline]
pub fn plate_diag(
    pv: &PlateValues,
    pc: &PlateConductances<'_>,
    fk: Option<&[f64]>,
    i: usize,
) -> f64 {
    (if pv.bottom_c.is_some() {
        scaled_plate_conductance(pc.bottom, pc.robin_bottom, fk, i)
    } else {
        0.0
    }) + (if pv.top_c.is_some() {
        scaled_plate_conductance(pc.top, pc.robin_top, fk, i)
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
