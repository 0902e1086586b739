//! Issue 11: a 1e5 h run at 3600 s steps ended with an energy residual of 6.0e-8 (tiny fixture),
//! above the 1e-9 of docs/stability.md. Cause: the running plate-heat sums grow without bound at
//! a steady state while their sum stays small, and plain `+=` drifted by a correlated half ulp
//! per step (integrators/plate_heat.rs); the sums are now compensated. A 12-sphere chain between
//! two plates, heat only, 1e5 steps of 3600 s in both fixed-step schemes' implicit variants.
use frostdem_testkit::{heat_scene, plate, run, set_scheme};
use frostdem_thermohydro::Simulation;
use frostdem_thermohydro::scene::Plates;

#[test]
fn a_hundred_thousand_hour_steps_keep_the_energy_balance() {
    let r = 1.5e-3;
    let packing = frostdem_format::chain(12, r);
    for method in ["implicit", "bdf2"] {
        let mut s = heat_scene();
        set_scheme(&mut s, method);
        s.plates = Plates {
            bottom: Some(plate(2.0 * r, 1.0)),
            top: Some(plate(22.0 * r, -7.0)),
        };
        s.initial.temperature_c = 10.0;
        s.time.dt_s = 3600.0;
        s.time.duration_h = Some(1e5);
        s.time.duration_min = None;
        s.output.interval_min = 60.0 * 1e4;
        let mut sim = Simulation::new(&s, &packing).unwrap();
        let res = run(&mut sim);
        assert_eq!(res.stats.steps, 100_000);
        let worst = res
            .diagnostics
            .iter()
            .map(|d| d.energy_residual_rel)
            .fold(0.0, f64::max);
        let flow = res.diagnostics.last().unwrap().bottom_heat_flow_w;
        println!(
            "ENERGY-LONG | {method} | steady flow {flow:.4e} W | largest energy residual {worst:.2e}"
        );
        assert!(worst < 1e-10, "{method}: energy residual {worst:e}");
    }
}
