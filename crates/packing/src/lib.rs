//! FrostDEM packing generator (paper §4.4, `docs/packing.md`).
//!
//! [`generate`] deposits spheres in a box with rapier3d in stages under added gravity (the
//! compaction), cuts the column at the target height, lets it come to rest, cuts a
//! vertical cylinder (parry3d shape test on the centres), finds the contacts among the kept
//! particles (parry3d BVH, gap tolerance) and records each contact's overlap, branch vector and
//! normal force (rapier contact impulse / Δt at rest). The result is a
//! [`frostdem_format::PackingFile`].
//!
//! [`Cache`] stores generated packings under a content hash of parameters, seed and generator
//! version, so a second request returns without running rapier.
//!
//! The same parameters and seed give a byte-identical packing file on the same machine
//! (single-threaded rapier; no wall-clock values in the file).

#![warn(missing_docs)]
// Units are written in brackets ([m], [W/K]); they are not intra-doc links.
#![allow(rustdoc::broken_intra_doc_links)]

mod cache;
mod error;
mod generate;
mod import;
mod params;
mod relax;

pub use cache::{Cache, CacheOutcome};
pub use error::PackingError;
pub use generate::{
    GenPhase, GenProgress, GenerationSummary, PlatenSummary, box_world, cut_cylinder,
    drop_rattlers, find_contacts, generate, wall_thickness_m,
};
pub use import::{
    IMPORT_GENERATOR_NAME, ImportFormat, ImportOptions, detect_format, export_xyzr, import_packing,
    import_spheres, parse_spheres,
};
pub use params::{Compaction, PackingParams};
pub use relax::{BodyKind, ColumnRelaxation, RelaxedColumn, relax_column};

/// Name recorded as `generator.name` in packing files.
pub const GENERATOR_NAME: &str = "frostdem-packing";

/// Version recorded as `generator.version` (the crate version plus an algorithm revision; it is
/// part of the cache key, so bump the revision whenever the generated packings change).
///
/// Revisions: alg1, the five-stage deposition, rest and optional platen; alg2, the platen
/// phase at rest by `rest_speed_m_s` (alg1: a fifth of it), so that a platen packing cached by
/// alg1 under the same parameters is regenerated rather than reused (gravity-recipe packings
/// are the same in both apart from this string and the hash).
pub const GENERATOR_VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), "+alg2");

/// Versions of the physics crates that the generator uses (recorded in `generator.versions`).
pub const PHYSICS_VERSIONS: [(&str, &str); 2] = [("rapier3d", "0.36.1"), ("parry3d", "0.31.1")];
