//! The discrete model: the material ([`Material`], in `crate::material`), the network, the
//! boundaries and the processes that run ([`Model`]), and the evolving state ([`State`]).
//!
//! State variables per sample element i (MODEL §3): enthalpy density e_i [J/m³] (primary),
//! temperature T_i [°C] (derived), liquid-equivalent total water W_i = θ_l + (ρ_i/ρ_w) θ_i [-]
//! (primary; changed only by migration) and liquid content θ_l,i [-]. Ice is derived:
//! θ_i = (ρ_w/ρ_i)(W − θ_l). With this choice ρ_w θ_l + ρ_i θ_i = ρ_w W exactly, so phase change
//! conserves water mass by construction.

pub use crate::material::{Curve, Material};

/// The discrete model (the equations): material, network, boundary values and which processes
/// run. Immutable during a run; time steppers act on a [`State`].
#[derive(Clone, Debug)]
pub struct Model {
    /// Material constants.
    pub mat: Material,
    /// Contact network.
    pub net: crate::network::Network,
    /// The plates: temperature programs and series conductances.
    pub plates: crate::boundary::Plates,
    /// Heat conduction runs.
    pub heat: bool,
    /// Phase change runs.
    pub phase: bool,
    /// Water migration runs.
    pub water: bool,
    /// K_fr/K if a frozen conductivity is set.
    pub kfr_ratio: Option<f64>,
}

impl Model {
    /// Adds each element's boundary heat flow [W] (positive into the element) at the plate and
    /// ambient temperatures `pv` and the element temperatures `t` [°C], with the frozen factors
    /// `fk` where the conductivity depends on ice, into `rate`; returns the (bottom, top, side)
    /// totals [W], all 0 without heat ([`crate::boundary::add_plate_flows`] on this model's
    /// plate conductances, over this network's boundary elements `at`).
    pub(crate) fn add_plate_heat(
        &self,
        pv: &crate::boundary::PlateValues,
        fk: &[f64],
        t: &[f64],
        rate: &mut [f64],
        at: &crate::boundary::BoundaryElements,
    ) -> [f64; 3] {
        if !self.heat {
            return [0.0; 3];
        }
        crate::boundary::add_plate_flows(
            pv,
            &self.plate_conductances(),
            self.kfr_ratio.map(|_| fk),
            t,
            rate,
            at,
        )
    }

    /// Adds the water flows between the open plates and the elements touching them
    /// ([`crate::water::plate_flows`]: Q_ib = K_s ĥ_i G_ib (φ_b − φ_i), positive into the
    /// element) at the half-conductances `half`, heads `phi` [m] and pore-full flags `full` to
    /// `rate_w` [m³/s], their conductances C_ib [m²/s] to `c_sum` if given, (C_ib, Q_ib) to
    /// `each_element` (per element and face), and, with `heat` = Some(rate_e) and heat
    /// conduction on, the sensible heat they carry, ρ_w c_w T_up Q_ib [W] with T_up the plate's
    /// temperature (from `pv`) for an inflow and the element's `t` for an outflow, to rate_e.
    /// Returns the (bottom, top) water totals [m³/s] and heat totals [W]; zeros and nothing
    /// added for a closed system.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn add_plate_water(
        &self,
        pv: &crate::boundary::PlateValues,
        half: &[f64],
        phi: &[f64],
        full: Option<&[bool]>,
        t: &[f64],
        rate_w: &mut [f64],
        mut c_sum: Option<&mut [f64]>,
        mut heat: Option<&mut [f64]>,
        mut each_element: impl FnMut(usize, usize, f64, f64),
    ) -> ([f64; 2], [f64; 2]) {
        let mut adv = [0.0; 2];
        if self.plates.open.is_empty() {
            return ([0.0; 2], adv);
        }
        let temps = pv.faces_c();
        let c_liq = self.mat.c_liq;
        let with_heat = self.heat;
        let water = crate::water::plate_flows(
            &self.plates.open,
            self.mat.k_sat,
            half,
            phi,
            full,
            |b, i, c, q| {
                rate_w[i] += q;
                if let Some(cs) = c_sum.as_deref_mut() {
                    cs[i] += c;
                }
                if with_heat && let Some(re) = heat.as_deref_mut() {
                    let t_up = crate::water::plate_upwind(q, temps[b], t[i]);
                    let a = crate::water::advected_heat(c_liq, t_up, q);
                    re[i] += a;
                    adv[b] += a;
                }
                each_element(b, i, c, q);
            },
        );
        (water, adv)
    }

    /// The plate (and ambient) temperatures at time `t` [s].
    pub fn plate_values(&self, t: f64) -> crate::boundary::PlateValues {
        self.plates.values_at(t)
    }

    /// The network's plate contact conductances with the plates' series conductances and the
    /// side conductances.
    pub fn plate_conductances(&self) -> crate::boundary::PlateConductances<'_> {
        self.plates
            .conductances(&self.net.hb_bottom, &self.net.hb_top)
    }

    /// Whether water/ice state is allocated (phase change or migration runs).
    pub fn has_water_state(&self) -> bool {
        self.phase || self.water
    }
}

/// The evolving state of the sample elements (SI; T in °C).
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    /// Time [s].
    pub time_s: f64,
    /// Enthalpy density e_i [J/m³] (primary).
    pub e: Vec<f64>,
    /// Temperature T_i [°C] (derived from e and the water state).
    pub t: Vec<f64>,
    /// Liquid-equivalent total water W_i [-] (empty when no water state).
    pub w: Vec<f64>,
    /// Liquid content θ_l,i [-] (empty when no water state).
    pub theta_l: Vec<f64>,
    /// Cumulative heat into the sample from the bottom plate [J] (conduction, plus the sensible
    /// heat of the water an open plate exchanges).
    pub heat_in_bottom_j: f64,
    /// Cumulative heat into the sample from the top plate [J] (as the bottom plate's).
    pub heat_in_top_j: f64,
    /// Cumulative heat into the sample through the side wall [J] (0 without a side exchange).
    pub heat_in_side_j: f64,
    /// Cumulative water volume into the sample through an open bottom plate [m³] (0 for a
    /// closed plate).
    pub water_in_bottom_m3: f64,
    /// Cumulative water volume into the sample through an open top plate [m³] (0 for a closed
    /// plate).
    pub water_in_top_m3: f64,
}

impl State {
    /// Uniform initial state: T0 [°C], all water liquid at θ0.
    pub fn initial(model: &Model, t0: f64) -> State {
        let n = model.net.n;
        let m = &model.mat;
        let (w, theta_l) = if model.has_water_state() {
            (vec![m.theta0; n], vec![m.theta0; n])
        } else {
            (vec![], vec![])
        };
        let mut s = State {
            time_s: 0.0,
            e: vec![0.0; n],
            t: vec![t0; n],
            w,
            theta_l,
            heat_in_bottom_j: 0.0,
            heat_in_top_j: 0.0,
            heat_in_side_j: 0.0,
            water_in_bottom_m3: 0.0,
            water_in_top_m3: 0.0,
        };
        s.set_temperatures(model, |_| t0);
        s
    }

    /// Sets every element's temperature from a function of its centre (water all liquid, no ice,
    /// unless the temperature is below the curve, in which case the water state is put on the
    /// curve in equilibrium) and recomputes the enthalpy.
    pub fn set_temperatures(&mut self, model: &Model, f: impl Fn([f64; 3]) -> f64) {
        let m = &model.mat;
        for i in 0..model.net.n {
            let t = f(model.net.center[i]);
            self.t[i] = t;
            if model.has_water_state() {
                let w = self.w[i];
                let th = if model.phase {
                    m.curve.unfrozen(t, w).0
                } else {
                    w
                };
                self.theta_l[i] = th;
                self.e[i] = crate::heat::enthalpy_density(m, t, w, th);
            } else {
                self.e[i] = m.c_heat_only * t;
            }
        }
    }

    /// Ice content of element i [-] (0 without water state).
    pub fn ice(&self, model: &Model, i: usize) -> f64 {
        if self.w.is_empty() {
            0.0
        } else {
            model.mat.ice(self.w[i], self.theta_l[i])
        }
    }

    /// Total enthalpy Σ V_i e_i [J].
    pub fn enthalpy(&self, model: &Model) -> f64 {
        self.e
            .iter()
            .zip(&model.net.volume)
            .map(|(e, v)| e * v)
            .sum()
    }

    /// Total water mass ρ_w Σ V_i W_i [kg] (0 without water state).
    pub fn water_mass(&self, model: &Model) -> f64 {
        model.mat.rho_w
            * self
                .w
                .iter()
                .zip(&model.net.volume)
                .map(|(w, v)| w * v)
                .sum::<f64>()
    }
}
