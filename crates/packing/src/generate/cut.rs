//! The cut: particles whose centre lies in the cylinder, their contacts (surfaces within the gap
//! tolerance), rattlers removed, the measured forces attached to the contacts.

use super::forces::Forces;
use crate::PackingParams;
use frostdem_format::{Contact, Cylinder, Particle, coordination};
use parry3d::bounding_volume::Aabb;
use parry3d::partitioning::{Bvh, BvhBuildStrategy};
use parry3d::query::PointQuery;
use rapier3d::prelude::*;

/// The cut packing.
pub(super) struct CutColumn {
    /// The cylinder the particles were cut with.
    pub cylinder: Cylinder,
    /// The particles kept.
    pub particles: Vec<Particle>,
    /// Their contacts, with normal forces [N].
    pub contacts: Vec<Contact>,
    /// Rattlers removed.
    pub rattlers: usize,
}

/// Cuts the cylinder out of the column of height `column_height` [m] (particles `all`), finds
/// the contacts and attaches the mean force of each.
pub(super) fn cut(
    p: &PackingParams,
    all: &[Particle],
    column_height: f64,
    forces: &Forces,
) -> CutColumn {
    let [lx, ly, _] = p.box_size_m;
    let (pair_impulse, force_time) = (&forces.pair_impulse, forces.force_time);
    let cylinder = Cylinder {
        axis: [lx / 2.0, ly / 2.0],
        radius: p.cylinder_diameter_m / 2.0,
        z_min: 0.0,
        z_max: column_height,
    };
    let mut kept = cut_cylinder(all, &cylinder);
    let mut particles: Vec<Particle> = kept.iter().map(|&k| all[k]).collect();
    let mut contacts = find_contacts(&particles, p.contact_gap_tolerance_m);
    // Rattlers: kept particles without any contact (caged, carrying no load) are removed, so
    // every particle of the packing belongs to the contact network.
    let mut rattlers = 0usize;
    if p.remove_rattlers
        && let Some(keep) = drop_rattlers(&mut particles, &mut contacts, p.contact_gap_tolerance_m)
    {
        rattlers = kept.len() - keep.len();
        kept = keep.iter().map(|&k| kept[k]).collect();
    }
    for c in &mut contacts {
        let (i, j) = (kept[c.i as usize] as u32, kept[c.j as usize] as u32);
        c.normal_force =
            Some((pair_impulse.get(&(i, j)).copied().unwrap_or(0.0) / force_time).max(0.0));
    }

    CutColumn {
        cylinder,
        particles,
        contacts,
        rattlers,
    }
}

/// The indices of `particles` whose centre lies inside `cylinder` (parry3d point-containment
/// test on a [`parry3d::shape::Cylinder`], whose axis is turned from parry's y to z).
pub fn cut_cylinder(particles: &[Particle], cylinder: &Cylinder) -> Vec<usize> {
    let half = 0.5 * (cylinder.z_max - cylinder.z_min);
    let zc = 0.5 * (cylinder.z_max + cylinder.z_min);
    let shape = parry3d::shape::Cylinder::new(half as Real, cylinder.radius as Real);
    particles
        .iter()
        .enumerate()
        .filter(|(_, q)| {
            let c = q.center;
            // Local frame of the parry cylinder: its axis is y.
            let local = Vector::new(
                (c[0] - cylinder.axis[0]) as Real,
                (c[2] - zc) as Real,
                (c[1] - cylinder.axis[1]) as Real,
            );
            shape.contains_local_point(local)
        })
        .map(|(k, _)| k)
        .collect()
}

/// Removes the rattlers (particles without any contact) and finds the contacts of the rest
/// again; returns the indices (into the old `particles`) of those kept, or `None` (nothing
/// changed) when there is no rattler.
pub fn drop_rattlers(
    particles: &mut Vec<Particle>,
    contacts: &mut Vec<Contact>,
    gap_tolerance: f64,
) -> Option<Vec<usize>> {
    let z = coordination(particles.len(), contacts);
    if z.iter().all(|&k| k > 0) {
        return None;
    }
    let keep: Vec<usize> = (0..particles.len()).filter(|&k| z[k] > 0).collect();
    *particles = keep.iter().map(|&k| particles[k]).collect();
    *contacts = find_contacts(particles, gap_tolerance);
    Some(keep)
}

/// All pairs `i < j` of `particles` whose surfaces are at most `gap_tolerance` [m] apart
/// (overlap ≥ −gap_tolerance), with overlap and branch vector computed in f64 from the centres.
/// Candidate pairs come from a parry3d BVH over the particles' bounding boxes loosened by half
/// the tolerance; the decision is exact (f64). Sorted by `(i, j)`; normal forces unset.
pub fn find_contacts(particles: &[Particle], gap_tolerance: f64) -> Vec<Contact> {
    // Loosen a little more than half the tolerance so f32 rounding never loses a pair.
    let loosen = 0.5 * gap_tolerance + 1e-6;
    let aabbs: Vec<Aabb> = particles
        .iter()
        .map(|q| {
            let c = Vector::new(
                q.center[0] as Real,
                q.center[1] as Real,
                q.center[2] as Real,
            );
            let r = (q.radius + loosen) as Real;
            Aabb::from_half_extents(c, Vector::splat(r))
        })
        .collect();
    let bvh = Bvh::from_leaves(BvhBuildStrategy::Binned, &aabbs);
    let mut contacts = Vec::new();
    let mut near: Vec<u32> = Vec::new();
    for (i, p) in particles.iter().enumerate() {
        near.clear();
        near.extend(bvh.intersect_aabb(&aabbs[i]).filter(|&j| j as usize > i));
        near.sort_unstable();
        for &j in &near {
            let q = &particles[j as usize];
            contacts.extend(Contact::between(i as u32, j, p, q, gap_tolerance));
        }
    }
    contacts
}
