//! Contact forces: the contacts' impulses averaged over `force_average_steps` further steps at
//! rest, the floor reaction and the platen force, and the force balance they must meet.

use super::rest::Rested;
use super::sim::Sim;
use crate::PackingError;
use frostdem_format::Particle;
use std::collections::HashMap;

/// What the force measurement found.
pub(super) struct Forces {
    /// Mean floor reaction [N].
    pub floor_reaction: f64,
    /// Mean platen force [N] (0 without a platen).
    pub platen_force: f64,
    /// Weight of the column M g [N].
    pub weight: f64,
    /// |floor reaction − weight − platen force| / (weight + platen force) [-].
    pub balance: f64,
    /// Kinetic energy after the measurement [J].
    pub ke: f64,
    /// Time the impulses were summed over [s].
    pub force_time: f64,
    /// Summed impulse of each particle pair (i < j, box indices) [N s].
    pub pair_impulse: HashMap<(u32, u32), f64>,
}

/// Averages the contact impulses at rest; refuses a column that moves again (above the rest
/// bound of `rested`).
pub(super) fn measure(sim: &mut Sim, rested: &Rested) -> Result<Forces, PackingError> {
    let p = sim.p;
    let (ke_bound, m_total) = (rested.ke_bound, rested.m_total);
    let dt = p.dt_s;
    let mut floor_impulse = 0.0;
    let mut platen_impulse = 0.0;
    let platen_collider = sim.platen.map(|(_, c)| c);
    let mut pair_impulse: HashMap<(u32, u32), f64> = HashMap::new();
    let avg_steps = p.force_average_steps.max(1) as u64;
    for _ in 0..avg_steps {
        sim.step_once();
        for pair in sim.world.narrow_phase.contact_pairs() {
            let impulse = pair.total_impulse_magnitude() as f64;
            if impulse == 0.0 {
                continue;
            }
            let (c1, c2) = (pair.collider1, pair.collider2);
            if c1 == sim.floor || c2 == sim.floor {
                floor_impulse += impulse;
                continue;
            }
            if platen_collider.is_some_and(|c| c == c1 || c == c2) {
                platen_impulse += impulse;
                continue;
            }
            let (Some(a), Some(b)) = (sim.world.colliders.get(c1), sim.world.colliders.get(c2))
            else {
                continue;
            };
            if a.parent().is_none() || b.parent().is_none() {
                continue; // a wall
            }
            let (i, j) = (a.user_data as u32, b.user_data as u32);
            let key = if i < j { (i, j) } else { (j, i) };
            *pair_impulse.entry(key).or_insert(0.0) += impulse;
        }
    }
    let force_time = avg_steps as f64 * dt;
    let floor_reaction = floor_impulse / force_time;
    let platen_force = platen_impulse / force_time;
    let (ke, _, _) = sim.kinetic();
    if ke > ke_bound {
        return Err(PackingError::Target {
            parameter: "rest_speed_m_s".into(),
            message: format!(
                "kinetic energy {ke:.3e} J rose above the rest bound {ke_bound:.3e} J while measuring forces"
            ),
        });
    }
    let weight = m_total * sim.g;
    let balance = (floor_reaction - weight - platen_force).abs() / (weight + platen_force);

    Ok(Forces {
        floor_reaction,
        platen_force,
        weight,
        balance,
        ke,
        force_time,
        pair_impulse,
    })
}

/// The final column: its height [m] and every particle in the box; refuses a column that misses
/// the target height or whose forces do not balance.
pub(super) fn final_column(
    sim: &Sim,
    rested: &Rested,
    forces: &Forces,
) -> Result<(f64, Vec<Particle>), PackingError> {
    let p = sim.p;
    let height_before = rested.height_before;
    let (floor_reaction, platen_force, weight, balance) = (
        forces.floor_reaction,
        forces.platen_force,
        forces.weight,
        forces.balance,
    );
    let column_height = sim.column_top();
    let all: Vec<Particle> = (0..sim.bodies.len())
        .map(|k| Particle {
            center: sim.pos(k),
            radius: sim.radii[k],
        })
        .collect();
    if (column_height - p.target_height_m).abs() > p.height_tolerance_m {
        let parameter = "particle_count";
        return Err(PackingError::Target {
            parameter: parameter.into(),
            message: format!(
                "column height {column_height:.5} m (deposited column {height_before:.5} m) misses the target {} ± {} m",
                p.target_height_m, p.height_tolerance_m
            ),
        });
    }
    if balance > p.force_balance_tolerance {
        return Err(PackingError::Target {
            parameter: "rest_speed_m_s".into(),
            message: format!(
                "floor reaction {floor_reaction:.6} N does not balance the weight {weight:.6} N plus the platen force {platen_force:.6} N (relative error {balance:.4}, tolerance {})",
                p.force_balance_tolerance
            ),
        });
    }

    Ok((column_height, all))
}
