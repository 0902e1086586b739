//! The generator: staged deposition under added gravity, top cut, rest, cylinder cut, contacts (see `docs/packing.md`).
//!
//! [`generate`] runs the phases in order, each in its module: the world and the deposition
//! ([`deposit`]), the rest and the cut at the target height ([`rest`]), the contact forces and
//! the balance they must meet ([`forces`]), the cylinder cut and the contacts ([`cut`]), and the
//! typed summary ([`summary`]); [`sim`] holds the rapier3d world they share.

mod cut;
mod deposit;
mod forces;
mod rest;
mod sim;
mod summary;

pub use cut::{cut_cylinder, drop_rattlers, find_contacts};
pub use deposit::{box_world, wall_thickness_m};
pub(crate) use deposit::{solver_world, wall_material};
pub use summary::{GenerationSummary, PlatenSummary};

use crate::{GENERATOR_NAME, GENERATOR_VERSION, PHYSICS_VERSIONS, PackingError, PackingParams};
use frostdem_format::{Container, Generator, PackingFile, SCHEMA_VERSION, Units, params_hash};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sim::Sim;
use std::time::Instant;

/// The phase of a generation, reported in [`GenProgress`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GenPhase {
    /// Depositing and settling stage [`GenProgress::stage`].
    Deposit,
    /// The deep layers are released; waiting for the whole column to come to rest.
    Rest,
    /// Cutting the cylinder and finding contacts (no more rapier steps).
    Contacts,
    /// Finished.
    Done,
}

/// A progress report of [`generate`], sent every few steps (the CLI draws a progress bar from it).
#[derive(Clone, Debug, PartialEq)]
pub struct GenProgress {
    /// What the generator is doing.
    pub phase: GenPhase,
    /// Current deposition stage, `1..=stages` (equal to `stages` after the deposition).
    pub stage: u32,
    /// Number of deposition stages.
    pub stages: u32,
    /// Rapier steps done so far.
    pub step: u64,
    /// Simulated time so far [s].
    pub sim_time_s: f64,
    /// Kinetic energy (translational + rotational) of the moving particles [J].
    pub kinetic_energy_j: f64,
    /// Particles currently simulated (not frozen).
    pub moving_particles: u32,
    /// Particles in the box so far.
    pub particles: u32,
    /// Wall-clock time since the start [s] (not recorded in the packing file).
    pub wall_time_s: f64,
}

/// How often (in steps) the rest criteria are evaluated and progress is reported.
pub(crate) const CHECK_EVERY: u64 = 10;

/// Generates a packing: staged rapier3d deposition under added gravity, cut of the column at
/// the target height, rest, cylinder cut and contacts with forces (`docs/packing.md` describes every step).
///
/// `progress` is called every few steps. The result is deterministic for a given
/// `(params, seed)` on one machine. Errors: invalid parameters (naming the field), a simulation
/// that loses particles, or a result that misses its targets (height, rest, force balance),
/// naming the parameter to change.
pub fn generate(
    params: &PackingParams,
    seed: u64,
    progress: &mut dyn FnMut(&GenProgress),
) -> Result<PackingFile, PackingError> {
    params.validate()?;
    let p = params;
    let start = Instant::now();
    let n_total = p.particle_count as usize;
    let g = p.gravity_factor * p.standard_gravity_m_s2;
    let (r_min, r_max) = p.radius_range();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let radii: Vec<f64> = (0..n_total)
        .map(|_| r_min + (r_max - r_min) * rng.random::<f64>())
        .collect();
    let masses: Vec<f64> = radii
        .iter()
        .map(|r| p.particle_density_kg_m3 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
        .collect();

    // Walls (and the platen) this thick [m]
    let t = deposit::wall_thickness_m(p);
    let (world, floor) = deposit::box_world(p, g, t);
    let mut sim = Sim {
        p,
        world,
        bodies: Vec::with_capacity(n_total),
        colliders: Vec::with_capacity(n_total),
        radii,
        masses,
        frozen: Vec::with_capacity(n_total),
        floor,
        platen: None,
        g,
        step: 0,
        stage: 0,
        start,
        progress,
    };

    let lattice_top_max = deposit::deposit(&mut sim, &mut rng, r_max)?;
    let rested = rest::rest(&mut sim, t)?;
    let forces = forces::measure(&mut sim, &rested)?;
    let (column_height, all) = forces::final_column(&sim, &rested, &forces)?;
    let cut = cut::cut(p, &all, column_height, &forces);
    let summary = GenerationSummary::measure(&summary::Measured {
        p,
        all: &all,
        column_height,
        lattice_top_max,
        rested: &rested,
        forces: &forces,
        cut: &cut,
        steps: sim.step,
    });
    let cut::CutColumn {
        cylinder,
        particles,
        contacts,
        ..
    } = cut;
    let params_json = p.to_json_value();
    let hash = params_hash(GENERATOR_NAME, GENERATOR_VERSION, &params_json);
    let packing = PackingFile {
        schema_version: SCHEMA_VERSION,
        units: Units::default(),
        generator: Generator {
            name: GENERATOR_NAME.into(),
            version: GENERATOR_VERSION.into(),
            seed,
            params: params_json,
            params_hash: hash,
            versions: PHYSICS_VERSIONS
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
        },
        container: Container {
            box_size: p.box_size_m,
            column_height,
            cylinder: Some(cylinder),
        },
        particles,
        contacts,
        summary: summary.to_map(),
    };
    packing.validate(std::path::Path::new("(generated packing)"))?;
    sim.report(GenPhase::Done, forces.ke, 0);
    Ok(packing)
}
