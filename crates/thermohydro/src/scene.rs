//! The scene: everything a run needs besides the packing itself, read from TOML.
//!
//! Units at this edge: temperatures in °C, durations in minutes or hours, mass water content in
//! percent, everything else SI. Inside the solver everything is SI ([`crate::model::Material`]
//! converts once). Every table uses `deny_unknown_fields`; [`Scene::validate`] range-checks every
//! value and names the field in its error (`scene.toml: field heat.conductivity: is -1; must be > 0`).
//!
//! The defaults of every parameter are the values of `MODEL.md` (the paper's Table 3 plus the
//! readings fixed there); [`Scene::paper`] is the paper's experiment.

use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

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

/// Where the packing comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PackingSource {
    /// `[packing] path = "..."`: a packing file (relative paths are resolved against the scene
    /// file's directory when the scene is read from a file).
    Path(PathBuf),
    /// `[packing.generate]`: generator parameters, carried verbatim; the CLI resolves them through
    /// the packing crate (an empty table = the generator's defaults, the paper's packing).
    Generate(toml::Table),
}

/// A plate: fixed temperature, no water. Particles beyond `height_m` belong to it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plate {
    /// Bottom plate: particles with centre z < `height_m`; top plate: z > `height_m` [m].
    pub height_m: f64,
    /// Fixed temperature of the plate [°C].
    pub temperature_c: f64,
}

/// The two plates. An omitted plate means an insulated, impermeable face (no plate particles).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plates {
    /// Warm bottom plate (paper: z < 0.01 m at +1 °C).
    #[serde(default)]
    pub bottom: Option<Plate>,
    /// Cold top plate (paper: z > 0.16 m at −5/−7/−10 °C).
    #[serde(default)]
    pub top: Option<Plate>,
}

/// Initial state of every sample element.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Initial {
    /// Initial temperature T0 [°C]; default 10.
    pub temperature_c: f64,
    /// Initial mass water content w0 [%] (all liquid); default 20.
    pub water_content_pct: f64,
}

impl Default for Initial {
    fn default() -> Self {
        Initial {
            temperature_c: 10.0,
            water_content_pct: 20.0,
        }
    }
}

/// Which processes run. A scene with `phase_change = false` and `water_migration = false` has no
/// water or ice state at all (heat capacity from the initial water content, all liquid).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Processes {
    /// Heat conduction (and advected sensible heat of migrating water); default true.
    pub heat: bool,
    /// Ice formation and melting; default true.
    pub phase_change: bool,
    /// Liquid water migration; default true.
    pub water_migration: bool,
}

impl Default for Processes {
    fn default() -> Self {
        Processes {
            heat: true,
            phase_change: true,
            water_migration: true,
        }
    }
}

/// Soil constants (MODEL §3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SoilParams {
    /// Solid (grain) density ρ_s [kg/m³]; default 2700.
    pub solid_density: f64,
    /// Porosity φ = θ_s [-]; default 0.512.
    pub porosity: f64,
    /// Water density ρ_w [kg/m³]; default 1000.
    pub water_density: f64,
    /// Ice density ρ_i [kg/m³]; default 917.
    pub ice_density: f64,
    /// Specific heat of the solid c_s [J/(kg·K)]; default 1800.
    pub solid_specific_heat: f64,
    /// Specific heat of water c_w [J/(kg·K)]; default 4184.
    pub water_specific_heat: f64,
    /// Specific heat of ice c_ice [J/(kg·K)]; default 2100.
    pub ice_specific_heat: f64,
    /// Gravitational acceleration g [m/s²]; default 9.81; allowed
    /// [`limits::MIN_GRAVITY`, `limits::MAX_GRAVITY`] = [1e-3, 1e3] (the water solves divide the
    /// suction by ρ_w g: g = 0 gives infinite heads).
    pub gravity: f64,
}

impl Default for SoilParams {
    fn default() -> Self {
        SoilParams {
            solid_density: 2700.0,
            porosity: 0.512,
            water_density: 1000.0,
            ice_density: 917.0,
            solid_specific_heat: 1800.0,
            water_specific_heat: 4184.0,
            ice_specific_heat: 2100.0,
            gravity: 9.81,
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

/// Heat conduction parameters (MODEL §4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HeatParams {
    /// Measured bulk thermal conductivity K [W/(m·K)]; default 1.32. Target of `hertz-calibrated`.
    pub conductivity: f64,
    /// Air conductivity k_2 in Maxwell–Eucken [W/(m·K)]; default 0.025.
    pub air_conductivity: f64,
    /// Air volume ratio v_2 in Maxwell–Eucken [-]; default 0.3 (v_1 = 1 − v_2).
    pub air_fraction: f64,
    /// Effective modulus E* of a soil element [Pa]; default 1e8 (only `hertz-paper` depends on it).
    pub effective_modulus_pa: f64,
    /// Floor of the contact radius as a fraction of R* [-]; default 0.05.
    pub min_contact_radius_factor: f64,
    /// Conductance scaling; default `hertz-calibrated`.
    pub conductance: ConductanceMode,
    /// Source of the contact radius; default `auto`.
    pub contact_radius: ContactRadius,
    /// Optional frozen conductivity K_fr [W/(m·K)]; default none (conductivity independent of ice).
    pub frozen_conductivity: Option<f64>,
    /// Accept sample particles without any contact (they then exchange nothing); default false.
    pub allow_isolated: bool,
}

impl Default for HeatParams {
    fn default() -> Self {
        HeatParams {
            conductivity: 1.32,
            air_conductivity: 0.025,
            air_fraction: 0.3,
            effective_modulus_pa: 1.0e8,
            min_contact_radius_factor: 0.05,
            conductance: ConductanceMode::HertzCalibrated,
            contact_radius: ContactRadius::Auto,
            frozen_conductivity: None,
            allow_isolated: false,
        }
    }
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

/// Phase change parameters (MODEL §5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhaseChangeParams {
    /// Latent heat of fusion L_f [J/kg]; default 334e3.
    pub latent_heat: f64,
    /// Freezing temperature T_f [°C]; default −0.6.
    pub freezing_temperature_c: f64,
    /// Curve shape; default `anderson-tice`.
    pub curve: CurveKind,
    /// Anderson–Tice α [-]; default 0.235.
    pub alpha: f64,
    /// Anderson–Tice β [-] (< 0); default −0.127.
    pub beta: f64,
    /// Anderson–Tice origin; default `fitted`.
    pub origin: CurveOrigin,
    /// Linear curve: liquidus [°C] (θ_u = W above); default = T_f when omitted.
    pub liquidus_c: Option<f64>,
    /// Linear curve: solidus [°C] (θ_u = 0 below); default = T_f − 1 when omitted.
    pub solidus_c: Option<f64>,
    /// Rate k_ph [1/s] of relaxation towards the curve; default 0.0051; `inf` = equilibrium.
    pub k_ph: f64,
    /// Width ε [-] (volume fraction) over which the cap u = min(θ_u(T), W) of the curve is
    /// smoothed by the adaptive scheme (a C¹ blend, ice forms where θ_u < W + ε); default 0
    /// (sharp, the model as specified). The explicit and implicit schemes use the sharp cap.
    pub onset_width: f64,
}

impl Default for PhaseChangeParams {
    fn default() -> Self {
        PhaseChangeParams {
            latent_heat: 334.0e3,
            freezing_temperature_c: -0.6,
            curve: CurveKind::AndersonTice,
            alpha: 0.235,
            beta: -0.127,
            origin: CurveOrigin::Fitted,
            liquidus_c: None,
            solidus_c: None,
            k_ph: 0.0051,
            onset_width: 0.0,
        }
    }
}

/// Water migration parameters (MODEL §6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WaterParams {
    /// Fredlund–Xing a [kPa]; default 32.957.
    pub fx_a_kpa: f64,
    /// Fredlund–Xing n [-]; default 0.236.
    pub fx_n: f64,
    /// Fredlund–Xing m [-]; default 1.825.
    pub fx_m: f64,
    /// Saturated volumetric water content θ_s [-]; default 0.512.
    pub theta_s: f64,
    /// Saturated hydraulic conductivity K_s [m/s]; default 1e-9.
    pub hydraulic_conductivity: f64,
    /// Impedance exponent F in I = 10^(F θ_ice) [-]; default −10.
    pub impedance_f: f64,
    /// Segregation temperature T_s [°C]: no migration into, out of or within colder elements;
    /// default −1.6.
    pub segregation_temperature_c: f64,
    /// Width δ [K] over which the adaptive scheme smooths the migration switch at T_s (a C¹
    /// smoothstep from T_s − δ/2 to T_s + δ/2); default 0 (sharp, the model as specified). The
    /// explicit and implicit schemes use the sharp switch.
    pub segregation_width_k: f64,
}

impl Default for WaterParams {
    fn default() -> Self {
        WaterParams {
            fx_a_kpa: 32.957,
            fx_n: 0.236,
            fx_m: 1.825,
            theta_s: 0.512,
            hydraulic_conductivity: 1.0e-9,
            impedance_f: -10.0,
            segregation_temperature_c: -1.6,
            segregation_width_k: 0.0,
        }
    }
}

/// Time stepping.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimeParams {
    /// Scheme: `adaptive` (default: monolithic implicit, variable-step BDF2 with error control),
    /// `explicit` (the paper's forward Euler) or `implicit` (fixed-step split backward Euler or BDF2).
    pub scheme: Scheme,
    /// Implicit scheme: `backward-euler` (default) or `bdf2`.
    pub implicit_method: ImplicitMethod,
    /// Step [s] of the explicit and implicit schemes; default 2 (the paper's). The explicit
    /// scheme sub-steps below it when needed. The adaptive scheme chooses its own steps.
    pub dt_s: f64,
    /// Adaptive: relative tolerance of the local error per step [-]; default 1e-4. Weights of
    /// the error norm: atol + rtol |y| (y = T in °C, W, I).
    pub rtol: f64,
    /// Adaptive: absolute tolerance of the temperatures [K]; default 1e-3.
    pub atol_temperature_k: f64,
    /// Adaptive: absolute tolerance of the water and ice contents (volume fractions) [-];
    /// default 1e-4.
    pub atol_water: f64,
    /// Adaptive: first step [s]; default 1.
    pub dt_initial_s: f64,
    /// Adaptive: smallest step [s]; a state that needs smaller steps stops with an error;
    /// default 1e-6.
    pub dt_min_s: f64,
    /// Adaptive: largest step [s]; default 3600 (on the paper's −7 °C scene over 40 h, 3600
    /// against 1800: 201 against 225 steps and 11 % fewer FGMRES iterations for the same
    /// answer; 7200 saved nothing more; docs/solver.md "Adaptive").
    pub dt_max_s: f64,
    /// Adaptive: relative residual tolerance of the FGMRES solve of each Newton correction [-];
    /// default 1e-2 (an inexact Newton correction: 1e-2 against 1e-3 took 21 % less time on the
    /// paper scene and moved its water profile by 3e-3 %-points).
    pub linear_tol: f64,
    /// Duration [h]; default 40 (when neither duration is given). Give either this or `duration_min`.
    pub duration_h: Option<f64>,
    /// Duration [min]; alternative to `duration_h`.
    pub duration_min: Option<f64>,
    /// Explicit: sub-steps are at most `safety` × the stability limit [-]; default 0.9.
    pub safety: f64,
    /// Explicit: refuse (error) instead of sub-stepping when dt exceeds safety × limit; default false.
    pub strict: bool,
    /// Explicit: most sub-steps one scene step may take; a state whose stability limit would
    /// need more (a nearly dry soil: the suction curve's slope makes the water limit ~1e-12 s)
    /// stops with an error naming the limit instead of running for ever; default 100000.
    pub max_substeps: u64,
    /// Implicit: Newton tolerance on the energy residual in kelvin-equivalent, |R_i|/(V_i C_v,i)
    /// [K], and on the water residual in volumetric content [-]; default 1e-8.
    pub newton_tol: f64,
    /// Implicit: maximum Newton iterations per step before the step is retried with dt/2; default 40.
    pub max_newton: u32,
    /// Implicit: maximum consecutive halvings of one step; default 12.
    pub max_retries: u32,
    /// Implicit: CG relative residual tolerance of each Newton correction; default 1e-5 (the
    /// conservative final update makes the balances exact whatever the inner tolerance).
    pub cg_tol: f64,
    /// Implicit: CG iteration limit; default 2000.
    pub cg_max_iter: u32,
    /// Implicit: CG preconditioner, `jacobi` or `sgs` (symmetric Gauss–Seidel); default `sgs`
    /// (2.5–3.9× fewer CG iterations than Jacobi on the lattice benchmarks, see docs/solver.md).
    pub preconditioner: PreconditionerKind,
    /// Adaptive: preconditioner of the FGMRES solves of the two-field Newton matrix, `sgs`
    /// (point-block symmetric Gauss–Seidel; default) or `amg` (unsmoothed-aggregation multigrid
    /// V-cycle with block Gauss–Seidel smoothing: half the FGMRES iterations and × 0.93 the run
    /// time of `sgs` on the paper's 40 h −7 °C scene, but × 1.8 with k_ph = ∞, where Newton
    /// fails more often; docs/benchmarks.md).
    pub block_preconditioner: BlockPreconditionerKind,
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

impl Default for TimeParams {
    fn default() -> Self {
        TimeParams {
            scheme: Scheme::Adaptive,
            implicit_method: ImplicitMethod::BackwardEuler,
            dt_s: 2.0,
            rtol: 1e-4,
            atol_temperature_k: 1e-3,
            atol_water: 1e-4,
            dt_initial_s: 1.0,
            dt_min_s: 1e-6,
            dt_max_s: 3600.0,
            linear_tol: 1e-2,
            duration_h: None,
            duration_min: None,
            safety: 0.9,
            strict: false,
            max_substeps: 100_000,
            newton_tol: 1e-8,
            max_newton: 40,
            max_retries: 12,
            cg_tol: 1e-5,
            cg_max_iter: 2000,
            preconditioner: PreconditionerKind::Sgs,
            block_preconditioner: BlockPreconditionerKind::Sgs,
        }
    }
}

impl TimeParams {
    /// The run duration [s].
    pub fn duration_s(&self) -> f64 {
        match (self.duration_h, self.duration_min) {
            (Some(h), _) => h * 3600.0,
            (None, Some(m)) => m * 60.0,
            (None, None) => 40.0 * 3600.0,
        }
    }
}

/// Output parameters (MODEL §8).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputParams {
    /// Interval of sensor/front/diagnostic records [min]; default 10.
    pub interval_min: f64,
    /// Times of particle-field snapshots (VTK) [min]; default [0, 400, 1200, 2400] (times after
    /// the end are dropped; the end is always added).
    pub snapshot_min: Vec<f64>,
    /// Sensor heights above the sample's bottom face [m]; default 0.14, 0.12, 0.10, 0.08, 0.06, 0.04.
    pub sensor_heights_m: Vec<f64>,
    /// Thickness of the slab a sensor averages over (volume-weighted) [m]; default 0.005.
    pub sensor_slab_m: f64,
    /// Coarse water-content slices (the lab's cut) [m]; default 0.01.
    pub slice_m: f64,
    /// Fine slices for the water/temperature profiles and the front [m]; default 0.002.
    pub fine_slice_m: f64,
    /// Wall-clock interval of checkpoints [min of wall time]; default 5. A run writes
    /// `checkpoint.bin` into its output directory at the first step boundary after every this
    /// many minutes of wall clock (so runs shorter than that write none), and on Ctrl-C;
    /// `frostdem freeze --resume DIR` continues from it. 0 = no periodic checkpoints.
    pub checkpoint_min: f64,
}

impl Default for OutputParams {
    fn default() -> Self {
        OutputParams {
            interval_min: 10.0,
            snapshot_min: vec![0.0, 400.0, 1200.0, 2400.0],
            sensor_heights_m: vec![0.14, 0.12, 0.10, 0.08, 0.06, 0.04],
            sensor_slab_m: 0.005,
            slice_m: 0.01,
            fine_slice_m: 0.002,
            checkpoint_min: 5.0,
        }
    }
}

/// A whole scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// The packing.
    pub packing: PackingSource,
    /// Plates (fixed temperature, no water).
    #[serde(default)]
    pub plates: Plates,
    /// Initial conditions.
    #[serde(default)]
    pub initial: Initial,
    /// Which processes run.
    #[serde(default)]
    pub processes: Processes,
    /// Soil constants.
    #[serde(default)]
    pub soil: SoilParams,
    /// Heat conduction.
    #[serde(default)]
    pub heat: HeatParams,
    /// Phase change.
    #[serde(default)]
    pub phase_change: PhaseChangeParams,
    /// Water migration.
    #[serde(default)]
    pub water: WaterParams,
    /// Time stepping.
    #[serde(default)]
    pub time: TimeParams,
    /// Outputs.
    #[serde(default)]
    pub output: OutputParams,
}

/// An error reading or validating a scene. `Display` is one line naming the file and the field.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not valid TOML.
    #[error("{path}: not valid TOML: {message}")]
    Syntax {
        /// The file.
        path: PathBuf,
        /// The parser's message (with line and column).
        message: String,
    },
    /// A field is unknown, of the wrong type, or out of range.
    #[error("{path}: field {field}: {message}")]
    Field {
        /// The file.
        path: PathBuf,
        /// Dotted path of the field, e.g. `phase_change.k_ph`.
        field: String,
        /// What is wrong and what is allowed.
        message: String,
    },
}

impl SceneError {
    /// The field the error is about, if any.
    pub fn field(&self) -> Option<&str> {
        match self {
            SceneError::Field { field, .. } => Some(field),
            _ => None,
        }
    }
}

fn ferr(path: &Path, field: &str, message: String) -> SceneError {
    SceneError::Field {
        path: path.to_path_buf(),
        field: field.to_string(),
        message,
    }
}

/// `text` cut to at most `max` characters (a JSON file given as a scene would otherwise be
/// quoted whole: it is one line).
fn shorten(text: &str, max: usize) -> String {
    if text.chars().count() <= max {
        text.to_string()
    } else {
        let cut: String = text.chars().take(max).collect();
        format!("{cut}…")
    }
}

/// Turns a toml deserialisation error into a [`SceneError`] naming the field.
fn toml_error(path: &Path, text: &str, mut e: toml::de::Error) -> SceneError {
    let message = e.message().to_string();
    // The key path is only printed when the input is not attached.
    e.set_input(None);
    let shown = e.to_string();
    let keys = shown
        .lines()
        .find_map(|l| l.strip_prefix("in `").and_then(|r| r.strip_suffix('`')));
    let unknown = message
        .strip_prefix("unknown field `")
        .and_then(|r| r.split('`').next())
        .map(str::to_string);
    let field = match (keys, unknown) {
        (Some(k), Some(u)) => Some(format!("{k}.{u}")),
        (None, Some(u)) => Some(u),
        (Some(k), None) => Some(k.to_string()),
        (None, None) => None,
    };
    let message = if field.as_deref() == Some("packing") && !message.starts_with("unknown field") {
        format!(
            "{message}; must hold either `path = \"...\"` or a [packing.generate] table (exactly one)"
        )
    } else {
        message
    };
    match field {
        Some(field) => SceneError::Field {
            path: path.to_path_buf(),
            field,
            message,
        },
        None => {
            let mut e2 = e;
            e2.set_input(Some(text));
            SceneError::Syntax {
                path: path.to_path_buf(),
                message: shorten(&e2.to_string().replace('\n', " "), 300),
            }
        }
    }
}

/// The limits [`Scene::validate`] and [`Scene::validate_on_packing`] apply beyond each value's
/// physical range: ceilings far above any soil (so that no product in the solver overflows) and
/// bounds on the derived sizes of a run (so that nothing allocates absurdly or runs for ever).
pub mod limits {
    /// Most scene steps a run may take (duration / `time.dt_s`).
    pub const MAX_STEPS: f64 = 1e8;
    /// Most output records a run may make (duration / `output.interval_min` + 1).
    pub const MAX_RECORDS: f64 = 1e6;
    /// Most entries of `output.snapshot_min`.
    pub const MAX_SNAPSHOTS: usize = 10_000;
    /// Most entries of `output.sensor_heights_m`.
    pub const MAX_SENSORS: usize = 10_000;
    /// Most slices of a height profile (sample height / `output.slice_m` or `fine_slice_m`).
    pub const MAX_SLICES: f64 = 1e6;
    /// Largest memory [bytes] a run may need for snapshots and records (4 GiB).
    pub const MAX_RUN_MEMORY_BYTES: f64 = 4.0 * 1024.0 * 1024.0 * 1024.0;
    /// Longest run [h] (about 114 years).
    pub const MAX_DURATION_H: f64 = 1e6;
    /// Largest |height| or length in the scene [m].
    pub const MAX_LENGTH_M: f64 = 1e3;
    /// Largest initial mass water content [%].
    pub const MAX_WATER_CONTENT_PCT: f64 = 1e3;
    /// Largest density [kg/m³] (osmium: 22,590).
    pub const MAX_DENSITY: f64 = 1e5;
    /// Largest specific heat [J/(kg·K)] (hydrogen gas: 14,300; water 4184).
    pub const MAX_SPECIFIC_HEAT: f64 = 1e5;
    /// Largest latent heat [J/kg] (water: 334e3).
    pub const MAX_LATENT_HEAT: f64 = 1e8;
    /// Largest conductivity [W/(m·K)] (diamond: ≈ 2,200).
    pub const MAX_CONDUCTIVITY: f64 = 1e4;
    /// Largest effective modulus [Pa] (diamond: ≈ 1.2e12).
    pub const MAX_MODULUS_PA: f64 = 1e13;
    /// Largest gravitational acceleration [m/s²].
    pub const MAX_GRAVITY: f64 = 1e3;
    /// Smallest gravitational acceleration [m/s²]: the pressure head is ψ/(ρ_w g), infinite at
    /// g = 0 (a NaN state, or a panic in the adaptive closure, before this bound).
    pub const MIN_GRAVITY: f64 = 1e-3;
    /// Smallest initial liquid content θ0 [-] with water migration on: the water Newton's
    /// lower bound on θ_l (the Fredlund–Xing suction overflows as θ → 0).
    pub const MIN_THETA0_MIGRATION: f64 = 1e-4;
    /// Largest Fredlund–Xing a [kPa].
    pub const MAX_SUCTION_KPA: f64 = 1e9;
    /// Largest saturated hydraulic conductivity [m/s] (clean gravel: ≈ 1e-2).
    pub const MAX_HYDRAULIC_CONDUCTIVITY: f64 = 1.0;
    /// Largest magnitude of a dimensionless curve parameter (α, β, n, m, F).
    pub const MAX_CURVE_PARAMETER: f64 = 1e3;
}

/// Refuses a table written as something else: serde would read `soil = [5000.0, 0.9]` as the
/// table's fields in declaration order and `time = []` as all defaults, silently.
fn check_tables(text: &str, path: &Path) -> Result<(), SceneError> {
    let Ok(root) = text.parse::<toml::Table>() else {
        return Ok(());
    };
    const TABLES: [&str; 10] = [
        "packing",
        "plates",
        "initial",
        "processes",
        "soil",
        "heat",
        "phase_change",
        "water",
        "time",
        "output",
    ];
    let bad = |field: &str, v: &toml::Value| {
        ferr(
            path,
            field,
            format!(
                "is {}; must be a table ([{field}] with named keys)",
                match v {
                    toml::Value::Array(_) => "an array".to_string(),
                    _ => format!("a value of type {}", v.type_str()),
                }
            ),
        )
    };
    for key in TABLES {
        let Some(v) = root.get(key) else { continue };
        let Some(t) = v.as_table() else {
            return Err(bad(key, v));
        };
        let subs: &[&str] = match key {
            "plates" => &["bottom", "top"],
            "packing" => &["generate"],
            _ => &[],
        };
        for sub in subs {
            if let Some(v) = t.get(*sub)
                && !v.is_table()
            {
                return Err(bad(&format!("{key}.{sub}"), v));
            }
        }
    }
    Ok(())
}

/// Range checks: a small builder that names the field.
struct Check<'a> {
    path: &'a Path,
}

impl Check<'_> {
    fn finite(&self, field: &str, x: f64) -> Result<(), SceneError> {
        if x.is_finite() {
            Ok(())
        } else {
            Err(ferr(
                self.path,
                field,
                format!("is {}; must be a finite number", show(x)),
            ))
        }
    }
    fn gt(&self, field: &str, x: f64, lo: f64) -> Result<(), SceneError> {
        self.finite(field, x)?;
        if x > lo {
            Ok(())
        } else {
            Err(ferr(
                self.path,
                field,
                format!("is {}; must be > {}", show(x), show(lo)),
            ))
        }
    }
    fn ge(&self, field: &str, x: f64, lo: f64) -> Result<(), SceneError> {
        self.finite(field, x)?;
        if x >= lo {
            Ok(())
        } else {
            Err(ferr(
                self.path,
                field,
                format!("is {}; must be ≥ {}", show(x), show(lo)),
            ))
        }
    }
    /// `lo < x ≤ hi` (a positive quantity with a plausibility ceiling).
    fn pos_max(&self, field: &str, x: f64, lo: f64, hi: f64) -> Result<(), SceneError> {
        self.finite(field, x)?;
        if x > lo && x <= hi {
            Ok(())
        } else {
            Err(ferr(
                self.path,
                field,
                format!("is {}; must be in ({}, {}]", show(x), show(lo), show(hi)),
            ))
        }
    }
    fn range(&self, field: &str, x: f64, lo: f64, hi: f64) -> Result<(), SceneError> {
        self.finite(field, x)?;
        if x >= lo && x <= hi {
            Ok(())
        } else {
            Err(ferr(
                self.path,
                field,
                format!("is {}; must be in [{}, {}]", show(x), show(lo), show(hi)),
            ))
        }
    }
    fn open(&self, field: &str, x: f64, lo: f64, hi: f64) -> Result<(), SceneError> {
        self.finite(field, x)?;
        if x > lo && x < hi {
            Ok(())
        } else {
            Err(ferr(
                self.path,
                field,
                format!("is {}; must be in ({}, {})", show(x), show(lo), show(hi)),
            ))
        }
    }
    fn temp(&self, field: &str, x: f64) -> Result<(), SceneError> {
        self.range(field, x, -100.0, 100.0)
    }
}

impl Default for Scene {
    fn default() -> Self {
        Scene::paper(-7.0)
    }
}

impl Scene {
    /// The paper's scene (MODEL §1): generated default packing, bottom plate z < 0.01 m at +1 °C,
    /// top plate z > 0.16 m at `cold_end_c` [°C], T0 = 10 °C, w0 = 20 %, 40 h, explicit at 2 s.
    pub fn paper(cold_end_c: f64) -> Scene {
        Scene {
            packing: PackingSource::Generate(toml::Table::new()),
            plates: Plates {
                bottom: Some(Plate {
                    height_m: 0.01,
                    temperature_c: 1.0,
                }),
                top: Some(Plate {
                    height_m: 0.16,
                    temperature_c: cold_end_c,
                }),
            },
            initial: Initial::default(),
            processes: Processes::default(),
            soil: SoilParams::default(),
            heat: HeatParams::default(),
            phase_change: PhaseChangeParams::default(),
            water: WaterParams::default(),
            time: TimeParams {
                duration_h: Some(40.0),
                ..TimeParams::default()
            },
            output: OutputParams::default(),
        }
    }

    /// Parses and validates a scene from TOML text; `path` names the file in errors and is the
    /// base of a relative packing path.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Scene, SceneError> {
        let mut scene: Scene = toml::from_str(text).map_err(|e| toml_error(path, text, e))?;
        check_tables(text, path)?;
        if let PackingSource::Path(p) = &mut scene.packing
            && p.is_relative()
            && let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty())
        {
            *p = dir.join(&*p);
        }
        scene.validate_at(path)?;
        if scene.time.duration_h.is_none() && scene.time.duration_min.is_none() {
            scene.time.duration_h = Some(40.0);
        }
        Ok(scene)
    }

    /// Reads, parses and validates a scene file.
    pub fn from_file(path: &Path) -> Result<Scene, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Scene::from_toml_str(&text, path)
    }

    /// Range-checks every value (errors name the field; the file is reported as `scene.toml`).
    pub fn validate(&self) -> Result<(), SceneError> {
        self.validate_at(Path::new("scene.toml"))
    }

    /// [`Scene::validate`] with the file name to report.
    ///
    /// Besides each value's own range (with a plausibility ceiling where a larger value would
    /// overflow the solver's arithmetic: see [`limits`]), the derived quantities are checked: the
    /// duration in seconds, the number of steps (duration / `time.dt_s`), of records
    /// (duration / `output.interval_min`) and of snapshots, sensors and (when both plates are
    /// given) profile slices, each against its limit in [`limits`]. The checks that need the
    /// packing (plates and sensors inside it, slice counts, memory) are
    /// [`Scene::validate_on_packing`].
    pub fn validate_at(&self, path: &Path) -> Result<(), SceneError> {
        use limits::*;
        let c = Check { path };
        if let PackingSource::Path(p) = &self.packing
            && p.as_os_str().is_empty()
        {
            return Err(ferr(
                path,
                "packing.path",
                "is empty; must name a packing file".into(),
            ));
        }
        if let Some(b) = &self.plates.bottom {
            c.range(
                "plates.bottom.height_m",
                b.height_m,
                -MAX_LENGTH_M,
                MAX_LENGTH_M,
            )?;
            c.temp("plates.bottom.temperature_c", b.temperature_c)?;
        }
        if let Some(t) = &self.plates.top {
            c.range(
                "plates.top.height_m",
                t.height_m,
                -MAX_LENGTH_M,
                MAX_LENGTH_M,
            )?;
            c.temp("plates.top.temperature_c", t.temperature_c)?;
        }
        if let (Some(b), Some(t)) = (&self.plates.bottom, &self.plates.top)
            && t.height_m <= b.height_m
        {
            return Err(ferr(
                path,
                "plates.top.height_m",
                format!(
                    "is {}; must be > plates.bottom.height_m = {}",
                    show(t.height_m),
                    show(b.height_m)
                ),
            ));
        }
        c.temp("initial.temperature_c", self.initial.temperature_c)?;
        c.range(
            "initial.water_content_pct",
            self.initial.water_content_pct,
            0.0,
            MAX_WATER_CONTENT_PCT,
        )?;
        let s = &self.soil;
        c.pos_max("soil.solid_density", s.solid_density, 0.0, MAX_DENSITY)?;
        c.open("soil.porosity", s.porosity, 0.0, 1.0)?;
        c.pos_max("soil.water_density", s.water_density, 0.0, MAX_DENSITY)?;
        c.pos_max("soil.ice_density", s.ice_density, 0.0, MAX_DENSITY)?;
        for (field, x) in [
            ("soil.solid_specific_heat", s.solid_specific_heat),
            ("soil.water_specific_heat", s.water_specific_heat),
            ("soil.ice_specific_heat", s.ice_specific_heat),
        ] {
            c.pos_max(field, x, 0.0, MAX_SPECIFIC_HEAT)?;
        }
        c.range("soil.gravity", s.gravity, MIN_GRAVITY, MAX_GRAVITY)?;
        let theta0 = self.initial.water_content_pct / 100.0 * (1.0 - s.porosity) * s.solid_density
            / s.water_density;
        if theta0 > s.porosity {
            return Err(ferr(
                path,
                "initial.water_content_pct",
                format!(
                    "is {}; the water (θ0 = {}) must fit the pore space θ_s = {}",
                    show(self.initial.water_content_pct),
                    show4(theta0),
                    show(s.porosity)
                ),
            ));
        }
        if theta0 <= 0.0 && (self.processes.phase_change || self.processes.water_migration) {
            return Err(ferr(
                path,
                "initial.water_content_pct",
                format!(
                    "is {}; must be > 0 when processes.phase_change or processes.water_migration is on \
                     (the freezing curve and the suction curve need liquid water); 0 is allowed for heat conduction only",
                    show(self.initial.water_content_pct)
                ),
            ));
        }
        if self.processes.water_migration && theta0 > 0.0 && theta0 < MIN_THETA0_MIGRATION {
            return Err(ferr(
                path,
                "initial.water_content_pct",
                format!(
                    "is {} (θ0 = {}); must give θ0 ≥ {} when processes.water_migration is on                      (the water solves hold θ_l ≥ {}: the suction of a drier soil overflows)",
                    show(self.initial.water_content_pct),
                    show(theta0),
                    show(MIN_THETA0_MIGRATION),
                    show(MIN_THETA0_MIGRATION)
                ),
            ));
        }
        let h = &self.heat;
        c.pos_max("heat.conductivity", h.conductivity, 0.0, MAX_CONDUCTIVITY)?;
        c.pos_max(
            "heat.air_conductivity",
            h.air_conductivity,
            0.0,
            MAX_CONDUCTIVITY,
        )?;
        c.open("heat.air_fraction", h.air_fraction, 0.0, 1.0)?;
        c.pos_max(
            "heat.effective_modulus_pa",
            h.effective_modulus_pa,
            0.0,
            MAX_MODULUS_PA,
        )?;
        c.pos_max(
            "heat.min_contact_radius_factor",
            h.min_contact_radius_factor,
            0.0,
            1.0,
        )?;
        if let Some(k) = h.frozen_conductivity {
            c.pos_max("heat.frozen_conductivity", k, 0.0, MAX_CONDUCTIVITY)?;
        }
        let p = &self.phase_change;
        c.pos_max(
            "phase_change.latent_heat",
            p.latent_heat,
            0.0,
            MAX_LATENT_HEAT,
        )?;
        c.temp(
            "phase_change.freezing_temperature_c",
            p.freezing_temperature_c,
        )?;
        c.pos_max("phase_change.alpha", p.alpha, 0.0, MAX_CURVE_PARAMETER)?;
        c.finite("phase_change.beta", p.beta)?;
        if p.beta >= 0.0 || p.beta < -MAX_CURVE_PARAMETER {
            return Err(ferr(
                path,
                "phase_change.beta",
                format!(
                    "is {}; must be in [{}, 0)",
                    show(p.beta),
                    show(-MAX_CURVE_PARAMETER)
                ),
            ));
        }
        if let Some(l) = p.liquidus_c {
            c.temp("phase_change.liquidus_c", l)?;
        }
        if let Some(sol) = p.solidus_c {
            c.temp("phase_change.solidus_c", sol)?;
        }
        if p.curve == CurveKind::Linear {
            let (l, sol) = self.linear_curve_bounds();
            if sol >= l {
                return Err(ferr(
                    path,
                    "phase_change.solidus_c",
                    format!("is {}; must be < the liquidus {}", show(sol), show(l)),
                ));
            }
        }
        if p.k_ph.is_nan() || p.k_ph < 0.0 {
            return Err(ferr(
                path,
                "phase_change.k_ph",
                format!("is {}; must be ≥ 0 (inf = equilibrium)", show(p.k_ph)),
            ));
        }
        let w = &self.water;
        c.pos_max("water.fx_a_kpa", w.fx_a_kpa, 0.0, MAX_SUCTION_KPA)?;
        c.pos_max("water.fx_n", w.fx_n, 0.0, MAX_CURVE_PARAMETER)?;
        c.pos_max("water.fx_m", w.fx_m, 0.0, MAX_CURVE_PARAMETER)?;
        c.range("water.theta_s", w.theta_s, 1e-6, 1.0)?;
        c.range(
            "water.hydraulic_conductivity",
            w.hydraulic_conductivity,
            0.0,
            MAX_HYDRAULIC_CONDUCTIVITY,
        )?;
        c.range(
            "water.impedance_f",
            w.impedance_f,
            -MAX_CURVE_PARAMETER,
            0.0,
        )?;
        c.temp(
            "water.segregation_temperature_c",
            w.segregation_temperature_c,
        )?;
        c.range(
            "water.segregation_width_k",
            w.segregation_width_k,
            0.0,
            10.0,
        )?;
        c.range(
            "phase_change.onset_width",
            self.phase_change.onset_width,
            0.0,
            0.1,
        )?;
        let t = &self.time;
        c.gt("time.dt_s", t.dt_s, 0.0)?;
        match (t.duration_h, t.duration_min) {
            (Some(_), Some(_)) => {
                return Err(ferr(
                    path,
                    "time.duration_min",
                    "is given together with time.duration_h; give one".into(),
                ));
            }
            (Some(d), None) => c.pos_max("time.duration_h", d, 0.0, MAX_DURATION_H)?,
            (None, Some(d)) => c.pos_max("time.duration_min", d, 0.0, MAX_DURATION_H * 60.0)?,
            (None, None) => {}
        }
        let duration_field = if t.duration_h.is_none() && t.duration_min.is_some() {
            "time.duration_min"
        } else {
            "time.duration_h"
        };
        let duration_s = t.duration_s();
        c.finite(duration_field, duration_s)?;
        let steps = (duration_s / t.dt_s).ceil();
        if !(steps <= MAX_STEPS) {
            return Err(ferr(
                path,
                "time.dt_s",
                format!(
                    "is {} s; the run ({} s) would take {} steps, more than the limit {}; use a larger step or a shorter run",
                    show(t.dt_s),
                    show(duration_s),
                    show(steps),
                    show(MAX_STEPS)
                ),
            ));
        }
        c.open("time.safety", t.safety, 0.0, 1.0 + 1e-12)?;
        c.range("time.rtol", t.rtol, 0.0, 1.0)?;
        c.gt("time.atol_temperature_k", t.atol_temperature_k, 0.0)?;
        c.gt("time.atol_water", t.atol_water, 0.0)?;
        c.gt("time.dt_initial_s", t.dt_initial_s, 0.0)?;
        c.gt("time.dt_min_s", t.dt_min_s, 0.0)?;
        c.gt("time.dt_max_s", t.dt_max_s, 0.0)?;
        if t.dt_min_s > t.dt_initial_s || t.dt_initial_s > t.dt_max_s {
            return Err(ferr(
                path,
                "time.dt_initial_s",
                format!(
                    "is {}; must lie in [time.dt_min_s, time.dt_max_s] = [{}, {}]",
                    t.dt_initial_s, t.dt_min_s, t.dt_max_s
                ),
            ));
        }
        c.open("time.linear_tol", t.linear_tol, 0.0, 1.0)?;
        c.pos_max("time.newton_tol", t.newton_tol, 0.0, 1.0)?;
        if t.max_newton == 0 {
            return Err(ferr(path, "time.max_newton", "is 0; must be ≥ 1".into()));
        }
        c.open("time.cg_tol", t.cg_tol, 0.0, 1.0)?;
        if t.cg_max_iter == 0 {
            return Err(ferr(path, "time.cg_max_iter", "is 0; must be ≥ 1".into()));
        }
        if t.max_substeps == 0 {
            return Err(ferr(path, "time.max_substeps", "is 0; must be ≥ 1".into()));
        }
        if t.max_retries > 60 {
            return Err(ferr(
                path,
                "time.max_retries",
                format!("is {}; must be ≤ 60", t.max_retries),
            ));
        }
        let o = &self.output;
        c.gt("output.interval_min", o.interval_min, 0.0)?;
        let records = (duration_s / (o.interval_min * 60.0)).ceil() + 1.0;
        if !(records <= MAX_RECORDS) {
            return Err(ferr(
                path,
                "output.interval_min",
                format!(
                    "is {} min; the run ({} s) would make {} records, more than the limit {}; use a longer interval",
                    show(o.interval_min),
                    show(duration_s),
                    show(records),
                    show(MAX_RECORDS)
                ),
            ));
        }
        if o.snapshot_min.len() > MAX_SNAPSHOTS {
            return Err(ferr(
                path,
                "output.snapshot_min",
                format!(
                    "has {} times; at most {MAX_SNAPSHOTS} snapshots",
                    o.snapshot_min.len()
                ),
            ));
        }
        for (k, &x) in o.snapshot_min.iter().enumerate() {
            c.ge(&format!("output.snapshot_min[{k}]"), x, 0.0)?;
        }
        c.ge("output.checkpoint_min", o.checkpoint_min, 0.0)?;
        if o.sensor_heights_m.len() > MAX_SENSORS {
            return Err(ferr(
                path,
                "output.sensor_heights_m",
                format!(
                    "has {} heights; at most {MAX_SENSORS} sensors",
                    o.sensor_heights_m.len()
                ),
            ));
        }
        for (k, &x) in o.sensor_heights_m.iter().enumerate() {
            c.range(
                &format!("output.sensor_heights_m[{k}]"),
                x,
                -MAX_LENGTH_M,
                MAX_LENGTH_M,
            )?;
        }
        c.pos_max("output.sensor_slab_m", o.sensor_slab_m, 0.0, MAX_LENGTH_M)?;
        c.pos_max("output.slice_m", o.slice_m, 0.0, MAX_LENGTH_M)?;
        c.pos_max("output.fine_slice_m", o.fine_slice_m, 0.0, MAX_LENGTH_M)?;
        if let (Some(b), Some(t)) = (&self.plates.bottom, &self.plates.top) {
            self.check_slices(path, t.height_m - b.height_m)?;
        }
        Ok(())
    }

    /// The profile slice counts for a sample of `height` [m] against [`limits::MAX_SLICES`].
    fn check_slices(&self, path: &Path, height: f64) -> Result<(), SceneError> {
        for (field, dz) in [
            ("output.slice_m", self.output.slice_m),
            ("output.fine_slice_m", self.output.fine_slice_m),
        ] {
            let n = (height / dz).ceil();
            if !(n <= limits::MAX_SLICES) {
                return Err(ferr(
                    path,
                    field,
                    format!(
                        "is {} m; the sample ({} m high) would have {} slices, more than the limit {}",
                        show(dz),
                        show(height),
                        show(n),
                        show(limits::MAX_SLICES)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The checks that need the packing, as [`Simulation::new`](crate::Simulation::new) runs
    /// them before building anything: each plate height must lie within the packing's particle
    /// centres (a plate beyond them would hold no particle: an inert run), the sample (between
    /// the plates, or the packing's faces) must be thinner than [`limits::MAX_SLICES`] slices,
    /// each sensor must lie inside the sample (0 ≤ height ≤ sample height), and the run's
    /// memory for snapshots and records (≈ 24 bytes per element per snapshot, ≈ 8 bytes per
    /// value per record) must stay below [`limits::MAX_RUN_MEMORY_BYTES`]. Errors name the
    /// field and give the packing's extent; `path` names the scene file.
    pub fn validate_on_packing(
        &self,
        path: &Path,
        packing: &frostdem_format::PackingFile,
    ) -> Result<(), SceneError> {
        let (mut zmin, mut zmax) = (f64::INFINITY, f64::NEG_INFINITY);
        for q in &packing.particles {
            zmin = zmin.min(q.center[2]);
            zmax = zmax.max(q.center[2]);
        }
        let extent = format!(
            "the packing's particle centres span z = {} … {} m",
            show4(zmin),
            show4(zmax)
        );
        for (field, plate) in [
            ("plates.bottom.height_m", &self.plates.bottom),
            ("plates.top.height_m", &self.plates.top),
        ] {
            if let Some(p) = plate
                && !(p.height_m > zmin && p.height_m < zmax)
            {
                return Err(ferr(
                    path,
                    field,
                    format!(
                        "is {} m; must lie strictly inside the packing ({extent}; a plate beyond them holds no particle)",
                        show(p.height_m)
                    ),
                ));
            }
        }
        let c = &packing.container;
        let (z_lo0, z_hi0) = match &c.cylinder {
            Some(cyl) => (cyl.z_min, cyl.z_max),
            None => (0.0, c.column_height),
        };
        let z_bottom = self.plates.bottom.as_ref().map_or(z_lo0, |p| p.height_m);
        let z_top = self.plates.top.as_ref().map_or(z_hi0, |p| p.height_m);
        let height = z_top - z_bottom;
        if height.is_finite() && height > 0.0 {
            self.check_slices(path, height)?;
            for (k, &h) in self.output.sensor_heights_m.iter().enumerate() {
                if !(0.0..=height).contains(&h) {
                    return Err(ferr(
                        path,
                        &format!("output.sensor_heights_m[{k}]"),
                        format!(
                            "is {} m; must lie inside the sample: 0 ≤ height ≤ {} m above its bottom face \
                             (z = {} … {} m; {extent})",
                            show(h),
                            show4(height),
                            show4(z_bottom),
                            show4(z_top)
                        ),
                    ));
                }
            }
        }
        let n = packing.particles.len() as f64;
        let snapshots = self.output.snapshot_min.len() as f64 + 1.0;
        let duration_s = self.time.duration_s();
        let records = (duration_s / (self.output.interval_min * 60.0)).ceil() + 1.0;
        let per_record = 8.0 * (self.output.sensor_heights_m.len() as f64 + 24.0);
        let bytes = 24.0 * n * snapshots + per_record * records;
        if !(bytes <= limits::MAX_RUN_MEMORY_BYTES) {
            let (field, what) = if 24.0 * n * snapshots > per_record * records {
                (
                    "output.snapshot_min",
                    format!("{} snapshots", show(snapshots)),
                )
            } else {
                ("output.interval_min", format!("{} records", show(records)))
            };
            return Err(ferr(
                path,
                field,
                format!(
                    "the run would hold {what} in memory, about {} bytes for {} particles; the limit is {} bytes",
                    show(bytes),
                    n,
                    show(limits::MAX_RUN_MEMORY_BYTES)
                ),
            ));
        }
        Ok(())
    }

    /// (liquidus, solidus) of the linear curve [°C] with defaults applied.
    pub fn linear_curve_bounds(&self) -> (f64, f64) {
        let tf = self.phase_change.freezing_temperature_c;
        (
            self.phase_change.liquidus_c.unwrap_or(tf),
            self.phase_change.solidus_c.unwrap_or(tf - 1.0),
        )
    }

    /// Renders the fully resolved scene as TOML, every parameter commented with its unit and
    /// meaning. Parsing the result gives back an equal scene.
    pub fn to_documented_toml(&self) -> String {
        let mut o = String::new();
        let f = |x: f64| -> String { fmt_f64(x) };
        let b = |x: bool| x.to_string();
        macro_rules! line {
            ($key:expr, $val:expr, $doc:expr) => {
                let _ = writeln!(o, "{:<28} # {}", format!("{} = {}", $key, $val), $doc);
            };
        }
        o.push_str("# FrostDEM scene (fully resolved). Units: °C, minutes/hours, % at this edge; SI otherwise.\n\n");
        match &self.packing {
            PackingSource::Path(p) => {
                o.push_str("[packing]\n");
                line!(
                    "path",
                    toml_string(&p.to_string_lossy()),
                    "packing file (JSON, frostdem-format)"
                );
            }
            PackingSource::Generate(t) => {
                o.push_str("# generator parameters, resolved by the packing crate (empty = its defaults)\n");
                let mut generate = toml::Table::new();
                generate.insert("generate".into(), toml::Value::Table(t.clone()));
                let mut root = toml::Table::new();
                root.insert("packing".into(), toml::Value::Table(generate));
                let body = toml::to_string(&root).unwrap_or_default();
                if body.contains("[packing.generate]") {
                    o.push_str(&body);
                } else {
                    o.push_str("[packing.generate]\n");
                }
            }
        }
        o.push_str("\n# plates: fixed temperature, no water; an omitted plate = insulated, impermeable face\n");
        o.push_str("[plates]\n");
        if self.plates.bottom.is_none() && self.plates.top.is_none() {
            o.push_str("# (no plates)\n");
        }
        if let Some(p) = &self.plates.bottom {
            o.push_str("[plates.bottom]\n");
            line!(
                "height_m",
                f(p.height_m),
                "m; particles with centre z below this are the bottom plate"
            );
            line!("temperature_c", f(p.temperature_c), "°C; fixed");
        }
        if let Some(p) = &self.plates.top {
            o.push_str("[plates.top]\n");
            line!(
                "height_m",
                f(p.height_m),
                "m; particles with centre z above this are the top plate"
            );
            line!("temperature_c", f(p.temperature_c), "°C; fixed");
        }
        o.push_str("\n[initial]\n");
        line!(
            "temperature_c",
            f(self.initial.temperature_c),
            "°C; initial temperature T0"
        );
        line!(
            "water_content_pct",
            f(self.initial.water_content_pct),
            "%; initial mass water content w0 (all liquid)"
        );
        o.push_str("\n[processes]\n");
        line!(
            "heat",
            b(self.processes.heat),
            "heat conduction + advected sensible heat"
        );
        line!(
            "phase_change",
            b(self.processes.phase_change),
            "ice formation / melting"
        );
        line!(
            "water_migration",
            b(self.processes.water_migration),
            "liquid water migration"
        );
        let s = &self.soil;
        o.push_str("\n[soil]\n");
        line!("solid_density", f(s.solid_density), "kg/m³; ρ_s");
        line!("porosity", f(s.porosity), "-; φ = θ_s of the pore space");
        line!("water_density", f(s.water_density), "kg/m³; ρ_w");
        line!("ice_density", f(s.ice_density), "kg/m³; ρ_i");
        line!(
            "solid_specific_heat",
            f(s.solid_specific_heat),
            "J/(kg·K); c_s"
        );
        line!(
            "water_specific_heat",
            f(s.water_specific_heat),
            "J/(kg·K); c_w"
        );
        line!(
            "ice_specific_heat",
            f(s.ice_specific_heat),
            "J/(kg·K); c_ice"
        );
        line!("gravity", f(s.gravity), "m/s²; g");
        let h = &self.heat;
        o.push_str("\n[heat]\n");
        line!(
            "conductivity",
            f(h.conductivity),
            "W/(m·K); measured K, target of hertz-calibrated"
        );
        line!(
            "air_conductivity",
            f(h.air_conductivity),
            "W/(m·K); k_2 in Maxwell–Eucken"
        );
        line!(
            "air_fraction",
            f(h.air_fraction),
            "-; v_2 in Maxwell–Eucken (v_1 = 1 − v_2)"
        );
        line!(
            "effective_modulus_pa",
            f(h.effective_modulus_pa),
            "Pa; E* in the Hertz contact radius"
        );
        line!(
            "min_contact_radius_factor",
            f(h.min_contact_radius_factor),
            "-; a_min = factor · R*"
        );
        line!(
            "conductance",
            toml_string(match h.conductance {
                ConductanceMode::HertzCalibrated => "hertz-calibrated",
                ConductanceMode::HertzPaper => "hertz-paper",
            }),
            "hertz-calibrated (scaled so k_eff = K) | hertz-paper"
        );
        line!(
            "contact_radius",
            toml_string(match h.contact_radius {
                ContactRadius::Auto => "auto",
                ContactRadius::Force => "force",
                ContactRadius::Overlap => "overlap",
                ContactRadius::Uniform => "uniform",
            }),
            "auto (force if present, else overlap) | force | overlap | uniform (a = R*, flat)"
        );
        match h.frozen_conductivity {
            Some(k) => { line!("frozen_conductivity", f(k), "W/(m·K); K_fr, linear in the ice share"); }
            None => o.push_str("# frozen_conductivity = 1.32       # W/(m·K); K_fr (unset: conductivity independent of ice)\n"),
        }
        line!(
            "allow_isolated",
            b(h.allow_isolated),
            "accept sample particles without contacts"
        );
        let p = &self.phase_change;
        o.push_str("\n[phase_change]\n");
        line!("latent_heat", f(p.latent_heat), "J/kg; L_f");
        line!(
            "freezing_temperature_c",
            f(p.freezing_temperature_c),
            "°C; T_f, where ice first forms"
        );
        line!(
            "curve",
            toml_string(match p.curve {
                CurveKind::AndersonTice => "anderson-tice",
                CurveKind::Linear => "linear",
                CurveKind::Step => "step",
            }),
            "anderson-tice | linear | step"
        );
        line!("alpha", f(p.alpha), "-; Anderson–Tice α");
        line!("beta", f(p.beta), "-; Anderson–Tice β (< 0)");
        line!(
            "origin",
            toml_string(match p.origin {
                CurveOrigin::Fitted => "fitted",
                CurveOrigin::FreezingPoint => "freezing-point",
            }),
            "fitted (θ_u(T_f) = θ0) | freezing-point (T_0 = T_f)"
        );
        match p.liquidus_c {
            Some(x) => { line!("liquidus_c", f(x), "°C; linear curve: θ_u = W above"); }
            None => o.push_str("# liquidus_c = <T_f>             # °C; linear curve: θ_u = W above (default T_f)\n"),
        }
        match p.solidus_c {
            Some(x) => { line!("solidus_c", f(x), "°C; linear curve: θ_u = 0 below"); }
            None => o.push_str("# solidus_c = <T_f - 1>          # °C; linear curve: θ_u = 0 below (default T_f − 1)\n"),
        }
        line!(
            "k_ph",
            f(p.k_ph),
            "1/s; relaxation rate towards the curve (inf = equilibrium)"
        );
        line!(
            "onset_width",
            f(p.onset_width),
            "-; adaptive: smoothing of the cap min(θ_u, W) (0 = sharp)"
        );
        let w = &self.water;
        o.push_str("\n[water]\n");
        line!("fx_a_kpa", f(w.fx_a_kpa), "kPa; Fredlund–Xing a");
        line!("fx_n", f(w.fx_n), "-; Fredlund–Xing n");
        line!("fx_m", f(w.fx_m), "-; Fredlund–Xing m");
        line!(
            "theta_s",
            f(w.theta_s),
            "-; saturated volumetric water content"
        );
        line!(
            "hydraulic_conductivity",
            f(w.hydraulic_conductivity),
            "m/s; K_s"
        );
        line!("impedance_f", f(w.impedance_f), "-; F in I = 10^(F θ_ice)");
        line!(
            "segregation_temperature_c",
            f(w.segregation_temperature_c),
            "°C; T_s, no migration in colder elements"
        );
        line!(
            "segregation_width_k",
            f(w.segregation_width_k),
            "K; adaptive: smoothing of the T_s switch (0 = sharp)"
        );
        let t = &self.time;
        o.push_str("\n[time]\n");
        line!(
            "scheme",
            toml_string(t.scheme.name()),
            "adaptive | explicit | implicit"
        );
        line!(
            "implicit_method",
            toml_string(match t.implicit_method {
                ImplicitMethod::BackwardEuler => "backward-euler",
                ImplicitMethod::Bdf2 => "bdf2",
            }),
            "implicit: backward-euler | bdf2"
        );
        line!(
            "dt_s",
            f(t.dt_s),
            "s; explicit/implicit time step (explicit sub-steps below it)"
        );
        line!(
            "rtol",
            f(t.rtol),
            "-; adaptive: relative local error tolerance"
        );
        line!(
            "atol_temperature_k",
            f(t.atol_temperature_k),
            "K; adaptive: absolute tolerance of T"
        );
        line!(
            "atol_water",
            f(t.atol_water),
            "-; adaptive: absolute tolerance of W and ice"
        );
        line!("dt_initial_s", f(t.dt_initial_s), "s; adaptive: first step");
        line!("dt_min_s", f(t.dt_min_s), "s; adaptive: smallest step");
        line!("dt_max_s", f(t.dt_max_s), "s; adaptive: largest step");
        line!(
            "linear_tol",
            f(t.linear_tol),
            "-; adaptive: FGMRES relative residual tolerance"
        );
        match (t.duration_h, t.duration_min) {
            (_, Some(m)) if t.duration_h.is_none() => {
                line!("duration_min", f(m), "min; run duration");
            }
            _ => {
                line!(
                    "duration_h",
                    f(t.duration_s() / 3600.0),
                    "h; run duration (or duration_min)"
                );
            }
        }
        line!(
            "safety",
            f(t.safety),
            "-; explicit sub-step ≤ safety × stability limit"
        );
        line!(
            "strict",
            b(t.strict),
            "explicit: refuse instead of sub-stepping"
        );
        line!(
            "max_substeps",
            t.max_substeps,
            "explicit: most sub-steps per step before an error"
        );
        line!(
            "newton_tol",
            f(t.newton_tol),
            "K (energy) and - (θ); implicit Newton tolerance"
        );
        line!(
            "max_newton",
            t.max_newton,
            "implicit: Newton iterations before dt/2 retry"
        );
        line!(
            "max_retries",
            t.max_retries,
            "implicit: consecutive halvings of one step"
        );
        line!("cg_tol", f(t.cg_tol), "-; CG relative residual tolerance");
        line!("cg_max_iter", t.cg_max_iter, "CG iteration limit");
        line!(
            "preconditioner",
            toml_string(match t.preconditioner {
                PreconditionerKind::Jacobi => "jacobi",
                PreconditionerKind::Sgs => "sgs",
            }),
            "jacobi | sgs (symmetric Gauss–Seidel)"
        );
        line!(
            "block_preconditioner",
            toml_string(match t.block_preconditioner {
                BlockPreconditionerKind::Sgs => "sgs",
                BlockPreconditionerKind::Amg => "amg",
            }),
            "adaptive: sgs | amg (aggregation multigrid)"
        );
        let out = &self.output;
        o.push_str("\n[output]\n");
        line!(
            "interval_min",
            f(out.interval_min),
            "min; sensor/front/diagnostics records"
        );
        line!(
            "snapshot_min",
            list(&out.snapshot_min),
            "min; VTK snapshot times (end always added)"
        );
        line!(
            "sensor_heights_m",
            list(&out.sensor_heights_m),
            "m above the sample's bottom face"
        );
        line!(
            "sensor_slab_m",
            f(out.sensor_slab_m),
            "m; slab thickness a sensor averages over"
        );
        line!(
            "slice_m",
            f(out.slice_m),
            "m; coarse water-content slices (lab cut)"
        );
        line!(
            "fine_slice_m",
            f(out.fine_slice_m),
            "m; fine profile slices and front detection"
        );
        line!(
            "checkpoint_min",
            f(out.checkpoint_min),
            "min of wall clock between checkpoints (0 = only on Ctrl-C)"
        );
        o
    }
}

fn fmt_f64(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        let s = format!("{x:?}");
        s
    }
}

/// A number for an error message: plain for ordinary magnitudes, exponent form otherwise (so
/// 1e300 prints as `1e300`, not as 301 digits).
pub(crate) fn show(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || (1e-4..1e15).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// [`show`] with 4 decimals for ordinary magnitudes.
fn show4(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || (1e-4..1e15).contains(&x.abs()) {
        format!("{x:.4}")
    } else {
        format!("{x:.4e}")
    }
}

fn list(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|&x| fmt_f64(x)).collect();
    format!("[{}]", items.join(", "))
}

fn toml_string(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}
