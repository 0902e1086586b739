//! The generator: staged deposition under added gravity, top cut, rest, cylinder cut, contacts (see `docs/packing.md`).

use crate::{
    Compaction, GENERATOR_NAME, GENERATOR_VERSION, PHYSICS_VERSIONS, PackingError, PackingParams,
};
use frostdem_format::{
    Contact, Container, Cylinder, Generator, PackingFile, Particle, SCHEMA_VERSION, Units,
    params_hash,
};
use parry3d::bounding_volume::Aabb;
use parry3d::partitioning::{Bvh, BvhBuildStrategy};
use parry3d::query::PointQuery;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::*;
use std::collections::{BTreeMap, HashMap};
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
const CHECK_EVERY: u64 = 10;

struct Sim<'a> {
    p: &'a PackingParams,
    world: PhysicsWorld,
    /// Body of each deposited particle.
    bodies: Vec<RigidBodyHandle>,
    colliders: Vec<ColliderHandle>,
    /// Radius and mass of every particle (all drawn up front).
    radii: Vec<f64>,
    masses: Vec<f64>,
    frozen: Vec<bool>,
    floor: ColliderHandle,
    /// The platen (`compaction = "platen"`), once placed: body and collider.
    platen: Option<(RigidBodyHandle, ColliderHandle)>,
    g: f64,
    step: u64,
    stage: u32,
    start: Instant,
    progress: &'a mut dyn FnMut(&GenProgress),
}

impl Sim<'_> {
    fn pos(&self, k: usize) -> [f64; 3] {
        let t = self.world.bodies[self.bodies[k]].translation();
        [t.x as f64, t.y as f64, t.z as f64]
    }

    /// Kinetic energy, sum of masses and count of the moving (dynamic) particles.
    fn kinetic(&self) -> (f64, f64, u32) {
        let (mut ke_t, mut ke_r, mut m_sum, mut n) = (0.0, 0.0, 0.0, 0u32);
        for k in 0..self.bodies.len() {
            if self.frozen[k] {
                continue;
            }
            let rb = &self.world.bodies[self.bodies[k]];
            let v = rb.linvel();
            let w = rb.angvel();
            let m = self.masses[k];
            let r = self.radii[k];
            ke_t += 0.5
                * m
                * (v.x as f64 * v.x as f64 + v.y as f64 * v.y as f64 + v.z as f64 * v.z as f64);
            ke_r += 0.5
                * 0.4
                * m
                * r
                * r
                * (w.x as f64 * w.x as f64 + w.y as f64 * w.y as f64 + w.z as f64 * w.z as f64);
            m_sum += m;
            n += 1;
        }
        (ke_t + ke_r, m_sum, n)
    }

    fn report(&mut self, phase: GenPhase, ke: f64, moving: u32) {
        let report = GenProgress {
            phase,
            stage: self.stage,
            stages: self.p.stages,
            step: self.step,
            sim_time_s: self.step as f64 * self.p.dt_s,
            kinetic_energy_j: ke,
            moving_particles: moving,
            particles: self.bodies.len() as u32,
            wall_time_s: self.start.elapsed().as_secs_f64(),
        };
        (self.progress)(&report);
    }

    fn step_once(&mut self) {
        self.world.step();
        self.step += 1;
    }

    /// Steps until the r.m.s. speed of the moving particles is below `speed` (checked every
    /// [`CHECK_EVERY`] steps, not before `min_steps`), or `max_steps` are done. Returns whether
    /// the criterion was met, the last kinetic energy and the steps taken. While `before_step`
    /// returns true the criterion is not applied.
    fn settle(
        &mut self,
        phase: GenPhase,
        speed: f64,
        min_steps: u64,
        max_steps: u64,
        mut before_step: impl FnMut(&mut Self, u64) -> bool,
    ) -> Result<(bool, f64, u64), PackingError> {
        let mut ke = 0.0;
        for s in 1..=max_steps {
            let hold = before_step(self, s);
            self.step_once();
            if s % CHECK_EVERY == 0 || s == max_steps {
                let (e, m, n) = self.kinetic();
                if !e.is_finite() {
                    return Err(PackingError::Simulation(format!(
                        "non-finite kinetic energy at step {} (try a smaller `dt_s` or a lower `contact_natural_frequency_hz`)",
                        self.step
                    )));
                }
                ke = e;
                self.report(phase, e, n);
                let v_rms = if m > 0.0 { (2.0 * e / m).sqrt() } else { 0.0 };
                if s >= min_steps && !hold && v_rms < speed {
                    return Ok((true, ke, s));
                }
            }
        }
        Ok((false, ke, max_steps))
    }

    fn highest_center(&self) -> f64 {
        (0..self.bodies.len())
            .map(|k| self.pos(k)[2])
            .fold(0.0, f64::max)
    }

    fn column_top(&self) -> f64 {
        (0..self.bodies.len())
            .map(|k| self.pos(k)[2] + self.radii[k])
            .fold(0.0, f64::max)
    }

    fn check_inside(&self) -> Result<(), PackingError> {
        let b = self.p.box_size_m;
        for k in 0..self.bodies.len() {
            let x = self.pos(k);
            let r = self.radii[k];
            let slack = r; // allow the solver's softness
            if !(x.iter().all(|c| c.is_finite())
                && x[0] > -slack
                && x[0] < b[0] + slack
                && x[1] > -slack
                && x[1] < b[1] + slack
                && x[2] > -slack)
            {
                return Err(PackingError::Simulation(format!(
                    "particle {k} left the box (centre {x:?}); contacts too soft: raise `contact_natural_frequency_hz` or `solver_iterations`, or lower `dt_s`"
                )));
            }
        }
        Ok(())
    }

    fn set_frozen(&mut self, k: usize, frozen: bool) {
        if self.frozen[k] == frozen {
            return;
        }
        let rb = &mut self.world.bodies[self.bodies[k]];
        if frozen {
            rb.set_linvel(Vector::ZERO, false);
            rb.set_angvel(Vector::ZERO, false);
            rb.set_body_type(RigidBodyType::Fixed, false);
        } else {
            rb.set_body_type(RigidBodyType::Dynamic, true);
        }
        self.frozen[k] = frozen;
    }

    /// Places the platen (a frictionless cuboid as wide as the box minus 0.1 mm each side,
    /// `thickness` thick, free to move along z only, no gravity) with its bottom face at `z`.
    fn insert_platen(&mut self, z: f64, thickness: f64) {
        let p = self.p;
        let [lx, ly, _] = p.box_size_m;
        let gap = 1e-4;
        let (hx, hy, hz) = (lx / 2.0 - gap, ly / 2.0 - gap, thickness / 2.0);
        let volume = 8.0 * hx * hy * hz;
        let body = RigidBodyBuilder::dynamic()
            .translation(Vector::new(
                (lx / 2.0) as Real,
                (ly / 2.0) as Real,
                (z + hz) as Real,
            ))
            .enabled_translations(false, false, true)
            .lock_rotations()
            .gravity_scale(0.0)
            .linear_damping(p.rest_damping_per_s as Real)
            .can_sleep(false);
        let collider = ColliderBuilder::cuboid(hx as Real, hy as Real, hz as Real)
            .density((p.platen_mass_kg / volume) as Real)
            .friction(p.wall_friction as Real)
            .friction_combine_rule(CoefficientCombineRule::Min)
            .restitution(0.0)
            .restitution_combine_rule(CoefficientCombineRule::Min)
            .user_data(u128::MAX);
        self.platen = Some(self.world.insert(body, collider));
    }

    /// Sets the platen's downward force to `fraction` of `platen_stress_pa × box area`.
    fn push_platen(&mut self, fraction: f64) {
        if let Some((body, _)) = self.platen {
            let area = self.p.box_size_m[0] * self.p.box_size_m[1];
            let f = fraction.clamp(0.0, 1.0) * self.p.platen_stress_pa * area;
            let rb = &mut self.world.bodies[body];
            rb.reset_forces(false);
            rb.add_force(Vector::new(0.0, 0.0, -f as Real), true);
        }
    }

    /// Whether the platen still sinks faster than a fifth of `rest_speed_m_s` (the column under
    /// it still creeps); false without a platen.
    fn platen_moving(&self) -> bool {
        self.platen.is_some_and(|(body, _)| {
            (self.world.bodies[body].linvel().z as f64).abs() > 0.2 * self.p.rest_speed_m_s
        })
    }

    /// Moves the platen (at rest) so that its bottom face is at `z`.
    fn move_platen(&mut self, z: f64, thickness: f64) {
        if let Some((body, _)) = self.platen {
            let rb = &mut self.world.bodies[body];
            let t = rb.translation();
            rb.set_translation(Vector::new(t.x, t.y, (z + thickness / 2.0) as Real), true);
            rb.set_linvel(Vector::ZERO, true);
        }
    }

    /// Removes every particle whose top is above `height`; returns how many.
    fn trim_above(&mut self, height: f64) -> usize {
        let keep: Vec<bool> = (0..self.bodies.len())
            .map(|k| self.pos(k)[2] + self.radii[k] <= height)
            .collect();
        let removed = keep.iter().filter(|&&k| !k).count();
        if removed == 0 {
            return 0;
        }
        let (mut bodies, mut colliders, mut radii, mut masses, mut frozen) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (k, &kept) in keep.iter().enumerate() {
            if kept {
                let new_k = bodies.len();
                self.world.colliders[self.colliders[k]].user_data = new_k as u128;
                bodies.push(self.bodies[k]);
                colliders.push(self.colliders[k]);
                radii.push(self.radii[k]);
                masses.push(self.masses[k]);
                frozen.push(self.frozen[k]);
            } else {
                self.world.remove_body(self.bodies[k]);
            }
        }
        (
            self.bodies,
            self.colliders,
            self.radii,
            self.masses,
            self.frozen,
        ) = (bodies, colliders, radii, masses, frozen);
        removed
    }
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
    let mut z = vec![0u32; particles.len()];
    for c in contacts.iter() {
        z[c.i as usize] += 1;
        z[c.j as usize] += 1;
    }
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

    // The world.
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
    let [lx, ly, lz] = p.box_size_m;
    let t = 0.02_f64.max(4.0 * r_max); // wall thickness
    let wall_h = 2.0 * lz; // walls taller than the box: nothing may leave over the top
    let wall = |hx: f64, hy: f64, hz: f64, cx: f64, cy: f64, cz: f64| {
        ColliderBuilder::cuboid(hx as Real, hy as Real, hz as Real)
            .translation(Vector::new(cx as Real, cy as Real, cz as Real))
            .friction(p.wall_friction as Real)
            .friction_combine_rule(CoefficientCombineRule::Min)
            .restitution(0.0)
            .restitution_combine_rule(CoefficientCombineRule::Min)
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

    // Deposition in stages.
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
    let platen_thickness = t;
    let ramp = p.platen_ramp_steps as u64;
    if p.compaction == Compaction::Platen {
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
    let trimmed = sim.trim_above(p.target_height_m);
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

    // Forces: contact impulses averaged over `force_average_steps` further steps at rest.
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

    // Final state.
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

    // Cut and contacts.
    let cylinder = Cylinder {
        axis: [lx / 2.0, ly / 2.0],
        radius: p.cylinder_diameter_m / 2.0,
        z_min: 0.0,
        z_max: column_height,
    };
    let mut kept = cut_cylinder(&all, &cylinder);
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

    // Summary.
    let mut summary = BTreeMap::new();
    let vol = |r: f64| 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    let v_kept: f64 = particles.iter().map(|q| vol(q.radius)).sum();
    let v_all: f64 = all.iter().map(|q| vol(q.radius)).sum();
    let cyl_vol = std::f64::consts::PI * cylinder.radius * cylinder.radius * column_height;
    let mut overlaps: Vec<f64> = contacts.iter().map(|c| c.overlap).collect();
    let mut forces: Vec<f64> = contacts.iter().filter_map(|c| c.normal_force).collect();
    let n_c = contacts.len() as f64;
    let mut z = vec![0u32; particles.len()];
    for c in &contacts {
        z[c.i as usize] += 1;
        z[c.j as usize] += 1;
    }
    let mut ins = |k: &str, v: f64| {
        summary.insert(k.to_string(), v);
    };
    ins("column_height_m", column_height);
    ins("height_deposited_m", height_before);
    ins("height_before_trim_m", height_settled);
    ins("particles_trimmed", trimmed as f64);
    ins("lattice_top_max_m", lattice_top_max);
    ins("kinetic_energy_j", ke);
    ins("kinetic_energy_bound_j", ke_bound);
    ins("weight_n", weight);
    ins("floor_reaction_n", floor_reaction);
    ins("force_balance_rel_error", balance);
    if p.compaction == Compaction::Platen {
        let area = lx * ly;
        ins("platen_force_n", platen_force);
        ins("platen_force_target_n", p.platen_stress_pa * area);
        ins("platen_stress_pa", platen_force / area);
    }
    ins("particles_deposited", n_total as f64);
    ins("particles_in_box", all.len() as f64);
    ins("particles_in_cylinder", particles.len() as f64);
    ins("solid_fraction", v_kept / cyl_vol);
    ins("solid_fraction_box", v_all / (lx * ly * column_height));
    ins("contacts", n_c);
    ins(
        "mean_coordination",
        if particles.is_empty() {
            0.0
        } else {
            2.0 * n_c / particles.len() as f64
        },
    );
    ins(
        "particles_without_contact",
        z.iter().filter(|&&k| k == 0).count() as f64,
    );
    ins("rattlers_removed", rattlers as f64);
    ins(
        "contacts_with_gap",
        contacts.iter().filter(|c| c.overlap < 0.0).count() as f64,
    );
    ins(
        "contacts_with_force",
        forces.iter().filter(|&&f| f > 0.0).count() as f64,
    );
    ins(
        "overlap_mean_m",
        if n_c > 0.0 {
            overlaps.iter().sum::<f64>() / n_c
        } else {
            0.0
        },
    );
    ins(
        "overlap_max_m",
        overlaps
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
            .max(0.0),
    );
    ins(
        "overlap_min_m",
        overlaps
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
            .min(0.0),
    );
    ins("overlap_median_m", median(&mut overlaps));
    ins(
        "normal_force_mean_n",
        if n_c > 0.0 {
            forces.iter().sum::<f64>() / n_c
        } else {
            0.0
        },
    );
    ins(
        "normal_force_max_n",
        forces.iter().copied().fold(0.0, f64::max),
    );
    ins("normal_force_median_n", median(&mut forces));
    ins("steps", sim.step as f64);
    ins("simulated_time_s", sim.step as f64 * dt);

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
        summary,
    };
    packing.validate(std::path::Path::new("(generated packing)"))?;
    sim.report(GenPhase::Done, ke, 0);
    Ok(packing)
}
