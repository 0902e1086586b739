//! The generation's summary: what it measured, as a typed struct, written into the packing
//! file's `summary` table (string keys, the file format's) by [`GenerationSummary::to_map`].

use super::cut::CutColumn;
use super::forces::Forces;
use super::rest::Rested;
use crate::{Compaction, PackingParams};
use frostdem_format::{Particle, coordination};
use std::collections::BTreeMap;

/// The platen's forces (`compaction = "platen"`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlatenSummary {
    /// Mean platen force on the column [N].
    pub force_n: f64,
    /// The force asked for, `platen_stress_pa` × box area [N].
    pub force_target_n: f64,
    /// Mean platen stress [Pa].
    pub stress_pa: f64,
}

/// What a generation measured (each field is the key of the same name in the packing file's
/// `summary`, see [`GenerationSummary::to_map`]).
#[derive(Clone, Debug, PartialEq)]
pub struct GenerationSummary {
    /// Final column height [m].
    pub column_height_m: f64,
    /// Height of the deposited column [m].
    pub height_deposited_m: f64,
    /// Height after the first rest, before the cut at the target height [m].
    pub height_before_trim_m: f64,
    /// Particles removed by the cut at the target height.
    pub particles_trimmed: usize,
    /// Highest top of any stage's lattice [m].
    pub lattice_top_max_m: f64,
    /// Kinetic energy after the force measurement [J].
    pub kinetic_energy_j: f64,
    /// The rest bound [J].
    pub kinetic_energy_bound_j: f64,
    /// Weight of the column [N].
    pub weight_n: f64,
    /// Mean floor reaction [N].
    pub floor_reaction_n: f64,
    /// Relative force-balance error [-].
    pub force_balance_rel_error: f64,
    /// The platen's forces, with `compaction = "platen"`.
    pub platen: Option<PlatenSummary>,
    /// Particles deposited.
    pub particles_deposited: usize,
    /// Particles in the box at the end.
    pub particles_in_box: usize,
    /// Particles kept in the cylinder.
    pub particles_in_cylinder: usize,
    /// Solid fraction of the cylinder [-].
    pub solid_fraction: f64,
    /// Solid fraction of the box up to the column height [-].
    pub solid_fraction_box: f64,
    /// Contacts.
    pub contacts: usize,
    /// Mean coordination 2 N_c / N [-].
    pub mean_coordination: f64,
    /// Kept particles without a contact.
    pub particles_without_contact: usize,
    /// Rattlers removed.
    pub rattlers_removed: usize,
    /// Contacts whose surfaces do not touch (within the gap tolerance).
    pub contacts_with_gap: usize,
    /// Contacts carrying a positive force.
    pub contacts_with_force: usize,
    /// Mean overlap [m].
    pub overlap_mean_m: f64,
    /// Largest overlap (≥ 0) [m].
    pub overlap_max_m: f64,
    /// Smallest overlap (≤ 0) [m].
    pub overlap_min_m: f64,
    /// Median overlap [m].
    pub overlap_median_m: f64,
    /// Mean normal force [N].
    pub normal_force_mean_n: f64,
    /// Largest normal force [N].
    pub normal_force_max_n: f64,
    /// Median normal force [N].
    pub normal_force_median_n: f64,
    /// Rapier steps.
    pub steps: u64,
    /// Simulated time [s].
    pub simulated_time_s: f64,
}

/// What the phases of a generation hand to the summary.
pub(super) struct Measured<'a> {
    pub p: &'a PackingParams,
    pub all: &'a [Particle],
    pub column_height: f64,
    pub lattice_top_max: f64,
    pub rested: &'a Rested,
    pub forces: &'a Forces,
    pub cut: &'a CutColumn,
    pub steps: u64,
}

impl GenerationSummary {
    /// The summary of a generation from its phases' measurements.
    pub(super) fn measure(m: &Measured) -> GenerationSummary {
        let (p, all, column_height) = (m.p, m.all, m.column_height);
        let (particles, contacts) = (&m.cut.particles, &m.cut.contacts);
        let [lx, ly, _] = p.box_size_m;
        let vol = |r: f64| 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        let v_kept: f64 = particles.iter().map(|q| vol(q.radius)).sum();
        let v_all: f64 = all.iter().map(|q| vol(q.radius)).sum();
        let radius = m.cut.cylinder.radius;
        let cyl_vol = std::f64::consts::PI * radius * radius * column_height;
        let mut overlaps: Vec<f64> = contacts.iter().map(|c| c.overlap).collect();
        let mut forces: Vec<f64> = contacts.iter().filter_map(|c| c.normal_force).collect();
        let n_c = contacts.len() as f64;
        let z = coordination(particles.len(), contacts);
        let mean = |v: &[f64]| {
            if n_c > 0.0 {
                v.iter().sum::<f64>() / n_c
            } else {
                0.0
            }
        };
        let f = m.forces;
        GenerationSummary {
            column_height_m: column_height,
            height_deposited_m: m.rested.height_before,
            height_before_trim_m: m.rested.height_settled,
            particles_trimmed: m.rested.trimmed,
            lattice_top_max_m: m.lattice_top_max,
            kinetic_energy_j: f.ke,
            kinetic_energy_bound_j: m.rested.ke_bound,
            weight_n: f.weight,
            floor_reaction_n: f.floor_reaction,
            force_balance_rel_error: f.balance,
            platen: (p.compaction == Compaction::Platen).then(|| {
                let area = lx * ly;
                PlatenSummary {
                    force_n: f.platen_force,
                    force_target_n: p.platen_stress_pa * area,
                    stress_pa: f.platen_force / area,
                }
            }),
            particles_deposited: p.particle_count as usize,
            particles_in_box: all.len(),
            particles_in_cylinder: particles.len(),
            solid_fraction: v_kept / cyl_vol,
            solid_fraction_box: v_all / (lx * ly * column_height),
            contacts: contacts.len(),
            mean_coordination: if particles.is_empty() {
                0.0
            } else {
                2.0 * n_c / particles.len() as f64
            },
            particles_without_contact: z.iter().filter(|&&k| k == 0).count(),
            rattlers_removed: m.cut.rattlers,
            contacts_with_gap: contacts.iter().filter(|c| c.overlap < 0.0).count(),
            contacts_with_force: forces.iter().filter(|&&f| f > 0.0).count(),
            overlap_mean_m: mean(&overlaps),
            overlap_max_m: overlaps
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max)
                .max(0.0),
            overlap_min_m: overlaps
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min)
                .min(0.0),
            overlap_median_m: median(&mut overlaps),
            normal_force_mean_n: mean(&forces),
            normal_force_max_n: forces.iter().copied().fold(0.0, f64::max),
            normal_force_median_n: median(&mut forces),
            steps: m.steps,
            simulated_time_s: m.steps as f64 * p.dt_s,
        }
    }

    /// The summary as the packing file's `summary` table (one key per field; the platen's keys
    /// `platen_force_n`, `platen_force_target_n`, `platen_stress_pa` only with a platen).
    pub fn to_map(&self) -> BTreeMap<String, f64> {
        let mut map = BTreeMap::new();
        let mut ins = |k: &str, v: f64| {
            map.insert(k.to_string(), v);
        };
        ins("column_height_m", self.column_height_m);
        ins("height_deposited_m", self.height_deposited_m);
        ins("height_before_trim_m", self.height_before_trim_m);
        ins("particles_trimmed", self.particles_trimmed as f64);
        ins("lattice_top_max_m", self.lattice_top_max_m);
        ins("kinetic_energy_j", self.kinetic_energy_j);
        ins("kinetic_energy_bound_j", self.kinetic_energy_bound_j);
        ins("weight_n", self.weight_n);
        ins("floor_reaction_n", self.floor_reaction_n);
        ins("force_balance_rel_error", self.force_balance_rel_error);
        if let Some(pl) = &self.platen {
            ins("platen_force_n", pl.force_n);
            ins("platen_force_target_n", pl.force_target_n);
            ins("platen_stress_pa", pl.stress_pa);
        }
        ins("particles_deposited", self.particles_deposited as f64);
        ins("particles_in_box", self.particles_in_box as f64);
        ins("particles_in_cylinder", self.particles_in_cylinder as f64);
        ins("solid_fraction", self.solid_fraction);
        ins("solid_fraction_box", self.solid_fraction_box);
        ins("contacts", self.contacts as f64);
        ins("mean_coordination", self.mean_coordination);
        ins(
            "particles_without_contact",
            self.particles_without_contact as f64,
        );
        ins("rattlers_removed", self.rattlers_removed as f64);
        ins("contacts_with_gap", self.contacts_with_gap as f64);
        ins("contacts_with_force", self.contacts_with_force as f64);
        ins("overlap_mean_m", self.overlap_mean_m);
        ins("overlap_max_m", self.overlap_max_m);
        ins("overlap_min_m", self.overlap_min_m);
        ins("overlap_median_m", self.overlap_median_m);
        ins("normal_force_mean_n", self.normal_force_mean_n);
        ins("normal_force_max_n", self.normal_force_max_n);
        ins("normal_force_median_n", self.normal_force_median_n);
        ins("steps", self.steps as f64);
        ins("simulated_time_s", self.simulated_time_s);
        map
    }
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}
