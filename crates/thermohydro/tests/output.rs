//! Output files: every writer produces a parseable file consistent with the in-memory result.
mod common;
use common::*;
use frostdem_format::cubic_lattice;
use frostdem_thermohydro::Simulation;
use frostdem_thermohydro::output::write_run;
use frostdem_thermohydro::scene::*;

#[test]
fn write_run_produces_all_files_consistent_with_the_result() {
    let packing = cubic_lattice(3, 3, 20, 1.5e-3);
    let mut scene = heat_scene();
    scene.processes = Processes::default();
    scene.heat.conductance = ConductanceMode::HertzCalibrated;
    scene.plates.bottom = Some(Plate {
        height_m: 0.004,
        temperature_c: 1.0,
    });
    scene.plates.top = Some(Plate {
        height_m: 0.056,
        temperature_c: -7.0,
    });
    scene.time.scheme = Scheme::Implicit;
    scene.time.dt_s = 60.0;
    scene.time.duration_h = Some(1.0);
    scene.output.interval_min = 15.0;
    scene.output.snapshot_min = vec![0.0, 30.0];
    scene.output.sensor_heights_m = vec![0.04, 0.02, 0.5];
    let mut sim = Simulation::new(&scene, &packing).unwrap();
    let mut calls = 0;
    let res = sim
        .run(&mut |p| {
            calls += 1;
            assert!(p.time_s <= p.end_s);
        })
        .unwrap();
    assert_eq!(res.times_s.len(), 5, "records at 0, 15, 30, 45, 60 min");
    assert_eq!(calls, 5);
    assert_eq!(res.snapshots.len(), 3, "0, 30 min and the end");
    assert!(
        res.sensor_temps_c[2].iter().all(|t| t.is_nan()),
        "a sensor outside the sample reads NaN"
    );
    let dir = tempfile::tempdir().unwrap();
    write_run(dir.path(), &scene, &res, &sim).unwrap();
    let read = |n: &str| std::fs::read_to_string(dir.path().join(n)).unwrap();
    let sensors = read("sensors.csv");
    let lines: Vec<&str> = sensors.lines().collect();
    assert_eq!(lines.len(), 6);
    assert_eq!(lines[0], "time_min,T_0.04m_c,T_0.02m_c,T_0.5m_c");
    let last: Vec<&str> = lines[5].split(',').collect();
    assert_eq!(last[0], "60");
    assert!((last[1].parse::<f64>().unwrap() - res.sensor_temps_c[0][4]).abs() < 1e-12);
    assert_eq!(read("front.csv").lines().count(), 6);
    let wp = read("water_profile.csv");
    assert_eq!(
        wp.lines().count(),
        1 + res.water_profile.values.len() + res.water_profile_fine.values.len()
    );
    assert!(read("temperature_profile.csv").starts_with("height_m,temperature_c\n"));
    assert_eq!(read("diagnostics.csv").lines().count(), 6);
    let summary: serde_json::Value = serde_json::from_str(&read("summary.json")).unwrap();
    assert_eq!(summary["scheme"], "implicit");
    assert!(
        (summary["max_water_content_pct"].as_f64().unwrap() - res.max_water_content_pct).abs()
            < 1e-12
    );
    assert!(summary["k_eff_w_per_m_k"].as_f64().unwrap() > 0.0);
    assert!(summary["stats"]["newton_iterations"].as_u64().unwrap() > 0);
    let back = Scene::from_toml_str(&read("scene.toml"), &dir.path().join("scene.toml")).unwrap();
    assert_eq!(back.time, scene.time);
    assert_eq!(back.plates, scene.plates);
    let pvd = read("run.pvd");
    assert_eq!(pvd.matches("<DataSet").count(), 3);
    assert!(pvd.contains("timestep=\"1800\""));
    let vtp = read("snapshots/step_0002.vtp");
    assert!(vtp.contains(&format!("NumberOfPoints=\"{}\"", packing.particles.len())));
    assert!(vtp.contains("Name=\"theta_i\""));
    // no temporary files left behind
    assert!(
        std::fs::read_dir(dir.path()).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .ends_with(".tmp"))
    );
}

/// A heat-only scene allocates no water state.
#[test]
fn heat_only_scene_has_no_water_state() {
    let packing = cubic_lattice(2, 2, 6, 1.5e-3);
    let scene = heat_scene();
    let sim = Simulation::new(&scene, &packing).unwrap();
    assert!(sim.state.w.is_empty() && sim.state.theta_l.is_empty());
}
