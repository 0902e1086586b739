//! Phase change and water migration: Neumann (Stefan) freezing, water steady state,
//! conservation to round-off, boundary-flux energy budget.
use frostdem_format::{chain, cubic_lattice};
use frostdem_testkit::*;
use frostdem_thermohydro::Simulation;
use frostdem_thermohydro::scene::*;
use frostdem_thermohydro::verification::neumann_lambda;

/// Long chain, cold plate at one end, isothermal step curve, k_ph = ∞. The discrete front
/// X = d/2 + d Σ_k (frozen fraction of element k) follows 2λ sqrt(α_s t).
/// Tolerance 1 %: the enthalpy method's front on a grid of d = 3 mm advances element by element
/// (a staircase of up to ≈ d/2 around the exact curve at early times; measured 0.2 % at X ≈ 33 mm),
/// and time stepping adds well under 0.5 % at these steps.
#[test]
fn neumann_two_phase_freezing_front() {
    let r = 1.5e-3;
    let d = 2.0 * r;
    let nn = 160;
    let packing = chain(nn, r);
    let mut scene = stefan_chain_scene(d);
    let probe = Simulation::new(&scene, &packing).unwrap();
    let net = &probe.model.net;
    let m = &probe.model.mat;
    let area = net.volume[0] / d;
    let k = net.h[0] * d / area;
    assert!((k - 1.32).abs() < 1e-9, "chain calibrated to K: {k}");
    let w = m.theta0;
    let cs = m.c_dry + m.c_ice_eq * w;
    let cl = m.c_dry + m.c_liq * w;
    let lv = m.latent * w;
    let lam = neumann_lambda(cs, cl, k, lv, -10.0, 0.0, 4.0);
    let front = |t: f64| 2.0 * lam * (k / cs * t).sqrt();
    let t_end = 6.0 * 3600.0;
    assert!(
        front(t_end) < 0.3 * nn as f64 * d,
        "the far end stays undisturbed"
    );
    for (scheme, dt) in [
        (Scheme::Explicit, 2.0),
        (Scheme::Implicit, 10.0),
        (Scheme::Adaptive, 1.0),
    ] {
        for t in [t_end / 4.0, t_end] {
            scene.time.scheme = scheme;
            scene.time.dt_s = dt;
            scene.time.duration_h = None;
            scene.time.duration_min = Some(t / 60.0);
            scene.output.interval_min = t / 60.0;
            let mut sim = Simulation::new(&scene, &packing).unwrap();
            run(&mut sim);
            let frozen: f64 = (0..sim.model.net.n)
                .map(|i| (w - sim.state.theta_l[i]) / w)
                .sum();
            let x = 0.5 * d + d * frozen;
            let exact = front(t);
            eprintln!("{scheme:?} dt={dt} t={t}: front {x:.5} m vs Neumann {exact:.5} m");
            assert!(
                (x / exact - 1.0).abs() < 0.01,
                "{scheme:?} t={t}: front {x} vs Neumann {exact}"
            );
        }
    }
}

/// Closed column at uniform temperature: water settles to a uniform total head
/// (−s/(ρ_w g) + z = const, suction balancing gravity), wetter at the bottom; mass conserved.
#[test]
fn water_reaches_the_gravity_suction_balance() {
    let r = 1.5e-3;
    let packing = chain(40, r);
    let mut scene = heat_scene();
    scene.processes = Processes {
        heat: true,
        phase_change: true,
        water_migration: true,
    };
    scene.heat.conductance = ConductanceMode::HertzCalibrated;
    scene.initial.temperature_c = 5.0;
    for (scheme, dt) in [
        ("implicit", 600.0),
        ("explicit", 60.0),
        ("bdf2", 600.0),
        ("adaptive", 1.0),
    ] {
        set_scheme(&mut scene, scheme);
        scene.time.dt_s = dt;
        // a uniform head within 1e-5 m needs θ to ≈ 1e-9 here (dφ/dθ ≈ 1e4 m): the adaptive
        // scheme's Newton stops at a fraction of its water tolerance, so set that tolerance
        scene.time.atol_water = 1e-10;
        scene.time.rtol = 1e-9;
        scene.time.duration_h = Some(60.0);
        scene.time.duration_min = None;
        scene.output.interval_min = 600.0;
        let mut sim = Simulation::new(&scene, &packing).unwrap();
        let res = run(&mut sim);
        let m = &sim.model.mat;
        let phi: Vec<f64> = (0..sim.model.net.n)
            .map(|i| {
                frostdem_thermohydro::water::head(
                    m,
                    sim.state.theta_l[i],
                    sim.model.net.center[i][2],
                )
                .0
            })
            .collect();
        let mean = phi.iter().sum::<f64>() / phi.len() as f64;
        let spread = phi.iter().map(|p| (p - mean).abs()).fold(0.0, f64::max);
        let th0 = &sim.state.theta_l;
        eprintln!(
            "{scheme:?}: head spread {spread:e} m, θ bottom {} top {}, water res {:e}, stats {:?}",
            th0[0],
            th0[th0.len() - 1],
            res.water_residual_rel,
            res.stats
        );
        assert!(
            spread < 1e-5,
            "{scheme:?}: head spread {spread} m (column 0.12 m)"
        );
        let th = &sim.state.theta_l;
        assert!(
            th[0] > th[th.len() - 1] + 1e-5,
            "{scheme:?}: wetter at the bottom: {} vs {}",
            th[0],
            th[th.len() - 1]
        );
        assert!(th.windows(2).all(|p| p[0] > p[1]), "{scheme:?}: monotone");
        assert_balances(&res, 1e-12, 1e-13, &format!("{scheme:?}"));
        if scheme == "explicit" {
            assert!(
                res.stats.substeps > res.stats.steps,
                "explicit water at 60 s sub-steps: {:?}",
                res.stats
            );
        }
    }
}

/// Insulated, impermeable lattice with a temperature gradient across freezing, all processes:
/// total enthalpy and water mass are constant to round-off (both schemes, finite and infinite k_ph).
#[test]
fn insulated_coupled_run_conserves_energy_and_water_to_round_off() {
    let packing = cubic_lattice(4, 4, 12, 1.5e-3);
    for (scheme, dt, kph) in [
        ("explicit", 2.0, 0.0051),
        ("implicit", 60.0, 0.0051),
        ("implicit", 60.0, f64::INFINITY),
        ("explicit", 2.0, f64::INFINITY),
        ("bdf2", 60.0, 0.0051),
        ("bdf2", 60.0, f64::INFINITY),
        ("adaptive", 1.0, 0.0051),
        ("adaptive", 1.0, f64::INFINITY),
    ] {
        let mut scene = coupled_scene(None, None);
        scene.heat.frozen_conductivity = Some(2.0);
        scene.phase_change.k_ph = kph;
        set_scheme(&mut scene, scheme);
        scene.time.dt_s = dt;
        scene.time.duration_h = Some(2.0);
        scene.output.interval_min = 30.0;
        let mut sim = Simulation::new(&scene, &packing).unwrap();
        sim.set_initial_temperatures(|x| 5.0 - 13.0 * x[2] / 0.036);
        let res = run(&mut sim);
        let ice: f64 = (0..sim.model.net.n)
            .map(|i| sim.state.ice(&sim.model, i))
            .sum();
        assert!(ice > 0.1, "ice formed");
        assert_eq!(res.boundary_heat_j, 0.0);
        eprintln!(
            "{scheme:?} k_ph={kph}: energy {:e} water {:e} ice {ice}",
            res.energy_residual_rel, res.water_residual_rel
        );
        assert_balances(&res, 1e-12, 1e-13, &format!("{scheme:?} k_ph={kph}"));
        let moved = (0..sim.model.net.n)
            .map(|i| (sim.state.w[i] - sim.model.mat.theta0).abs())
            .fold(0.0, f64::max);
        assert!(moved > 1e-4, "{scheme:?}: water migrated ({moved})");
    }
}

/// With fixed plate temperatures, ΔH equals the time-integrated plate heat flow; the front moves
/// down from the cold plate and both schemes agree on where it is.
#[test]
fn plate_heat_budget_closes_and_schemes_agree() {
    let packing = cubic_lattice(3, 3, 30, 1.5e-3);
    let zmax = 30.0 * 3e-3;
    let mut fronts = vec![];
    for (scheme, dt) in [
        ("explicit", 2.0),
        ("implicit", 30.0),
        ("bdf2", 30.0),
        ("adaptive", 1.0),
    ] {
        let mut scene = coupled_scene(Some((0.006, 1.0)), Some((zmax - 0.006, -7.0)));
        set_scheme(&mut scene, scheme);
        scene.time.dt_s = dt;
        scene.time.duration_h = Some(3.0);
        scene.output.interval_min = 30.0;
        let mut sim = Simulation::new(&scene, &packing).unwrap();
        let res = run(&mut sim);
        assert!(
            res.boundary_heat_j < 0.0,
            "net heat leaves through the cold plate"
        );
        assert_balances(&res, 1e-10, 1e-13, &format!("{scheme:?}"));
        let f = *res.front_height_m.last().unwrap();
        assert!(
            f.is_finite() && f > 0.0 && f < zmax - 0.012,
            "{scheme:?}: front {f}"
        );
        fronts.push(f);
        eprintln!(
            "{scheme:?}: front {f} maxw {} at {} energy {:e} stats {:?}",
            res.max_water_content_pct, res.max_water_height_m, res.energy_residual_rel, res.stats
        );
        assert!(
            res.max_water_content_pct > 20.0,
            "water accumulates somewhere: {}",
            res.max_water_content_pct
        );
    }
    assert!(
        fronts[1..].iter().all(|f| (fronts[0] - f).abs() < 0.003),
        "fronts {fronts:?}"
    );
    assert!(
        (fronts[0] - fronts[3]).abs() < 3e-4,
        "adaptive front within 0.3 mm of explicit: {fronts:?}"
    );
}

/// Robustness on an irregular, polydisperse packing (perturbed lattice, radii in
/// [0.7, 1.3] × 1.5 mm, contacts within a 0.6 mm gap, floored radii): the paper's scene physics in
/// both schemes runs without retries failing, conserves water and closes the energy budget.
#[test]
fn irregular_polydisperse_packing_runs_and_conserves() {
    use frostdem_format::{Particle, packing_from_particles};
    let mut seed = 12345u64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut ps = vec![];
    let d = 3.0e-3;
    for k in 0..24 {
        for j in 0..4 {
            for i in 0..4 {
                let r = 1.5e-3 * (0.7 + 0.6 * rnd());
                let c = [
                    d * (i as f64 + 0.5) + 0.4e-3 * (rnd() - 0.5),
                    d * (j as f64 + 0.5) + 0.4e-3 * (rnd() - 0.5),
                    d * (k as f64 + 0.5) + 0.4e-3 * (rnd() - 0.5),
                ];
                ps.push(Particle {
                    center: c,
                    radius: r,
                });
            }
        }
    }
    let packing = packing_from_particles(ps, 0.6e-3, "irregular");
    for (scheme, dt) in [
        (Scheme::Explicit, 2.0),
        (Scheme::Implicit, 120.0),
        (Scheme::Adaptive, 1.0),
    ] {
        let mut scene = coupled_scene(Some((0.006, 1.0)), Some((0.066, -10.0)));
        scene.time.scheme = scheme;
        scene.time.dt_s = dt;
        scene.time.duration_h = Some(1.5);
        scene.output.interval_min = 60.0;
        let mut sim = Simulation::new(&scene, &packing).unwrap();
        assert!((sim.model.net.k_eff() - 1.32).abs() < 1e-9);
        let res = run(&mut sim);
        assert_balances(&res, 1e-10, 1e-13, &format!("{scheme:?}"));
        let f = *res.front_height_m.last().unwrap();
        assert!(f > 0.0 && f < 0.06, "{scheme:?}: front {f}");
        eprintln!(
            "{scheme:?}: front {f} max w {} stats {:?}",
            res.max_water_content_pct, res.stats
        );
    }
}

/// A step whose Newton iteration does not converge within `max_newton` is retried with half the
/// step; retries are counted, and when halving cannot help the error says how many were tried.
#[test]
fn failed_implicit_steps_are_halved_and_counted() {
    let packing = cubic_lattice(3, 3, 12, 1.5e-3);
    let mut scene = coupled_scene(None, Some((0.03, -7.0)));
    scene.time.scheme = Scheme::Implicit;
    scene.time.dt_s = 1800.0;
    scene.time.duration_h = Some(2.0);
    scene.time.max_newton = 3;
    scene.output.interval_min = 60.0;
    let mut sim = Simulation::new(&scene, &packing).unwrap();
    let res = run(&mut sim);
    eprintln!("{:?}", res.stats);
    assert!(
        res.stats.retries > 0,
        "some 1800 s steps need more than 3 Newton iterations: {:?}",
        res.stats
    );
    assert!(res.stats.substeps > res.stats.steps);
    assert_balances(&res, 1e-10, 1e-13, "retried run");
    scene.time.max_newton = 1; // one iteration can never also confirm convergence
    scene.time.max_retries = 3;
    let mut sim = Simulation::new(&scene, &packing).unwrap();
    let e = sim.run(&mut |_| {}).unwrap_err().to_string();
    assert!(e.contains("did not converge after 3 halvings"), "{e}");
}

/// Strict explicit mode refuses a step above the water stability limit and names the process.
#[test]
fn strict_explicit_refuses_above_the_water_limit() {
    let packing = chain(20, 1.5e-3);
    let mut scene = coupled_scene(None, None);
    scene.initial.temperature_c = 5.0;
    scene.time.scheme = Scheme::Explicit;
    scene.time.strict = true;
    scene.time.dt_s = 10.0; // heat limit ≈ 11.8 s, water ≈ 6.7 s on this chain
    scene.time.duration_h = Some(1.0);
    let mut sim = Simulation::new(&scene, &packing).unwrap();
    let e = sim.run(&mut |_| {}).unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(
            e,
            frostdem_thermohydro::SolverError::Stability {
                process: "water",
                ..
            }
        ),
        "{msg}"
    );
    assert!(msg.contains("water stability limit"), "{msg}");
    scene.time.dt_s = 2.0;
    let mut sim = Simulation::new(&scene, &packing).unwrap();
    assert!(
        sim.run(&mut |_| {}).is_ok(),
        "below both limits strict mode runs"
    );
}

/// Regression: on a generated packing, elements reach T_s just short of pore-full (freezing in
/// place leaves θ_l + θ_i a hair below φ). Backward Euler's water Newton used to clamp such an
/// element's content to its free pore space while the lagged pore-full flag still let water in,
/// so the residual could not fall and every halving failed (at 28,400 s for −5 °C with 60 s
/// steps). All three paper cold ends must now run 40 h, converge without retries running out,
/// keep θ_l within (0, θ_s], and conserve.
#[test]
fn implicit_water_newton_converges_near_pore_full_on_a_generated_packing() {
    let packing = frostdem_format::read_packing(&fixture("small-column.json")).unwrap();
    for cold in [-5.0, -7.0, -10.0] {
        let mut scene = Scene::paper(cold);
        scene.plates.top = Some(plate(packing.container.column_height - 0.02, cold));
        scene.time.scheme = Scheme::Implicit;
        scene.time.dt_s = 60.0;
        scene.output.interval_min = 60.0;
        scene.output.snapshot_min = vec![];
        // The paper's sensors (0.04–0.14 m) lie above this 0.06 m column's sample.
        scene.output.sensor_heights_m = vec![0.02, 0.01];
        let mut sim = Simulation::new(&scene, &packing).unwrap();
        let res = sim
            .run(&mut |_| {})
            .unwrap_or_else(|e| panic!("{cold} °C: {e}"));
        assert_balances(&res, 1e-10, 1e-12, &format!("{cold} °C"));
        for row in &res.diagnostics {
            assert!(
                row.theta_l_min > 0.0 && row.theta_l_max <= 0.512 + 1e-12,
                "{cold}: θ_l out of (0, θ_s]: {row:?}"
            );
        }
    }
}
