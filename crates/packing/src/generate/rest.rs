//! Rest: the settled column released (with the rest damping, the platen ramped up if any),
//! cut at the target height, and rested again; the platen is then held in place.

use super::GenPhase;
use super::sim::Sim;
use crate::{Compaction, PackingError};
use rapier3d::prelude::*;

/// What the rest phase measured.
pub(super) struct Rested {
    /// Height of the deposited column [m].
    pub height_before: f64,
    /// Height after the first rest, before the cut [m].
    pub height_settled: f64,
    /// Particles removed by the cut at the target height.
    pub trimmed: usize,
    /// The rest bound ½ M v_rest² [J].
    pub ke_bound: f64,
    /// Mass of the moving particles [kg].
    pub m_total: f64,
}

/// Releases, rests, cuts at the target height and rests again; `platen_thickness` [m].
pub(super) fn rest(sim: &mut Sim, platen_thickness: f64) -> Result<Rested, PackingError> {
    let p = sim.p;
    // Compaction is the added gravity of the deposition (`gravity_factor`); the settled column
    // is then cut at the target height: particles poking above it are removed (the top face is
    // cut like the cylinder's side).
    let height_before = sim.column_top();
    if height_before < p.target_height_m - p.height_tolerance_m {
        return Err(PackingError::Target {
            parameter: "particle_count".into(),
            message: format!(
                "the deposited column is {height_before:.5} m high, below the target {} ± {} m: deposit more particles",
                p.target_height_m, p.height_tolerance_m
            ),
        });
    }

    // Release the frozen layers, with the rest damping, and let the whole column settle under
    // its full weight (it sinks by ≈ 2 mm at the default size).
    for k in 0..sim.bodies.len() {
        sim.set_frozen(k, false);
        let rb = &mut sim.world.bodies[sim.bodies[k]];
        rb.set_linear_damping(p.rest_damping_per_s as Real);
        rb.set_angular_damping(p.rest_damping_per_s as Real);
    }
    let max_rest = p.max_rest_steps as u64;
    // With a platen: it is placed on the column's top and its force ramped up over
    // `platen_ramp_steps` while the released column rests (the rest criterion waits for the ramp).
    let ramp = p.platen_ramp_steps as u64;
    if p.compaction == Compaction::Platen {
        // The platen's gravity (`platen_gravity_factor`) holds from the release to the force
        // measurement, whose weight uses it. (Ramping it down with the platen force instead
        // took 6 % more rest steps.)
        if let Some(f) = p.platen_gravity_factor {
            sim.g = f * p.standard_gravity_m_s2;
            sim.world.gravity = Vector::new(0.0, 0.0, -sim.g as Real);
        }
        let top = sim.column_top();
        sim.insert_platen(top, platen_thickness);
    }
    let (first_rest, _, _) =
        sim.settle(GenPhase::Rest, p.rest_speed_m_s, 30, max_rest, |s, k| {
            if s.platen.is_some() && k <= ramp + 1 {
                s.push_platen(k as f64 / ramp.max(1) as f64);
                return true;
            }
            s.platen_moving()
        })?;
    sim.check_inside()?;
    let height_settled = sim.column_top();
    // Cut at the target height, then rest again (the cut barely disturbs the column). The
    // platen, if any, is moved down onto the cut column, keeping its force.
    let allowance = if sim.platen.is_some() {
        p.platen_cut_allowance_m
    } else {
        0.0
    };
    let trimmed = sim.trim_above(p.target_height_m + allowance);
    if let Some(d) = p.cut_rest_damping_per_s {
        for k in 0..sim.bodies.len() {
            let rb = &mut sim.world.bodies[sim.bodies[k]];
            rb.set_linear_damping(d as Real);
            rb.set_angular_damping(d as Real);
        }
    }
    if sim.platen.is_some() {
        let top = sim.column_top();
        sim.move_platen(top, platen_thickness);
    }
    let (second_rest, ke, _) =
        sim.settle(GenPhase::Rest, p.rest_speed_m_s, 30, max_rest, |s, _| {
            s.platen_moving()
        })?;
    let at_rest = first_rest && second_rest;
    sim.check_inside()?;
    // The platen is then held where it stands (a fixed body): the column keeps its stress.
    if let Some((body, _)) = sim.platen {
        let rb = &mut sim.world.bodies[body];
        rb.set_linvel(Vector::ZERO, false);
        rb.set_body_type(RigidBodyType::Fixed, true);
    }
    let (_, m_total, _) = sim.kinetic();
    let ke_bound = 0.5 * m_total * p.rest_speed_m_s * p.rest_speed_m_s;
    if !at_rest {
        return Err(PackingError::Target {
            parameter: "max_rest_steps".into(),
            message: format!(
                "the column did not come to rest: kinetic energy {ke:.3e} J after {} rest steps, bound {ke_bound:.3e} J (r.m.s. speed {} m/s)",
                p.max_rest_steps, p.rest_speed_m_s
            ),
        });
    }
    sim.report(GenPhase::Contacts, ke, 0);

    Ok(Rested {
        height_before,
        height_settled,
        trimmed,
        ke_bound,
        m_total,
    })
}
