//! Packing statistics, for `frostdem stats PACKING [PACKING ...]`.
//!
//! [`packing_stats`] computes, for one packing file, a [`PackingStats`]: particle counts (total,
//! sample, plates), column height, solid fraction (overall, between the plates, and as a profile
//! along the height with exact sphere–slab volumes), coordination (mean, distribution, rattlers),
//! the fabric tensor of the contact normals and its anisotropy, and quantile summaries of the
//! radius, overlap, contact-force and coordination distributions. The caller may add further
//! distributions and scalars (for example contact conductances and the effective conductivity
//! from the solver) with [`PackingStats::add_distribution`] and [`PackingStats::add_scalar`].
//!
//! [`compare`] gives, for two packings, the difference of every scalar and a two-sample
//! Kolmogorov–Smirnov test of every distribution; [`render_text`] and [`render_markdown`] put
//! several packings side by side, one column each (with the comparison columns when there are
//! exactly two). `PackingStats` serialises with serde (for `--json`); the raw values of the
//! distributions are not serialised, only their summaries.
//!
//! # Definitions
//!
//! * **Plates.** A particle whose centre lies below `z_bottom_plate` belongs to the bottom plate,
//!   one whose centre lies above `z_top_plate` to the top plate; the others are the *sample*.
//!   Per-particle statistics (radius, coordination, rattlers) are over the sample; per-contact
//!   statistics (overlap, force, fabric) over the contacts with at least one sample particle.
//!   Coordination numbers count all contacts of a sample particle, plate particles included.
//! * **Solid fraction.** Volume of the spheres inside a height range divided by the volume of the
//!   container over that range. The container cross-section is the cylinder's (π R²) if the
//!   packing has one, else the box's (`box_size[0] · box_size[1]`). The overall range is the
//!   cylinder's `[z_min, z_max]`, or `[0, column_height]` without a cylinder; the sample range is
//!   `[z_bottom_plate, z_top_plate]`. Spheres are cut exactly by horizontal planes (spherical
//!   caps, V = π h² (3r − h) / 3); parts of spheres outside the cylinder wall radially are counted
//!   (the cut to the cylinder is by centre).
//! * **Rattlers.** Particles that carry no load: a sample particle with fewer than
//!   `rattler_threshold` (default 4 = d + 1 in three dimensions) contacts is removed, the
//!   contacts of the remaining ones are recounted, and so on until every remaining sample particle
//!   has at least the threshold (the iterative definition of, e.g., Agnolin & Roux 2007, Phys.
//!   Rev. E 76, 061302). Plate particles are held by the plates and never rattlers. The mean
//!   coordination without rattlers is 2 N_c / N over the remaining particles and the contacts
//!   among them (contacts with plate particles count once, for the sample particle).
//!   Walls are not particles: a particle held by the floor or the cylinder wall may be counted as
//!   a rattler.
//! * **Fabric.** F = ⟨n ⊗ n⟩ over contacts, n the unit branch vector (Oda 1982; Satake 1982),
//!   trace 1, eigenvalues F₁ ≥ F₂ ≥ F₃ (all 1/3 when isotropic). The anisotropy is the
//!   second-order coefficient of the contact-normal density E(n) = (1 + a_ij n_i n_j) / (4π),
//!   a_ij = (15/2) F'_ij with F' the deviator of F (Ouadfel & Rothenburg 2001, Mech. Mater. 33,
//!   201–221; Guo & Zhao 2013, Comput. Geotech. 47, 1–15): reported as a = a₁ − a₃ =
//!   (15/2)(F₁ − F₃), and as the invariant a_d = (15/2) √(3/2 F'_ij F'_ij). Both are 0 when
//!   isotropic and 15/2 for contacts all along one direction.
//! * **Quantiles** are of type 7 of Hyndman & Fan (1996) (linear interpolation between order
//!   statistics; the default of R and NumPy).

use frostdem_format::PackingFile;
use serde::Serialize;
use std::f64::consts::PI;
use std::fmt::Write as _;

mod structure;
pub use structure::{OVERLAP_WARN_SHARE, Structure, structure};

/// Parameters of the statistics.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StatsOptions {
    /// Height \[m\] below which particle centres belong to the bottom plate. Default 0.01 m.
    pub z_bottom_plate: f64,
    /// Height \[m\] above which particle centres belong to the top plate; `None` is
    /// `column_height − top_plate_gap`.
    pub z_top_plate: Option<f64>,
    /// Distance \[m\] of the top plate below the column top when `z_top_plate` is `None`.
    /// Default 0.02 m.
    pub top_plate_gap: f64,
    /// Number of slabs of the solid-fraction profile over the overall height range (used when
    /// `slab_thickness` is `None`). Default 20.
    pub slab_count: usize,
    /// Thickness \[m\] of the profile slabs, from the bottom of the range up (the last slab may be
    /// thinner); overrides `slab_count`.
    pub slab_thickness: Option<f64>,
    /// A sample particle with fewer contacts than this is a rattler candidate. Default 4.
    pub rattler_threshold: u32,
    /// Contacts with an overlap \[m\] below this are ignored (a file may list near contacts with a
    /// small gap, overlap < 0); `None` counts every contact of the file.
    pub min_overlap: Option<f64>,
    /// Thickness \[m\] of the slabs of the vertical network profiles (mean normal force,
    /// coordination and any profile added by the caller), from the bottom of the overall range
    /// up. Default 0.01 m.
    pub network_slab_thickness: f64,
}

impl Default for StatsOptions {
    fn default() -> StatsOptions {
        StatsOptions {
            z_bottom_plate: 0.01,
            z_top_plate: None,
            top_plate_gap: 0.02,
            slab_count: 20,
            slab_thickness: None,
            rattler_threshold: 4,
            min_overlap: None,
            network_slab_thickness: 0.01,
        }
    }
}

/// The most slabs a height profile may have (10⁵: 1 µm slabs over a 0.1 m column); a packing or
/// an option that would need more is refused with [`StatsError::TooManySlabs`] instead of
/// allocating without bound.
pub const MAX_PROFILE_SLABS: usize = 100_000;

/// An error computing statistics.
#[derive(Debug, thiserror::Error)]
pub enum StatsError {
    /// The top plate is not above the bottom plate.
    #[error("the top plate (z = {top} m) must be above the bottom plate (z = {bottom} m)")]
    PlatesOutOfOrder {
        /// Bottom plate height \[m\].
        bottom: f64,
        /// Top plate height \[m\].
        top: f64,
    },
    /// The container has no positive cross-section or height.
    #[error(
        "the container has cross-section {area} m² and height range [{z_min}, {z_max}] m: no volume"
    )]
    DegenerateContainer {
        /// Cross-section \[m²\].
        area: f64,
        /// Bottom of the height range \[m\].
        z_min: f64,
        /// Top of the height range \[m\].
        z_max: f64,
    },
    /// A profile would need more than [`MAX_PROFILE_SLABS`] slabs (a height range far larger
    /// than the slab thickness: a wrong unit or an implausible container).
    #[error(
        "the {profile} profile over z = [{z_min:e}, {z_max:e}] m in slabs of {thickness:e} m would need {count:e} slabs (at most {max}); check container.column_height and container.cylinder.z_min/z_max",
        max = MAX_PROFILE_SLABS
    )]
    TooManySlabs {
        /// Which profile (`solid fraction`, `network`).
        profile: &'static str,
        /// Bottom of the height range \[m\].
        z_min: f64,
        /// Top of the height range \[m\].
        z_max: f64,
        /// Slab thickness \[m\].
        thickness: f64,
        /// Slabs the range would need.
        count: f64,
    },
    /// An option is out of range.
    #[error("option `{option}`: {message}")]
    InvalidOption {
        /// The option's field name.
        option: &'static str,
        /// What is allowed.
        message: String,
    },
    /// A contact names a particle that does not exist.
    #[error("contact {index} ({i}, {j}) names a particle beyond the {count} particles")]
    ContactIndex {
        /// Position of the contact in the list.
        index: usize,
        /// First particle index.
        i: u32,
        /// Second particle index.
        j: u32,
        /// Number of particles.
        count: usize,
    },
}

// ---------------------------------------------------------------------------------------------
// Elementary statistics

/// Quantile summary of a set of values (non-finite values are dropped first). Every field but
/// `count` is NaN (JSON `null`) for an empty set. Units are those of the values.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Number of finite values.
    pub count: usize,
    /// Smallest value.
    pub min: f64,
    /// 5 % quantile (type 7).
    pub p05: f64,
    /// Median.
    pub median: f64,
    /// 95 % quantile (type 7).
    pub p95: f64,
    /// Largest value.
    pub max: f64,
    /// Arithmetic mean.
    pub mean: f64,
    /// Sample standard deviation (divisor n − 1; 0 for one value).
    pub std: f64,
}

/// The `q`-quantile (0 ≤ q ≤ 1) of values sorted in increasing order, by linear interpolation
/// between order statistics (type 7 of Hyndman & Fan 1996): h = (n − 1) q,
/// Q = x\[⌊h⌋\] + (h − ⌊h⌋)(x\[⌊h⌋ + 1\] − x\[⌊h⌋\]). NaN for an empty slice.
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * q.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

fn sorted_finite(values: &[f64]) -> Vec<f64> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v
}

/// The [`Summary`] of `values` (non-finite values are dropped).
pub fn summarize(values: &[f64]) -> Summary {
    let v = sorted_finite(values);
    let n = v.len();
    if n == 0 {
        let nan = f64::NAN;
        return Summary {
            count: 0,
            min: nan,
            p05: nan,
            median: nan,
            p95: nan,
            max: nan,
            mean: nan,
            std: nan,
        };
    }
    let mean = v.iter().sum::<f64>() / n as f64;
    let std = if n > 1 {
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    Summary {
        count: n,
        min: v[0],
        p05: quantile(&v, 0.05),
        median: quantile(&v, 0.5),
        p95: quantile(&v, 0.95),
        max: v[n - 1],
        mean,
        std,
    }
}

/// Result of a two-sample Kolmogorov–Smirnov test.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct KsTest {
    /// Size of the first sample (finite values).
    pub n1: usize,
    /// Size of the second sample (finite values).
    pub n2: usize,
    /// D = sup_x |F₁(x) − F₂(x)| of the empirical distribution functions, in \[0, 1\].
    pub d: f64,
    /// Asymptotic p-value Q_KS(λ), λ = (√nₑ + 0.12 + 0.11/√nₑ) D, nₑ = n₁n₂/(n₁ + n₂)
    /// (Stephens 1970; Numerical Recipes §14.3): the probability of a D at least this large if
    /// both samples come from one continuous distribution. Rough for nₑ < 4, and for
    /// discrete data (ties) conservative.
    pub p_value: f64,
}

/// The two-sample Kolmogorov–Smirnov test of `a` and `b` (non-finite values are dropped);
/// `None` if either sample is empty. Ties (within and across samples) are handled exactly:
/// both empirical distribution functions step at a shared value before they are compared.
pub fn ks_two_sample(a: &[f64], b: &[f64]) -> Option<KsTest> {
    let (a, b) = (sorted_finite(a), sorted_finite(b));
    let (n1, n2) = (a.len(), b.len());
    if n1 == 0 || n2 == 0 {
        return None;
    }
    let (mut i, mut j, mut d) = (0usize, 0usize, 0.0f64);
    while i < n1 && j < n2 {
        let v = a[i].min(b[j]);
        while i < n1 && a[i] <= v {
            i += 1;
        }
        while j < n2 && b[j] <= v {
            j += 1;
        }
        d = d.max((i as f64 / n1 as f64 - j as f64 / n2 as f64).abs());
    }
    let ne = (n1 as f64 * n2 as f64) / (n1 + n2) as f64;
    let sq = ne.sqrt();
    let p_value = kolmogorov_q((sq + 0.12 + 0.11 / sq) * d);
    Some(KsTest { n1, n2, d, p_value })
}

/// The Kolmogorov survival function Q_KS(λ) = P(K > λ) = 2 Σ_{j≥1} (−1)^{j−1} e^{−2j²λ²},
/// evaluated for λ < 1.18 by the equivalent fast-converging series
/// 1 − (√(2π)/λ) Σ_{j≥1} e^{−(2j−1)²π²/(8λ²)}. 1 for λ ≤ 0.
pub fn kolmogorov_q(lambda: f64) -> f64 {
    if lambda.is_nan() {
        return f64::NAN;
    }
    if lambda <= 0.0 {
        return 1.0;
    }
    if lambda < 1.18 {
        let y = (-PI * PI / (8.0 * lambda * lambda)).exp();
        let mut s = 0.0;
        for j in 1..=10 {
            let k = (2 * j - 1) as f64;
            s += y.powf(k * k);
        }
        (1.0 - (2.0 * PI).sqrt() / lambda * s).clamp(0.0, 1.0)
    } else {
        let mut s = 0.0;
        for j in 1..=100 {
            let jf = j as f64;
            let t = (-2.0 * jf * jf * lambda * lambda).exp();
            s += if j % 2 == 1 { t } else { -t };
            if t < 1e-17 {
                break;
            }
        }
        (2.0 * s).clamp(0.0, 1.0)
    }
}

// ---------------------------------------------------------------------------------------------
// Geometry

/// Volume \[m³\] of the part of a sphere (centre height `zc` \[m\], radius `r` \[m\]) below the
/// horizontal plane at height `z` \[m\]: the spherical cap π h² (3r − h) / 3 with
/// h = clamp(z − (zc − r), 0, 2r).
pub fn sphere_volume_below(zc: f64, r: f64, z: f64) -> f64 {
    let h = (z - (zc - r)).clamp(0.0, 2.0 * r);
    PI * h * h * (3.0 * r - h) / 3.0
}

/// Volume \[m³\] of the part of a sphere (centre height `zc`, radius `r`, \[m\]) between the heights
/// `z_lo` and `z_hi` \[m\] (0 if `z_hi ≤ z_lo`).
pub fn sphere_slab_volume(zc: f64, r: f64, z_lo: f64, z_hi: f64) -> f64 {
    if z_hi <= z_lo {
        return 0.0;
    }
    (sphere_volume_below(zc, r, z_hi) - sphere_volume_below(zc, r, z_lo)).max(0.0)
}

/// One slab of the solid-fraction profile.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Slab {
    /// Bottom of the slab \[m\].
    pub z_min: f64,
    /// Top of the slab \[m\].
    pub z_max: f64,
    /// Volume of the spheres inside the slab \[m³\].
    pub particle_volume: f64,
    /// Solid fraction of the slab \[−\]: `particle_volume / (cross_section · (z_max − z_min))`.
    pub solid_fraction: f64,
}

/// The solid-fraction profile of `packing` over `[z_min, z_max]` \[m\] in slabs of `thickness` \[m\]
/// (the last one may be thinner), for a container cross-section `area` \[m²\].
pub fn solid_fraction_profile(
    packing: &PackingFile,
    area: f64,
    z_min: f64,
    z_max: f64,
    thickness: f64,
) -> Vec<Slab> {
    if !(thickness > 0.0 && z_max > z_min && area > 0.0) {
        return Vec::new();
    }
    let n = (((z_max - z_min) / thickness) - 1e-9).ceil().max(1.0) as usize;
    let mut slabs: Vec<Slab> = (0..n)
        .map(|k| {
            let lo = z_min + k as f64 * thickness;
            let hi = if k + 1 == n {
                z_max
            } else {
                z_min + (k + 1) as f64 * thickness
            };
            Slab {
                z_min: lo,
                z_max: hi,
                particle_volume: 0.0,
                solid_fraction: 0.0,
            }
        })
        .collect();
    for p in &packing.particles {
        let (zc, r) = (p.center[2], p.radius);
        // Only the slabs the sphere reaches.
        let first = (((zc - r - z_min) / thickness).floor().max(0.0) as usize).min(n - 1);
        let last = (((zc + r - z_min) / thickness).floor().max(0.0) as usize).min(n - 1);
        for s in &mut slabs[first..=last] {
            s.particle_volume += sphere_slab_volume(zc, r, s.z_min, s.z_max);
        }
    }
    for s in &mut slabs {
        s.solid_fraction = s.particle_volume / (area * (s.z_max - s.z_min));
    }
    slabs
}

// ---------------------------------------------------------------------------------------------
// Vertical network profiles

/// One slab of the vertical profile of the contact network.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct NetworkSlab {
    /// Bottom of the slab \[m\].
    pub z_min: f64,
    /// Top of the slab \[m\].
    pub z_max: f64,
    /// Particles whose centre lies in the slab (`z_min ≤ z < z_max`; the top slab includes its top).
    pub particles: usize,
    /// Contacts whose midpoint (mean of the two centres' heights) lies in the slab.
    pub contacts: usize,
    /// Mean coordination \[−\] of the slab's particles: Σ contacts of each (all its contacts,
    /// wherever the partner is) / particles. NaN for an empty slab.
    pub mean_coordination: f64,
    /// Mean normal force \[N\] of the slab's contacts that carry a `normal_force` (a listed
    /// contact with force 0 counts as 0); NaN if none has one.
    pub mean_normal_force: f64,
}

/// The slab of `slabs` (consecutive, increasing) holding height `z`, or `None` outside.
fn slab_index(slabs: &[NetworkSlab], z: f64) -> Option<usize> {
    let (first, last) = (slabs.first()?, slabs.last()?);
    if !(z >= first.z_min && z <= last.z_max) {
        return None;
    }
    let t = first.z_max - first.z_min;
    let k = ((z - first.z_min) / t).floor() as usize;
    Some(k.min(slabs.len() - 1))
}

/// The vertical profile of the contact network of `packing` over `[z_min, z_max]` \[m\] in slabs
/// of `thickness` \[m\] (the last one may be thinner): per slab the particles (by centre), the
/// contacts (by midpoint), the mean coordination and the mean normal force. Contacts with an
/// overlap below `min_overlap` \[m\] are ignored (`None`: all). Empty for a degenerate range.
pub fn network_profile(
    packing: &PackingFile,
    z_min: f64,
    z_max: f64,
    thickness: f64,
    min_overlap: Option<f64>,
) -> Vec<NetworkSlab> {
    if !(thickness > 0.0 && z_max > z_min) {
        return Vec::new();
    }
    let n = (((z_max - z_min) / thickness) - 1e-9).ceil().max(1.0) as usize;
    let mut slabs: Vec<NetworkSlab> = (0..n)
        .map(|k| NetworkSlab {
            z_min: z_min + k as f64 * thickness,
            z_max: if k + 1 == n {
                z_max
            } else {
                z_min + (k + 1) as f64 * thickness
            },
            particles: 0,
            contacts: 0,
            mean_coordination: 0.0,
            mean_normal_force: 0.0,
        })
        .collect();
    let z = coordination_numbers(packing, min_overlap);
    let mut z_sum = vec![0u64; n];
    for (p, &zk) in packing.particles.iter().zip(&z) {
        if let Some(k) = slab_index(&slabs, p.center[2]) {
            slabs[k].particles += 1;
            z_sum[k] += zk as u64;
        }
    }
    let mut f_sum = vec![0.0; n];
    let mut f_count = vec![0usize; n];
    for c in packing.contacts.iter().filter(|c| counted(c, min_overlap)) {
        let (a, b) = (
            &packing.particles[c.i as usize],
            &packing.particles[c.j as usize],
        );
        if let Some(k) = slab_index(&slabs, 0.5 * (a.center[2] + b.center[2])) {
            slabs[k].contacts += 1;
            if let Some(f) = c.normal_force {
                f_sum[k] += f;
                f_count[k] += 1;
            }
        }
    }
    for (k, s) in slabs.iter_mut().enumerate() {
        s.mean_coordination = if s.particles > 0 {
            z_sum[k] as f64 / s.particles as f64
        } else {
            f64::NAN
        };
        s.mean_normal_force = if f_count[k] > 0 {
            f_sum[k] / f_count[k] as f64
        } else {
            f64::NAN
        };
    }
    slabs
}

/// Per slab of `slabs`, the mean of `values` (one per contact of `packing`, in its order; NaN
/// entries are skipped) over the contacts whose midpoint lies in the slab; NaN for a slab
/// without values. For per-contact quantities of the caller, e.g. contact radii.
pub fn contact_slab_means(
    packing: &PackingFile,
    slabs: &[NetworkSlab],
    values: &[f64],
) -> Vec<f64> {
    let mut sum = vec![0.0; slabs.len()];
    let mut count = vec![0usize; slabs.len()];
    for (c, &v) in packing.contacts.iter().zip(values) {
        if !v.is_finite() {
            continue;
        }
        let (a, b) = (
            &packing.particles[c.i as usize],
            &packing.particles[c.j as usize],
        );
        if let Some(k) = slab_index(slabs, 0.5 * (a.center[2] + b.center[2])) {
            sum[k] += v;
            count[k] += 1;
        }
    }
    sum.iter()
        .zip(&count)
        .map(|(s, &c)| if c > 0 { s / c as f64 } else { f64::NAN })
        .collect()
}

/// A vertical profile added by the caller: one value per slab of [`PackingStats::network_profile`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Profile {
    /// Name, snake_case (for example `"contact_radius"`).
    pub name: String,
    /// Unit (for example `"m"`, `"W/(m K)"`).
    pub unit: String,
    /// One value per slab (NaN where undefined).
    pub values: Vec<f64>,
}

/// Deviation of a profile from its mean: `(min/mean − 1, max/mean − 1)` over the finite values
/// (the mean is the arithmetic mean of the slab values); NaN if there is none.
pub fn profile_spread(values: &[f64]) -> (f64, f64) {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (lo / mean - 1.0, hi / mean - 1.0)
}

// ---------------------------------------------------------------------------------------------
// Contacts

fn counted(c: &frostdem_format::Contact, min_overlap: Option<f64>) -> bool {
    min_overlap.is_none_or(|m| c.overlap >= m)
}

/// Number of contacts of each particle, counting only contacts with overlap ≥ `min_overlap` \[m\]
/// (all with `None`). Contacts naming missing particles are skipped.
pub fn coordination_numbers(packing: &PackingFile, min_overlap: Option<f64>) -> Vec<u32> {
    let n = packing.particles.len();
    let mut z = vec![0u32; n];
    for c in packing.contacts.iter().filter(|c| counted(c, min_overlap)) {
        let (i, j) = (c.i as usize, c.j as usize);
        if i < n && j < n {
            z[i] += 1;
            z[j] += 1;
        }
    }
    z
}

/// Rattler flags by the iterative definition (see the module documentation): a particle with
/// `candidate[k]` true and fewer than `threshold` contacts among the non-rattlers becomes a
/// rattler, until none is left. Particles with `candidate[k]` false (plate particles) never are.
/// `contacts` are pairs of particle indices (< `candidate.len()`).
pub fn rattlers(candidate: &[bool], contacts: &[(usize, usize)], threshold: u32) -> Vec<bool> {
    let n = candidate.len();
    let mut z = vec![0u32; n];
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); n];
    for &(i, j) in contacts {
        z[i] += 1;
        z[j] += 1;
        adj[i].push(j);
        adj[j].push(i);
    }
    let mut rattler = vec![false; n];
    let mut stack: Vec<usize> = (0..n)
        .filter(|&k| candidate[k] && z[k] < threshold)
        .collect();
    for &k in &stack {
        rattler[k] = true;
    }
    while let Some(k) = stack.pop() {
        for &m in &adj[k] {
            z[m] -= 1;
            if candidate[m] && !rattler[m] && z[m] < threshold {
                rattler[m] = true;
                stack.push(m);
            }
        }
    }
    rattler
}

/// Coordination statistics of the sample particles.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Coordination {
    /// Mean number of contacts per sample particle \[−\].
    pub mean: f64,
    /// Mean coordination of the non-rattler sample particles, counting only contacts with
    /// non-rattlers \[−\] (NaN if all are rattlers).
    pub mean_without_rattlers: f64,
    /// The threshold of the rattler definition (contacts).
    pub rattler_threshold: u32,
    /// Number of rattlers (iterative definition).
    pub rattler_count: usize,
    /// Rattlers / sample particles \[−\].
    pub rattler_fraction: f64,
    /// Sample particles with fewer than `rattler_threshold` contacts, in one pass (no recounting).
    pub under_coordinated_count: usize,
    /// `histogram[k]` = number of sample particles with exactly k contacts.
    pub histogram: Vec<usize>,
}

/// The fabric of the contact normals (see the module documentation).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Fabric {
    /// Number of contacts used (non-zero branch vectors).
    pub contact_count: usize,
    /// F = ⟨n ⊗ n⟩ \[−\], symmetric, trace 1; index 2 is vertical.
    pub tensor: [[f64; 3]; 3],
    /// Eigenvalues F₁ ≥ F₂ ≥ F₃ \[−\].
    pub eigenvalues: [f64; 3],
    /// Unit eigenvector of F₁ (sign chosen with z ≥ 0) \[−\].
    pub major_direction: [f64; 3],
    /// Vertical component F_zz \[−\] (1/3 isotropic, 1 all vertical, 0 all horizontal).
    pub f_zz: f64,
    /// a = (15/2)(F₁ − F₃) \[−\].
    pub anisotropy: f64,
    /// a_d = (15/2) √(3/2 F'_ij F'_ij) \[−\], F' the deviator of F.
    pub deviatoric_anisotropy: f64,
}

/// Eigenvalues of a symmetric 3 × 3 matrix, in decreasing order (trigonometric closed form,
/// Smith 1961).
pub fn symmetric_eigenvalues(a: &[[f64; 3]; 3]) -> [f64; 3] {
    let p1 = a[0][1].powi(2) + a[0][2].powi(2) + a[1][2].powi(2);
    let q = (a[0][0] + a[1][1] + a[2][2]) / 3.0;
    let p2 = (a[0][0] - q).powi(2) + (a[1][1] - q).powi(2) + (a[2][2] - q).powi(2) + 2.0 * p1;
    let scale = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    if p2 <= (1e-30 * scale).powi(2) || p1 <= 1e-300 {
        let mut e = [a[0][0], a[1][1], a[2][2]];
        e.sort_by(|x, y| y.total_cmp(x));
        return e;
    }
    let p = (p2 / 6.0).sqrt();
    let mut b = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            b[i][j] = (a[i][j] - if i == j { q } else { 0.0 }) / p;
        }
    }
    let det = b[0][0] * (b[1][1] * b[2][2] - b[1][2] * b[2][1])
        - b[0][1] * (b[1][0] * b[2][2] - b[1][2] * b[2][0])
        + b[0][2] * (b[1][0] * b[2][1] - b[1][1] * b[2][0]);
    let phi = (det / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
    let e1 = q + 2.0 * p * phi.cos();
    let e3 = q + 2.0 * p * (phi + 2.0 * PI / 3.0).cos();
    let e2 = 3.0 * q - e1 - e3;
    let mut e = [e1, e2, e3];
    e.sort_by(|x, y| y.total_cmp(x));
    e
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Unit eigenvector of symmetric `a` for eigenvalue `e` (the largest cross product of two rows
/// of A − eI); for a repeated eigenvalue any vector of its space.
fn eigenvector(a: &[[f64; 3]; 3], e: f64) -> [f64; 3] {
    let rows: Vec<[f64; 3]> = (0..3)
        .map(|i| {
            [
                a[i][0] - if i == 0 { e } else { 0.0 },
                a[i][1] - if i == 1 { e } else { 0.0 },
                a[i][2] - if i == 2 { e } else { 0.0 },
            ]
        })
        .collect();
    let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let mut best = [0.0; 3];
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        let c = cross(rows[i], rows[j]);
        if norm(c) > norm(best) {
            best = c;
        }
    }
    if norm(best) < 1e-12 {
        // A − eI has rank ≤ 1: any vector orthogonal to its non-zero row, or any vector.
        let r = rows
            .iter()
            .copied()
            .max_by(|x, y| norm(*x).total_cmp(&norm(*y)))
            .unwrap_or([0.0; 3]);
        if norm(r) < 1e-12 {
            return [0.0, 0.0, 1.0];
        }
        let t = if r[0].abs() < 0.9 * norm(r) {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        best = cross(r, t);
    }
    let n = norm(best);
    let mut v = [best[0] / n, best[1] / n, best[2] / n];
    if v[2] < 0.0 || (v[2] == 0.0 && (v[1] < 0.0 || (v[1] == 0.0 && v[0] < 0.0))) {
        v = [-v[0], -v[1], -v[2]];
    }
    v
}

/// The fabric of a set of contact branch vectors \[m\] (any length; zero vectors are skipped);
/// `None` if no vector is usable.
pub fn fabric(branches: impl IntoIterator<Item = [f64; 3]>) -> Option<Fabric> {
    let mut t = [[0.0f64; 3]; 3];
    let mut count = 0usize;
    for b in branches {
        let len = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
        if !(len > 0.0 && len.is_finite()) {
            continue;
        }
        let n = [b[0] / len, b[1] / len, b[2] / len];
        for i in 0..3 {
            for j in 0..3 {
                t[i][j] += n[i] * n[j];
            }
        }
        count += 1;
    }
    if count == 0 {
        return None;
    }
    for row in &mut t {
        for v in row.iter_mut() {
            *v /= count as f64;
        }
    }
    let e = symmetric_eigenvalues(&t);
    let tr = t[0][0] + t[1][1] + t[2][2];
    let mut dev2 = 0.0;
    for (i, row) in t.iter().enumerate() {
        for (j, v) in row.iter().enumerate() {
            let d = v - if i == j { tr / 3.0 } else { 0.0 };
            dev2 += d * d;
        }
    }
    Some(Fabric {
        contact_count: count,
        tensor: t,
        eigenvalues: e,
        major_direction: eigenvector(&t, e[0]),
        f_zz: t[2][2],
        anisotropy: 7.5 * (e[0] - e[2]),
        deviatoric_anisotropy: 7.5 * (1.5 * dev2).sqrt(),
    })
}

// ---------------------------------------------------------------------------------------------
// Packing statistics

/// A distribution: its name, unit, summary and (not serialised) values.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Distribution {
    /// Name, snake_case (for example `"radius"`, `"contact_conductance"`).
    pub name: String,
    /// Unit of the values (for example `"m"`, `"W/K"`, `"-"`).
    pub unit: String,
    /// Quantile summary.
    pub summary: Summary,
    /// The values (for the Kolmogorov–Smirnov comparison; not serialised).
    #[serde(skip)]
    pub values: Vec<f64>,
}

impl Distribution {
    /// A distribution of `values` (its summary computed here).
    pub fn new(name: impl Into<String>, unit: impl Into<String>, values: Vec<f64>) -> Distribution {
        Distribution {
            name: name.into(),
            unit: unit.into(),
            summary: summarize(&values),
            values,
        }
    }
}

/// A named scalar with its unit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scalar {
    /// Name, snake_case (for example `"effective_conductivity"`).
    pub name: String,
    /// Unit (for example `"W/(m K)"`, `"-"`).
    pub unit: String,
    /// The value.
    pub value: f64,
}

/// The statistics of one packing (see the module documentation for the definitions).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PackingStats {
    /// Label of the packing (for example its file name), the column heading in tables.
    pub name: String,
    /// All particles.
    pub particle_count: usize,
    /// Particles between the plates (the sample).
    pub sample_count: usize,
    /// Particles of the bottom plate (centre below `z_bottom_plate`).
    pub bottom_plate_count: usize,
    /// Particles of the top plate (centre above `z_top_plate`).
    pub top_plate_count: usize,
    /// Contacts counted (all, after `min_overlap`).
    pub contact_count: usize,
    /// Contacts with at least one sample particle.
    pub sample_contact_count: usize,
    /// Height of the column \[m\] (from the container).
    pub column_height: f64,
    /// Bottom plate height \[m\].
    pub z_bottom_plate: f64,
    /// Top plate height \[m\].
    pub z_top_plate: f64,
    /// Bottom of the overall height range \[m\].
    pub z_min: f64,
    /// Top of the overall height range \[m\].
    pub z_max: f64,
    /// Container cross-section \[m²\].
    pub cross_section: f64,
    /// Container volume over the overall height range \[m³\].
    pub reference_volume: f64,
    /// Volume of the spheres inside the overall height range \[m³\].
    pub particle_volume: f64,
    /// Overall solid fraction \[−\].
    pub solid_fraction: f64,
    /// Solid fraction between the plates \[−\].
    pub sample_solid_fraction: f64,
    /// Solid-fraction profile along the height, over the overall range.
    pub profile: Vec<Slab>,
    /// Vertical profile of the contact network (slabs of `network_slab_thickness` over the
    /// overall range): particles, contacts, mean coordination, mean normal force.
    pub network_profile: Vec<NetworkSlab>,
    /// Further vertical profiles added by the caller (one value per slab of `network_profile`).
    pub extra_profiles: Vec<Profile>,
    /// Coordination of the sample particles.
    pub coordination: Coordination,
    /// Fabric of the sample contacts (`None` without contacts).
    pub fabric: Option<Fabric>,
    /// Distributions: `radius` \[m\] and `coordination` \[−\] of the sample particles, `overlap` \[m\]
    /// of the sample contacts, `normal_force` \[N\] where the file has forces, then any added.
    pub distributions: Vec<Distribution>,
    /// Further scalars added by the caller.
    pub extra_scalars: Vec<Scalar>,
}

impl PackingStats {
    /// Adds a distribution (for example `("contact_conductance", "W/K", values)` from the
    /// solver); a distribution of the same name is replaced.
    pub fn add_distribution(
        &mut self,
        name: impl Into<String>,
        unit: impl Into<String>,
        values: Vec<f64>,
    ) {
        let d = Distribution::new(name, unit, values);
        match self.distributions.iter_mut().find(|x| x.name == d.name) {
            Some(slot) => *slot = d,
            None => self.distributions.push(d),
        }
    }

    /// Adds a scalar (for example `("effective_conductivity", "W/(m K)", k)`); a scalar of the
    /// same name is replaced.
    pub fn add_scalar(&mut self, name: impl Into<String>, unit: impl Into<String>, value: f64) {
        let s = Scalar {
            name: name.into(),
            unit: unit.into(),
            value,
        };
        match self.extra_scalars.iter_mut().find(|x| x.name == s.name) {
            Some(slot) => *slot = s,
            None => self.extra_scalars.push(s),
        }
    }

    /// Adds a vertical profile, one value per slab of [`Self::network_profile`] (for example
    /// `("contact_radius", "m", values)`); a profile of the same name is replaced.
    pub fn add_profile(
        &mut self,
        name: impl Into<String>,
        unit: impl Into<String>,
        values: Vec<f64>,
    ) {
        let p = Profile {
            name: name.into(),
            unit: unit.into(),
            values,
        };
        match self.extra_profiles.iter_mut().find(|x| x.name == p.name) {
            Some(slot) => *slot = p,
            None => self.extra_profiles.push(p),
        }
    }

    /// Every vertical network profile as `(name, unit, values per slab)`: `normal_force_mean`
    /// \[N\], `coordination_mean` \[−\], then the added ones.
    pub fn network_profiles(&self) -> Vec<(String, String, Vec<f64>)> {
        let mut v = vec![
            (
                "normal_force_mean".to_string(),
                "N".to_string(),
                self.network_profile
                    .iter()
                    .map(|s| s.mean_normal_force)
                    .collect(),
            ),
            (
                "coordination_mean".to_string(),
                "-".to_string(),
                self.network_profile
                    .iter()
                    .map(|s| s.mean_coordination)
                    .collect(),
            ),
        ];
        v.extend(
            self.extra_profiles
                .iter()
                .map(|p| (p.name.clone(), p.unit.clone(), p.values.clone())),
        );
        v
    }

    /// The distribution named `name`, if any.
    pub fn distribution(&self, name: &str) -> Option<&Distribution> {
        self.distributions.iter().find(|d| d.name == name)
    }

    /// Every scalar of the statistics as `(name, unit, value)`, in table order (counts as
    /// floats). Distribution summaries and the profile are not included.
    pub fn scalars(&self) -> Vec<Scalar> {
        let s = |name: &str, unit: &str, value: f64| Scalar {
            name: name.into(),
            unit: unit.into(),
            value,
        };
        let mut v = vec![
            s("particle_count", "-", self.particle_count as f64),
            s("sample_count", "-", self.sample_count as f64),
            s("bottom_plate_count", "-", self.bottom_plate_count as f64),
            s("top_plate_count", "-", self.top_plate_count as f64),
            s("contact_count", "-", self.contact_count as f64),
            s(
                "sample_contact_count",
                "-",
                self.sample_contact_count as f64,
            ),
            s("column_height", "m", self.column_height),
            s("z_bottom_plate", "m", self.z_bottom_plate),
            s("z_top_plate", "m", self.z_top_plate),
            s("solid_fraction", "-", self.solid_fraction),
            s("sample_solid_fraction", "-", self.sample_solid_fraction),
            s("coordination_mean", "-", self.coordination.mean),
            s(
                "coordination_mean_without_rattlers",
                "-",
                self.coordination.mean_without_rattlers,
            ),
            s("rattler_count", "-", self.coordination.rattler_count as f64),
            s("rattler_fraction", "-", self.coordination.rattler_fraction),
            s(
                "under_coordinated_count",
                "-",
                self.coordination.under_coordinated_count as f64,
            ),
        ];
        if let Some(f) = &self.fabric {
            v.extend([
                s("fabric_f1", "-", f.eigenvalues[0]),
                s("fabric_f2", "-", f.eigenvalues[1]),
                s("fabric_f3", "-", f.eigenvalues[2]),
                s("fabric_fzz", "-", f.f_zz),
                s("fabric_anisotropy", "-", f.anisotropy),
                s("fabric_deviatoric_anisotropy", "-", f.deviatoric_anisotropy),
            ]);
        }
        v.extend(self.extra_scalars.iter().cloned());
        v
    }
}

/// Computes the statistics of `packing`, labelled `name` (see the module documentation).
pub fn packing_stats(
    name: &str,
    packing: &PackingFile,
    opt: &StatsOptions,
) -> Result<PackingStats, StatsError> {
    let n = packing.particles.len();
    for (index, c) in packing.contacts.iter().enumerate() {
        if c.i as usize >= n || c.j as usize >= n {
            return Err(StatsError::ContactIndex {
                index,
                i: c.i,
                j: c.j,
                count: n,
            });
        }
    }
    let cont = &packing.container;
    let column_height = cont.column_height;
    let z_bottom_plate = opt.z_bottom_plate;
    let z_top_plate = opt.z_top_plate.unwrap_or(column_height - opt.top_plate_gap);
    if !(z_bottom_plate.is_finite() && z_top_plate.is_finite() && z_top_plate > z_bottom_plate) {
        return Err(StatsError::PlatesOutOfOrder {
            bottom: z_bottom_plate,
            top: z_top_plate,
        });
    }
    if opt.slab_thickness.is_none() && opt.slab_count == 0 {
        return Err(StatsError::InvalidOption {
            option: "slab_count",
            message: "must be at least 1".into(),
        });
    }
    if let Some(t) = opt.slab_thickness
        && !(t > 0.0 && t.is_finite())
    {
        return Err(StatsError::InvalidOption {
            option: "slab_thickness",
            message: format!("must be > 0 m, got {t}"),
        });
    }
    let (area, z_min, z_max) = match &cont.cylinder {
        Some(c) => (PI * c.radius * c.radius, c.z_min, c.z_max),
        None => (cont.box_size[0] * cont.box_size[1], 0.0, column_height),
    };
    if !(area > 0.0 && area.is_finite() && z_max > z_min && z_min.is_finite() && z_max.is_finite())
    {
        return Err(StatsError::DegenerateContainer { area, z_min, z_max });
    }

    // Plates and sample.
    let zc: Vec<f64> = packing.particles.iter().map(|p| p.center[2]).collect();
    let in_sample: Vec<bool> = zc
        .iter()
        .map(|&z| z >= z_bottom_plate && z <= z_top_plate)
        .collect();
    let bottom_plate_count = zc.iter().filter(|&&z| z < z_bottom_plate).count();
    let top_plate_count = zc.iter().filter(|&&z| z > z_top_plate).count();
    let sample_count = in_sample.iter().filter(|&&s| s).count();

    // Solid fraction.
    let volume_in = |lo: f64, hi: f64| -> f64 {
        packing
            .particles
            .iter()
            .map(|p| sphere_slab_volume(p.center[2], p.radius, lo, hi))
            .sum()
    };
    let reference_volume = area * (z_max - z_min);
    let particle_volume = volume_in(z_min, z_max);
    let sample_solid_fraction =
        volume_in(z_bottom_plate, z_top_plate) / (area * (z_top_plate - z_bottom_plate));
    let thickness = opt
        .slab_thickness
        .unwrap_or((z_max - z_min) / opt.slab_count as f64);
    if !(opt.network_slab_thickness > 0.0 && opt.network_slab_thickness.is_finite()) {
        return Err(StatsError::InvalidOption {
            option: "network_slab_thickness",
            message: format!("must be > 0 m, got {}", opt.network_slab_thickness),
        });
    }
    for (profile, t) in [
        ("solid fraction", thickness),
        ("network", opt.network_slab_thickness),
    ] {
        let count = (z_max - z_min) / t;
        if count.is_nan() || count > MAX_PROFILE_SLABS as f64 {
            return Err(StatsError::TooManySlabs {
                profile,
                z_min,
                z_max,
                thickness: t,
                count,
            });
        }
    }
    let profile = solid_fraction_profile(packing, area, z_min, z_max, thickness);
    let network_profile = network_profile(
        packing,
        z_min,
        z_max,
        opt.network_slab_thickness,
        opt.min_overlap,
    );

    // Contacts and coordination.
    let contacts: Vec<&frostdem_format::Contact> = packing
        .contacts
        .iter()
        .filter(|c| counted(c, opt.min_overlap))
        .collect();
    let sample_contacts: Vec<&&frostdem_format::Contact> = contacts
        .iter()
        .filter(|c| in_sample[c.i as usize] || in_sample[c.j as usize])
        .collect();
    let z_all = coordination_numbers(packing, opt.min_overlap);
    let z_sample: Vec<u32> = (0..n).filter(|&k| in_sample[k]).map(|k| z_all[k]).collect();
    let pairs: Vec<(usize, usize)> = contacts
        .iter()
        .map(|c| (c.i as usize, c.j as usize))
        .collect();
    let rattler = rattlers(&in_sample, &pairs, opt.rattler_threshold);
    let rattler_count = (0..n).filter(|&k| in_sample[k] && rattler[k]).count();
    let backbone_contacts: usize = pairs
        .iter()
        .filter(|&&(i, j)| !rattler[i] && !rattler[j])
        .map(|&(i, j)| usize::from(in_sample[i]) + usize::from(in_sample[j]))
        .sum();
    let backbone = sample_count - rattler_count;
    let mut histogram = vec![0usize; z_sample.iter().copied().max().map_or(0, |m| m as usize + 1)];
    for &z in &z_sample {
        histogram[z as usize] += 1;
    }
    let coordination = Coordination {
        mean: if sample_count > 0 {
            z_sample.iter().map(|&z| z as f64).sum::<f64>() / sample_count as f64
        } else {
            f64::NAN
        },
        mean_without_rattlers: if backbone > 0 {
            backbone_contacts as f64 / backbone as f64
        } else {
            f64::NAN
        },
        rattler_threshold: opt.rattler_threshold,
        rattler_count,
        rattler_fraction: if sample_count > 0 {
            rattler_count as f64 / sample_count as f64
        } else {
            f64::NAN
        },
        under_coordinated_count: z_sample
            .iter()
            .filter(|&&z| z < opt.rattler_threshold)
            .count(),
        histogram,
    };
    let fabric = fabric(sample_contacts.iter().map(|c| c.branch));

    let mut distributions = vec![
        Distribution::new(
            "radius",
            "m",
            packing
                .particles
                .iter()
                .zip(&in_sample)
                .filter(|(_, s)| **s)
                .map(|(p, _)| p.radius)
                .collect(),
        ),
        Distribution::new(
            "coordination",
            "-",
            z_sample.iter().map(|&z| z as f64).collect(),
        ),
        Distribution::new(
            "overlap",
            "m",
            sample_contacts.iter().map(|c| c.overlap).collect(),
        ),
    ];
    let forces: Vec<f64> = sample_contacts
        .iter()
        .filter_map(|c| c.normal_force)
        .collect();
    if !forces.is_empty() {
        distributions.push(Distribution::new("normal_force", "N", forces));
    }

    Ok(PackingStats {
        name: name.to_string(),
        particle_count: n,
        sample_count,
        bottom_plate_count,
        top_plate_count,
        contact_count: contacts.len(),
        sample_contact_count: sample_contacts.len(),
        column_height,
        z_bottom_plate,
        z_top_plate,
        z_min,
        z_max,
        cross_section: area,
        reference_volume,
        particle_volume,
        solid_fraction: particle_volume / reference_volume,
        sample_solid_fraction,
        profile,
        network_profile,
        extra_profiles: Vec::new(),
        coordination,
        fabric,
        distributions,
        extra_scalars: Vec::new(),
    })
}

// ---------------------------------------------------------------------------------------------
// Comparison

/// One scalar of two packings and its difference.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScalarDiff {
    /// Name of the scalar.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Value for the first packing (NaN if it lacks the scalar).
    pub a: f64,
    /// Value for the second packing (NaN if it lacks the scalar).
    pub b: f64,
    /// `b − a`.
    pub diff: f64,
}

/// One distribution of two packings compared.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DistributionDiff {
    /// Name of the distribution.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Difference of the medians, b − a.
    pub median_diff: f64,
    /// Difference of the means, b − a.
    pub mean_diff: f64,
    /// The Kolmogorov–Smirnov test; `None` if either side is empty or missing.
    pub ks: Option<KsTest>,
}

/// Two packings compared: every scalar's difference and every distribution's KS test.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// Name of the first packing.
    pub a: String,
    /// Name of the second packing.
    pub b: String,
    /// Scalars present in either packing, in table order.
    pub scalars: Vec<ScalarDiff>,
    /// Distributions present in either packing.
    pub distributions: Vec<DistributionDiff>,
}

/// Compares two packings' statistics (`b − a`).
pub fn compare(a: &PackingStats, b: &PackingStats) -> Comparison {
    let (sa, sb) = (a.scalars(), b.scalars());
    let mut names: Vec<(String, String)> = sa
        .iter()
        .map(|s| (s.name.clone(), s.unit.clone()))
        .collect();
    for s in &sb {
        if !names.iter().any(|(n, _)| *n == s.name) {
            names.push((s.name.clone(), s.unit.clone()));
        }
    }
    let get = |v: &[Scalar], n: &str| v.iter().find(|s| s.name == n).map_or(f64::NAN, |s| s.value);
    let scalars = names
        .into_iter()
        .map(|(name, unit)| {
            let (x, y) = (get(&sa, &name), get(&sb, &name));
            ScalarDiff {
                name,
                unit,
                a: x,
                b: y,
                diff: y - x,
            }
        })
        .collect();
    let mut dnames: Vec<(String, String)> = a
        .distributions
        .iter()
        .map(|d| (d.name.clone(), d.unit.clone()))
        .collect();
    for d in &b.distributions {
        if !dnames.iter().any(|(n, _)| *n == d.name) {
            dnames.push((d.name.clone(), d.unit.clone()));
        }
    }
    let distributions = dnames
        .into_iter()
        .map(|(name, unit)| {
            let (da, db) = (a.distribution(&name), b.distribution(&name));
            let ks = match (da, db) {
                (Some(x), Some(y)) => ks_two_sample(&x.values, &y.values),
                _ => None,
            };
            let med = |d: Option<&Distribution>| d.map_or(f64::NAN, |d| d.summary.median);
            let mean = |d: Option<&Distribution>| d.map_or(f64::NAN, |d| d.summary.mean);
            DistributionDiff {
                median_diff: med(db) - med(da),
                mean_diff: mean(db) - mean(da),
                name,
                unit,
                ks,
            }
        })
        .collect();
    Comparison {
        a: a.name.clone(),
        b: b.name.clone(),
        scalars,
        distributions,
    }
}

// ---------------------------------------------------------------------------------------------
// Tables

/// A number with 4 significant digits (integers in full), "—" for NaN.
pub fn format_number(v: f64) -> String {
    if v.is_nan() {
        return "—".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf".into() } else { "-inf".into() };
    }
    if v == v.trunc() && v.abs() < 1e9 {
        return format!("{}", v as i64);
    }
    let a = v.abs();
    if (1e-3..1e6).contains(&a) {
        let decimals = (3 - a.log10().floor() as i64).max(0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{v:.3e}")
    }
}

struct Table {
    header: Vec<String>,
    /// `None` rows are section rules; `Some(cells)` data rows.
    rows: Vec<(bool, Vec<String>)>,
}

fn label(name: &str, unit: &str) -> String {
    if unit == "-" || unit.is_empty() {
        name.to_string()
    } else {
        format!("{name} [{unit}]")
    }
}

fn build_table(stats: &[PackingStats]) -> Table {
    let two = stats.len() == 2;
    let cmp = two.then(|| compare(&stats[0], &stats[1]));
    let mut header = vec!["quantity".to_string()];
    if two {
        header.push(format!("A: {}", stats[0].name));
        header.push(format!("B: {}", stats[1].name));
    } else {
        header.extend(stats.iter().map(|s| s.name.clone()));
    }
    if two {
        header.push("B − A".into());
        header.push("KS D".into());
        header.push("KS p".into());
    }
    let width = header.len();
    let mut rows: Vec<(bool, Vec<String>)> = Vec::new();
    let section = |rows: &mut Vec<(bool, Vec<String>)>, title: &str| {
        let mut r = vec![title.to_string()];
        r.resize(width, String::new());
        rows.push((true, r));
    };
    let get_scalar = |s: &PackingStats, name: &str| {
        s.scalars()
            .into_iter()
            .find(|x| x.name == name)
            .map(|x| x.value)
    };
    let push_scalar = |rows: &mut Vec<(bool, Vec<String>)>, name: &str, unit: &str, key: &str| {
        let vals: Vec<f64> = stats
            .iter()
            .map(|s| get_scalar(s, key).unwrap_or(f64::NAN))
            .collect();
        let mut r = vec![label(name, unit)];
        r.extend(vals.iter().map(|v| format_number(*v)));
        if two {
            r.push(format_number(vals[1] - vals[0]));
            r.push(String::new());
            r.push(String::new());
        }
        rows.push((false, r));
    };
    section(&mut rows, "particles");
    for (name, key) in [
        ("total", "particle_count"),
        ("sample", "sample_count"),
        ("bottom plate", "bottom_plate_count"),
        ("top plate", "top_plate_count"),
        ("contacts", "contact_count"),
        ("sample contacts", "sample_contact_count"),
    ] {
        push_scalar(&mut rows, name, "-", key);
    }
    section(&mut rows, "geometry");
    push_scalar(&mut rows, "column height", "m", "column_height");
    push_scalar(&mut rows, "bottom plate z", "m", "z_bottom_plate");
    push_scalar(&mut rows, "top plate z", "m", "z_top_plate");
    section(&mut rows, "solid fraction");
    push_scalar(&mut rows, "overall", "-", "solid_fraction");
    push_scalar(
        &mut rows,
        "sample (between plates)",
        "-",
        "sample_solid_fraction",
    );
    section(&mut rows, "coordination (sample)");
    push_scalar(
        &mut rows,
        "mean Z (all contacts, gaps ≤ tolerance)",
        "-",
        "coordination_mean",
    );
    push_scalar(
        &mut rows,
        "mean Z without rattlers",
        "-",
        "coordination_mean_without_rattlers",
    );
    push_scalar(&mut rows, "rattlers", "-", "rattler_count");
    push_scalar(&mut rows, "rattler fraction", "-", "rattler_fraction");
    push_scalar(
        &mut rows,
        "under-coordinated (one pass)",
        "-",
        "under_coordinated_count",
    );
    let zmax = stats
        .iter()
        .map(|s| s.coordination.histogram.len())
        .max()
        .unwrap_or(0);
    for k in 0..zmax {
        let vals: Vec<f64> = stats
            .iter()
            .map(|s| {
                let n = s.sample_count.max(1) as f64;
                s.coordination.histogram.get(k).copied().unwrap_or(0) as f64 / n
            })
            .collect();
        let mut r = vec![format!("fraction with Z = {k}")];
        r.extend(vals.iter().map(|v| format_number(*v)));
        if two {
            r.push(format_number(vals[1] - vals[0]));
            r.push(String::new());
            r.push(String::new());
        }
        rows.push((false, r));
    }
    if stats.iter().any(|s| s.fabric.is_some()) {
        section(&mut rows, "fabric of contact normals");
        push_scalar(&mut rows, "F1", "-", "fabric_f1");
        push_scalar(&mut rows, "F2", "-", "fabric_f2");
        push_scalar(&mut rows, "F3", "-", "fabric_f3");
        push_scalar(&mut rows, "F_zz", "-", "fabric_fzz");
        push_scalar(&mut rows, "a = 15/2 (F1 − F3)", "-", "fabric_anisotropy");
        push_scalar(
            &mut rows,
            "a_d = 15/2 √(3/2 F':F')",
            "-",
            "fabric_deviatoric_anisotropy",
        );
    }
    // Distributions, in first-seen order.
    let mut dnames: Vec<(String, String)> = Vec::new();
    for s in stats {
        for d in &s.distributions {
            if !dnames.iter().any(|(n, _)| *n == d.name) {
                dnames.push((d.name.clone(), d.unit.clone()));
            }
        }
    }
    for (name, unit) in &dnames {
        let mut title = vec![format!("distribution: {}", label(name, unit))];
        title.resize(width, String::new());
        if let Some(c) = &cmp
            && let Some(ks) = c
                .distributions
                .iter()
                .find(|d| d.name == *name)
                .and_then(|d| d.ks)
        {
            title[width - 2] = format_number(ks.d);
            title[width - 1] = format_number(ks.p_value);
        }
        rows.push((true, title));
        type Pick = fn(&Summary) -> f64;
        let fields: [(&str, Pick); 8] = [
            ("count", |s| s.count as f64),
            ("min", |s| s.min),
            ("p05", |s| s.p05),
            ("median", |s| s.median),
            ("p95", |s| s.p95),
            ("max", |s| s.max),
            ("mean", |s| s.mean),
            ("std", |s| s.std),
        ];
        for (field, pick) in fields {
            let vals: Vec<f64> = stats
                .iter()
                .map(|s| s.distribution(name).map_or(f64::NAN, |d| pick(&d.summary)))
                .collect();
            let mut r = vec![format!("  {field}")];
            r.extend(vals.iter().map(|v| format_number(*v)));
            if two {
                r.push(format_number(vals[1] - vals[0]));
                r.push(String::new());
                r.push(String::new());
            }
            rows.push((false, r));
        }
    }
    // Extra scalars, in first-seen order.
    let mut extra: Vec<(String, String)> = Vec::new();
    for s in stats {
        for x in &s.extra_scalars {
            if !extra.iter().any(|(n, _)| *n == x.name) {
                extra.push((x.name.clone(), x.unit.clone()));
            }
        }
    }
    if !extra.is_empty() {
        section(&mut rows, "other");
        for (name, unit) in &extra {
            push_scalar(&mut rows, name, unit, name);
        }
    }
    // Profile: by slab index; heights shown when every packing has the same slabs.
    let nslab = stats.iter().map(|s| s.profile.len()).max().unwrap_or(0);
    if nslab > 0 {
        section(&mut rows, "solid fraction profile");
        for k in 0..nslab {
            let slabs: Vec<Option<&Slab>> = stats.iter().map(|s| s.profile.get(k)).collect();
            let same = slabs.iter().all(|s| {
                s.zip(slabs[0]).is_some_and(|(a, b)| {
                    let tol = 1e-9 * b.z_max.abs().max(1e-9);
                    (a.z_min - b.z_min).abs() < tol && (a.z_max - b.z_max).abs() < tol
                })
            });
            let name = match (same, slabs[0]) {
                (true, Some(s)) => {
                    format!("z {}–{} m", format_number(s.z_min), format_number(s.z_max))
                }
                _ => format!("slab {} of {nslab} (own heights)", k + 1),
            };
            let vals: Vec<f64> = slabs
                .iter()
                .map(|s| s.map_or(f64::NAN, |s| s.solid_fraction))
                .collect();
            let mut r = vec![name];
            r.extend(vals.iter().map(|v| format_number(*v)));
            if two {
                r.push(format_number(vals[1] - vals[0]));
                r.push(String::new());
                r.push(String::new());
            }
            rows.push((false, r));
        }
    }
    // Vertical network profiles, by slab index (heights from the first packing).
    let mut pnames: Vec<(String, String)> = Vec::new();
    for s in stats {
        for (n, u, _) in s.network_profiles() {
            if !pnames.iter().any(|(x, _)| *x == n) {
                pnames.push((n, u));
            }
        }
    }
    let nslab = stats
        .iter()
        .map(|s| s.network_profile.len())
        .max()
        .unwrap_or(0);
    for (name, unit) in pnames.iter().filter(|_| nslab > 0) {
        section(
            &mut rows,
            &format!("profile: {} (per slab)", label(name, unit)),
        );
        let per: Vec<Vec<f64>> = stats
            .iter()
            .map(|s| {
                s.network_profiles()
                    .into_iter()
                    .find(|(n, _, _)| n == name)
                    .map_or(vec![], |(_, _, v)| v)
            })
            .collect();
        for k in 0..nslab {
            let heading = stats
                .iter()
                .find_map(|s| s.network_profile.get(k))
                .map_or(format!("slab {}", k + 1), |s| {
                    format!("z {}–{} m", format_number(s.z_min), format_number(s.z_max))
                });
            let vals: Vec<f64> = per
                .iter()
                .map(|v| v.get(k).copied().unwrap_or(f64::NAN))
                .collect();
            let mut r = vec![heading];
            r.extend(vals.iter().map(|v| format_number(*v)));
            if two {
                r.push(format_number(vals[1] - vals[0]));
                r.push(String::new());
                r.push(String::new());
            }
            rows.push((false, r));
        }
        let spreads: Vec<(f64, f64)> = per.iter().map(|v| profile_spread(v)).collect();
        let mut r = vec!["min/mean − 1, max/mean − 1".to_string()];
        r.extend(
            spreads
                .iter()
                .map(|(lo, hi)| format!("{} / {}", format_number(*lo), format_number(*hi))),
        );
        if two {
            r.extend([String::new(), String::new(), String::new()]);
        }
        rows.push((false, r));
    }
    Table { header, rows }
}

fn char_len(s: &str) -> usize {
    s.chars().count()
}

/// Renders the statistics of one or more packings side by side as a plain-text table (one column
/// per packing, headed by its name; with exactly two, headed `A: name` and `B: name`, also the
/// difference B − A and, on each distribution's heading row, the two-sample Kolmogorov–Smirnov
/// D and its asymptotic p-value). Numbers have 4 significant digits; "—" marks a missing value.
pub fn render_text(stats: &[PackingStats]) -> String {
    let t = build_table(stats);
    let ncol = t.header.len();
    let mut w = vec![0usize; ncol];
    for row in std::iter::once(&t.header).chain(t.rows.iter().map(|(_, r)| r)) {
        for (k, c) in row.iter().enumerate() {
            w[k] = w[k].max(char_len(c));
        }
    }
    let mut out = String::new();
    let line = |cells: &[String], out: &mut String| {
        let mut s = String::new();
        for (k, c) in cells.iter().enumerate() {
            let pad = w[k] - char_len(c);
            if k == 0 {
                s.push_str(c);
                s.push_str(&" ".repeat(pad));
            } else {
                s.push_str("  ");
                s.push_str(&" ".repeat(pad));
                s.push_str(c);
            }
        }
        let _ = writeln!(out, "{}", s.trim_end());
    };
    line(&t.header, &mut out);
    let total: usize = w.iter().sum::<usize>() + 2 * (ncol - 1);
    let _ = writeln!(out, "{}", "=".repeat(total));
    for (is_section, r) in &t.rows {
        if *is_section {
            out.push('\n');
            line(r, &mut out);
            let _ = writeln!(out, "{}", "-".repeat(total));
        } else {
            line(r, &mut out);
        }
    }
    out
}

/// Renders the same table as [`render_text`] as a Markdown (GitHub) table; section headings are
/// bold rows.
pub fn render_markdown(stats: &[PackingStats]) -> String {
    let t = build_table(stats);
    let cell = |s: &str| s.replace('|', "\\|");
    let mut out = String::new();
    let _ = writeln!(
        out,
        "| {} |",
        t.header
            .iter()
            .map(|h| cell(h))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    let _ = writeln!(
        out,
        "|{}|",
        (0..t.header.len())
            .map(|k| if k == 0 { ":---" } else { "---:" })
            .collect::<Vec<_>>()
            .join("|")
    );
    for (is_section, r) in &t.rows {
        let cells: Vec<String> = r
            .iter()
            .enumerate()
            .map(|(k, c)| {
                if *is_section && k == 0 {
                    format!("**{}**", cell(c.trim()))
                } else {
                    cell(c.trim())
                }
            })
            .collect();
        let _ = writeln!(out, "| {} |", cells.join(" | "));
    }
    out
}

/// A chart of the solid-fraction profiles (height on the vertical axis), one curve per packing,
/// drawn as steps over each slab.
pub fn profile_chart(stats: &[PackingStats]) -> crate::plot::Chart {
    let mut c = crate::plot::Chart::new(
        "Solid fraction profile",
        "height z [m]",
        "solid fraction φ [−]",
    );
    c.swap_axes = true;
    for s in stats {
        let mut pts = Vec::with_capacity(2 * s.profile.len());
        for slab in &s.profile {
            pts.push((slab.z_min, slab.solid_fraction));
            pts.push((slab.z_max, slab.solid_fraction));
        }
        c.series
            .push(crate::plot::Series::line(s.name.clone(), pts));
    }
    for (z, label) in stats.first().map_or(vec![], |s| {
        vec![
            (s.z_bottom_plate, "bottom plate"),
            (s.z_top_plate, "top plate"),
        ]
    }) {
        c.vlines.push(crate::plot::RefLine {
            value: z,
            label: label.into(),
            color: None,
        });
    }
    c
}

/// A chart of the vertical network profile `name` (see [`PackingStats::network_profiles`]),
/// height on the vertical axis, one step curve per packing; `None` if no packing has it.
pub fn network_profile_chart(stats: &[PackingStats], name: &str) -> Option<crate::plot::Chart> {
    let mut unit = None;
    let mut series = Vec::new();
    for s in stats {
        let Some((_, u, values)) = s.network_profiles().into_iter().find(|(n, _, _)| n == name)
        else {
            continue;
        };
        unit.get_or_insert(u);
        let mut pts = Vec::with_capacity(2 * values.len());
        for (slab, v) in s.network_profile.iter().zip(&values) {
            if v.is_finite() {
                pts.push((slab.z_min, *v));
                pts.push((slab.z_max, *v));
            }
        }
        series.push(crate::plot::Series::line(s.name.clone(), pts));
    }
    let unit = unit?;
    let mut c = crate::plot::Chart::new(
        format!("Vertical profile: {name}"),
        "height z [m]",
        label(name, &unit),
    );
    c.swap_axes = true;
    c.series = series;
    Some(c)
}

#[cfg(test)]
mod tests;
