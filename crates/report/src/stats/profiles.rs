//! Vertical profiles of the contact network: particles, contacts, mean coordination and mean
//! normal force per slab, and profiles added by the caller.

use super::coordination::counted;
use super::coordination_numbers;
use frostdem_format::PackingFile;
use serde::Serialize;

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

/// A vertical profile added by the caller: one value per slab of [`network_profile`].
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
