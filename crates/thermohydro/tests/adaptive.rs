//! The adaptive integrator: its achieved error follows the tolerance, on the paper's physics on
//! the tiny packing fixture, for the finite phase-change rate and for equilibrium (k_ph = ∞).
use frostdem_testkit::*;
use frostdem_thermohydro::scene::*;
use frostdem_thermohydro::{RunResult, Simulation};

/// The adaptive scheme at tolerance `tol` on [`tiny_scene`] (the tiny fixture between +1 °C and
/// −7 °C plates, 2 h), with the output of fixtures/scenes/accuracy-tiny.toml: records every
/// 4 min, six sensors, 4 mm slices.
fn adaptive_scene(k_ph: f64, tol: f64) -> Scene {
    let mut s = tiny_scene();
    s.phase_change.k_ph = k_ph;
    s.time.scheme = Scheme::Adaptive;
    s.time.rtol = tol;
    s.time.atol_temperature_k = 10.0 * tol;
    s.time.atol_water = tol;
    s.output.interval_min = 4.0;
    s.output.snapshot_min = vec![];
    s.output.sensor_heights_m = vec![0.017, 0.014, 0.011, 0.008, 0.005, 0.002];
    s.output.slice_m = 0.004;
    s
}

fn run_tiny(k_ph: f64, tol: f64) -> RunResult {
    let mut sim = Simulation::new(&adaptive_scene(k_ph, tol), &tiny_column()).unwrap();
    let r = run(&mut sim);
    assert_balances(&r, 1e-12, 1e-13, &format!("k_ph {k_ph} tol {tol}"));
    r
}

/// RMS differences (sensor temperatures over all records [K], final fine water profile [%]).
fn errors(a: &RunResult, b: &RunResult) -> (f64, f64) {
    let mut s = (0.0, 0usize);
    for (x, y) in a.sensor_temps_c.iter().zip(&b.sensor_temps_c) {
        for (u, v) in x.iter().zip(y) {
            if u.is_finite() && v.is_finite() {
                s.0 += (u - v).powi(2);
                s.1 += 1;
            }
        }
    }
    let (pa, pb) = (&a.water_profile_fine.values, &b.water_profile_fine.values);
    let w = pa.iter().zip(pb).map(|(u, v)| (u - v).powi(2)).sum::<f64>() / pa.len() as f64;
    ((s.0 / s.1 as f64).sqrt(), w.sqrt())
}

/// Error against a run at a 100× tighter tolerance than the tightest: the sensor error falls by
/// a factor 2–30 per decade of tolerance (proportional to it within the spread a step-size
/// controller allows); the final 2 mm water profile, which on this tiny packing is a handful of
/// elements per slice and moves in jumps where one element crosses the migration switch, must
/// fall every decade and by ≥ 5× over the two (measured: 3.8e-2, 6.8e-3, 5.8e-3 %); and every
/// run is close to the reference in absolute terms.
#[test]
fn achieved_error_follows_the_tolerance() {
    for k_ph in [0.0051, f64::INFINITY] {
        let reference = run_tiny(k_ph, 1e-7);
        let mut last: Option<(f64, f64, u64)> = None;
        let mut water = Vec::new();
        for tol in [1e-3, 1e-4, 1e-5] {
            let r = run_tiny(k_ph, tol);
            let (es, ew) = errors(&r, &reference);
            eprintln!(
                "k_ph {k_ph} tol {tol:e}: {} steps, sensors {es:.3e} K, water {ew:.3e} %",
                r.stats.substeps
            );
            assert!(
                es < 50.0 * tol && ew < 1000.0 * tol,
                "k_ph {k_ph} tol {tol}: errors {es} K / {ew} % out of proportion to the tolerance"
            );
            if let Some((ls, lw, steps)) = last {
                assert!(
                    r.stats.substeps > steps,
                    "a tighter tolerance takes more steps"
                );
                let ratio = ls / es;
                assert!(
                    (2.0..=30.0).contains(&ratio),
                    "k_ph {k_ph}: sensor error fell by {ratio} from tol {} to {tol}",
                    tol * 10.0
                );
                assert!(
                    ew < lw,
                    "k_ph {k_ph}: water error {lw} → {ew} from tol {} to {tol}",
                    tol * 10.0
                );
            }
            last = Some((es, ew, r.stats.substeps));
            water.push(ew);
        }
        assert!(
            water[0] > 5.0 * water[2],
            "k_ph {k_ph}: water error over two decades of tolerance: {water:?}"
        );
    }
}

/// The FGMRES absolute tolerance (`time.linear_abs_fraction`, a fraction of the Newton
/// tolerance) stops solves that the relative tolerance would carry on: at 0.5, at the default
/// 0.8 and at the largest allowed, 1, the run takes fewer linear iterations than with the
/// relative tolerance alone (0), and its answer moves by less than the error the tolerance
/// allows (each correction's error stays a fraction of what the Newton test accepts): sensors
/// by ≤ 20 tol K (measured ≤ 1.0e-3 K; the strict run's own error at tol = 1e-4 is
/// 1.1e-3–1.7e-3 K against a 100× tighter run; the proportionality bound of
/// `achieved_error_follows_the_tolerance` is 50 tol), the final 2 mm water profile by ≤ 500 tol
/// %, half the bound of `achieved_error_follows_the_tolerance` (this profile moves in jumps
/// where one element crosses the migration switch: measured 2.4e-2 % at 0.5, the strict run's
/// own error 6e-3 to 2e-2 %), for the finite rate and for equilibrium.
#[test]
fn linear_absolute_tolerance_keeps_the_answer() {
    for k_ph in [0.0051, f64::INFINITY] {
        let tol = 1e-4;
        let with = |frac: f64| {
            let mut scene = adaptive_scene(k_ph, tol);
            scene.time.linear_abs_fraction = frac;
            let mut sim = Simulation::new(&scene, &tiny_column()).unwrap();
            let r = run(&mut sim);
            assert_balances(&r, 1e-12, 1e-13, &format!("k_ph {k_ph} fraction {frac}"));
            r
        };
        let strict = with(0.0);
        for frac in [0.5, 0.8, 1.0] {
            let r = with(frac);
            let (ds, dw) = errors(&r, &strict);
            eprintln!(
                "k_ph {k_ph} fraction {frac}: {} against {} FGMRES iterations; moved {ds:.2e} K \
                 / {dw:.2e} %",
                r.stats.cg_iterations, strict.stats.cg_iterations
            );
            assert!(
                r.stats.cg_iterations < strict.stats.cg_iterations,
                "k_ph {k_ph} fraction {frac}: {} FGMRES iterations against {}",
                r.stats.cg_iterations,
                strict.stats.cg_iterations
            );
            assert!(
                ds <= 20.0 * tol && dw <= 500.0 * tol,
                "k_ph {k_ph} fraction {frac}: moved {ds:e} K / {dw:e} %"
            );
        }
    }
}

/// The absolute linear stop leaves the near-dry case of the stability matrix (θ0 = 0.02,
/// w0 = 1.52 %, suction ≈ 2e15 Pa) as it is without it: its first step's Newton diverges
/// whatever the fraction (the dry elements' heads lose all precision) and the run ends at
/// t = 0 with the nearly-dry cause and the same message (the same update norm to the last
/// digit: the same solves), not with a different failure.
#[test]
fn absolute_linear_stop_leaves_the_near_dry_case_as_it_is() {
    let fail = |frac: f64| {
        let mut scene = adaptive_scene(0.0051, 1e-4);
        scene.initial.water_content_pct = 0.02 / 1.3176 * 100.0;
        scene.time.linear_abs_fraction = frac;
        let mut sim = Simulation::new(&scene, &tiny_column()).unwrap();
        match sim.run(&mut |_| {}) {
            Ok(_) => panic!("fraction {frac}: the near-dry run finished"),
            Err(e) => e.to_string(),
        }
    };
    let strict = fail(0.0);
    assert!(strict.contains("nearly dry"), "{strict}");
    assert_eq!(fail(0.5), strict);
    assert_eq!(fail(0.8), strict);
    assert_eq!(fail(1.0), strict);
}
