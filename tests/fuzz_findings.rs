//! Defects the fuzz campaign found (`crates/cli/examples/fuzz_campaign/`, docs/stability.md),
//! each through the real binary on the tiny fixtures: exit 2 with the field named, never a
//! panic (101) or an abort (a signal).

mod support;
use support::{Env, code, repo, stderr};

/// `frostdem freeze` of the tiny scene into `run/` (no plots) with `--set` of each of `sets`.
fn freeze_tiny(env: &Env, sets: &[&str]) -> std::process::Output {
    let mut args = vec!["freeze", "--scene", "s.toml", "--out", "run", "--no-plots"];
    for s in sets {
        args.extend(["--set", s]);
    }
    env.run(&args)
}

/// `soil.gravity = 0` passed `check`; `freeze` then failed with "θ_l = NaN" naming no field
/// (implicit) or panicked in the phase-change closure (adaptive, exit 101).
#[test]
fn zero_gravity_is_refused_by_check_and_freeze() {
    let env = Env::new();
    env.tiny_scene();
    let o = env.run(&["check", "s.toml", "--set", "soil.gravity=0"]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(stderr(&o).contains("soil.gravity"), "{}", stderr(&o));
    for scheme in ["implicit", "adaptive"] {
        let o = freeze_tiny(
            &env,
            &[
                "soil.gravity=-0.0",
                &format!("time.scheme=\"{scheme}\""),
                "time.duration_min=5",
            ],
        );
        assert_eq!(code(&o), 2, "{scheme}: {}", stderr(&o));
        assert!(stderr(&o).contains("soil.gravity"), "{}", stderr(&o));
        assert!(!env.path("run").exists(), "no output directory");
    }
}

/// The tiny packing with `container.cylinder.z_max = 4294967296` was accepted; `stats` then
/// aborted allocating 20 TB for its network profile (SIGABRT).
#[test]
fn a_cylinder_far_above_the_column_is_refused_by_stats() {
    let env = Env::new();
    let text = std::fs::read_to_string(repo().join("fixtures/tiny-column.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["container"]["cylinder"]["z_max"] = serde_json::json!(4294967296.0);
    env.write("m.json", &v.to_string());
    let o = env.run(&["stats", "m.json"]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("m.json") && stderr(&o).contains("container.cylinder.z_max"),
        "{}",
        stderr(&o)
    );
}

/// The tiny packing with `container.cylinder.radius = 4294967296` was accepted; `stats` printed
/// a void ratio of `inf` with exit 0.
#[test]
fn a_cylinder_wider_than_the_box_is_refused_by_stats() {
    let env = Env::new();
    let text = std::fs::read_to_string(repo().join("fixtures/tiny-column.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["container"]["cylinder"]["radius"] = serde_json::json!(4294967296.0);
    env.write("m.json", &v.to_string());
    let o = env.run(&["stats", "m.json"]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("container.cylinder.radius"),
        "{}",
        stderr(&o)
    );
}

/// A run without heat conduction (`processes.heat = false`, accepted) wrote `NaN` for its
/// energy residuals in diagnostics.csv with exit 0; a residual that does not apply is now an
/// empty cell, and every other cell a finite number.
#[test]
fn a_run_without_heat_writes_no_nan() {
    let env = Env::new();
    env.tiny_scene();
    let o = freeze_tiny(&env, &["processes.heat=false", "time.duration_min=5"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let text = std::fs::read_to_string(env.path("run/diagnostics.csv")).unwrap();
    let mut r = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let mut rows = 0;
    for rec in r.records() {
        let rec = rec.unwrap();
        rows += 1;
        for (name, cell) in header.iter().zip(rec.iter()) {
            if name.starts_with("energy_residual") {
                assert_eq!(cell, "", "{name}: no energy equation, no value");
            } else {
                let x: f64 = cell.parse().unwrap_or_else(|_| panic!("{name}: {cell:?}"));
                assert!(x.is_finite(), "{name} = {cell}");
            }
        }
    }
    assert!(rows >= 2, "{text}");
}

/// Issue 11: four of the campaign's seven failed `freeze` runs (extreme solver settings or
/// curves) quoted a NaN from inside a solve ("CG broke down: p·Ap = NaN", "GMRES broke down:
/// non-finite value", "θ_l = NaN ≤ 0") without naming a field. Every failed step now names the
/// likely field, the element and the time (crates/thermohydro/src/failure.rs); exit 2, no output.
/// (A curve that cannot work at all is refused before the run: the next test.)
#[test]
fn a_failed_step_names_the_likely_field_the_element_and_the_time() {
    let env = Env::new();
    env.tiny_scene();
    // water.fx_m = 0.14: the suction at θ0 is 1e216 Pa, finite (so `check` only warns, see
    // below; fx_m = 1e-6 is now refused before the run); w0 = 1 %, the driest start not taken
    // for a fraction (the campaign's 0.999 % is now refused before the run: tests/first_use.rs)
    let cases: [(&str, &[&str], &str); 6] = [
        (
            "implicit",
            &["water.fx_m=0.14"],
            "initial.water_content_pct",
        ),
        (
            "adaptive",
            &["water.fx_m=0.14"],
            "initial.water_content_pct",
        ),
        (
            "adaptive",
            &["initial.water_content_pct=1.0", "phase_change.k_ph=inf"],
            "initial.water_content_pct",
        ),
        (
            "implicit",
            &["initial.water_content_pct=1.0", "phase_change.k_ph=inf"],
            "initial.water_content_pct",
        ),
        (
            "implicit",
            &["time.newton_tol=0.999", "heat.conductivity=1e-12"],
            "time.newton_tol",
        ),
        (
            "adaptive",
            &["time.linear_max_iter=1", "time.dt_min_s=1"],
            "time.linear_max_iter",
        ),
    ];
    for (scheme, sets, field) in cases {
        let scheme_set = format!("time.scheme=\"{scheme}\"");
        let mut all = vec![scheme_set.as_str(), "time.duration_min=10"];
        all.extend(sets.iter().copied());
        let o = freeze_tiny(&env, &all);
        let e = stderr(&o);
        assert_eq!(code(&o), 2, "{scheme} {sets:?}: {e}");
        let cause = e
            .split_once("likely cause: ")
            .map(|x| x.1)
            .unwrap_or_else(|| panic!("{scheme} {sets:?}: no likely cause: {e}"));
        assert!(cause.starts_with(field), "{scheme} {sets:?}: {e}");
        assert!(
            cause.contains("particle ") && cause.contains(" at t = "),
            "{scheme} {sets:?}: {e}"
        );
        assert!(!env.path("run").exists(), "no output directory");
    }
}

/// Issue 11: `water.fx_m = 1e-6` (or anything that makes the Fredlund–Xing suction overflow at
/// θ0) passed `check` and failed the first step of every scheme at run time. It is refused before
/// the run by `check` and `freeze` (exit 2, one line naming the file, the field and the rule, no
/// output directory). Valid settings far from where the solvers work (the thresholds of
/// `scene::advice::SOLVER_ADVICE`, the ones a failed step names as its likely cause) and a
/// nearly dry start are warned by `check` (exit 0, one line naming the field and the
/// threshold); the defaults, and a setting the scene's scheme does not read, are not.
#[test]
fn settings_that_cannot_work_are_refused_before_the_run_and_far_ones_warned() {
    let env = Env::new();
    env.tiny_scene();
    for m in ["1e-6", "0.13"] {
        let set = format!("water.fx_m={m}");
        let o = env.run(&["check", "s.toml", "--set", &set]);
        let e = stderr(&o);
        assert_eq!(code(&o), 2, "{e}");
        assert!(
            e.contains("s.toml") && e.contains("field water.fx_m") && e.contains("must be finite"),
            "{e}"
        );
        assert_eq!(e.trim().lines().count(), 1, "{e}");
        for scheme in ["implicit", "adaptive", "explicit"] {
            let scheme_set = format!("time.scheme=\"{scheme}\"");
            let o = freeze_tiny(&env, &[&set, &scheme_set]);
            let e = stderr(&o);
            assert_eq!(code(&o), 2, "{scheme}: {e}");
            assert!(
                e.contains("field water.fx_m") && !e.contains("likely cause"),
                "{e}"
            );
            assert!(!env.path("run").exists(), "refused before the run");
        }
    }
    let o = env.run(&["check", "s.toml"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
    let cases = [
        (
            "implicit",
            "time.cg_max_iter=1",
            "time.cg_max_iter",
            "below 10",
        ),
        (
            "implicit",
            "time.max_newton=1",
            "time.max_newton",
            "below 4",
        ),
        (
            "implicit",
            "time.newton_tol=0.5",
            "time.newton_tol",
            "above 0.0001",
        ),
        ("implicit", "time.cg_tol=0.5", "time.cg_tol", "above 0.01"),
        (
            "adaptive",
            "time.linear_max_iter=1",
            "time.linear_max_iter",
            "below 10",
        ),
        ("adaptive", "time.rtol=0.5", "time.rtol", "above 0.1"),
        (
            "adaptive",
            "water.fx_m=0.14",
            "initial.water_content_pct",
            "1e12 Pa",
        ),
    ];
    for (scheme, set, field, threshold) in cases {
        let scheme_set = format!("time.scheme=\"{scheme}\"");
        let o = env.run(&["check", "s.toml", "--set", &scheme_set, "--set", set]);
        let e = stderr(&o);
        assert_eq!(code(&o), 0, "{set}: {e}");
        let w: Vec<&str> = e.lines().filter(|l| l.contains("warning")).collect();
        assert_eq!(w.len(), 1, "{set}: {e}");
        assert!(
            w[0].starts_with("s.toml: warning: field ") && w[0].contains(field),
            "{set}: {e}"
        );
        assert!(w[0].contains(threshold), "{set}: {e}");
        assert!(e.contains(": ok"), "{set}: still valid: {e}");
    }
    // time.cg_max_iter is the implicit scheme's: the adaptive scheme does not read it
    let o = env.run(&[
        "check",
        "s.toml",
        "--set",
        "time.scheme=\"adaptive\"",
        "--set",
        "time.cg_max_iter=1",
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
}

/// Two in-range settings that `check` accepts with a warning: a steep retention curve (fx_n =
/// 0.0153, suction 1e16 Pa at θ0) and a freezing curve that dries the migrating elements later
/// (α = 0.00603). The implicit scheme refused both at once; the adaptive scheme crawled on in
/// millisecond steps for many minutes without a progress line. Both schemes now exit 2 naming
/// the nearly dry soil, without an output directory.
#[test]
fn nearly_dry_states_end_the_adaptive_scheme_as_the_implicit_one() {
    let env = Env::new();
    env.tiny_scene();
    for set in ["water.fx_n=0.0152579", "phase_change.alpha=0.00603"] {
        for scheme in ["implicit", "adaptive"] {
            let t0 = std::time::Instant::now();
            let o = freeze_tiny(
                &env,
                &[
                    set,
                    &format!("time.scheme=\"{scheme}\""),
                    "time.duration_min=60",
                ],
            );
            assert_eq!(code(&o), 2, "{set} {scheme}: {}", stderr(&o));
            assert!(
                stderr(&o).contains("the soil is nearly dry"),
                "{}",
                stderr(&o)
            );
            assert!(!env.path("run").exists(), "no output directory");
            // about ending, not speed
            assert!(
                t0.elapsed().as_secs() < 30,
                "{set} {scheme}: {:?}",
                t0.elapsed()
            );
        }
    }
}
