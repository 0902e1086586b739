//! The box and the staged deposition: loose lattices of particles dropped under the added
//! gravity, each stage settled, the deep layers frozen below `freeze_depth_m`.

use super::GenPhase;
use super::sim::Sim;
use crate::{PackingError, PackingParams};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::*;

/// An empty world with the generator's solver settings: gravity g [m/s²] downwards, the time
/// step, solver iterations, contact softness, length unit and speed limits of `p` (shared by the
/// generation and the frost-heave relaxation, [`crate::relax_column`]).
pub(crate) fn solver_world(p: &PackingParams, g: f64) -> PhysicsWorld {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, 0.0, -g as Real);
    {
        let ip = &mut world.integration_parameters;
        ip.dt = p.dt_s as Real;
        ip.num_solver_iterations = p.solver_iterations as usize;
        let soft = SpringCoefficients::new(
            p.contact_natural_frequency_hz as Real,
            p.contact_damping_ratio as Real,
        );
        ip.contact_softness = soft;
        ip.static_contact_softness = soft;
        ip.length_unit = p.length_unit_m as Real;
        // Rapier scales these by `length_unit`; the parameters are absolute.
        ip.normalized_max_corrective_velocity =
            (p.max_corrective_velocity_m_s / p.length_unit_m) as Real;
        ip.normalized_max_linear_velocity = (p.max_linear_velocity_m_s / p.length_unit_m) as Real;
    }
    world
}

/// `b` with the material of every wall, floor, platen and mould face: `wall_friction` and no
/// restitution, each combined with a particle's by the smaller of the two.
pub(crate) fn wall_material(b: ColliderBuilder, p: &PackingParams) -> ColliderBuilder {
    b.friction(p.wall_friction as Real)
        .friction_combine_rule(CoefficientCombineRule::Min)
        .restitution(0.0)
        .restitution_combine_rule(CoefficientCombineRule::Min)
}

/// Thickness [m] of the generator's walls and platen: several particle diameters, at least
/// 2 cm: max(0.02 m, 4 r_max), r_max the largest radius of `p` ([`PackingParams::radius_range`]).
pub fn wall_thickness_m(p: &PackingParams) -> f64 {
    0.02_f64.max(4.0 * p.radius_range().1)
}

/// The generator's world before the first particle: gravity g [m/s²] downwards, the solver
/// parameters of `p`, the floor and four side walls of `p.box_size_m` (taller than the box) of
/// thickness `t` [m] (the generator's is [`wall_thickness_m`]); returns the world and the
/// floor's collider. Public for probes of rapier's cost on the generator's settings
/// (`examples/order_probe.rs`).
pub fn box_world(p: &PackingParams, g: f64, t: f64) -> (PhysicsWorld, ColliderHandle) {
    let mut world = solver_world(p, g);
    let [lx, ly, lz] = p.box_size_m;
    let wall_h = 2.0 * lz; // walls taller than the box: nothing may leave over the top
    let wall = |hx: f64, hy: f64, hz: f64, cx: f64, cy: f64, cz: f64| {
        wall_material(
            ColliderBuilder::cuboid(hx as Real, hy as Real, hz as Real)
                .translation(Vector::new(cx as Real, cy as Real, cz as Real)),
            p,
        )
    };
    let floor = world.insert_collider(
        wall(
            lx / 2.0 + t,
            ly / 2.0 + t,
            t / 2.0,
            lx / 2.0,
            ly / 2.0,
            -t / 2.0,
        ),
        None,
    );
    // The four side walls (x = 0, x = lx, y = 0, y = ly), in this order: half extents, centre.
    let sides = [
        (t / 2.0, ly / 2.0 + t, -t / 2.0, ly / 2.0),
        (t / 2.0, ly / 2.0 + t, lx + t / 2.0, ly / 2.0),
        (lx / 2.0 + t, t / 2.0, lx / 2.0, -t / 2.0),
        (lx / 2.0 + t, t / 2.0, lx / 2.0, ly + t / 2.0),
    ];
    for (hx, hy, cx, cy) in sides {
        world.insert_collider(wall(hx, hy, wall_h / 2.0, cx, cy, wall_h / 2.0), None);
    }

    (world, floor)
}

/// Deposits the particles in `p.stages` stages (jittered inside their lattice cells with
/// `rng`), settling each; returns the highest lattice top [m] of any stage.
pub(super) fn deposit(
    sim: &mut Sim,
    rng: &mut ChaCha8Rng,
    r_max: f64,
) -> Result<f64, PackingError> {
    let p = sim.p;
    let g = sim.g;
    let n_total = sim.radii.len();
    let [lx, ly, _] = p.box_size_m;
    let s = 2.0 * r_max * p.lattice_spacing_factor;
    let stages = p.stages as usize;
    let mut lattice_top_max: f64 = 0.0;
    for stage in 0..stages {
        sim.stage = stage as u32 + 1;
        let n_stage = n_total / stages + usize::from(stage < n_total % stages);
        let base = if sim.bodies.is_empty() {
            0.0
        } else {
            sim.column_top()
        } + p.lattice_gap_m;
        let points = lattice([lx, ly], s, r_max, base, n_stage);
        let mut lattice_top = base;
        for pt in points {
            let k = sim.bodies.len();
            let r = sim.radii[k];
            // Jitter within the lattice cell's free room (never creates an overlap).
            let room = (0.5 * s - r).max(0.0) / std::f64::consts::SQRT_2;
            let jx = room * (2.0 * rng.random::<f64>() - 1.0);
            let jy = room * (2.0 * rng.random::<f64>() - 1.0);
            let body = RigidBodyBuilder::dynamic()
                .translation(Vector::new(
                    (pt[0] + jx) as Real,
                    (pt[1] + jy) as Real,
                    pt[2] as Real,
                ))
                .linear_damping(p.linear_damping_per_s as Real)
                .angular_damping(p.angular_damping_per_s as Real)
                .can_sleep(false);
            let collider = ColliderBuilder::ball(r as Real)
                .density(p.particle_density_kg_m3 as Real)
                .friction(p.friction as Real)
                .restitution(p.restitution as Real)
                .user_data(k as u128);
            let (bh, ch) = sim.world.insert(body, collider);
            sim.bodies.push(bh);
            sim.colliders.push(ch);
            sim.frozen.push(false);
            lattice_top = lattice_top.max(pt[2] + r_max);
        }
        lattice_top_max = lattice_top_max.max(lattice_top);
        // Fall time of the lattice's top over its own height, plus margin.
        let fall = (2.0 * (lattice_top - base + s) / g).sqrt();
        let min_steps = (fall / p.dt_s).ceil() as u64 + 20;
        let (_settled, _ke, _n) = sim.settle(
            GenPhase::Deposit,
            p.settle_speed_m_s,
            min_steps,
            p.max_stage_steps as u64,
            |_, _| false,
        )?;
        sim.check_inside()?;
        if p.freeze_depth_m > 0.0 {
            let cut = sim.highest_center() - p.freeze_depth_m;
            for k in 0..sim.bodies.len() {
                if sim.pos(k)[2] < cut {
                    sim.set_frozen(k, true);
                }
            }
        }
    }

    Ok(lattice_top_max)
}

/// Positions of a loose lattice filling the box from height `z0` (bottom of the lowest
/// particles) upwards: square layers of spacing `s`, every other layer shifted by `s/2` in x and
/// y, layers `s/√2` apart (nearest neighbours exactly `s` apart). Returns the first `n` points.
fn lattice(box_xy: [f64; 2], s: f64, r_max: f64, z0: f64, n: usize) -> Vec<[f64; 3]> {
    let h = s / std::f64::consts::SQRT_2;
    let mut out = Vec::with_capacity(n);
    let mut layer = 0usize;
    while out.len() < n {
        let shifted = layer % 2 == 1;
        let off = if shifted { s } else { s / 2.0 };
        let nx = ((box_xy[0] - 2.0 * off) / s).floor() as i64 + 1;
        let ny = ((box_xy[1] - 2.0 * off) / s).floor() as i64 + 1;
        let z = z0 + r_max + layer as f64 * h;
        for iy in 0..ny.max(0) {
            for ix in 0..nx.max(0) {
                if out.len() < n {
                    out.push([off + ix as f64 * s, off + iy as f64 * s, z]);
                }
            }
        }
        layer += 1;
        if layer > 1_000_000 {
            break;
        }
    }
    out
}
