//! The scenes and packings the tests build in code.

use crate::paths::tiny_column_path;
use frostdem_format::{PackingFile, Particle, packing_from_particles};
use frostdem_thermohydro::scene::*;

/// A plate face at `height_m` [m] held at `temperature_c` [°C].
pub fn plate(height_m: f64, temperature_c: f64) -> Plate {
    Plate::fixed(height_m, temperature_c)
}

/// The paper's physics (`Scene::paper(-7.0)`: all processes, default parameters, from +10 °C)
/// on the tiny packing ([`tiny_column_path`]) with the plates of
/// `fixtures/scenes/accuracy-tiny.toml`: +1 °C below z = 5 mm, −7 °C above z = 25 mm (a 20 mm
/// sample), 2 h, sensors averaging over 3 mm slabs. The scheme, step and output cadence are the
/// paper's defaults; each test sets its own.
pub fn tiny_scene() -> Scene {
    let mut s = Scene::paper(-7.0);
    s.packing = PackingSource::Path(tiny_column_path());
    s.plates.bottom = Some(plate(0.005, 1.0));
    s.plates.top = Some(plate(0.025, -7.0));
    s.time.duration_h = Some(2.0);
    s.output.sensor_slab_m = 0.003;
    s
}

/// A heat-only scene without plates, unscaled Hertz conductances, no snapshots, no sensors (the
/// packing path is a placeholder: the tests pass the packing itself).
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

/// [`heat_scene`] with all processes (heat, phase change, migration) and Hertz-calibrated
/// conductances, between a bottom and a top plate given as `(height_m, temperature_c)` (`None`:
/// no plate).
pub fn coupled_scene(bottom: Option<(f64, f64)>, top: Option<(f64, f64)>) -> Scene {
    let mut scene = heat_scene();
    scene.processes = Processes::default();
    scene.heat.conductance = ConductanceMode::HertzCalibrated;
    scene.plates.bottom = bottom.map(|(h, t)| plate(h, t));
    scene.plates.top = top.map(|(h, t)| plate(h, t));
    scene
}

/// The one-phase-change Stefan problem on a chain of spacing `d` [m]: heat and equilibrium
/// phase change (step curve, T_f = 0 °C, k_ph = ∞), no migration, Hertz-calibrated
/// conductances, the sample at +4 °C and a bottom plate at −10 °C one spacing below.
pub fn stefan_chain_scene(d: f64) -> Scene {
    let mut scene = heat_scene();
    scene.processes = Processes {
        heat: true,
        phase_change: true,
        water_migration: false,
    };
    scene.heat.conductance = ConductanceMode::HertzCalibrated;
    scene.phase_change.curve = CurveKind::Step;
    scene.phase_change.freezing_temperature_c = 0.0;
    scene.phase_change.k_ph = f64::INFINITY;
    scene.initial.temperature_c = 4.0;
    scene.plates.bottom = Some(plate(d, -10.0));
    scene
}

/// Sets the scheme by name: "explicit", "implicit" (backward Euler), "bdf2" or "adaptive"
/// (anything else: backward Euler).
pub fn set_scheme(scene: &mut Scene, name: &str) {
    scene.time.scheme = match name {
        "explicit" => Scheme::Explicit,
        "adaptive" => Scheme::Adaptive,
        _ => Scheme::Implicit,
    };
    scene.time.implicit_method = if name == "bdf2" {
        ImplicitMethod::Bdf2
    } else {
        ImplicitMethod::BackwardEuler
    };
}

/// Two touching spheres of radii `r1` (below) and `r2` (above) [m] on the z axis.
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

/// `scene` run to its end with `scheme` (a [`set_scheme`] name) at step `dt` [s]; returns the
/// simulation (its final state) and the result.
pub fn run_scheme(
    scene: &mut Scene,
    packing: &PackingFile,
    scheme: &str,
    dt: f64,
) -> (
    frostdem_thermohydro::Simulation,
    frostdem_thermohydro::RunResult,
) {
    set_scheme(scene, scheme);
    scene.time.dt_s = dt;
    let mut sim = frostdem_thermohydro::Simulation::new(scene, packing).unwrap();
    let res = crate::checks::run(&mut sim);
    (sim, res)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::paths::tiny_scene_path;

    /// The code's tiny scene and the fixture file describe the same sample: packing, plates,
    /// initial state, duration and sensor slab (the file is what the binary's tests run).
    #[test]
    fn tiny_scene_matches_the_fixture_file() {
        let file = Scene::from_file(&tiny_scene_path()).expect("accuracy-tiny.toml");
        let code = tiny_scene();
        let canon = |s: &Scene| match &s.packing {
            PackingSource::Path(p) => p.canonicalize().expect("the packing exists"),
            other => panic!("a packing path, got {other:?}"),
        };
        assert_eq!(canon(&code), canon(&file));
        assert_eq!(code.plates, file.plates);
        assert_eq!(code.initial, file.initial);
        assert_eq!(code.output.sensor_slab_m, file.output.sensor_slab_m);
        let minutes = |s: &Scene| {
            s.time
                .duration_min
                .or(s.time.duration_h.map(|h| 60.0 * h))
                .unwrap()
        };
        assert_eq!(minutes(&code), minutes(&file));
    }
}
