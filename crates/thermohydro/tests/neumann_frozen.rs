//! Two-phase Neumann freezing with different frozen and unfrozen conductivities and heat
//! capacities on a chain: the closed-form test of the frozen-conductivity factor on the plate
//! contacts (issue 10). Without the factor on the plate contact the first contact keeps the
//! unfrozen conductivity, an extra resistance d (1/K − 1/K_fr) at the cold plate that grows with
//! the spacing d; the front then falls several per cent behind.
use frostdem_format::chain;
use frostdem_testkit::*;
use frostdem_thermohydro::Simulation;
use frostdem_thermohydro::verification::neumann_lambda_two_k;

/// Chain of `nn` spheres of radius `r`, the first one a −10 °C plate; step curve at 0 °C,
/// k_ph = ∞, K = 1.32 and K_fr = 2.4 W/(m·K) (so the frozen and unfrozen heat capacities and
/// conductivities both differ), initially +4 °C. At every record (each 30 min from 1 h to 6 h)
/// the discrete front X = d/2 + d Σ_k (frozen fraction of k) is compared with
/// X = 2λ sqrt(α_s t), λ from the two-conductivity Neumann equation, for each integrator.
///
/// Tolerance 1 %. Measured with the fix (worst record over the four integrators): 0.97 % at
/// d = 1.5 mm, 0.52 % at d = 0.75 mm; with the unscaled plate contacts 5.6 % and 2.7 %. What is
/// left is first order in d and not the plate's: the element at the front mixes K and K_fr
/// linearly in its ice share (MODEL §4), which lags the sharp front of the closed form (3.7 % at
/// d = 6 mm); that is why the spacings here are smaller than the one-conductivity test's.
fn check_spacing(r: f64, nn: usize) {
    let d = 2.0 * r;
    let (k, kfr) = (1.32, 2.4);
    let packing = chain(nn, r);
    let mut scene = stefan_chain_scene(d);
    scene.heat.frozen_conductivity = Some(kfr);
    let probe = Simulation::new(&scene, &packing).unwrap();
    let m = &probe.model.mat;
    let w = m.theta0;
    let cs = m.c_dry + m.c_ice_eq * w;
    let cl = m.c_dry + m.c_liq * w;
    assert!(
        cs < 0.9 * cl,
        "the two phases' heat capacities differ: {cs} {cl}"
    );
    let lam = neumann_lambda_two_k(cs, cl, kfr, k, m.latent * w, -10.0, 0.0, 4.0);
    let front = |t: f64| 2.0 * lam * (kfr / cs * t).sqrt();
    let t_end = 6.0 * 3600.0;
    assert!(
        front(t_end) < 0.3 * nn as f64 * d,
        "the far end stays undisturbed"
    );
    scene.time.duration_h = None;
    scene.time.duration_min = Some(t_end / 60.0);
    scene.output.interval_min = 30.0;
    scene.output.snapshot_min = (2..=12).map(|k| 30.0 * k as f64).collect();
    for (scheme, dt) in [
        ("explicit", 2.0),
        ("implicit", 5.0),
        ("bdf2", 5.0),
        ("adaptive", 1.0),
    ] {
        set_scheme(&mut scene, scheme);
        scene.time.dt_s = dt;
        let mut sim = Simulation::new(&scene, &packing).unwrap();
        let res = run(&mut sim);
        assert_eq!(res.snapshots.len(), 11, "{scheme}: one snapshot per record");
        let mut worst = 0.0f64;
        for snap in &res.snapshots {
            let frozen: f64 = snap.theta_l.iter().map(|l| (w - l) / w).sum();
            let x = 0.5 * d + d * frozen;
            let exact = front(snap.time_s);
            let rel = x / exact - 1.0;
            worst = worst.max(rel.abs());
            assert!(
                rel.abs() < 0.01,
                "{scheme} d={d} t={} s: front {x:.5} m vs Neumann {exact:.5} m ({:+.2} %)",
                snap.time_s,
                100.0 * rel
            );
        }
        eprintln!(
            "{scheme} dt={dt} d={d}: worst front error {:.3} %",
            100.0 * worst
        );
        assert_balances(&res, 1e-9, 1e-12, scheme);
    }
}

#[test]
fn neumann_front_with_frozen_conductivity_1_5mm_chain() {
    check_spacing(0.75e-3, 320);
}

#[test]
fn neumann_front_with_frozen_conductivity_0_75mm_chain() {
    check_spacing(0.375e-3, 640);
}
