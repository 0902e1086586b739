//! Solver errors. `Display` is one line naming the file, field or particle and what is allowed.

use crate::linalg::CgError;
use crate::scene::SceneError;
use std::path::PathBuf;

/// Everything that can stop a simulation.
#[derive(Debug, thiserror::Error)]
pub enum SolverError {
    /// The scene is invalid.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The packing does not fit the scene.
    #[error("packing: {0}")]
    Packing(#[from] PackingError),
    /// A sample particle has no contact at all.
    #[error(
        "packing: particle {particle} (centre {center:?} m) has no contact; it would be thermally isolated (set heat.allow_isolated = true to accept)"
    )]
    IsolatedParticle {
        /// Index in the packing file.
        particle: usize,
        /// Its centre [m].
        center: [f64; 3],
    },
    /// The virtual conductivity test could not be run or gave no conductivity.
    #[error("virtual conductivity test: {0}")]
    Calibration(String),
    /// Explicit scheme in strict mode with a step above its stability limit.
    #[error(
        "explicit scheme (strict): dt = {dt_s} s exceeds safety × the {process} stability limit {limit_s:.6e} s set by particle {particle} at t = {time_s} s; use dt ≤ {allowed_s:.6e} s, sub-stepping (time.strict = false) or the implicit scheme"
    )]
    Stability {
        /// "heat" or "water".
        process: &'static str,
        /// The step asked for [s].
        dt_s: f64,
        /// The limit [s].
        limit_s: f64,
        /// safety × limit [s].
        allowed_s: f64,
        /// Packing index of the particle that sets it.
        particle: usize,
        /// When [s].
        time_s: f64,
    },
    /// Explicit scheme: the stability limit would need more than `time.max_substeps` sub-steps
    /// in one scene step.
    #[error(
        "explicit scheme: the {process} stability limit {limit_s:.3e} s set by particle {particle} at t = {time_s} s would need {needed:.3e} sub-steps of the {dt_s} s step (time.max_substeps = {max}); use the implicit scheme or raise time.max_substeps"
    )]
    TooManySubsteps {
        /// "heat" or "water".
        process: &'static str,
        /// The scene step [s].
        dt_s: f64,
        /// The limit [s].
        limit_s: f64,
        /// Sub-steps the step would need.
        needed: f64,
        /// `time.max_substeps`.
        max: u64,
        /// Packing index of the particle that sets the limit.
        particle: usize,
        /// When [s].
        time_s: f64,
    },
    /// The implicit scheme did not converge even after the allowed step halvings.
    #[error(
        "implicit step at t = {time_s} s did not converge after {retries} halvings (last dt {dt_s:e} s): {message}"
    )]
    NoConvergence {
        /// When [s].
        time_s: f64,
        /// Step halvings tried.
        retries: u32,
        /// Last step tried [s].
        dt_s: f64,
        /// What failed last.
        message: String,
    },
    /// A state variable left its admissible range (never silently continued).
    #[error("state out of range at t = {time_s} s: particle {particle}: {message}")]
    OutOfRange {
        /// When [s].
        time_s: f64,
        /// Packing index.
        particle: usize,
        /// What.
        message: String,
    },
    /// A state value became NaN or infinite (found by the finite-state check at every record).
    #[error(
        "non-finite state at t = {time_s} s: particle {particle}: {quantity} is {value}; likely cause: {hint}"
    )]
    NonFinite {
        /// When [s].
        time_s: f64,
        /// Packing index of the element.
        particle: usize,
        /// Which state variable.
        quantity: &'static str,
        /// Its value (NaN or ±inf).
        value: f64,
        /// The scene fields that most likely produced it.
        hint: &'static str,
    },
    /// A linear solve failed outside a retryable step (e.g. the conductivity test).
    #[error(transparent)]
    Cg(#[from] CgError),
    /// Writing outputs failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A checkpoint file that cannot be resumed from (not one, another schema version,
    /// truncated, damaged, or of another run).
    #[error("{path}: {message}")]
    Checkpoint {
        /// The checkpoint file.
        path: PathBuf,
        /// What is wrong and what is allowed.
        message: String,
    },
}

/// Why a packing does not fit its scene (checked while the network is built).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PackingError {
    /// Every particle lies in a plate.
    #[error(
        "no sample particles: all {particles} particles lie in the plates (bottom z < {bottom_below_m:?}, top z > {top_above_m:?})"
    )]
    NoSample {
        /// Particles in the packing.
        particles: usize,
        /// The bottom plate's height [m], if any.
        bottom_below_m: Option<f64>,
        /// The top plate's height [m], if any.
        top_above_m: Option<f64>,
    },
    /// The faces leave no sample between them.
    #[error("sample height is not positive (bottom face {bottom_m} m, top face {top_m} m)")]
    EmptySample {
        /// The sample's bottom face [m].
        bottom_m: f64,
        /// The sample's top face [m].
        top_m: f64,
    },
    /// `heat.contact_radius = "force"` and a contact holds no normal force.
    #[error(
        "contacts[{contact}] ({i}, {j}) has no normal_force but heat.contact_radius = \"force\""
    )]
    ContactWithoutForce {
        /// Index in the packing's contact list.
        contact: usize,
        /// Its first particle.
        i: u32,
        /// Its second particle.
        j: u32,
    },
}
