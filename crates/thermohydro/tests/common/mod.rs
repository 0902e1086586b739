#![allow(dead_code)]
use frostdem_format::{PackingFile, Particle, packing_from_particles};
use frostdem_thermohydro::scene::*;
use frostdem_thermohydro::{RunResult, Simulation};

/// A heat-only scene without plates, unscaled Hertz conductances, no snapshots.
pub fn heat_scene() -> Scene {
    let mut s = Scene::paper(-7.0);
    s.packing = PackingSource::Path("unused.json".into());
    s.plates = Plates::default();
    s.processes = Processes {
        heat: true,
        phase_change: false,
        water_migration: false,
    };
    s.heat.conductance = ConductanceMode::HertzPaper;
    s.output.snapshot_min = vec![];
    s.output.sensor_heights_m = vec![];
    s
}

pub fn run(sim: &mut Simulation) -> RunResult {
    sim.run(&mut |_| {}).expect("run")
}

pub fn two_particles(r1: f64, r2: f64) -> PackingFile {
    packing_from_particles(
        vec![
            Particle {
                center: [r2, r2, r1],
                radius: r1,
            },
            Particle {
                center: [r2, r2, 2.0 * r1 + r2],
                radius: r2,
            },
        ],
        1e-9,
        "pair",
    )
}

/// erf by its Taylor series (|x| ≤ 4 gives ~1e-13 in f64).
pub fn erf(x: f64) -> f64 {
    if x.abs() > 5.0 {
        return x.signum();
    }
    let mut sum = 0.0;
    let mut term = x; // x^(2n+1) (-1)^n / n!
    let mut n = 0.0;
    loop {
        let t = term / (2.0 * n + 1.0);
        sum += t;
        if t.abs() < 1e-17 * sum.abs().max(1e-300) {
            break;
        }
        n += 1.0;
        term *= -x * x / n;
        if n > 400.0 {
            break;
        }
    }
    sum * 2.0 / std::f64::consts::PI.sqrt()
}

pub fn erfc(x: f64) -> f64 {
    1.0 - erf(x)
}

/// Sets the scheme by name: "explicit", "implicit" (backward Euler) or "bdf2".
pub fn set_scheme(scene: &mut Scene, name: &str) {
    scene.time.scheme = if name == "explicit" {
        Scheme::Explicit
    } else {
        Scheme::Implicit
    };
    scene.time.implicit_method = if name == "bdf2" {
        ImplicitMethod::Bdf2
    } else {
        ImplicitMethod::BackwardEuler
    };
}
