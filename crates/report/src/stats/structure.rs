//! Void and contact measures beside the base statistics: porosity and void ratio of the sample,
//! a touching-only coordination number, and the contacts whose overlap is too large for a
//! packing of (nearly) rigid spheres.
//!
//! * **Porosity** n = 1 − φ with φ the solid fraction between the plate faces (exact
//!   sphere–slab volumes, as `sample_solid_fraction`); **void ratio** e = n / (1 − n).
//! * **Touching coordination** Z_touch: the mean, over the sample particles, of the contacts
//!   with overlap δ ≥ 0 (plate particles included, as for the gap-tolerant Z). The packing
//!   file's contacts include pairs up to its gap tolerance apart (30 µm for generated packings,
//!   `docs/packing-format.md`), which the gap-tolerant Z counts.
//! * **Overlap share** δ / min(r_i, r_j) of each contact with a sample particle; shares above
//!   [`OVERLAP_WARN_SHARE`] are counted and reported as a warning.

use frostdem_format::PackingFile;

/// The overlap share δ / min(r_i, r_j) above which a contact is reported [−]: 10 %. Generated
/// packings of the paper's parameters stay below it for 99.9 % of their contacts
/// (`frostdem stats` on the default packing), so a larger share flags an import in the wrong
/// unit, a packing not at rest, or spheres pushed into each other.
pub const OVERLAP_WARN_SHARE: f64 = 0.10;

/// Void and contact measures of a packing's sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Structure {
    /// Porosity n = 1 − φ between the plate faces [−].
    pub porosity: f64,
    /// Void ratio e = n / (1 − n) [−].
    pub void_ratio: f64,
    /// Mean number of touching contacts (δ ≥ 0) per sample particle [−] (NaN without one).
    pub touching_coordination: f64,
    /// Largest δ / min(r_i, r_j) of the contacts with a sample particle [−] (0 without contacts).
    pub max_overlap_share: f64,
    /// Largest overlap δ [m] of those contacts.
    pub max_overlap_m: f64,
    /// Contacts with a sample particle and δ / min(r_i, r_j) > [`OVERLAP_WARN_SHARE`].
    pub large_overlaps: usize,
}

/// The measures of `packing` with the sample between `z_bottom_plate` and `z_top_plate`
/// (particle centres, as the base statistics) and its solid fraction `sample_solid_fraction`.
pub fn structure(
    packing: &PackingFile,
    z_bottom_plate: f64,
    z_top_plate: f64,
    sample_solid_fraction: f64,
) -> Structure {
    let sample: Vec<bool> = packing
        .particles
        .iter()
        .map(|p| p.center[2] >= z_bottom_plate && p.center[2] <= z_top_plate)
        .collect();
    let n_sample = sample.iter().filter(|s| **s).count();
    let mut touching = 0usize;
    let (mut max_share, mut max_overlap, mut large) = (0.0f64, 0.0f64, 0usize);
    for c in &packing.contacts {
        let (i, j) = (c.i as usize, c.j as usize);
        let ends = usize::from(sample[i]) + usize::from(sample[j]);
        if ends == 0 {
            continue;
        }
        if c.overlap >= 0.0 {
            touching += ends;
        }
        let r = packing.particles[i].radius.min(packing.particles[j].radius);
        let share = c.overlap / r;
        if share > max_share {
            max_share = share;
            max_overlap = c.overlap;
        }
        if share > OVERLAP_WARN_SHARE {
            large += 1;
        }
    }
    let porosity = 1.0 - sample_solid_fraction;
    Structure {
        porosity,
        void_ratio: porosity / (1.0 - porosity),
        touching_coordination: if n_sample > 0 {
            touching as f64 / n_sample as f64
        } else {
            f64::NAN
        },
        max_overlap_share: max_share,
        max_overlap_m: max_overlap,
        large_overlaps: large,
    }
}
