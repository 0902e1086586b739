//! Checks of a finished run, and of the optional Python readers.

use frostdem_format::PackingFile;
use frostdem_thermohydro::scene::Scene;
use frostdem_thermohydro::{RunResult, Simulation};

/// Runs a built simulation to its end without an observer; panics naming the error.
pub fn run(sim: &mut Simulation) -> RunResult {
    sim.run(&mut |_| {}).expect("run")
}

/// Runs `scene` on `packing` for `t_end` [s] in 400 steps of its scheme, recording four times
/// (for a steady state reached long before the end); returns the simulation and its result.
pub fn run_to_steady(
    scene: &mut Scene,
    packing: &PackingFile,
    t_end: f64,
) -> (Simulation, RunResult) {
    scene.time.dt_s = t_end / 400.0;
    scene.time.duration_h = None;
    scene.time.duration_min = Some(t_end / 60.0);
    scene.output.interval_min = t_end / 60.0 / 4.0;
    let mut sim = Simulation::new(scene, packing).unwrap();
    let res = run(&mut sim);
    (sim, res)
}

/// Asserts the run's relative energy and water balance residuals are below the given bounds;
/// `what` labels the case in the failure message.
pub fn assert_balances(res: &RunResult, energy: f64, water: f64, what: &str) {
    assert!(
        res.energy_residual_rel < energy,
        "{what}: energy residual {} ≥ {energy:e}",
        res.energy_residual_rel
    );
    assert!(
        res.water_residual_rel < water,
        "{what}: water residual {} ≥ {water:e}",
        res.water_residual_rel
    );
}

/// Whether VTK's Python reader can run here (`python3 -c "import vtk"`); see
/// [`python_module_available`].
pub fn vtk_reader_available() -> bool {
    python_module_available("vtk")
}

/// Whether python3 can import `module` (the readers the output checks drive: `vtk`, ParaView's
/// readers, and `pandas`). Where it cannot, the check is skipped with a printed reason, unless
/// `FROSTDEM_REQUIRE_VTK` is set (as `.ci/run` sets it, after installing both wheels): then a
/// missing module fails the test.
pub fn python_module_available(module: &str) -> bool {
    let ok = std::process::Command::new("python3")
        .args(["-c", &format!("import {module}")])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var_os("FROSTDEM_REQUIRE_VTK").is_none(),
            "FROSTDEM_REQUIRE_VTK is set but python3 cannot import {module} (python3 -m pip install {module})"
        );
        eprintln!(
            "skipped: this check needs python3 with the {module} wheel (python3 -m pip install {module})"
        );
    }
    ok
}

/// The lines of a run's CSV file without the `#` comment lines that open it (the frame, the
/// faces, the time unit): the column header, then one line per row.
pub fn csv_lines(text: &str) -> Vec<&str> {
    text.lines().filter(|l| !l.starts_with('#')).collect()
}

/// The largest θ_l − θ_s over the run's records [-] (negative when no record reached
/// saturation).
pub fn theta_l_excess(res: &RunResult, theta_s: f64) -> f64 {
    res.diagnostics
        .iter()
        .map(|d| d.theta_l_max - theta_s)
        .fold(f64::NEG_INFINITY, f64::max)
}
