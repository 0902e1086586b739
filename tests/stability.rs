//! Stability matrix: stiff and extreme scenes on small packings (docs/stability.md).
//!
//! Every case either finishes or fails with an error that names its cause (asserted on the
//! message). A finished run is checked by one shared checker ([`check_run`]):
//! - every temperature recorded (diagnostics min/max at every record, every snapshot element) is
//!   finite and inside the maximum-principle bounds [T_lo − ε, T_hi + ε], T_lo/T_hi = min/max of
//!   the initial and plate temperatures. Latent heat cannot push a temperature outside them (ice
//!   forms only below the curve's onset ≤ T_f and releases heat only until the element is back on
//!   the curve; melting absorbs heat only until it is back on the curve, which lies above the
//!   coldest temperature the element had), so the allowed latent-heat excursion is ε = 1e-6 K
//!   (round-off of the enthalpy closure, far below any physical effect);
//! - θ_l ∈ (0, θ_s] and θ_i ≥ 0 at every record (diagnostics) and in every snapshot element;
//! - water is conserved to round-off: |ΔM|/M0 < 1e-11 at every record;
//! - energy: |ΔH − ∫ plate heat dt| / max(|∫ plate heat dt|, Σ V C_v · 1 K) < 1e-9 at every record;
//! - explicit runs: the scheme met its stability limit and sub-stepped when dt was above it.
//!
//! Each case prints one `STABILITY |...|` line (the table row of docs/stability.md); run with
//! `cargo test -p frostdem-cli --release --test stability -- --nocapture --test-threads 2`.

use frostdem_format::{PackingFile, Particle, cubic_lattice, packing_from_particles};
use frostdem_thermohydro::scene::*;
use frostdem_thermohydro::{RunResult, Simulation, SolverError};

/// Allowed excursion beyond the maximum-principle bounds [K] (see the module doc).
const EPS_T: f64 = 1e-6;
/// Water conservation tolerance (relative).
const TOL_WATER: f64 = 1e-11;
/// Energy balance tolerance (relative, as the solver reports it).
const TOL_ENERGY: f64 = 1e-9;

mod support;
use support::{fixture, plate, theta_l_excess, tiny_column as tiny, tiny_scene};

/// Base scene: [`tiny_scene`] (the tiny fixture, bottom plate z < 5 mm at +1 °C, top plate
/// z > 25 mm at −7 °C, T0 = 10 °C, 2 h) with `scheme` at its base step, records every 10 min,
/// snapshots every 30 min.
fn base(scheme: Scheme) -> Scene {
    let mut s = tiny_scene();
    s.time.scheme = scheme;
    s.time.dt_s = match scheme {
        Scheme::Explicit => 2.0,
        Scheme::Implicit | Scheme::Adaptive => 60.0,
    };
    s.output.interval_min = 10.0;
    s.output.snapshot_min = vec![0.0, 30.0, 60.0, 90.0];
    s.output.sensor_heights_m = vec![0.015, 0.01, 0.005];
    s
}

/// A lattice scene: plates are the bottom and top layers.
fn lattice_scene(scheme: Scheme, nz: usize, r: f64) -> Scene {
    let mut s = base(scheme);
    s.packing = PackingSource::Path("synthetic.json".into());
    s.plates.bottom = Some(plate(2.0 * r, 1.0));
    s.plates.top = Some(plate(2.0 * r * (nz as f64 - 1.0), -7.0));
    s.output.sensor_heights_m = vec![];
    s
}

/// What the checker measured (one row of the matrix).
#[derive(Debug, Default)]
struct Report {
    steps: u64,
    substeps: u64,
    retries: u64,
    /// Largest excursion beyond the maximum-principle bounds [K] (≤ 0: inside).
    excursion_k: f64,
    t_min: f64,
    t_max: f64,
    theta_l_min: f64,
    theta_i_max: f64,
    energy: f64,
    water: f64,
    min_limit_s: f64,
}

/// Temperature bounds of a scene (initial and plate temperatures), widened by `extra` values.
fn bounds(scene: &Scene, extra: &[f64]) -> (f64, f64) {
    let mut v = vec![scene.initial.temperature_c];
    v.extend(
        scene
            .plates
            .bottom
            .iter()
            .map(|p| p.temperature_c.initial_c()),
    );
    v.extend(scene.plates.top.iter().map(|p| p.temperature_c.initial_c()));
    v.extend_from_slice(extra);
    (
        v.iter().copied().fold(f64::INFINITY, f64::min),
        v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    )
}

/// The shared checker of a finished run (see the module doc).
fn check_run(name: &str, sim: &Simulation, res: &RunResult, lo: f64, hi: f64) -> Report {
    let m = &sim.model.mat;
    let water_state = sim.model.phase || sim.model.water;
    let mut rep = Report {
        steps: res.stats.steps,
        substeps: res.stats.substeps,
        retries: res.stats.retries,
        excursion_k: f64::NEG_INFINITY,
        t_min: f64::INFINITY,
        t_max: f64::NEG_INFINITY,
        theta_l_min: f64::INFINITY,
        min_limit_s: res.stats.min_heat_limit_s.min(res.stats.min_water_limit_s),
        ..Report::default()
    };
    assert!(!res.diagnostics.is_empty(), "{name}: no records");
    for d in &res.diagnostics {
        assert!(
            d.t_min_c.is_finite() && d.t_max_c.is_finite(),
            "{name}: non-finite temperature at {} min: {d:?}",
            d.time_min
        );
        rep.t_min = rep.t_min.min(d.t_min_c);
        rep.t_max = rep.t_max.max(d.t_max_c);
        rep.excursion_k = rep.excursion_k.max(lo - d.t_min_c).max(d.t_max_c - hi);
        assert!(
            d.water_residual_rel.is_finite() && d.water_residual_rel < TOL_WATER,
            "{name}: water residual {} at {} min",
            d.water_residual_rel,
            d.time_min
        );
        assert!(
            d.energy_residual_rel.is_finite() && d.energy_residual_rel < TOL_ENERGY,
            "{name}: energy residual {} at {} min",
            d.energy_residual_rel,
            d.time_min
        );
        rep.energy = rep.energy.max(d.energy_residual_rel);
        rep.water = rep.water.max(d.water_residual_rel);
        if water_state {
            assert!(
                d.theta_l_min > 0.0 && d.theta_l_max <= m.theta_s + 1e-12,
                "{name}: θ_l range [{}, {}] at {} min",
                d.theta_l_min,
                d.theta_l_max,
                d.time_min
            );
            assert!(
                d.theta_i_max >= 0.0 && d.theta_i_max.is_finite(),
                "{name}: θ_i max {}",
                d.theta_i_max
            );
            rep.theta_l_min = rep.theta_l_min.min(d.theta_l_min);
            rep.theta_i_max = rep.theta_i_max.max(d.theta_i_max);
        }
    }
    assert!(
        !res.snapshots.is_empty(),
        "{name}: the end snapshot is always taken"
    );
    // BDF2 has no discrete maximum principle and its error control is a weighted RMS over the
    // elements: the adaptive scheme may overshoot the bounds by the order of its temperature
    // tolerance in single elements (seen: 8.9e-4 K, and 1.4e-3 K with FGMRES at 1e-3, when the last ice melts in the thawing case
    // at the default 1e-3 K); twice the tolerance is the bound asserted
    let eps_t = if sim.scene.time.scheme == Scheme::Adaptive {
        EPS_T.max(2.0 * sim.scene.time.atol_temperature_k)
    } else {
        EPS_T
    };
    for s in &res.snapshots {
        for (i, &t) in s.temperature_c.iter().enumerate() {
            assert!(
                t.is_finite() && t >= lo - eps_t && t <= hi + eps_t,
                "{name}: element {i} at {} s: T = {t} outside [{lo}, {hi}]",
                s.time_s
            );
        }
        for (i, (&l, &ice)) in s.theta_l.iter().zip(&s.theta_i).enumerate() {
            assert!(
                l > 0.0 && l <= m.theta_s + 1e-12,
                "{name}: element {i} at {} s: θ_l = {l}",
                s.time_s
            );
            assert!(
                ice >= 0.0 && ice.is_finite(),
                "{name}: element {i} at {} s: θ_i = {ice}",
                s.time_s
            );
        }
    }
    assert!(
        rep.excursion_k <= eps_t,
        "{name}: temperature range [{}, {}] leaves [{lo}, {hi}] by {} K",
        rep.t_min,
        rep.t_max,
        rep.excursion_k
    );
    if sim.scene.time.scheme == Scheme::Explicit {
        assert!(
            rep.min_limit_s.is_finite() && rep.min_limit_s > 0.0,
            "{name}: the explicit scheme computed its limit"
        );
        let dt = sim.scene.time.dt_s;
        if dt > sim.scene.time.safety * rep.min_limit_s * 1.0000001 {
            assert!(
                rep.substeps > rep.steps,
                "{name}: dt {dt} s above the limit {} s must sub-step: {:?}",
                rep.min_limit_s,
                res.stats
            );
        }
    }
    rep
}

/// Builds, runs, checks; prints the matrix row. `extra` widens the temperature bounds (an
/// initial temperature field).
fn run_case(
    name: &str,
    scene: &Scene,
    packing: &PackingFile,
    extra: &[f64],
) -> (Simulation, RunResult, Report) {
    let mut sim =
        Simulation::new(scene, packing).unwrap_or_else(|e| panic!("{name}: build failed: {e}"));
    let res = sim
        .run(&mut |_| {})
        .unwrap_or_else(|e| panic!("{name}: run failed: {e}"));
    let (lo, hi) = bounds(scene, extra);
    let rep = check_run(name, &sim, &res, lo, hi);
    print_row(name, scene, "finished", &rep);
    (sim, res, rep)
}

fn print_row(name: &str, scene: &Scene, status: &str, r: &Report) {
    println!(
        "STABILITY | {name} | {} | {} | {status} | {} | {} | {} | {:.2e} | [{:.3}, {:.3}] | {:.2e} | {:.3} | {:.3} | {:.1e} | {:.1e} |",
        scene.time.scheme.name(),
        scene.time.dt_s,
        r.steps,
        r.substeps,
        r.retries,
        r.min_limit_s,
        r.t_min,
        r.t_max,
        r.excursion_k.max(0.0),
        r.theta_l_min,
        r.theta_i_max,
        r.energy,
        r.water
    );
}

fn print_error(name: &str, scene: &Scene, msg: &str) {
    println!(
        "STABILITY | {name} | {} | {} | error: {msg} | | | | | | | | | | |",
        scene.time.scheme.name(),
        scene.time.dt_s
    );
}

/// Runs a case that must fail with an error (after building); prints its error row and
/// returns the error and its message.
fn run_failing(name: &str, s: &Scene, p: &PackingFile) -> (SolverError, String) {
    let mut sim = Simulation::new(s, p).unwrap_or_else(|e| panic!("{name}: build failed: {e}"));
    let Err(err) = sim.run(&mut |_| {}) else {
        panic!("{name}: finished, but an error was expected")
    };
    let msg = err.to_string();
    print_error(name, s, &msg);
    (err, msg)
}

/// Total ice volume Σ V θ_i of a snapshot [m³].
fn ice_volume(sim: &Simulation, snap: &frostdem_thermohydro::simulation::Snapshot) -> f64 {
    snap.theta_i
        .iter()
        .zip(&sim.model.net.volume)
        .map(|(i, v)| i * v)
        .sum()
}

/// Both schemes at their base steps.
const SCHEMES: [Scheme; 3] = [Scheme::Explicit, Scheme::Implicit, Scheme::Adaptive];

#[test]
fn baseline_paper_physics() {
    let p = tiny();
    for sc in SCHEMES {
        let (_, res, _) = run_case("baseline", &base(sc), &p, &[]);
        assert!(
            res.front_height_m.last().unwrap().is_finite(),
            "a front forms"
        );
    }
}

#[test]
fn fast_phase_change_k_ph_1e3() {
    let p = tiny();
    for sc in SCHEMES {
        let mut s = base(sc);
        s.phase_change.k_ph = 1e3;
        run_case("k_ph = 1e3 1/s", &s, &p, &[]);
    }
}

/// k_ph = ∞ is `k_ph = inf` in a scene file (the equilibrium limit: relaxation factor 0).
#[test]
fn equilibrium_phase_change_k_ph_inf() {
    let text = format!(
        "[packing]\npath = {:?}\n[phase_change]\nk_ph = inf\n",
        fixture("tiny-column.json").display().to_string()
    );
    let parsed =
        Scene::from_toml_str(&text, std::path::Path::new("inf.toml")).expect("k_ph = inf parses");
    assert!(parsed.phase_change.k_ph.is_infinite());
    let p = tiny();
    let mut ice = vec![];
    for sc in SCHEMES {
        let mut s = base(sc);
        s.phase_change.k_ph = f64::INFINITY;
        let (sim, res, _) = run_case("k_ph = inf (equilibrium)", &s, &p, &[]);
        ice.push(ice_volume(&sim, res.snapshots.last().unwrap()));
        // Equilibrium: every element sits on the curve θ_l = min(θ_u(T), W).
        let m = &sim.model.mat;
        for i in 0..sim.model.net.n {
            let (u, _) = m.curve.unfrozen(sim.state.t[i], sim.state.w[i]);
            assert!(
                (sim.state.theta_l[i] - u).abs() < 1e-9,
                "{sc:?}: element {i}: θ_l {} vs curve {u}",
                sim.state.theta_l[i]
            );
        }
    }
    assert!(
        (ice[0] - ice[1]).abs() < 0.05 * ice[1],
        "both schemes freeze about the same ice: {ice:?}"
    );
}

#[test]
fn cold_end_minus_40() {
    let p = tiny();
    for sc in SCHEMES {
        let mut s = base(sc);
        s.plates.top.as_mut().unwrap().temperature_c = PlateTemperature::Constant(-40.0);
        let (_, res, rep) = run_case("cold end -40 °C", &s, &p, &[]);
        assert!(rep.t_min < -20.0, "the sample gets cold: {}", rep.t_min);
        assert!(res.front_height_m.last().unwrap().is_finite());
    }
}

/// Warm end +40 °C, both schemes must pass the checks. Regression case of the solver bug found
/// here (docs/stability.md, fixed in 2d4a3c4): at t ≈ 2221 s element 112 of the tiny fixture is
/// at T = −1.56 °C (above T_s, still migrating) with θ_l + θ_i = 0.5134 > φ = 0.512 (9 % ice
/// expansion, no heave); the implicit water Newton clamped θ_l ≤ φ − θ_i below its
/// start-of-step value and failed with NoConvergence after 12 halvings.
#[test]
fn warm_end_plus_40() {
    let p = tiny();
    for sc in SCHEMES {
        let mut s = base(sc);
        s.plates.bottom.as_mut().unwrap().temperature_c = PlateTemperature::Constant(40.0);
        let (_, res, rep) = run_case("warm end +40 °C", &s, &p, &[]);
        assert!(rep.t_max > 20.0, "the sample warms: {}", rep.t_max);
        assert!(
            res.stats.max_pore_full > 0,
            "{sc:?}: an element gets pore-full by ice expansion: {:?}",
            res.stats
        );
    }
}

/// Runs a case that must finish and pass the checks, or fail with a NoConvergence error whose
/// message names each of `causes` (a clear error, never a panic or NaN) and leaves an admissible
/// state.
fn run_or_clear_error(name: &str, s: &Scene, p: &PackingFile, causes: &[&str]) {
    let mut sim = Simulation::new(s, p).unwrap_or_else(|e| panic!("{name}: build failed: {e}"));
    match sim.run(&mut |_| {}) {
        Ok(res) => {
            let (lo, hi) = bounds(s, &[]);
            let rep = check_run(name, &sim, &res, lo, hi);
            print_row(name, s, "finished", &rep);
        }
        Err(e) => {
            let msg = e.to_string();
            print_error(name, s, &msg);
            assert!(
                matches!(e, SolverError::NoConvergence { .. })
                    && causes.iter().all(|c| msg.contains(c)),
                "{name}: {msg}"
            );
            // the state it stopped in is still admissible
            assert!(
                sim.state.t.iter().all(|t| t.is_finite())
                    && sim.state.theta_l.iter().all(|&l| l > 0.0)
            );
        }
    }
}

/// [`run_or_clear_error`] with the implicit scheme's error naming the water Newton iteration.
fn run_or_clear_water_newton_error(name: &str, s: &Scene, p: &PackingFile) {
    run_or_clear_error(name, s, p, &["water Newton", "halvings"]);
}

/// Cold end +2 °C, above T_f and above the curve origin T_0 ≈ −0.19 °C: no ice, no front.
#[test]
fn cold_end_above_freezing_forms_no_ice() {
    let p = tiny();
    for sc in SCHEMES {
        let mut s = base(sc);
        s.plates.top.as_mut().unwrap().temperature_c = PlateTemperature::Constant(2.0);
        let (_, res, rep) = run_case("cold end +2 °C (no ice)", &s, &p, &[]);
        assert_eq!(rep.theta_i_max, 0.0, "{sc:?}: no ice ever");
        assert!(
            res.snapshots
                .iter()
                .all(|s| s.theta_i.iter().all(|&x| x == 0.0))
        );
        assert!(
            res.front_height_m.iter().all(|f| f.is_nan()),
            "{sc:?}: no front"
        );
        assert!(
            rep.t_min >= 1.0 - EPS_T,
            "{sc:?}: nothing colder than the plates: {}",
            rep.t_min
        );
    }
}

/// A frozen sample (−5 °C everywhere, water on the curve) between +5 °C plates: the ice melts,
/// the heat that enters is the latent plus sensible heat (energy balance), water is conserved.
#[test]
fn thawing_a_frozen_sample() {
    let p = tiny();
    for sc in SCHEMES {
        let mut s = base(sc);
        s.initial.temperature_c = -5.0;
        s.plates.bottom.as_mut().unwrap().temperature_c = PlateTemperature::Constant(5.0);
        s.plates.top.as_mut().unwrap().temperature_c = PlateTemperature::Constant(5.0);
        s.time.duration_h = Some(4.0);
        s.output.snapshot_min = vec![0.0, 60.0, 120.0, 180.0];
        let (sim, res, _) = run_case("thawing (-5 °C sample, +5 °C plates)", &s, &p, &[]);
        let ice0 = ice_volume(&sim, &res.snapshots[0]);
        let ice_end = ice_volume(&sim, res.snapshots.last().unwrap());
        assert!(ice0 > 0.0, "{sc:?}: the sample starts frozen");
        assert!(
            ice_end < 1e-3 * ice0,
            "{sc:?}: the ice melts: {ice0} → {ice_end} m³"
        );
        assert!(res.boundary_heat_j > 0.0, "{sc:?}: heat flows in");
        // Latent heat of the melted ice is part of the heat that came in.
        let latent = sim.model.mat.rho_i * 334.0e3 * (ice0 - ice_end);
        assert!(
            res.boundary_heat_j > latent,
            "{sc:?}: heat in {} J ≥ latent {latent} J",
            res.boundary_heat_j
        );
    }
}

/// K_s = 1e-5 m/s (10⁴ × the paper's): the explicit water limit collapses. Strict explicit
/// refuses naming the water limit; sub-stepping explicit survives a short run; implicit runs 2 h.
#[test]
fn very_fast_migration_k_s_1e_minus_5() {
    let p = tiny();
    let mut s = base(Scheme::Explicit);
    s.water.hydraulic_conductivity = 1e-5;
    s.time.strict = true;
    let (err, msg) = run_failing("K_s = 1e-5 m/s, strict", &s, &p);
    assert!(
        matches!(
            err,
            SolverError::Stability {
                process: "water",
                ..
            }
        ),
        "{msg}"
    );
    assert!(
        msg.contains("water stability limit") && msg.contains("particle"),
        "{msg}"
    );
    s.time.strict = false;
    s.time.duration_h = None;
    s.time.duration_min = Some(0.2);
    s.output.interval_min = 0.1;
    s.output.snapshot_min = vec![0.0];
    let (_, _, rep) = run_case("K_s = 1e-5 m/s (12 s)", &s, &p, &[]);
    assert!(
        rep.substeps > 100 * rep.steps,
        "many water sub-steps: {rep:?}"
    );
    for sc in [Scheme::Implicit, Scheme::Adaptive] {
        let mut s = base(sc);
        s.water.hydraulic_conductivity = 1e-5;
        run_case("K_s = 1e-5 m/s", &s, &p, &[]);
    }
}

/// K_s = 0: nothing migrates; every element's total water W stays θ0 exactly.
#[test]
fn no_migration_k_s_0_keeps_the_water_profile() {
    let p = tiny();
    for sc in SCHEMES {
        let mut s = base(sc);
        s.water.hydraulic_conductivity = 0.0;
        let (sim, res, rep) = run_case("K_s = 0", &s, &p, &[]);
        let th0 = sim.model.mat.theta0;
        for (i, w) in sim.state.w.iter().enumerate() {
            assert_eq!(*w, th0, "{sc:?}: element {i}: W changed");
        }
        assert_eq!(rep.water, 0.0);
        let first = res.water_profile_fine.values[0];
        assert!(
            res.water_profile_fine
                .values
                .iter()
                .all(|v| (v - first).abs() < 1e-12),
            "uniform profile"
        );
        assert!(rep.theta_i_max > 0.0, "it still freezes");
    }
}

/// θ0 = 0.50 (w0 = 37.95 %), close to θ_s = 0.512: freezing expands the water beyond the pore
/// space (no heave); migration into full elements is blocked.
#[test]
fn nearly_saturated_theta0_0_50() {
    let p = tiny();
    for sc in SCHEMES {
        let mut s = base(sc);
        s.initial.water_content_pct = 0.50 / 1.3176 * 100.0;
        let (sim, _, rep) = run_case("θ0 = 0.50 (near θ_s)", &s, &p, &[]);
        assert!((sim.model.mat.theta0 - 0.50).abs() < 1e-4);
        assert!(rep.theta_i_max > 0.0);
    }
}

/// w0 = 38.5 % (θ0 = 0.5073 = 0.991 θ_s), the issue-11 edge: the fixed-step implicit scheme
/// failed at t = 3548 s ("water Newton did not reach 1e-8 in 40 iterations" after 12 halvings):
/// an unfrozen element 8e-9 below θ_s kept its inflow open while its iterate was held at θ_s.
/// The water Newton now closes the inflow of an element that reaches θ_s (an active set), and a
/// BDF2 step whose extrapolated start would overfill an element is backward Euler (it ended
/// 1.5e-5 above θ_s): both finish within the checker's bounds (θ_l ≤ θ_s + 1e-12).
///
/// The explicit scheme (lagged pore-full rule: one sub-step's inflow overfilled) and the
/// adaptive scheme (the same within a step, and the BDF2 history term of an element flagged
/// full) ended 7.8e-7 and 4.0e-4 above θ_s; both now hand the water a step would put beyond an
/// element's room back upstream (`water/pore_full.rs`). This asserts that they finish with
/// both balances and ice, and with θ_l ≤ θ_s to round-off (the checker's 1e-12).
#[test]
fn nearly_saturated_w0_38_5_every_scheme() {
    let p = tiny();
    for bdf2 in [false, true] {
        let mut s = base(Scheme::Implicit);
        s.initial.water_content_pct = 38.5;
        if bdf2 {
            s.time.implicit_method = frostdem_thermohydro::scene::ImplicitMethod::Bdf2;
        }
        let label = if bdf2 {
            "w0 = 38.5 % (BDF2)"
        } else {
            "w0 = 38.5 %"
        };
        let (sim, _, rep) = run_case(label, &s, &p, &[]);
        assert!((sim.model.mat.theta0 / sim.model.mat.theta_s - 0.991).abs() < 1e-3);
        assert!(rep.theta_i_max > 0.0, "{label}: ice forms");
    }
    // w0 = 38.85 % is θ0 = 0.99978 θ_s: the adaptive scheme ended 3.9e-8 above θ_s there until
    // a BDF2 step whose history term alone overfills became backward Euler
    for (sc, w0, bound) in [
        (Scheme::Explicit, 38.5, 1e-12),
        (Scheme::Adaptive, 38.5, 1e-12),
        (Scheme::Adaptive, 38.85, 1e-12),
    ] {
        let mut s = base(sc);
        s.initial.water_content_pct = w0;
        let mut sim = Simulation::new(&s, &p).unwrap();
        let res = sim.run(&mut |_| {}).unwrap();
        let theta_s = sim.model.mat.theta_s;
        let over = theta_l_excess(&res, theta_s);
        let ice = res
            .diagnostics
            .iter()
            .map(|d| d.theta_i_max)
            .fold(0.0, f64::max);
        println!(
            "SATURATION | w0 = {w0} % | {} | largest θ_l − θ_s = {over:.2e} | max θ_i = {ice:.3}",
            sc.name()
        );
        assert!(
            over < bound,
            "{} at w0 = {w0} %: θ_l − θ_s = {over:e}",
            sc.name()
        );
        assert!(ice > 0.0);
        for d in &res.diagnostics {
            assert!(d.theta_l_min > 0.0);
            assert!(d.water_residual_rel < TOL_WATER && d.energy_residual_rel < TOL_ENERGY);
        }
    }
}

/// θ0 = 0.02 (w0 = 1.52 %), nearly dry: suction ≈ 2e12 Pa, dφ/dθ huge. The explicit water limit
/// is ≈ 3e-12 s: strict explicit refuses naming it (sub-stepping explicit would need ≈ 1e12
/// sub-steps per 2 s step: `time.max_substeps` (default 1e5) stops it with an error naming the
/// limit). The implicit scheme finishes or stops with its clear water-Newton error.
#[test]
fn nearly_dry_theta0_0_02() {
    let p = tiny();
    let mut s = base(Scheme::Explicit);
    s.initial.water_content_pct = 0.02 / 1.3176 * 100.0;
    s.time.strict = true;
    let (err, msg) = run_failing("θ0 = 0.02 (near dry), strict", &s, &p);
    match err {
        SolverError::Stability {
            process, limit_s, ..
        } => {
            assert_eq!(process, "water", "{msg}");
            assert!(
                limit_s < 1e-9,
                "a dry soil's water limit is tiny: {limit_s}"
            );
        }
        other => panic!("expected a refusal, got {other}"),
    }
    // Without strict mode the sub-step cap stops the run with the limit in the message
    // instead of ~1e12 sub-steps.
    let mut s = base(Scheme::Explicit);
    s.initial.water_content_pct = 0.02 / 1.3176 * 100.0;
    let (err, msg) = run_failing("θ0 = 0.02 (near dry), sub-stepping", &s, &p);
    match err {
        SolverError::TooManySubsteps {
            process,
            needed,
            max,
            ..
        } => {
            assert_eq!(process, "water", "{msg}");
            assert!(needed > max as f64 && max == s.time.max_substeps, "{msg}");
            assert!(msg.contains("time.max_substeps"), "{msg}");
        }
        other => panic!("expected the sub-step cap, got {other}"),
    }
    let mut s = base(Scheme::Implicit);
    s.initial.water_content_pct = 0.02 / 1.3176 * 100.0;
    run_or_clear_water_newton_error("θ0 = 0.02 (near dry)", &s, &p);
}

/// θ0 = 0.02 with backward Euler: finishes within every bound. (It failed at t = 0 even at
/// dt/2¹² before the water Newton measured its residual against the round-off floor of heads of
/// ~1e8 m and damped its updates; docs/stability.md.) The adaptive scheme stops in the first
/// second with its clear error (Newton fails below `time.dt_min_s`; docs/stability.md): never a
/// panic, NaN or a state out of bounds.
#[test]
fn nearly_dry_implicit_finishes() {
    let mut s = base(Scheme::Implicit);
    s.initial.water_content_pct = 0.02 / 1.3176 * 100.0;
    run_case("θ0 = 0.02 (near dry)", &s, &tiny(), &[]);
    let mut s = base(Scheme::Adaptive);
    s.initial.water_content_pct = 0.02 / 1.3176 * 100.0;
    run_or_clear_error(
        "θ0 = 0.02 (near dry)",
        &s,
        &tiny(),
        &["adaptive step failed", "time.dt_min_s"],
    );
}

/// Implicit steps of one hour over 12 h (records every hour, so the loop does not shorten them).
#[test]
fn implicit_one_hour_steps() {
    let p = tiny();
    let mut s = base(Scheme::Implicit);
    s.time.dt_s = 3600.0;
    s.time.duration_h = Some(12.0);
    s.output.interval_min = 60.0;
    s.output.snapshot_min = vec![0.0, 60.0, 360.0];
    let (_, res, rep) = run_case("implicit dt = 1 h", &s, &p, &[]);
    assert_eq!(rep.steps, 12, "one step per hour");
    // Steady: the sample approaches the linear profile between the plates, a front exists.
    assert!(res.front_height_m.last().unwrap().is_finite());
}

/// The adaptive scheme over 12 h with hourly records and steps up to one hour: its steps pass
/// the records (each record is interpolated), so it needs fewer steps than records once the
/// sample is near steady, and every record still passes the checker (balances at round-off at
/// interpolated records too).
#[test]
fn adaptive_long_steps_pass_records() {
    let p = tiny();
    let mut s = base(Scheme::Adaptive);
    s.time.duration_h = Some(12.0);
    s.time.dt_max_s = 3600.0;
    s.output.interval_min = 20.0;
    s.output.snapshot_min = vec![0.0, 60.0, 360.0];
    let (_, res, _) = run_case("adaptive, 12 h, records every 20 min", &s, &p, &[]);
    // over the last 6 h (18 records) the steps are longer than the record interval
    let d = &res.diagnostics;
    let half = d.iter().position(|r| r.time_min >= 360.0).unwrap();
    let (steps, records) = (
        d.last().unwrap().substeps - d[half].substeps,
        (d.len() - 1 - half) as u64,
    );
    assert!(
        steps < records,
        "steps pass the records: {steps} steps for {records} records in the last 6 h"
    );
    assert!(res.front_height_m.last().unwrap().is_finite());
}

/// A vertical column mixing r = 0.5 mm and r = 5 mm spheres (radius ratio 10, volume ratio 10³).
fn radius_ratio_packing() -> PackingFile {
    let (rs, rb) = (0.5e-3, 5.0e-3);
    let mut z = 0.0;
    let mut ps = vec![];
    let mut add = |r: f64, ps: &mut Vec<Particle>| {
        z += r;
        ps.push(Particle {
            center: [rb, rb, z],
            radius: r,
        });
        z += r;
    };
    for k in 0..30 {
        let r = if k % 10 == 5 { rb } else { rs };
        add(r, &mut ps);
    }
    packing_from_particles(ps, 1e-9, "radius ratio 10 column")
}

#[test]
fn radius_ratio_10() {
    let p = radius_ratio_packing();
    let rmax = p.particles.iter().map(|q| q.radius).fold(0.0, f64::max);
    let rmin = p
        .particles
        .iter()
        .map(|q| q.radius)
        .fold(f64::INFINITY, f64::min);
    assert!((rmax / rmin - 10.0).abs() < 1e-12);
    let ztop = p.particles.last().unwrap().center[2];
    for sc in SCHEMES {
        let mut s = base(sc);
        s.output.sensor_heights_m = vec![];
        s.plates.bottom = Some(plate(0.0009, 1.0));
        s.plates.top = Some(plate(ztop - 0.0001, -7.0));
        let (sim, _, _) = run_case("radius ratio 10", &s, &p, &[]);
        assert_eq!(sim.model.net.n, 28);
    }
}

/// Cubic lattice whose contacts alternate (pseudo-randomly) between two normal forces 10¹⁸
/// apart; with the force-based Hertz radius a ∝ F^(1/3) that is a conductance contrast of 10⁶
/// (the contact-radius floor lowered so it does not clip the weak contacts).
#[test]
fn conductance_contrast_1e6() {
    let r = 1.5e-3;
    let nz = 12;
    let mut p = cubic_lattice(4, 4, nz, r);
    let mut x: u64 = 12345;
    for c in &mut p.contacts {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        c.normal_force = Some(if (x >> 33).is_multiple_of(2) {
            1.0
        } else {
            1e-18
        });
    }
    for sc in SCHEMES {
        let mut s = lattice_scene(sc, nz, r);
        s.heat.contact_radius = ContactRadius::Force;
        s.heat.min_contact_radius_factor = 1e-12;
        let (sim, _, _) = run_case("conductance contrast 1e6", &s, &p, &[]);
        let h = &sim.model.net.h;
        let (hmin, hmax) = (
            h.iter().copied().fold(f64::INFINITY, f64::min),
            h.iter().copied().fold(0.0, f64::max),
        );
        assert!(
            (hmax / hmin / 1e6 - 1.0).abs() < 1e-6,
            "contrast {}",
            hmax / hmin
        );
    }
}

/// A lattice plus one sphere touching a single lattice sphere from the side.
#[test]
fn particle_with_a_single_contact() {
    let r = 1.5e-3;
    let nz = 12;
    let base_p = cubic_lattice(3, 3, nz, r);
    let mut ps = base_p.particles.clone();
    ps.push(Particle {
        center: [7.0 * r, r, 13.0 * r],
        radius: r,
    }); // touches (5r, r, 13r) only
    let p = packing_from_particles(ps, r * 1e-6, "lattice + one single-contact sphere");
    let extra = p.particles.len() - 1;
    assert_eq!(p.coordination()[extra], 1);
    for sc in SCHEMES {
        let s = lattice_scene(sc, nz, r);
        let (sim, _, _) = run_case("particle with a single contact", &s, &p, &[]);
        let i = sim
            .model
            .net
            .particle
            .iter()
            .position(|&k| k as usize == extra)
            .unwrap();
        assert!(
            sim.state.t[i] < 10.0 - 1.0,
            "the single-contact element cools through its contact: {}",
            sim.state.t[i]
        );
    }
}

/// A lattice plus one sphere 1 mm away from everything: an error naming it, unless the scene
/// allows isolated particles; then it keeps its initial state exactly.
#[test]
fn particle_without_contact() {
    let r = 1.5e-3;
    let nz = 12;
    let mut ps = cubic_lattice(3, 3, nz, r).particles;
    ps.push(Particle {
        center: [7.0 * r + 1e-3, r, 13.0 * r],
        radius: r,
    });
    let p = packing_from_particles(ps, r * 1e-6, "lattice + one isolated sphere");
    let extra = p.particles.len() - 1;
    assert_eq!(p.coordination()[extra], 0);
    for sc in SCHEMES {
        let mut s = lattice_scene(sc, nz, r);
        let Err(err) = Simulation::new(&s, &p) else {
            panic!("isolated particle accepted")
        };
        let msg = err.to_string();
        print_error("particle without contact", &s, &msg);
        assert!(
            matches!(err, SolverError::IsolatedParticle { particle, .. } if particle == extra),
            "{msg}"
        );
        assert!(
            msg.contains(&format!("particle {extra}"))
                && msg.contains("no contact")
                && msg.contains("allow_isolated"),
            "{msg}"
        );
        s.heat.allow_isolated = true;
        let (sim, _, _) = run_case("particle without contact, allow_isolated", &s, &p, &[]);
        let i = sim
            .model
            .net
            .particle
            .iter()
            .position(|&k| k as usize == extra)
            .unwrap();
        assert_eq!(
            sim.state.t[i], 10.0,
            "an isolated element exchanges nothing"
        );
        assert_eq!(sim.state.w[i], sim.model.mat.theta0);
    }
}

/// T_s = T_f: no frozen fringe (migration stops where ice can first form).
#[test]
fn segregation_equal_to_freezing_temperature() {
    let p = tiny();
    for sc in SCHEMES {
        let mut s = base(sc);
        s.water.segregation_temperature_c = s.phase_change.freezing_temperature_c;
        run_case("T_s = T_f (no fringe)", &s, &p, &[]);
    }
}

/// The explicit scheme at 10 s: sub-steps (below safety × limit) or, strict, refuses naming the
/// limit and the particle.
#[test]
fn explicit_refuses_or_substeps_above_its_limit() {
    let p = tiny();
    let mut s = base(Scheme::Explicit);
    s.time.dt_s = 10.0;
    let (_, res, rep) = run_case("explicit dt = 10 s, sub-stepping", &s, &p, &[]);
    assert!(rep.min_limit_s < 10.0 * 0.9);
    assert!(
        res.stats.max_substeps_per_step as f64 >= (10.0 / (0.9 * rep.min_limit_s)).floor(),
        "{:?}",
        res.stats
    );
    s.time.strict = true;
    let (err, msg) = run_failing("explicit dt = 10 s, strict", &s, &p);
    match err {
        SolverError::Stability {
            limit_s,
            allowed_s,
            dt_s,
            ..
        } => {
            assert_eq!(dt_s, 10.0);
            assert!(allowed_s < 10.0 && (allowed_s / limit_s - 0.9).abs() < 1e-12);
            assert!(msg.contains(&format!("{limit_s:.6e}")), "{msg}");
        }
        other => panic!("expected a stability refusal, got {other}"),
    }
}
