//! The resolved material model: every scene parameter converted once to SI and to the
//! combinations the hot loops need.
//!
//! State variables per sample element i (MODEL §3): enthalpy density e_i [J/m³] (primary),
//! temperature T_i [°C] (derived), liquid-equivalent total water W_i = θ_l + (ρ_i/ρ_w) θ_i [-]
//! (primary; changed only by migration) and liquid content θ_l,i [-]. Ice is derived:
//! θ_i = (ρ_w/ρ_i)(W − θ_l). With this choice ρ_w θ_l + ρ_i θ_i = ρ_w W exactly, so phase change
//! conserves water mass by construction.

use crate::scene::{CurveKind, CurveOrigin, Scene};

/// Resolved freezing characteristic curve θ_u(T; W) (MODEL §5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Curve {
    /// θ_u = min(α (T_0 − T)^β, W) for T < T_0, W above. `t0` [°C].
    AndersonTice {
        /// α [-].
        alpha: f64,
        /// β [-] (< 0).
        beta: f64,
        /// Origin T_0 [°C].
        t0: f64,
    },
    /// θ_u = W · clamp((T − T_sol)/(T_liq − T_sol), 0, 1).
    Linear {
        /// Liquidus [°C].
        liquidus: f64,
        /// Solidus [°C].
        solidus: f64,
    },
    /// θ_u = W above T_f, 0 below (an isothermal step; the jump is resolved by the enthalpy).
    Step {
        /// Step temperature [°C].
        tf: f64,
    },
}

impl Curve {
    /// Unfrozen water content u = θ_u(T) capped at W, and du/dT [1/K] (0 where capped).
    #[inline]
    pub fn unfrozen(&self, t: f64, w: f64) -> (f64, f64) {
        match *self {
            Curve::AndersonTice { alpha, beta, t0 } => {
                if t >= t0 {
                    return (w, 0.0);
                }
                let d = t0 - t;
                let u = alpha * (beta * d.ln()).exp();
                if u >= w { (w, 0.0) } else { (u, -beta * u / d) }
            }
            Curve::Linear { liquidus, solidus } => {
                if t >= liquidus {
                    (w, 0.0)
                } else if t <= solidus {
                    (0.0, 0.0)
                } else {
                    let s = 1.0 / (liquidus - solidus);
                    (w * (t - solidus) * s, w * s)
                }
            }
            Curve::Step { tf } => {
                if t > tf {
                    (w, 0.0)
                } else {
                    (0.0, 0.0)
                }
            }
        }
    }

    /// The curve with its cap at W smoothed over a width `eps` [-] of water content, and its
    /// partial derivatives: returns (u, ∂u/∂T [1/K], ∂u/∂W [-]).
    ///
    /// With d = θ_u(T) − W: u = W for d ≥ ε, u = θ_u for d ≤ −ε, and in between the C¹ blend
    /// u = θ_u − (d + ε)²/(4ε) (so ∂u/∂θ_u = 1 − (d + ε)/(2ε), ∂u/∂W = (d + ε)/(2ε)). The blend
    /// lies below both branches by at most ε/4: ice starts to form where θ_u(T) < W + ε, i.e.
    /// slightly above the sharp onset. `eps = 0` is the sharp cap u = min(θ_u, W) of
    /// [`Curve::unfrozen`] exactly (∂u/∂W = 1 where capped, else 0). The linear and step curves
    /// are proportional to W and have no cap to smooth.
    #[inline]
    pub fn unfrozen_smooth(&self, t: f64, w: f64, eps: f64) -> (f64, f64, f64) {
        match *self {
            Curve::AndersonTice { alpha, beta, t0 } => {
                if t >= t0 {
                    return (w, 0.0, 1.0);
                }
                let d = t0 - t;
                let th = alpha * (beta * d.ln()).exp();
                let dth = -beta * th / d;
                let x = th - w;
                if x >= eps {
                    (w, 0.0, 1.0)
                } else if x <= -eps {
                    (th, dth, 0.0)
                } else {
                    let q = (x + eps) / (2.0 * eps);
                    (th - (x + eps) * q * 0.5, (1.0 - q) * dth, q)
                }
            }
            Curve::Linear { liquidus, solidus } => {
                if t >= liquidus {
                    (w, 0.0, 1.0)
                } else if t <= solidus {
                    (0.0, 0.0, 0.0)
                } else {
                    let s = 1.0 / (liquidus - solidus);
                    (w * (t - solidus) * s, w * s, (t - solidus) * s)
                }
            }
            Curve::Step { tf } => {
                if t > tf {
                    (w, 0.0, 1.0)
                } else {
                    (0.0, 0.0, 0.0)
                }
            }
        }
    }

    /// Highest temperature [°C] at which the curve can hold less than `w` (ice can exist below).
    #[inline]
    pub fn onset(&self, w: f64) -> f64 {
        match *self {
            Curve::AndersonTice { alpha, beta, t0 } => {
                if w <= 0.0 {
                    t0
                } else {
                    t0 - (w / alpha).powf(1.0 / beta)
                }
            }
            Curve::Linear { liquidus, .. } => liquidus,
            Curve::Step { tf } => tf,
        }
    }
}

/// SI material constants and their combinations.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// ρ_w [kg/m³].
    pub rho_w: f64,
    /// ρ_i [kg/m³].
    pub rho_i: f64,
    /// Dry density ρ_d = (1 − φ) ρ_s [kg/m³].
    pub rho_d: f64,
    /// Porosity φ [-] (pore space, used for the pore-full rule).
    pub porosity: f64,
    /// ρ_d c_s [J/(m³·K)].
    pub c_dry: f64,
    /// ρ_w c_w [J/(m³·K)] per unit θ_l.
    pub c_liq: f64,
    /// ρ_w c_ice [J/(m³·K)] per unit of liquid-equivalent ice (W − θ_l).
    pub c_ice_eq: f64,
    /// ρ_w L_f [J/m³] per unit of liquid-equivalent ice.
    pub latent: f64,
    /// Initial volumetric water content θ0 = w0 ρ_d/ρ_w [-].
    pub theta0: f64,
    /// Freezing temperature T_f [°C].
    pub t_freeze: f64,
    /// The freezing curve.
    pub curve: Curve,
    /// Phase change rate k_ph [1/s] (∞ = equilibrium).
    pub k_ph: f64,
    /// Fredlund–Xing a [Pa].
    pub fx_a: f64,
    /// Fredlund–Xing n.
    pub fx_n: f64,
    /// Fredlund–Xing m.
    pub fx_m: f64,
    /// θ_s of the retention curve [-].
    pub theta_s: f64,
    /// K_s [m/s].
    pub k_sat: f64,
    /// Impedance exponent F.
    pub imp_f: f64,
    /// Segregation temperature T_s [°C].
    pub t_seg: f64,
    /// ρ_w g [Pa/m].
    pub rho_w_g: f64,
    /// Heat capacity [J/(m³·K)] of a heat-only scene (initial water, all liquid).
    pub c_heat_only: f64,
    /// Smoothing width of the T_s switch [K] (adaptive scheme; 0 = sharp).
    pub seg_width: f64,
    /// Smoothing width of the curve's cap at W [-] (adaptive scheme; 0 = sharp).
    pub onset_width: f64,
}

impl Material {
    /// Resolves a scene's parameters.
    pub fn from_scene(scene: &Scene) -> Material {
        let s = &scene.soil;
        let p = &scene.phase_change;
        let w = &scene.water;
        let rho_d = (1.0 - s.porosity) * s.solid_density;
        let theta0 = scene.theta0();
        let curve = match p.curve {
            CurveKind::AndersonTice => {
                let t0 = match p.origin {
                    CurveOrigin::Fitted if theta0 > 0.0 => {
                        p.freezing_temperature_c + (theta0 / p.alpha).powf(1.0 / p.beta)
                    }
                    _ => p.freezing_temperature_c,
                };
                Curve::AndersonTice {
                    alpha: p.alpha,
                    beta: p.beta,
                    t0,
                }
            }
            CurveKind::Linear => {
                let (liquidus, solidus) = scene.linear_curve_bounds();
                Curve::Linear { liquidus, solidus }
            }
            CurveKind::Step => Curve::Step {
                tf: p.freezing_temperature_c,
            },
        };
        let c_dry = rho_d * s.solid_specific_heat;
        let c_liq = s.water_density * s.water_specific_heat;
        Material {
            rho_w: s.water_density,
            rho_i: s.ice_density,
            rho_d,
            porosity: s.porosity,
            c_dry,
            c_liq,
            c_ice_eq: s.water_density * s.ice_specific_heat,
            latent: s.water_density * p.latent_heat,
            theta0,
            t_freeze: p.freezing_temperature_c,
            curve,
            k_ph: p.k_ph,
            fx_a: w.fx_a_kpa * 1000.0,
            fx_n: w.fx_n,
            fx_m: w.fx_m,
            theta_s: w.theta_s,
            k_sat: w.hydraulic_conductivity,
            imp_f: w.impedance_f,
            t_seg: w.segregation_temperature_c,
            rho_w_g: s.water_density * s.gravity,
            c_heat_only: c_dry + c_liq * theta0,
            seg_width: w.segregation_width_k,
            onset_width: p.onset_width,
        }
    }

    /// Ice content θ_i = (ρ_w/ρ_i)(W − θ_l) [-].
    #[inline]
    pub fn ice(&self, w: f64, theta_l: f64) -> f64 {
        (self.rho_w / self.rho_i) * (w - theta_l).max(0.0)
    }

    /// Total mass water content [%] = ρ_w W/ρ_d · 100.
    #[inline]
    pub fn mass_water_pct(&self, w: f64) -> f64 {
        100.0 * self.rho_w * w / self.rho_d
    }
}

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
    /// totals [W], all 0 without heat ([`crate::boundary::add_plate_flows`] on this model's plate
    /// conductances).
    pub(crate) fn add_plate_heat(
        &self,
        pv: &crate::boundary::PlateValues,
        fk: &[f64],
        t: &[f64],
        rate: &mut [f64],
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
        )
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
    /// Cumulative heat into the sample from the bottom plate [J].
    pub heat_in_bottom_j: f64,
    /// Cumulative heat into the sample from the top plate [J].
    pub heat_in_top_j: f64,
    /// Cumulative heat into the sample through the side wall [J] (0 without a side exchange).
    pub heat_in_side_j: f64,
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
