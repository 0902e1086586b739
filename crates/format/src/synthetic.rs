//! Small synthetic packings (chains, lattices, a scatter of spheres) for tests and verification scenes. They use the
//! same file format as generated packings, with generator name `"synthetic"`; contacts come from a
//! cell-list search (no parry3d, so the solver's tests need no geometry engine).

use crate::{
    Contact, Container, Generator, PackingFile, Particle, SCHEMA_VERSION, Units, params_hash,
};
use std::collections::{BTreeMap, HashMap};

/// Builds a packing from particles, with contacts for every pair whose surfaces are within
/// `gap_tolerance` [m] (overlap ≥ −gap_tolerance), found with a uniform cell list. `label` is
/// recorded as the generator parameters. Normal forces are left unset.
pub fn packing_from_particles(
    particles: Vec<Particle>,
    gap_tolerance: f64,
    label: &str,
) -> PackingFile {
    let r_max = particles.iter().map(|p| p.radius).fold(0.0, f64::max);
    let cell = (2.0 * r_max + gap_tolerance).max(1e-12);
    let key = |x: &[f64; 3]| -> (i64, i64, i64) {
        (
            (x[0] / cell).floor() as i64,
            (x[1] / cell).floor() as i64,
            (x[2] / cell).floor() as i64,
        )
    };
    let mut grid: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::new();
    for (k, p) in particles.iter().enumerate() {
        grid.entry(key(&p.center)).or_default().push(k as u32);
    }
    let mut contacts = Vec::new();
    for (i, p) in particles.iter().enumerate() {
        let (cx, cy, cz) = key(&p.center);
        let mut near = Vec::new();
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(list) = grid.get(&(cx + dx, cy + dy, cz + dz)) {
                        near.extend(list.iter().copied().filter(|&j| j as usize > i));
                    }
                }
            }
        }
        near.sort_unstable();
        for j in near {
            let q = &particles[j as usize];
            contacts.extend(Contact::between(i as u32, j, p, q, gap_tolerance));
        }
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in &particles {
        for a in 0..3 {
            lo[a] = lo[a].min(p.center[a] - p.radius);
            hi[a] = hi[a].max(p.center[a] + p.radius);
        }
    }
    let params = serde_json::json!({ "label": label, "gap_tolerance": gap_tolerance });
    let version = env!("CARGO_PKG_VERSION").to_string();
    PackingFile {
        schema_version: SCHEMA_VERSION,
        units: Units::default(),
        generator: Generator {
            name: "synthetic".into(),
            params_hash: params_hash("synthetic", &version, &params),
            version,
            seed: 0,
            params,
            versions: BTreeMap::new(),
        },
        container: Container {
            box_size: [(hi[0]).max(1e-9), (hi[1]).max(1e-9), (hi[2]).max(1e-9)],
            column_height: hi[2].max(0.0),
            cylinder: None,
        },
        particles,
        contacts,
        summary: BTreeMap::new(),
    }
}

/// A vertical chain of `n` equal spheres of radius `radius` [m], touching (centre spacing
/// 2·radius), the first centred at `z = radius`.
pub fn chain(n: usize, radius: f64) -> PackingFile {
    let particles = (0..n)
        .map(|k| Particle {
            center: [radius, radius, radius * (1.0 + 2.0 * k as f64)],
            radius,
        })
        .collect();
    packing_from_particles(particles, radius * 1e-6, &format!("chain n={n} r={radius}"))
}

/// A simple cubic lattice of `nx × ny × nz` touching spheres of radius `radius` [m] (spacing
/// 2·radius), with the lowest layer centred at `z = radius`; each sphere touches its six
/// axis neighbours.
pub fn cubic_lattice(nx: usize, ny: usize, nz: usize, radius: f64) -> PackingFile {
    let mut particles = Vec::with_capacity(nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let c = |m: usize| radius * (1.0 + 2.0 * m as f64);
                particles.push(Particle {
                    center: [c(i), c(j), c(k)],
                    radius,
                });
            }
        }
    }
    packing_from_particles(
        particles,
        radius * 1e-6,
        &format!("cubic {nx}x{ny}x{nz} r={radius}"),
    )
}

/// A fixed pseudo-random sequence of numbers in [0, 1) from `seed` (Knuth's MMIX linear
/// congruential generator x ← 6364136223846793005 x + 1442695040888963407 mod 2⁶⁴, the top 53 bits
/// of x as the fraction): the same numbers on every machine, for synthetic test geometry that
/// must not depend on a random-number crate's version.
pub fn unit_sequence(seed: u64) -> impl FnMut() -> f64 {
    let mut x = seed;
    move || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `n` spheres of radii 1–3 mm at pseudo-random places in a 36 mm × 36 mm × ≈ 53 mm box (a fixed
/// linear congruential sequence, so the same packing every call; overlaps allowed, no contacts:
/// gap tolerance 0). For statistics that need several radii and no particular structure.
pub fn scatter(n: usize) -> PackingFile {
    let mut rnd = unit_sequence(12345);
    let particles = (0..n)
        .map(|_| {
            let r = 0.001 + 0.002 * rnd();
            Particle {
                center: [0.003 + 0.03 * rnd(), 0.003 + 0.03 * rnd(), r + 0.05 * rnd()],
                radius: r,
            }
        })
        .collect();
    packing_from_particles(particles, 0.0, "scatter")
}
