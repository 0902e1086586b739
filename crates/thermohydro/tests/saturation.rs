//! Near saturation (issue 11): every scheme that hands overfilled water back
//! (`water/pore_full.rs`) ends with θ_l ≤ θ_s to round-off, both balances closed.
//!
//! The scene is the stability matrix's base (tests/stability.rs `base`): the tiny fixture, a
//! +1 °C plate below 5 mm and a −7 °C plate above 25 mm, 2 h from +10 °C, records every 10 min.
//! At w0 = 38.8 % (θ0 = 0.5112 = 0.9984 θ_s) the adaptive scheme ended 7.0e-12 above θ_s: the
//! balance projection spread Newton's water residual over every element, full ones included,
//! and an element at θ_s inside a block of full elements (its inflow closed, no neighbour above
//! its head) could not hand its share back upstream; the projection now leaves such elements
//! out (`adaptive/elements.rs`, `cap_water_projection`), and the hand-back starts from the
//! projected θ_l.
//!
//! Bound: 1e-14 absolute, ≈ 90 ulps of θ_s = 0.512 (1 ulp = 1.1e-16). What is left is the
//! rounding of the hand-back's transfers (one subtraction per cut, a few cuts per element and
//! step) and of the closure θ_l = f (W − Î) + (1 − f) u after them; measured: 1.1e-16 at
//! 38.8 %, 1.1e-15 at 38.85 %.

use frostdem_format::read_packing;
use frostdem_testkit::{fixture, theta_l_excess};
use frostdem_thermohydro::Simulation;
use frostdem_thermohydro::scene::{PackingSource, Plate, Scene, Scheme};

/// θ_l − θ_s may exceed 0 by this much [-] (module doc).
const BOUND: f64 = 1e-14;

fn scene(scheme: Scheme, w0: f64) -> Scene {
    let mut s = Scene::paper(-7.0);
    s.packing = PackingSource::Path(fixture("tiny-column.json"));
    s.plates.bottom = Some(Plate::fixed(0.005, 1.0));
    s.plates.top = Some(Plate::fixed(0.025, -7.0));
    s.time.scheme = scheme;
    s.time.dt_s = if scheme == Scheme::Explicit {
        2.0
    } else {
        60.0
    };
    s.time.duration_h = Some(2.0);
    s.output.interval_min = 10.0;
    s.output.snapshot_min = vec![0.0, 30.0, 60.0, 90.0];
    s.output.sensor_heights_m = vec![0.015, 0.01, 0.005];
    s.output.sensor_slab_m = 0.003;
    s.initial.water_content_pct = w0;
    s
}

#[test]
fn nearly_saturated_runs_end_at_theta_s_to_round_off() {
    let p = read_packing(&fixture("tiny-column.json")).unwrap();
    for (sc, w0) in [
        (Scheme::Adaptive, 38.8),
        (Scheme::Adaptive, 38.85),
        (Scheme::Explicit, 38.8),
    ] {
        let s = scene(sc, w0);
        let mut sim = Simulation::new(&s, &p).unwrap();
        let res = sim.run(&mut |_| {}).unwrap();
        let theta_s = sim.model.mat.theta_s;
        let over = theta_l_excess(&res, theta_s).max(
            sim.state
                .theta_l
                .iter()
                .map(|t| t - theta_s)
                .fold(f64::NEG_INFINITY, f64::max),
        );
        println!(
            "SATURATION | w0 = {w0} % | {} | largest θ_l − θ_s = {over:.2e}",
            sc.name()
        );
        assert!(
            over <= BOUND,
            "{} at w0 = {w0} %: θ_l − θ_s = {over:e}",
            sc.name()
        );
        assert!(over > -1e-3, "{}: it reaches saturation", sc.name());
        for d in &res.diagnostics {
            assert!(d.theta_i_max >= 0.0 && d.theta_l_min > 0.0);
            assert!(
                d.water_residual_rel < 1e-11 && d.energy_residual_rel < 1e-9,
                "{d:?}"
            );
        }
        assert!(
            res.diagnostics.iter().any(|d| d.theta_i_max > 0.0),
            "ice forms"
        );
    }
}
