//! Bounded-time mutation test (issue 11): mutated copies of the tiny fixture scene and packing
//! (byte flips, truncations, deleted lines and fields, extreme numbers) never make the parsers,
//! `Simulation::new` or a short run panic, and a short run never ends Ok with a non-finite
//! result; a sample goes through the real binary (`check`, `stats`), whose exit code must be
//! 0, 1 or 2 (never 101, a panic). Deterministic (fixed seeds); a few seconds in release.

use frostdem_format::PackingFile;
use frostdem_thermohydro::{Scene, Simulation};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

#[path = "support/mutate.rs"]
mod mutate;
use mutate::{Rng, mutate, numbers};

mod support;
use support::{Env, code, stderr, tiny_column, tiny_column_path, tiny_scene_path};

fn quiet<T>(f: impl FnOnce() -> T) -> std::thread::Result<T> {
    catch_unwind(AssertUnwindSafe(f))
}

/// Prints the `MUTATION | what: counts, N panics` line and asserts that no mutant panicked
/// (naming the first that did).
fn assert_no_panics(what: &str, counts: &str, panics: &[String]) {
    eprintln!("MUTATION | {what}: {counts}, {} panics", panics.len());
    assert!(
        panics.is_empty(),
        "{} panics, first: {}",
        panics.len(),
        panics[0]
    );
}

#[test]
fn mutated_scenes_never_panic_and_runs_never_end_ok_with_nan() {
    let scene_path = tiny_scene_path();
    let orig = std::fs::read(&scene_path).unwrap();
    let packing = tiny_column();
    let nums = numbers(&orig);
    let mut rng = Rng(0x5eed_0011);
    let (mut accepted, mut ran) = (0, 0);
    std::panic::set_hook(Box::new(|_| {}));
    let started = std::time::Instant::now();
    let mut panics = Vec::new();
    for k in 0..3000 {
        if started.elapsed().as_secs() > 25 {
            break;
        }
        let bytes = mutate(&mut rng, &orig, &nums);
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let parsed = quiet(|| Scene::from_toml_str(&text, &scene_path));
        let scene = match parsed {
            Err(_) => {
                panics.push(format!("parse #{k}: {text}"));
                continue;
            }
            Ok(Err(_)) => continue,
            Ok(Ok(s)) => s,
        };
        accepted += 1;
        let built = quiet(|| Simulation::new(&scene, &packing));
        let mut sim = match built {
            Err(_) => {
                panics.push(format!("Simulation::new #{k}: {text}"));
                continue;
            }
            Ok(Err(_)) => continue,
            Ok(Ok(sim)) => sim,
        };
        // A short run: three scene steps (implicit only: explicit sub-stepping of an extreme
        // scene may legitimately take long).
        if scene.time.scheme != frostdem_thermohydro::Scheme::Implicit {
            continue;
        }
        sim.scene.time.duration_h = None;
        sim.scene.time.duration_min = Some(3.0 * scene.time.dt_s.min(600.0) / 60.0);
        ran += 1;
        match quiet(|| sim.run(&mut |_| {})) {
            Err(_) => panics.push(format!("run #{k}: {text}")),
            Ok(Ok(r)) => {
                let finite = r.diagnostics.iter().all(|d| {
                    d.t_min_c.is_finite()
                        && d.t_max_c.is_finite()
                        && d.energy_residual_rel.is_finite()
                });
                assert!(finite, "run #{k} ended Ok with a non-finite state: {text}");
            }
            Ok(Err(_)) => {}
        }
    }
    let _ = std::panic::take_hook();
    assert_no_panics(
        "scenes",
        &format!("{accepted} accepted, {ran} run"),
        &panics,
    );
    assert!(
        accepted > 50 && ran > 20,
        "too few accepted mutants ({accepted}, {ran} run): the mutator is too destructive"
    );
}

#[test]
fn mutated_packings_never_panic() {
    let path = tiny_column_path();
    let orig = std::fs::read(&path).unwrap();
    let nums = numbers(&orig);
    let mut rng = Rng(0x5eed_0012);
    let mut panics = Vec::new();
    let mut accepted = 0;
    let started = std::time::Instant::now();
    std::panic::set_hook(Box::new(|_| {}));
    for k in 0..2000 {
        if started.elapsed().as_secs() > 20 {
            break;
        }
        let bytes = mutate(&mut rng, &orig, &nums);
        match quiet(|| PackingFile::from_json_slice(&bytes, Path::new("m.json"))) {
            Err(_) => panics.push(format!("parse #{k}")),
            Ok(Err(_)) => {}
            Ok(Ok(p)) => {
                accepted += 1;
                let params = frostdem_thermohydro::network::NetworkParams::default();
                if quiet(|| frostdem_thermohydro::network::Network::build(&p, &params)).is_err() {
                    panics.push(format!("Network::build #{k}"));
                }
            }
        }
    }
    let _ = std::panic::take_hook();
    assert_no_panics("packings", &format!("{accepted} accepted"), &panics);
    assert!(accepted > 10, "too few accepted mutants: {accepted}");
}

/// A sample through the real binary: exit codes 0, 1 or 2 only.
#[test]
fn mutated_inputs_through_check_and_stats_exit_0_1_or_2() {
    let env = Env::new();
    let scene_orig = std::fs::read_to_string(tiny_scene_path())
        .unwrap()
        .replace("../tiny-column.json", "p.json");
    let pack_orig = std::fs::read(tiny_column_path()).unwrap();
    std::fs::write(env.path("p.json"), &pack_orig).unwrap();
    let (sn, pn) = (numbers(scene_orig.as_bytes()), numbers(&pack_orig));
    let mut rng = Rng(0x5eed_0013);
    for k in 0..40 {
        let s = mutate(&mut rng, scene_orig.as_bytes(), &sn);
        std::fs::write(env.path("s.toml"), &s).unwrap();
        let o = env.run(&["check", "s.toml"]);
        assert!(
            (0..=2).contains(&code(&o)),
            "check #{k} exit {}: {}\n{}",
            code(&o),
            stderr(&o),
            String::from_utf8_lossy(&s)
        );
        let p = mutate(&mut rng, &pack_orig, &pn);
        std::fs::write(env.path("m.json"), &p).unwrap();
        let o = env.run(&["stats", "m.json"]);
        assert!(
            (0..=2).contains(&code(&o)),
            "stats #{k} exit {}: {}",
            code(&o),
            stderr(&o)
        );
    }
}
