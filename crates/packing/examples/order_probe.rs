//! Does the order in which the bodies are inserted change rapier's cost per particle-step on
//! the 10⁶-particle specimen's floor? A slab of LAYERS layers of the generator's stage lattice
//! (square layers of spacing s = 2 r_max, every other one shifted by s/2, layers s/√2 apart:
//! twelve touching neighbours) of spheres of radius 1.002 s/2 in the generator's world for
//! `PackingParams::paper_widened(1_000_000)` ([`frostdem_packing::box_world`]: the solver
//! settings, 4 g, the 357.5 mm square floor and its walls; no friction) is stepped 5 times and
//! then timed over STEPS steps, in four insertion orders: the generator's (layer by layer,
//! rows in y, x fastest), Morton (z-order of the lattice indices), tiles of 8 × 8 lattice
//! columns each bottom to top, and a random shuffle; ROUNDS times in turn. Prints the wall
//! time per step and per particle-step and Σ v² after the steps [m²/s²] (the orders step the
//! same slab, not the same bits).
//!
//! ```sh
//! cargo run --release -p frostdem-packing --example order_probe -- LAYERS STEPS ROUNDS
//! ```

use frostdem_packing::{PackingParams, box_world, wall_thickness_m};
use rapier3d::prelude::*;
use std::time::Instant;

/// The generator's world (solver settings, floor and walls) with one ball per point.
fn world(p: &PackingParams, pts: &[[f64; 3]], r: f64) -> PhysicsWorld {
    let g = p.gravity_factor * p.standard_gravity_m_s2;
    let (mut world, _floor) = box_world(p, g, wall_thickness_m(p));
    for pt in pts {
        let body = RigidBodyBuilder::dynamic()
            .translation(Vector::new(pt[0] as Real, pt[1] as Real, pt[2] as Real))
            .can_sleep(false);
        let collider = ColliderBuilder::ball(r as Real)
            .density(p.particle_density_kg_m3 as Real)
            .friction(p.friction as Real)
            .restitution(0.0);
        world.insert(body, collider);
    }
    world
}

/// The Morton key (bits of x, y, z interleaved) of a lattice index.
fn morton(x: u64, y: u64, z: u64) -> u64 {
    let spread = |mut v: u64| {
        let mut out = 0;
        for b in 0..21 {
            out |= (v & 1) << (3 * b);
            v >>= 1;
        }
        out
    };
    spread(x) | (spread(y) << 1) | (spread(z) << 2)
}

fn main() {
    const USAGE: &str =
        "usage: order_probe LAYERS STEPS ROUNDS (three positive integers, e.g. 25 10 2)";
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().ok().filter(|&v: &usize| v > 0))
        .collect::<Option<_>>()
        .filter(|a: &Vec<usize>| a.len() == 3)
        .unwrap_or_else(|| {
            eprintln!("{USAGE}");
            std::process::exit(2)
        });
    let (layers, steps, rounds) = (args[0], args[1], args[2]);
    let p = PackingParams::paper_widened(1_000_000);
    let r_max = p.radius_range().1;
    let s = 2.0 * r_max;
    let h = s / std::f64::consts::SQRT_2;
    // (ix, iy, layer, point): the generator's lattice, touching spheres of radius s/2 · 1.002
    let mut pts: Vec<(u64, u64, u64, [f64; 3])> = Vec::new();
    for layer in 0..layers {
        let off = if layer % 2 == 1 { s } else { s / 2.0 };
        let nx = ((p.box_size_m[0] - 2.0 * off) / s).floor() as u64 + 1;
        let ny = ((p.box_size_m[1] - 2.0 * off) / s).floor() as u64 + 1;
        for iy in 0..ny {
            for ix in 0..nx {
                pts.push((
                    ix,
                    iy,
                    layer as u64,
                    [
                        off + ix as f64 * s,
                        off + iy as f64 * s,
                        r_max + layer as f64 * h,
                    ],
                ));
            }
        }
    }
    let layer_order: Vec<[f64; 3]> = pts.iter().map(|q| q.3).collect();
    let mut m = pts.clone();
    m.sort_by_key(|q| morton(q.0, q.1, q.2));
    let morton_order: Vec<[f64; 3]> = m.iter().map(|q| q.3).collect();
    // columns: tiles of 8 × 8 lattice columns, each tile bottom to top
    let mut c = pts.clone();
    c.sort_by_key(|q| (q.1 / 8, q.0 / 8, q.2, q.1, q.0));
    let tile_order: Vec<[f64; 3]> = c.iter().map(|q| q.3).collect();
    let mut rnd = pts.clone();
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    for i in (1..rnd.len()).rev() {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        rnd.swap(i, (state % (i as u64 + 1)) as usize);
    }
    let random_order: Vec<[f64; 3]> = rnd.iter().map(|q| q.3).collect();
    let r = 0.5 * s * 1.002;
    eprintln!("{} particles, {} layers", pts.len(), layers);
    let orders = [
        ("layers", &layer_order),
        ("morton", &morton_order),
        ("tiles8", &tile_order),
        ("random", &random_order),
    ];
    for round in 0..rounds {
        for (name, o) in orders {
            let mut w = world(&p, o, r);
            for _ in 0..5 {
                w.step();
            }
            let t0 = Instant::now();
            for _ in 0..steps {
                w.step();
            }
            let dt = t0.elapsed().as_secs_f64();
            let ke: f64 = w
                .bodies
                .iter()
                .map(|(_, b)| {
                    let v = b.linvel();
                    (v.x * v.x + v.y * v.y + v.z * v.z) as f64
                })
                .sum();
            println!(
                "round {round} {name:7} {:.3} s per step, {:.2} us per particle-step, sum v2 {ke:.6e}",
                dt / steps as f64,
                dt / steps as f64 / pts.len() as f64 * 1e6
            );
        }
    }
}
