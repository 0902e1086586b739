//! Heat conduction verification: exact solutions of the semi-discrete network equations.
use frostdem_format::chain;
use frostdem_testkit::*;
use frostdem_thermohydro::Simulation;
use frostdem_thermohydro::scene::*;

/// Two particles of different size: T1 − T2 decays as exp(−h (1/C1 + 1/C2) t), C_i = V_i C_v.
#[test]
fn two_particles_exchange_heat_exponentially() {
    let packing = two_particles(1.0e-3, 1.5e-3);
    for scheme in [Scheme::Explicit, Scheme::Implicit, Scheme::Adaptive] {
        let mut scene = heat_scene();
        scene.time.scheme = scheme;
        // a tolerance far below the 0.2 % the test asks for (10 K differences)
        scene.time.atol_temperature_k = 1e-6;
        scene.time.rtol = 1e-7;
        let mut sim = Simulation::new(&scene, &packing).unwrap();
        let net = &sim.model.net;
        assert_eq!(net.n, 2);
        assert_eq!(net.h.len(), 1);
        let h = net.h[0];
        let c = sim.model.mat.c_heat_only;
        let (c1, c2) = (net.volume[0] * c, net.volume[1] * c);
        assert!(
            (net.volume[1] / net.volume[0] - 3.375).abs() < 1e-12,
            "volumes ∝ r³"
        );
        let rate = h * (1.0 / c1 + 1.0 / c2);
        let tau = 1.0 / rate;
        scene.time.dt_s = 1e-3 * tau;
        scene.time.duration_min = Some(2.0 * tau / 60.0);
        scene.time.duration_h = None;
        scene.output.interval_min = 0.25 * tau / 60.0;
        let z0 = sim.model.net.center[0][2];
        sim = Simulation::new(&scene, &packing).unwrap();
        sim.set_initial_temperatures(|x| if x[2] <= z0 + 1e-9 { 0.0 } else { 10.0 });
        let mean0 = (c1 * 0.0 + c2 * 10.0) / (c1 + c2);
        let res = run(&mut sim);
        let t = &sim.state.t;
        let expect = 10.0 * (-rate * res.times_s.last().unwrap()).exp();
        let got = t[1] - t[0];
        assert!(
            (got / expect - 1.0).abs() < 2e-3,
            "{scheme:?}: ΔT {got} vs exact {expect}"
        );
        let mean = (c1 * t[0] + c2 * t[1]) / (c1 + c2);
        assert!(
            (mean - mean0).abs() < 1e-12,
            "{scheme:?}: the heat-capacity-weighted mean is conserved"
        );
    }
}

fn eigen_setup(n: usize) -> (frostdem_format::PackingFile, Scene) {
    (chain(n, 1.5e-3), heat_scene())
}

/// Insulated chain: the cosine mode k decays at the discrete Laplacian eigenvalue
/// λ_k = 2h/(V C) (1 − cos(kπ/N)).
#[test]
fn chain_eigenmode_decays_at_the_discrete_eigenvalue() {
    let n = 20;
    let (packing, mut scene) = eigen_setup(n);
    let probe = Simulation::new(&scene, &packing).unwrap();
    let h = probe.model.net.h[0];
    assert!(probe.model.net.h.iter().all(|&x| (x - h).abs() < 1e-15 * h));
    let cap = probe.model.net.volume[0] * probe.model.mat.c_heat_only;
    for k in [1usize, 3] {
        let lam = 2.0 * h / cap * (1.0 - (k as f64 * std::f64::consts::PI / n as f64).cos());
        for scheme in [Scheme::Explicit, Scheme::Implicit, Scheme::Adaptive] {
            scene.time.scheme = scheme;
            scene.time.atol_temperature_k = 1e-6;
            scene.time.rtol = 1e-7;
            scene.time.dt_s = 1e-3 / lam;
            scene.time.duration_h = None;
            scene.time.duration_min = Some(1.5 / lam / 60.0);
            scene.output.interval_min = 0.5 / lam / 60.0;
            let mut sim = Simulation::new(&scene, &packing).unwrap();
            let r = packing.particles[0].radius;
            let mode = move |z: f64| {
                let i = ((z / r - 1.0) / 2.0).round();
                (k as f64 * std::f64::consts::PI * (i + 0.5) / n as f64).cos()
            };
            sim.set_initial_temperatures(|x| 1.0 + mode(x[2]));
            let res = run(&mut sim);
            let tend = *res.times_s.last().unwrap();
            let (mut num, mut den) = (0.0, 0.0);
            for i in 0..n {
                let m = mode(sim.model.net.center[i][2]);
                num += (sim.state.t[i] - 1.0) * m;
                den += m * m;
            }
            let amp = num / den;
            let measured = -amp.ln() / tend;
            assert!(
                (measured / lam - 1.0).abs() < 1.5e-3,
                "{scheme:?} k={k}: rate {measured} vs λ {lam}"
            );
        }
    }
}

/// Chain between two plates: steady state is linear in the index and the heat flow is exactly
/// h ΔT/(number of bonds).
#[test]
fn steady_conduction_is_linear_with_exact_flux() {
    let nn = 12;
    let r = 1.5e-3;
    let packing = chain(nn, r);
    let mut scene = heat_scene();
    scene.plates.bottom = Some(plate(2.0 * r, 4.0));
    scene.plates.top = Some(plate(2.0 * r * (nn as f64 - 1.0), -6.0));
    scene.time.scheme = Scheme::Implicit;
    let probe = Simulation::new(&scene, &packing).unwrap();
    let h = probe.model.net.h[0];
    let cap = probe.model.net.volume[0] * probe.model.mat.c_heat_only;
    assert_eq!(probe.model.net.n, nn - 2);
    scene.time.dt_s = 50.0 * cap / h;
    scene.time.duration_h = None;
    scene.time.duration_min = Some(400.0 * 50.0 * cap / h / 60.0);
    scene.output.interval_min = scene.time.duration_min.unwrap() / 4.0;
    let mut sim = Simulation::new(&scene, &packing).unwrap();
    let res = run(&mut sim);
    let bonds = (nn - 1) as f64;
    for i in 0..nn - 2 {
        let exact = 4.0 + (-10.0) * (i + 1) as f64 / bonds;
        assert!(
            (sim.state.t[i] - exact).abs() < 1e-8,
            "element {i}: {} vs {exact}",
            sim.state.t[i]
        );
    }
    let q = h * 10.0 / bonds;
    let qb = *res.bottom_heat_flow_w.last().unwrap();
    let qt = *res.top_heat_flow_w.last().unwrap();
    assert!((qb / q - 1.0).abs() < 1e-8, "bottom flow {qb} vs {q}");
    assert!((qt / -q - 1.0).abs() < 1e-8, "top flow {qt} vs {}", -q);
    assert!(
        res.energy_residual_rel < 1e-10,
        "{}",
        res.energy_residual_rel
    );
}

/// The eigenmode convergence study: the insulated chain's lowest cosine mode, run for one decay
/// time 1/λ with the implicit `method` at dt = 1/(λ·10), 1/(λ·20), 1/(λ·40); returns the max
/// error against the exact decay exp(−λ t) at each step and the two successive error ratios.
fn eigenmode_convergence(method: ImplicitMethod, tight: bool) -> (Vec<f64>, f64, f64) {
    let n = 10;
    let (packing, mut scene) = eigen_setup(n);
    let probe = Simulation::new(&scene, &packing).unwrap();
    let h = probe.model.net.h[0];
    let cap = probe.model.net.volume[0] * probe.model.mat.c_heat_only;
    let lam = 2.0 * h / cap * (1.0 - (std::f64::consts::PI / n as f64).cos());
    scene.time.scheme = Scheme::Implicit;
    scene.time.implicit_method = method;
    if tight {
        scene.time.newton_tol = 1e-12;
        scene.time.cg_tol = 1e-12;
    }
    scene.time.duration_h = None;
    scene.time.duration_min = Some(1.0 / lam / 60.0);
    scene.output.interval_min = scene.time.duration_min.unwrap();
    let r = packing.particles[0].radius;
    let mode = move |z: f64| {
        let i = ((z / r - 1.0) / 2.0).round();
        (std::f64::consts::PI * (i + 0.5) / n as f64).cos()
    };
    let mut errs = vec![];
    for div in [10.0, 20.0, 40.0] {
        scene.time.dt_s = 1.0 / lam / div;
        let mut sim = Simulation::new(&scene, &packing).unwrap();
        sim.set_initial_temperatures(|x| 1.0 + mode(x[2]));
        let res = run(&mut sim);
        let tend = *res.times_s.last().unwrap();
        let exact = (-lam * tend).exp();
        let e = (0..n)
            .map(|i| (sim.state.t[i] - 1.0 - exact * mode(sim.model.net.center[i][2])).abs())
            .fold(0.0, f64::max);
        errs.push(e);
    }
    let (r1, r2) = (errs[0] / errs[1], errs[1] / errs[2]);
    (errs, r1, r2)
}

/// Backward Euler is first order: errors at dt, dt/2, dt/4 against the exact mode decay halve.
#[test]
fn backward_euler_is_first_order() {
    let (errs, r1, r2) = eigenmode_convergence(ImplicitMethod::BackwardEuler, false);
    assert!(
        (1.8..2.2).contains(&r1) && (1.85..2.15).contains(&r2),
        "error ratios {r1} {r2} (errors {errs:?})"
    );
}

/// Explicit scheme: a step 10× its limit is sub-stepped (and stays accurate); strict mode refuses
/// with the limit and the particle in the message.
#[test]
fn explicit_substeps_above_its_limit_and_strict_refuses() {
    let n = 10;
    let (packing, mut scene) = eigen_setup(n);
    let probe = Simulation::new(&scene, &packing).unwrap();
    let h = probe.model.net.h[0];
    let cap = probe.model.net.volume[0] * probe.model.mat.c_heat_only;
    let limit = cap / (2.0 * h); // interior element: Σh = 2h
    scene.time.scheme = Scheme::Explicit;
    scene.time.dt_s = 10.0 * limit;
    scene.time.duration_h = None;
    scene.time.duration_min = Some(200.0 * limit / 60.0);
    scene.output.interval_min = 1e9;
    let mut sim = Simulation::new(&scene, &packing).unwrap();
    sim.set_initial_temperatures(|x| if x[2] < 0.01 { -5.0 } else { 5.0 });
    let res = run(&mut sim);
    assert!(
        (res.stats.min_heat_limit_s / limit - 1.0).abs() < 1e-12,
        "limit {} vs {limit}",
        res.stats.min_heat_limit_s
    );
    assert!(
        res.stats.substeps >= 11 * res.stats.steps,
        "{:?}",
        res.stats
    );
    assert!(
        sim.state
            .t
            .iter()
            .all(|t| t.is_finite() && (-5.0..=5.0).contains(t)),
        "bounded: {:?}",
        sim.state.t
    );
    scene.time.strict = true;
    let mut sim = Simulation::new(&scene, &packing).unwrap();
    let err = sim.run(&mut |_| {}).unwrap_err().to_string();
    assert!(
        err.contains("stability limit") && err.contains("particle"),
        "{err}"
    );
    assert!(
        err.contains(&format!("{:.6e}", limit)),
        "the message states the limit: {err}"
    );
}

/// Both preconditioners solve the same implicit steps: identical results to solver tolerance,
/// and symmetric Gauss–Seidel needs fewer CG iterations than Jacobi.
#[test]
fn preconditioners_agree_and_sgs_needs_fewer_iterations() {
    let packing = frostdem_format::cubic_lattice(4, 4, 10, 1.5e-3);
    let mut out = vec![];
    for pc in [PreconditionerKind::Jacobi, PreconditionerKind::Sgs] {
        let mut scene = coupled_scene(None, Some((0.025, -7.0)));
        scene.time.scheme = Scheme::Implicit;
        scene.time.dt_s = 300.0;
        scene.time.duration_h = Some(1.0);
        scene.time.preconditioner = pc;
        scene.output.interval_min = 60.0;
        let mut sim = Simulation::new(&scene, &packing).unwrap();
        let res = run(&mut sim);
        out.push((sim.state.t.clone(), res.stats.cg_iterations));
    }
    let dmax = out[0]
        .0
        .iter()
        .zip(&out[1].0)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(dmax < 1e-5, "temperatures differ by {dmax}");
    assert!(
        out[1].1 < out[0].1,
        "SGS {} vs Jacobi {} CG iterations",
        out[1].1,
        out[0].1
    );
}

/// BDF2 is second order: errors at dt, dt/2, dt/4 against the exact mode decay fall by 4.
#[test]
fn bdf2_is_second_order() {
    let (errs, r1, r2) = eigenmode_convergence(ImplicitMethod::Bdf2, true);
    assert!(
        (3.4..4.6).contains(&r1) && (3.6..4.4).contains(&r2),
        "error ratios {r1} {r2} (errors {errs:?})"
    );
}
