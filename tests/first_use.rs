//! What a new user trips over in scenes, packings and figures, through the real binary on the
//! tiny fixtures: overrides of the duration, a percent given as a fraction, porosity against
//! θ_s and the packing's, `stats`' plate faces, `plot`'s axes, a sweep's packing path.
//! (Runs and their directories: `tests/first_use_runs.rs`.)

mod support;
use std::path::Path;
use support::{Env, code, repo, stderr, stdout};

/// `scene --resolve FILE --set …`'s `[time]` duration lines.
fn resolved_duration(env: &Env, file: &str, set: &str) -> Vec<String> {
    let o = env.run(&["scene", "--resolve", file, "--set", set]);
    assert_eq!(code(&o), 0, "{set}: {}", stderr(&o));
    stdout(&o)
        .lines()
        .filter(|l| l.starts_with("duration_"))
        .map(|l| l.split('#').next().unwrap().trim().to_string())
        .collect()
}

/// `check` of `frostdem scene --default` (duration_h = 40) with `--set time.duration_min=120`
/// was refused as "given together with time.duration_h"; a sweep's `[set]` was too. An
/// override in either unit replaces the scene's duration, whichever unit the file used.
#[test]
fn a_duration_override_in_either_unit_replaces_the_scenes() {
    let env = Env::new();
    env.tiny_scene();
    let o = env.run(&["scene", "--default"]);
    env.write("my.toml", &stdout(&o));
    let o = env.run(&["check", "my.toml", "--set", "time.duration_min=120"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(
        resolved_duration(&env, "my.toml", "time.duration_min=90"),
        ["duration_min = 90.0"]
    );
    // s.toml gives minutes; hours replace them
    assert_eq!(
        resolved_duration(&env, "s.toml", "time.duration_h=0.5"),
        ["duration_h = 0.5"]
    );
    // a file giving both is still refused
    let both = std::fs::read_to_string(env.path("s.toml"))
        .unwrap()
        .replace(
            "duration_min = 120.0",
            "duration_min = 120.0\nduration_h = 2.0",
        );
    env.write("both.toml", &both);
    let o = env.run(&["check", "both.toml"]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(stderr(&o).contains("time.duration_min"), "{}", stderr(&o));
    // a sweep's [set] in minutes on a base scene in hours
    let hours = std::fs::read_to_string(env.path("s.toml"))
        .unwrap()
        .replace("duration_min = 120.0", "duration_h = 2.0");
    env.write("h.toml", &hours);
    env.write(
        "sw.toml",
        "scene = \"h.toml\"\n\n[set]\ntime.duration_min = 30.0\n\n[[param]]\nkey = \"heat.conductivity\"\nvalues = [1.0, 2.0]\n",
    );
    let o = env.run(&["sweep", "sw.toml", "--out", "sw", "--plan-only"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let runs: Vec<_> = std::fs::read_dir(env.path("sw/runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(runs.len(), 2);
    for r in runs {
        let s = frostdem_thermohydro::Scene::from_file(&r.join("scene.toml")).unwrap();
        assert_eq!(s.time.duration_s(), 1800.0, "{}", r.display());
    }
}

/// `--set initial.water_content_pct=0.2` passed `check` with a warning, then `freeze` died
/// after seconds with a long Newton message. Below 1 % (with water migration) both refuse it
/// up front: exit 2, one line naming the file and the key, "0.2 % — did you mean 20 %?", no
/// output directory. 1 % itself and a scene without migration pass.
#[test]
fn a_percent_given_as_a_fraction_is_refused_up_front() {
    let env = Env::new();
    env.tiny_scene();
    for (w, meant) in [("0.2", "20"), ("0.07", "7"), ("0.999", "99.9")] {
        let set = format!("initial.water_content_pct={w}");
        for args in [
            vec!["check", "s.toml", "--set", &set],
            vec!["freeze", "--scene", "s.toml", "--out", "run", "--set", &set],
        ] {
            let o = env.run(&args);
            let e = stderr(&o);
            assert_eq!(code(&o), 2, "{args:?}: {e}");
            assert_eq!(e.trim().lines().count(), 1, "{e}");
            assert!(
                e.contains("s.toml")
                    && e.contains("field initial.water_content_pct")
                    && e.contains(&format!("is {w} % — did you mean {meant} %?")),
                "{e}"
            );
            assert!(!env.path("run").exists(), "no output");
        }
    }
    let o = env.run(&["check", "s.toml", "--set", "initial.water_content_pct=1"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(!stderr(&o).contains("did you mean"), "{}", stderr(&o));
    let no_migration = [
        "--set",
        "processes.water_migration=false",
        "--set",
        "initial.water_content_pct=0.5",
    ];
    let o = env.run(&[&["check", "s.toml"][..], &no_migration].concat());
    assert_eq!(code(&o), 0, "{}", stderr(&o));
}

/// `stats --json`'s first packing.
fn stats_json(env: &Env, args: &[&str]) -> serde_json::Value {
    let o = env.run(&[&["stats", "--json"][..], args].concat());
    assert_eq!(code(&o), 0, "{args:?}: {}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    v["packings"][0].clone()
}

/// `soil.porosity` and `water.theta_s` are one pore space (φ = θ_s) but two keys: `check`
/// accepted 0.45 against 0.512, and compared neither with the packing. It warns (exit 0, the
/// key and both values named), and prints the packing's own sample porosity, the one
/// `frostdem stats --scene` gives for the same faces, beside the scene's.
#[test]
fn check_warns_when_porosity_and_theta_s_differ_and_prints_the_packings() {
    let env = Env::new();
    env.tiny_scene();
    let o = env.run(&["check", "s.toml", "--set", "soil.porosity=0.45"]);
    let e = stderr(&o);
    assert_eq!(code(&o), 0, "{e}");
    let w: Vec<&str> = e.lines().filter(|l| l.contains("warning")).collect();
    assert_eq!(w.len(), 1, "{e}");
    assert!(
        w[0].starts_with(
            "s.toml: warning: field water.theta_s: is 0.512, but soil.porosity is 0.45"
        ),
        "{e}"
    );
    let line = e
        .lines()
        .find(|l| l.starts_with("s.toml: porosity: soil.porosity 0.45, the packing's "))
        .unwrap_or_else(|| panic!("{e}"));
    let packing: f64 = line
        .split("the packing's ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .unwrap()
        .parse()
        .unwrap();
    let s = stats_json(&env, &["p.json", "--scene", "s.toml"]);
    let n = 1.0 - s["sample_solid_fraction"].as_f64().unwrap();
    assert!((packing - n).abs() < 1e-4, "{line} against stats' {n}");
    // equal keys (the default), or no migration: no warning
    for set in ["soil.porosity=0.512", "processes.water_migration=false"] {
        let o = env.run(&[
            "check",
            "s.toml",
            "--set",
            set,
            "--set",
            "water.theta_s=0.512",
        ]);
        assert_eq!(code(&o), 0, "{}", stderr(&o));
        assert!(!stderr(&o).contains("warning"), "{set}: {}", stderr(&o));
    }
}

/// `stats --bottom-plate` is a z, `--top-plate` a thickness, unlike the scene's
/// `plates.top.height_m`; passing the scene's values gave an empty sample without a word.
/// `--scene FILE` takes both faces from the scene; options that leave no sample are an error
/// saying what they mean.
#[test]
fn stats_takes_the_plate_faces_from_a_scene_and_explains_its_options() {
    let env = Env::new();
    env.tiny_scene();
    let s = stats_json(&env, &["p.json", "--scene", "s.toml"]);
    assert_eq!(s["z_bottom_plate"], 0.005);
    assert_eq!(s["z_top_plate"], 0.025);
    let h = support::tiny_column().container.column_height;
    let gap = format!("{}", h - 0.025);
    let same = stats_json(
        &env,
        &["p.json", "--bottom-plate", "0.005", "--top-plate", &gap],
    );
    assert_eq!(same["sample_count"], s["sample_count"]);
    assert!(s["sample_count"].as_u64().unwrap() > 0);
    // the scene's values given to the options: refused, saying what they are
    let o = env.run(&[
        "stats",
        "p.json",
        "--bottom-plate",
        "0.005",
        "--top-plate",
        "0.025",
    ]);
    let e = stderr(&o);
    assert_eq!(code(&o), 2, "{e}");
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    assert!(
        e.contains("leave no particle in the sample")
            && e.contains("--top-plate the top plate's thickness")
            && e.contains("--scene FILE"),
        "{e}"
    );
    assert_eq!(stdout(&o), "");
    let o = env.run(&[
        "stats",
        "p.json",
        "--scene",
        "s.toml",
        "--top-plate",
        "0.01",
    ]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    let high = std::fs::read_to_string(env.path("s.toml"))
        .unwrap()
        .replace("height_m = 0.025", "height_m = 0.04");
    env.write("high.toml", &high);
    let o = env.run(&["stats", "p.json", "--scene", "high.toml"]);
    assert_eq!(code(&o), 2);
    assert!(
        stderr(&o).contains(
            "--scene high.toml: field plates.top.height_m: is 0.04, above the top of p.json"
        ),
        "{}",
        stderr(&o)
    );
}

/// The text of an SVG file's `<text>` elements.
fn svg_texts(path: &Path) -> Vec<String> {
    let svg = std::fs::read_to_string(path).unwrap();
    svg.split("<text")
        .skip(1)
        .filter_map(|t| Some(t.split_once('>')?.1.split_once("</text>")?.0.to_string()))
        .collect()
}

/// `plot run1 run2` took the z axis and the faces from the first run only: a second run on a
/// taller packing left the frame. The axis spans every run's sample, and faces that differ are
/// drawn per run, labelled with their runs.
#[test]
fn plot_takes_its_axes_from_every_run_and_draws_faces_per_run() {
    let env = Env::new();
    env.tiny_scene();
    std::fs::copy(
        repo().join("fixtures/small-column.json"),
        env.path("q.json"),
    )
    .unwrap();
    let tall = std::fs::read_to_string(env.path("s.toml"))
        .unwrap()
        .replace("\"p.json\"", "\"q.json\"")
        .replace("height_m = 0.025", "height_m = 0.05")
        .replace(
            "sensor_heights_m = [0.017, 0.014, 0.011, 0.008, 0.005, 0.002]",
            "sensor_heights_m = [0.04, 0.02]",
        );
    env.write("tall.toml", &tall);
    for (scene, out) in [("s.toml", "a"), ("tall.toml", "b")] {
        let o = env.run(&[
            "-q",
            "freeze",
            "--scene",
            scene,
            "--out",
            out,
            "--no-plots",
            "--set",
            "time.duration_min=8",
        ]);
        assert_eq!(code(&o), 0, "{scene}: {}", stderr(&o));
    }
    let o = env.run(&["plot", "a", "b", "--out", "figs"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    for figure in ["front", "water-profile", "temperature-profile"] {
        let texts = svg_texts(&env.path(&format!("figs/{figure}.svg")));
        // z ticks [m] (the other axis: minutes, %, °C, none of them in [0.045, 0.1))
        let ticks: Vec<f64> = texts.iter().filter_map(|t| t.parse().ok()).collect();
        assert!(
            ticks.iter().any(|z| (0.045..0.1).contains(z)),
            "{figure}: the z axis reaches b's top face: {texts:?}"
        );
        for label in ["a, b: bottom face", "a: top face", "b: top face"] {
            assert!(
                texts.iter().any(|t| t == label),
                "{figure}: {label}: {texts:?}"
            );
        }
    }
    // one run (or runs sharing their faces): two face lines, unlabelled by run
    let o = env.run(&["plot", "a", "--out", "one"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let texts = svg_texts(&env.path("one/front.svg"));
    assert!(texts.iter().any(|t| t == "top face"), "{texts:?}");
    assert!(!texts.iter().any(|t| t.contains(": top face")), "{texts:?}");
}

/// A relative `packing.path` in a sweep's `[set]` resolves against the base scene's directory,
/// not the sweep file's; the error for a missing file said neither.
#[test]
fn a_sweeps_packing_path_resolves_against_the_base_scene_and_says_so() {
    let env = Env::new();
    env.tiny_scene();
    std::fs::create_dir_all(env.path("sub")).unwrap();
    std::fs::copy(env.path("s.toml"), env.path("sub/base.toml")).unwrap();
    std::fs::copy(env.path("p.json"), env.path("sub/p.json")).unwrap();
    let sweep = |packing: &str| {
        format!(
            "scene = \"sub/base.toml\"\n\n[set]\npacking.path = \"{packing}\"\n\n[[param]]\nkey = \"heat.conductivity\"\nvalues = [1.0, 2.0]\n"
        )
    };
    // q.json is beside the sweep file only
    std::fs::copy(env.path("p.json"), env.path("q.json")).unwrap();
    env.write("sw.toml", &sweep("q.json"));
    let o = env.run(&["sweep", "sw.toml", "--out", "sw", "--plan-only"]);
    let e = stderr(&o);
    assert_eq!(code(&o), 2, "{e}");
    assert!(
        e.contains("sub/q.json")
            && e.contains("resolved against the base scene's directory")
            && e.contains("sub"),
        "{e}"
    );
    assert!(!env.path("sw").exists(), "nothing written");
    env.write("sw.toml", &sweep("p.json"));
    let o = env.run(&["sweep", "sw.toml", "--out", "sw", "--plan-only"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
}
