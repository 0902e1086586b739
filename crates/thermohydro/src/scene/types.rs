//! The scene's tables, each key declared once ([`params!`]): its doc, name, type, default
//! (the values of `MODEL.md`: the paper's Table 3 plus the readings fixed there), unit, allowed
//! range and TOML comment. The choices named in scene files are the enums below.

use super::keys::{Key, Range::*, fmt_f64, named_values, params};
use super::limits::*;
use serde::{Deserialize, Serialize};

/// Time integration scheme.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scheme {
    /// Forward Euler (the paper's), with automatic sub-stepping below the stability limit (or a
    /// refusal in `strict` mode).
    Explicit,
    /// Backward Euler: heat with phase change by Newton, water by a mass-conservative Newton
    /// iteration; linear systems by preconditioned CG.
    Implicit,
    /// Monolithic implicit (energy, water and ice of every element in one Newton iteration)
    /// with variable-step BDF2 and local error control (`rtol`, `atol_temperature_k`,
    /// `atol_water`); the default.
    Adaptive,
}

/// Time discretisation of the implicit scheme.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ImplicitMethod {
    /// Backward Euler (first order; default).
    #[default]
    BackwardEuler,
    /// Variable-step BDF2 on the same Newton machinery (backward Euler for the first step and
    /// whenever the step ratio exceeds 2.4). Second order for conduction and for migration at
    /// fixed temperature; the water/heat splitting and the finite-rate phase-change relaxation
    /// stay first order.
    Bdf2,
}

impl Scheme {
    /// The lowercase name used in scene files.
    pub fn name(self) -> &'static str {
        match self {
            Scheme::Explicit => "explicit",
            Scheme::Implicit => "implicit",
            Scheme::Adaptive => "adaptive",
        }
    }
}

/// How contact conductances are scaled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ConductanceMode {
    /// h_ij = f · k_s a_ij with one factor f chosen so that the network's k_eff equals K (default).
    HertzCalibrated,
    /// h_ij = k_s a_ij, unscaled (the paper's Eq. 9).
    HertzPaper,
}

/// Where the contact radius comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ContactRadius {
    /// From the normal force where the contact holds one, else from the overlap (default).
    Auto,
    /// Always Hertz from force, a = (3 F_n R*/(4E*))^(1/3); a contact without force is an error.
    Force,
    /// Always Hertz geometry, a = sqrt(R* max(δ, 0)).
    Overlap,
    /// The same contact radius relative to the pair's size everywhere, a = R* (no force or
    /// overlap): a network without the gravity-settled column's height gradient of contact
    /// radii, so its local conductivity is flat up to the packing's geometry (contact count and
    /// particle sizes). With `hertz-calibrated` the common factor is scaled so that k_eff = K.
    Uniform,
}

/// Shape of the freezing characteristic curve θ_u(T).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CurveKind {
    /// Anderson–Tice θ_u = α (T_0 − T)^β, capped at W (default).
    AndersonTice,
    /// Linear in T between the solidus (θ_u = 0) and the liquidus (θ_u = W).
    Linear,
    /// Isothermal step at T_f: all liquid above, all ice below.
    Step,
    /// The generalised Clapeyron equation on the retention curve (`water.retention`): liquid
    /// water at T below 0 °C is held at the suction s = ρ_w L_f ln(273.15 K / T), so
    /// θ_u = θ(s(T)), capped at W (ice forms below the freezing point the suction of W sets).
    Clapeyron,
}

/// The unsaturated hydraulic conductivity (MODEL §6 and its extension).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ConductivityKind {
    /// K_s whatever the liquid content (the paper's; only the ice impedance throttles it).
    Constant,
    /// Mualem's k_r(θ_l) on the retention curve (van Genuchten or Brooks–Corey), times the
    /// impedance; a pair takes the geometric mean of its ends'.
    Mualem,
}

/// What the ice impedance I = 10^(F X) of the water conductance acts on (MODEL §6 and §10).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ImpedanceBasis {
    /// X = θ_i, the volumetric ice content (the paper's, default).
    IceContent,
    /// X = Q = θ_i/(θ_l + θ_i), the ice share of the pore water (Hansson et al. 2004's
    /// 10^(−Ω Q), so F = −Ω).
    IceFraction,
}

/// The water retention curve θ(s) (MODEL §6; `crate::retention`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RetentionKind {
    /// Fredlund–Xing (the paper's; `water.fx_*`, θ_s).
    FredlundXing,
    /// van Genuchten with m = 1 − 1/n (`water.vg_alpha_per_m`, `water.vg_n`, `water.theta_r`).
    VanGenuchten,
    /// Brooks–Corey (`water.bc_air_entry_kpa`, `water.bc_lambda`, `water.theta_r`).
    BrooksCorey,
}

/// Where the Anderson–Tice curve has its origin T_0.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CurveOrigin {
    /// T_0 = T_f + (θ0/α)^(1/β), so that θ_u(T_f) = θ0 (default; ≈ −0.194 °C).
    Fitted,
    /// T_0 = T_f (ice first appears where θ_u = W, −1.01 °C for the defaults).
    FreezingPoint,
}

/// Preconditioner of the adaptive scheme's FGMRES solves, as named in scene files.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BlockPreconditionerKind {
    /// Point-block symmetric Gauss–Seidel.
    #[default]
    Sgs,
    /// Aggregation algebraic multigrid (one V-cycle).
    Amg,
}

/// CG preconditioner as named in scene files.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PreconditionerKind {
    /// Diagonal (Jacobi).
    Jacobi,
    /// Symmetric Gauss–Seidel.
    #[default]
    Sgs,
}

named_values!(
    Scheme,
    ImplicitMethod,
    ConductanceMode,
    ContactRadius,
    CurveKind,
    RetentionKind,
    ConductivityKind,
    ImpedanceBasis,
    CurveOrigin,
    BlockPreconditionerKind,
    PreconditionerKind,
);

params! {
    /// Initial state of every sample element.
    pub struct Initial in "initial" {
        /// Initial temperature T0.
        temperature_c: f64 = 10.0, unit "°C", range Temperature, toml "initial temperature T0";
        /// Initial mass water content w0 (all liquid), in percent; θ0 = w0 ρ_d/ρ_w
        /// (`Scene::theta0`) must fit the pore space. With water migration a value between 0
        /// and 1 % is refused as a fraction given for a percent (0.2 for 20 %).
        water_content_pct: f64 = 20.0, unit "%", range Closed(0.0, MAX_WATER_CONTENT_PCT),
            toml "initial mass water content w0 (all liquid)";
    }
}

params! {
    /// Which processes run. A scene with `phase_change = false` and `water_migration = false` has no
    /// water or ice state at all (heat capacity from the initial water content, all liquid).
    pub struct Processes in "processes" {
        /// Heat conduction (and advected sensible heat of migrating water).
        heat: bool = true, range Any, toml "heat conduction + advected sensible heat";
        /// Ice formation and melting.
        phase_change: bool = true, range Any, toml "ice formation / melting";
        /// Liquid water migration.
        water_migration: bool = true, range Any, toml "liquid water migration";
    }
}

params! {
    /// Soil constants (MODEL §3).
    pub struct SoilParams in "soil" {
        /// Solid (grain) density ρ_s.
        solid_density: f64 = 2700.0, unit "kg/m³", range PosMax(0.0, MAX_DENSITY), toml "ρ_s";
        /// Porosity φ = θ_s (with water migration, `check` and `freeze` warn when
        /// `water.theta_s` differs; `check` prints the packing's own sample porosity beside it).
        porosity: f64 = 0.512, unit "-", range Open(0.0, 1.0), toml "φ = θ_s of the pore space";
        /// Water density ρ_w.
        water_density: f64 = 1000.0, unit "kg/m³", range PosMax(0.0, MAX_DENSITY), toml "ρ_w";
        /// Ice density ρ_i.
        ice_density: f64 = 917.0, unit "kg/m³", range PosMax(0.0, MAX_DENSITY), toml "ρ_i";
        /// Specific heat of the solid c_s.
        solid_specific_heat: f64 = 1800.0, unit "J/(kg·K)", range PosMax(0.0, MAX_SPECIFIC_HEAT),
            toml "c_s";
        /// Specific heat of water c_w.
        water_specific_heat: f64 = 4184.0, unit "J/(kg·K)", range PosMax(0.0, MAX_SPECIFIC_HEAT),
            toml "c_w";
        /// Specific heat of ice c_ice.
        ice_specific_heat: f64 = 2100.0, unit "J/(kg·K)", range PosMax(0.0, MAX_SPECIFIC_HEAT),
            toml "c_ice";
        /// Gravitational acceleration g (at least `limits::MIN_GRAVITY`: the water solves divide
        /// the suction by ρ_w g, so g = 0 gives infinite heads).
        gravity: f64 = 9.81, unit "m/s²", range Closed(MIN_GRAVITY, MAX_GRAVITY), toml "g";
    }
}

params! {
    /// Heat conduction parameters (MODEL §4).
    pub struct HeatParams in "heat" {
        /// Measured bulk thermal conductivity K. Target of `hertz-calibrated`.
        conductivity: f64 = 1.32, unit "W/(m·K)", range PosMax(0.0, MAX_CONDUCTIVITY),
            toml "measured K, target of hertz-calibrated";
        /// Air conductivity k_2 in Maxwell–Eucken.
        air_conductivity: f64 = 0.025, unit "W/(m·K)", range PosMax(0.0, MAX_CONDUCTIVITY),
            toml "k_2 in Maxwell–Eucken";
        /// Air volume ratio v_2 in Maxwell–Eucken (v_1 = 1 − v_2).
        air_fraction: f64 = 0.3, unit "-", range Open(0.0, 1.0),
            toml "v_2 in Maxwell–Eucken (v_1 = 1 − v_2)";
        /// Effective modulus E* of a soil element (only `hertz-paper` depends on it).
        effective_modulus_pa: f64 = 1.0e8, unit "Pa", range PosMax(0.0, MAX_MODULUS_PA),
            toml "E* in the Hertz contact radius";
        /// Floor of the contact radius as a fraction of R*.
        min_contact_radius_factor: f64 = 0.05, unit "-", range PosMax(0.0, 1.0),
            toml "a_min = factor · R*";
        /// Conductance scaling.
        conductance: ConductanceMode = ConductanceMode::HertzCalibrated, range Any,
            toml "hertz-calibrated (scaled so k_eff = K) | hertz-paper";
        /// Source of the contact radius.
        contact_radius: ContactRadius = ContactRadius::Auto, range Any,
            toml "auto (force if present, else overlap) | force | overlap | uniform (a = R*, flat)";
        /// Optional frozen conductivity K_fr, linear in the ice share; unset: the conductivity
        /// does not depend on ice.
        frozen_conductivity: Option<f64> = None, unit "W/(m·K)",
            range PosMax(0.0, MAX_CONDUCTIVITY), toml "K_fr, linear in the ice share",
            unset "# frozen_conductivity = 1.32       # W/(m·K); K_fr (unset: conductivity independent of ice)";
        /// Accept sample particles without any contact (they then exchange nothing).
        allow_isolated: bool = false, range Any, toml "accept sample particles without contacts";
    }
}

params! {
    /// Phase change parameters (MODEL §5).
    pub struct PhaseChangeParams in "phase_change" {
        /// Latent heat of fusion L_f.
        latent_heat: f64 = 334.0e3, unit "J/kg", range PosMax(0.0, MAX_LATENT_HEAT), toml "L_f";
        /// Freezing temperature T_f.
        freezing_temperature_c: f64 = -0.6, unit "°C", range Temperature,
            toml "T_f, where ice first forms";
        /// Curve shape.
        curve: CurveKind = CurveKind::AndersonTice, range Any,
            toml "anderson-tice | linear | step | clapeyron";
        /// Anderson–Tice α.
        alpha: f64 = 0.235, unit "-", range PosMax(0.0, MAX_CURVE_PARAMETER),
            toml "Anderson–Tice α";
        /// Anderson–Tice β (< 0).
        beta: f64 = -0.127, unit "-", range ClosedOpen(-MAX_CURVE_PARAMETER, 0.0),
            toml "Anderson–Tice β (< 0)";
        /// Anderson–Tice origin.
        origin: CurveOrigin = CurveOrigin::Fitted, range Any,
            toml "fitted (θ_u(T_f) = θ0) | freezing-point (T_0 = T_f)";
        /// Linear curve: liquidus (θ_u = W above); T_f when unset.
        liquidus_c: Option<f64> = None, unit "°C", range Temperature,
            toml "linear curve: θ_u = W above",
            unset "# liquidus_c = <T_f>             # °C; linear curve: θ_u = W above (default T_f)";
        /// Linear curve: solidus (θ_u = 0 below), below the liquidus; T_f − 1 when unset.
        solidus_c: Option<f64> = None, unit "°C", range Temperature,
            toml "linear curve: θ_u = 0 below",
            unset "# solidus_c = <T_f - 1>          # °C; linear curve: θ_u = 0 below (default T_f − 1)";
        /// Rate k_ph of relaxation towards the curve; `inf` = equilibrium.
        k_ph: f64 = 0.0051, unit "1/s", range NonNegativeOrInf,
            toml "relaxation rate towards the curve (inf = equilibrium)";
        /// Width ε (volume fraction) over which the cap u = min(θ_u(T), W) of the curve is
        /// smoothed by the adaptive scheme (a C¹ blend, ice forms where θ_u < W + ε); 0 is
        /// sharp, the model as specified. The explicit and implicit schemes use the sharp cap.
        onset_width: f64 = 0.0, unit "-", range Closed(0.0, 0.1),
            toml "adaptive: smoothing of the cap min(θ_u, W) (0 = sharp)";
    }
}

params! {
    /// Water migration parameters (MODEL §6).
    pub struct WaterParams in "water" {
        /// Retention curve: `fredlund-xing` (the paper's), `van-genuchten` or `brooks-corey`.
        retention: RetentionKind = RetentionKind::FredlundXing, range Any,
            toml "fredlund-xing | van-genuchten | brooks-corey";
        /// Fredlund–Xing a.
        fx_a_kpa: f64 = 32.957, unit "kPa", range PosMax(0.0, MAX_SUCTION_KPA),
            toml "Fredlund–Xing a";
        /// Fredlund–Xing n.
        fx_n: f64 = 0.236, unit "-", range PosMax(0.0, MAX_CURVE_PARAMETER), toml "Fredlund–Xing n";
        /// Fredlund–Xing m. With water migration, the suction s(θ0) and its slope must be
        /// finite (checked with n, a and θ_s: `scene/advice.rs`; e.g. m ≤ 0.13 overflows with
        /// the other defaults).
        fx_m: f64 = 1.825, unit "-", range PosMax(0.0, MAX_CURVE_PARAMETER), toml "Fredlund–Xing m";
        /// Saturated volumetric water content θ_s; the model takes it equal to `soil.porosity`
        /// (a warning when it is not).
        theta_s: f64 = 0.512, unit "-", range Closed(MIN_THETA_S, 1.0),
            toml "saturated volumetric water content";
        /// van Genuchten α (per metre of pressure head; α/(ρ_w g) per Pa of suction).
        vg_alpha_per_m: f64 = 1.11, unit "1/m", range PosMax(0.0, MAX_CURVE_PARAMETER),
            toml "van Genuchten α";
        /// van Genuchten n (> 1; m = 1 − 1/n).
        vg_n: f64 = 1.48, unit "-", range Open(1.0, MAX_CURVE_PARAMETER),
            toml "van Genuchten n (m = 1 − 1/n)";
        /// Residual water content θ_r of the van Genuchten and Brooks–Corey curves (< θ_s).
        theta_r: f64 = 0.0, unit "-", range ClosedOpen(0.0, 1.0),
            toml "van Genuchten / Brooks–Corey θ_r";
        /// Brooks–Corey air-entry suction s_b.
        bc_air_entry_kpa: f64 = 1.0, unit "kPa", range PosMax(0.0, MAX_SUCTION_KPA),
            toml "Brooks–Corey air entry s_b";
        /// Brooks–Corey pore-size index λ.
        bc_lambda: f64 = 0.5, unit "-", range PosMax(0.0, MAX_CURVE_PARAMETER),
            toml "Brooks–Corey λ";
        /// Unsaturated conductivity: `constant` (K_s, the paper's) or `mualem` (K_s k_r(θ_l) on
        /// the van Genuchten or Brooks–Corey curve).
        conductivity: ConductivityKind = ConductivityKind::Constant, range Any,
            toml "constant | mualem";
        /// Mualem's pore-connectivity exponent l.
        mualem_l: f64 = 0.5, unit "-", range Closed(-MAX_CURVE_PARAMETER, MAX_CURVE_PARAMETER),
            toml "Mualem l";
        /// Saturated hydraulic conductivity K_s.
        hydraulic_conductivity: f64 = 1.0e-9, unit "m/s",
            range Closed(0.0, MAX_HYDRAULIC_CONDUCTIVITY), toml "K_s";
        /// Impedance exponent F in I = 10^(F θ_ice) (with `impedance_basis = "ice-fraction"`,
        /// I = 10^(F Q)).
        impedance_f: f64 = -10.0, unit "-", range Closed(-MAX_CURVE_PARAMETER, 0.0),
            toml "F in I = 10^(F θ_ice)";
        /// What the impedance acts on: `ice-content` (θ_i, the paper's) or `ice-fraction`
        /// (Q = θ_i/(θ_l + θ_i), Hansson et al. 2004's impedance 10^(−Ω Q) with F = −Ω).
        impedance_basis: ImpedanceBasis = ImpedanceBasis::IceContent, range Any,
            toml "ice-content | ice-fraction";
        /// Segregation temperature T_s: no migration into, out of or within colder elements.
        segregation_temperature_c: f64 = -1.6, unit "°C", range Temperature,
            toml "T_s, no migration in colder elements";
        /// Width δ over which the adaptive scheme smooths the migration switch at T_s (a C¹
        /// smoothstep from T_s − δ/2 to T_s + δ/2); 0 is sharp, the model as specified. The
        /// explicit and implicit schemes use the sharp switch.
        segregation_width_k: f64 = 0.0, unit "K", range Closed(0.0, 10.0),
            toml "adaptive: smoothing of the T_s switch (0 = sharp)";
    }
}

params! {
    /// Time stepping.
    pub struct TimeParams in "time" {
        /// Scheme: `adaptive` (monolithic implicit, variable-step BDF2 with error control),
        /// `explicit` (the paper's forward Euler) or `implicit` (fixed-step split backward Euler
        /// or BDF2).
        scheme: Scheme = Scheme::Adaptive, range Any, toml "adaptive | explicit | implicit";
        /// Implicit scheme: `backward-euler` or `bdf2`.
        implicit_method: ImplicitMethod = ImplicitMethod::BackwardEuler, range Any,
            toml "implicit: backward-euler | bdf2";
        /// Step of the explicit and implicit schemes (the paper's 2 s). The explicit scheme
        /// sub-steps below it when needed. The adaptive scheme chooses its own steps.
        dt_s: f64 = 2.0, unit "s", range Gt(0.0),
            toml "explicit/implicit time step (explicit sub-steps below it)";
        /// Adaptive: relative tolerance of the local error per step. Weights of the error norm:
        /// atol + rtol |y| (y = T in °C, W, I).
        rtol: f64 = 1e-4, unit "-", range Closed(0.0, 1.0),
            toml "adaptive: relative local error tolerance";
        /// Adaptive: absolute tolerance of the temperatures.
        atol_temperature_k: f64 = 1e-3, unit "K", range Gt(0.0),
            toml "adaptive: absolute tolerance of T";
        /// Adaptive: absolute tolerance of the water and ice contents (volume fractions).
        atol_water: f64 = 1e-4, unit "-", range Gt(0.0),
            toml "adaptive: absolute tolerance of W and ice";
        /// Adaptive: first step, between `dt_min_s` and `dt_max_s`.
        dt_initial_s: f64 = 1.0, unit "s", range Gt(0.0), toml "adaptive: first step";
        /// Adaptive: smallest step; a state that needs smaller steps stops with an error.
        dt_min_s: f64 = 1e-6, unit "s", range Gt(0.0), toml "adaptive: smallest step";
        /// Adaptive: largest step (on the paper's −7 °C scene over 40 h, 3600 s against 1800 s:
        /// 201 against 225 steps and 11 % fewer FGMRES iterations for the same answer; 7200 s
        /// saved nothing more; docs/solver.md "Adaptive").
        dt_max_s: f64 = 3600.0, unit "s", range Gt(0.0), toml "adaptive: largest step";
        /// Adaptive: attempted steps (accepted and failed) allowed between two output records
        /// (or snapshots) before the run stops with an error naming the mean step: a state
        /// that needs steps far below the record interval (stiff water near dryness) ends
        /// instead of crawling on. Every case of the stability matrix runs within the default
        /// (`cargo test --release --test stability`); its stiffest, K_s = 1e-5 m/s, takes
        /// 2,838 steps and 454 retries over 12 records (docs/stability.md).
        max_steps_per_record: u32 = 2000, range AtLeastOne,
            toml "adaptive: attempted steps per record before an error";
        /// Adaptive: relative residual tolerance of the FGMRES solve of each Newton correction
        /// (an inexact Newton correction: 1e-2 against 1e-3 took 21 % less time on the paper
        /// scene and moved its water profile by 3e-3 %-points).
        linear_tol: f64 = 1e-2, unit "-", range Open(0.0, 1.0),
            toml "adaptive: FGMRES relative residual tolerance";
        /// Adaptive: absolute residual tolerance of the same solves, as a fraction of the
        /// Newton tolerance: a solve also stops once the RMS of its scaled residual is at most
        /// this times the Newton test's bound (the correction's remaining error is then about
        /// that fraction of what Newton accepts; 0: the relative tolerance alone). On the
        /// paper's −7 °C scene over 40 h, 0.8 takes 1,505 FGMRES iterations against 0's 2,067
        /// with the same 202 steps, and keeps the sensors within 1.9e-3 K and the final 2 mm
        /// water profile within 0.048 %-point RMS of the explicit 2 s run; 1 fails two bounds
        /// of the stability matrix (docs/solver.md "Adaptive").
        linear_abs_fraction: f64 = 0.8, unit "-", range Closed(0.0, 1.0),
            toml "adaptive: FGMRES absolute tolerance / Newton tolerance";
        /// Adaptive: FGMRES iterations of one Newton correction before the step is retried at
        /// h/4 (a solve that needs more is far from converging: on the paper's −7 °C scene with
        /// k_ph = ∞ three solves ran to 2,000 without reaching 1e-2, more iterations than all
        /// the others together, while the longest converging one took 439; none of the finite-
        /// rate run's took more than 30).
        linear_max_iter: u32 = 200, range AtLeastOne,
            toml "adaptive: FGMRES iterations per Newton correction before h/4";
        /// Duration; 40 h when neither duration is given. Give either this or `duration_min`;
        /// an override of either (`--set`, a sweep's `[set]`) replaces the scene's duration.
        duration_h: Option<f64> = None, unit "h", range PosMax(0.0, MAX_DURATION_H),
            toml "run duration (or duration_min)", render duration_line;
        /// Duration; alternative to `duration_h`.
        duration_min: Option<f64> = None, unit "min", range PosMax(0.0, MAX_DURATION_H * 60.0),
            toml "run duration", render no_line;
        /// Explicit: sub-steps are at most `safety` × the stability limit.
        safety: f64 = 0.9, unit "-", range Open(0.0, SAFETY_CEILING),
            toml "explicit sub-step ≤ safety × stability limit";
        /// Explicit: refuse (error) instead of sub-stepping when dt exceeds safety × limit.
        strict: bool = false, range Any, toml "explicit: refuse instead of sub-stepping";
        /// Explicit: most sub-steps one scene step may take; a state whose stability limit would
        /// need more (a nearly dry soil: the suction curve's slope makes the water limit ~1e-12 s)
        /// stops with an error naming the limit instead of running for ever.
        max_substeps: u64 = 100_000, range AtLeastOne,
            toml "explicit: most sub-steps per step before an error";
        /// Implicit: Newton tolerance on the energy residual in kelvin-equivalent,
        /// |R_i|/(V_i C_v,i) [K], and on the water residual in volumetric content [-].
        newton_tol: f64 = 1e-8, unit "K (energy) and - (θ)", range PosMax(0.0, 1.0),
            toml "implicit Newton tolerance";
        /// Implicit: maximum Newton iterations per step before the step is retried with dt/2.
        max_newton: u32 = 40, range AtLeastOne, toml "implicit: Newton iterations before dt/2 retry";
        /// Implicit: maximum consecutive halvings of one step.
        max_retries: u32 = 12, range AtMost(MAX_RETRIES),
            toml "implicit: consecutive halvings of one step";
        /// Implicit: CG relative residual tolerance of each Newton correction (the conservative
        /// final update makes the balances exact whatever the inner tolerance).
        cg_tol: f64 = 1e-5, unit "-", range Open(0.0, 1.0), toml "CG relative residual tolerance";
        /// Implicit: CG iteration limit.
        cg_max_iter: u32 = 2000, range AtLeastOne, toml "CG iteration limit";
        /// Implicit: CG preconditioner, `jacobi` or `sgs` (symmetric Gauss–Seidel; 2.5–3.9×
        /// fewer CG iterations than Jacobi on the lattice benchmarks, see docs/solver.md).
        preconditioner: PreconditionerKind = PreconditionerKind::Sgs, range Any,
            toml "jacobi | sgs (symmetric Gauss–Seidel)";
        /// Adaptive: preconditioner of the FGMRES solves of the two-field Newton matrix, `sgs`
        /// (point-block symmetric Gauss–Seidel) or `amg` (unsmoothed-aggregation multigrid
        /// V-cycle with block Gauss–Seidel smoothing: half the FGMRES iterations and × 0.93 the
        /// run time of `sgs` on the paper's 40 h −7 °C scene, but × 1.8 with k_ph = ∞, where
        /// Newton fails more often; docs/benchmarks.md).
        block_preconditioner: BlockPreconditionerKind = BlockPreconditionerKind::Sgs, range Any,
            toml "adaptive: sgs | amg (aggregation multigrid)";
    }
}

/// The run duration when neither `time.duration_h` nor `time.duration_min` is given [h].
pub const DEFAULT_DURATION_H: f64 = 40.0;

/// The `[time]` duration line (declared on `duration_h`): `duration_min = m` when only the
/// minutes are given, else `duration_h` = the duration in hours.
pub(crate) fn duration_line(t: &TimeParams, key: &Key, o: &mut String) {
    match (t.duration_h, t.duration_min) {
        (None, Some(m)) => {
            let minutes = TimeParams::KEYS
                .iter()
                .find(|k| k.name == "duration_min")
                .expect("duration_min is declared");
            minutes.line(o, Some(fmt_f64(m)));
        }
        _ => key.line(o, Some(fmt_f64(t.duration_s() / 3600.0))),
    }
}

/// No line of its own (`duration_min` is written by [`duration_line`]).
pub(crate) fn no_line(_: &TimeParams, _: &Key, _: &mut String) {}

impl TimeParams {
    /// The run duration [s].
    pub fn duration_s(&self) -> f64 {
        match (self.duration_h, self.duration_min) {
            (Some(h), _) => h * 3600.0,
            (None, Some(m)) => m * 60.0,
            (None, None) => DEFAULT_DURATION_H * 3600.0,
        }
    }
}

params! {
    /// Output parameters (MODEL §8).
    pub struct OutputParams in "output" {
        /// Interval of sensor/front/diagnostic records.
        interval_min: f64 = 10.0, unit "min", range Gt(0.0),
            toml "sensor/front/diagnostics records";
        /// Times of particle-field snapshots (VTK) (times after the end are dropped; the end is
        /// always added); at most `limits::MAX_SNAPSHOTS`.
        snapshot_min: Vec<f64> = vec![0.0, 400.0, 1200.0, 2400.0], unit "min", range Ge(0.0),
            toml "VTK snapshot times (end always added)";
        /// Sensor heights above the sample's bottom face; at most `limits::MAX_SENSORS`, each inside
        /// the sample.
        sensor_heights_m: Vec<f64> = vec![0.14, 0.12, 0.10, 0.08, 0.06, 0.04], unit "m", sep " ",
            range Closed(-MAX_LENGTH_M, MAX_LENGTH_M), toml "above the sample's bottom face";
        /// Thickness of the slab a sensor averages over (volume-weighted).
        sensor_slab_m: f64 = 0.005, unit "m", range PosMax(0.0, MAX_LENGTH_M),
            toml "slab thickness a sensor averages over";
        /// Coarse water-content slices (the lab's cut).
        slice_m: f64 = 0.01, unit "m", range PosMax(0.0, MAX_LENGTH_M),
            toml "coarse water-content slices (lab cut)";
        /// Fine slices for the water/temperature profiles and the front.
        fine_slice_m: f64 = 0.002, unit "m", range PosMax(0.0, MAX_LENGTH_M),
            toml "fine profile slices and front detection";
        /// Wall-clock interval of checkpoints (minutes of wall time). A run writes
        /// `checkpoint.bin` into its output directory at the first step boundary after every this
        /// many minutes of wall clock (so runs shorter than that write none), and on Ctrl-C;
        /// `frostdem freeze --resume DIR` continues from it. 0 = no periodic checkpoints.
        checkpoint_min: f64 = 5.0, unit "min", sep " ", range Ge(0.0),
            toml "of wall clock between checkpoints (0 = only on Ctrl-C)";
    }
}
