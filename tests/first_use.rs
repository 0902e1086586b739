//! What a new user trips over, through the real binary on the tiny fixtures: overrides of the
//! duration, a percent given as a fraction, what an adaptive run records, `-q`, the resume and
//! signal wording, and the messages for a directory or file of the wrong kind.

use std::path::Path;

mod support;
use support::{Env, code, repo, stderr, stdout};

/// The tiny scene (accuracy-tiny.toml: implicit 60 s, `duration_min = 120`) as `s.toml`, its
/// packing copied beside it as `p.json`.
fn tiny(env: &Env) {
    std::fs::copy(repo().join("fixtures/tiny-column.json"), env.path("p.json")).unwrap();
    let scene = std::fs::read_to_string(repo().join("fixtures/scenes/accuracy-tiny.toml"))
        .unwrap()
        .replace("../tiny-column.json", "p.json");
    env.write("s.toml", &scene);
}

/// A file's JSON.
fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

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
    tiny(&env);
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
/// after seconds with a long Newton message. Below 1 % (with phase change or migration) both
/// refuse it up front: exit 2, one line naming the file and the key, "0.2 % — did you mean
/// 20 %?", no output directory. 1 % itself, 0 for a heat-only scene and the defaults pass.
#[test]
fn a_percent_given_as_a_fraction_is_refused_up_front() {
    let env = Env::new();
    tiny(&env);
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
    let heat_only = [
        "--set",
        "processes.phase_change=false",
        "--set",
        "processes.water_migration=false",
        "--set",
        "initial.water_content_pct=0.5",
    ];
    let o = env.run(&[&["check", "s.toml"][..], &heat_only].concat());
    assert_eq!(code(&o), 0, "{}", stderr(&o));
}

/// `freeze --scheme adaptive --dt 30` ignored `--dt` silently and summary.json said `dt_s: 30`.
/// It warns; summary.json and stdout record the steps taken (count, smallest, largest) and no
/// `dt_s`; the saved scene keeps the scene's step. A fixed-step run records its `dt_s`.
#[test]
fn an_adaptive_run_warns_about_dt_and_records_the_steps_taken() {
    let env = Env::new();
    tiny(&env);
    let short = ["--set", "time.duration_min=30", "--no-plots"];
    let o = env.run(
        &[
            &[
                "freeze", "--scene", "s.toml", "--out", "a", "--scheme", "adaptive",
            ][..],
            &["--dt", "30"],
            &short,
        ]
        .concat(),
    );
    let e = stderr(&o);
    assert_eq!(code(&o), 0, "{e}");
    assert!(
        e.contains("warning: --dt 30 is ignored: the adaptive scheme chooses its own steps"),
        "{e}"
    );
    let s = json(&env.path("a/summary.json"));
    assert!(s.get("dt_s").is_none(), "{s}");
    let taken = &s["steps_taken"];
    let count = taken["count"].as_u64().unwrap();
    assert_eq!(count, s["stats"]["substeps"].as_u64().unwrap());
    assert!(count > 1, "{taken}");
    let (lo, hi) = (
        taken["smallest_s"].as_f64().unwrap(),
        taken["largest_s"].as_f64().unwrap(),
    );
    assert!(0.0 < lo && lo < hi && hi <= 1800.0, "{taken}");
    assert_eq!(taken["rejected"], s["stats"]["retries"]);
    let head: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(head["steps_taken"], *taken);
    let saved = frostdem_thermohydro::Scene::from_file(&env.path("a/scene.toml")).unwrap();
    assert_eq!(saved.time.dt_s, 60.0, "the scene's step, not --dt");
    // a fixed step: dt_s, no warning
    let o = env.run(
        &[
            &["freeze", "--scene", "s.toml", "--out", "i", "--dt", "120"][..],
            &short,
        ]
        .concat(),
    );
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(!stderr(&o).contains("ignored"), "{}", stderr(&o));
    let s = json(&env.path("i/summary.json"));
    assert_eq!(s["dt_s"], 120.0);
    assert!(s.get("steps_taken").is_none(), "{s}");
}

/// `-q` printed `freeze`'s JSON and `pack --import`'s table; stdout's `front_end_m` was
/// `front_height_end_m` in summary.json. `-q` prints nothing on stdout unless `--json` asks;
/// the headline uses summary.json's names and values.
#[test]
fn quiet_prints_nothing_unless_asked_and_the_headline_uses_the_summarys_names() {
    let env = Env::new();
    tiny(&env);
    let run = [
        "freeze",
        "--scene",
        "s.toml",
        "--no-plots",
        "--set",
        "time.duration_min=20",
    ];
    let o = env.run(&[&["-q"][..], &run, &["--out", "q"]].concat());
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!((stdout(&o), stderr(&o)), (String::new(), String::new()));
    let o = env.run(&[&["-q"][..], &run, &["--out", "j", "--json"]].concat());
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(stderr(&o), "");
    let head: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let summary = json(&env.path("j/summary.json"));
    let keys: Vec<&String> = head.as_object().unwrap().keys().collect();
    assert!(keys.contains(&&"front_height_end_m".to_string()), "{head}");
    for k in keys {
        // `steps` is summary.json's `stats.steps` (and results.csv's `steps`)
        let in_summary = match k.as_str() {
            "steps" => &summary["stats"]["steps"],
            _ => &summary[k],
        };
        assert_eq!(head[k], *in_summary, "{k}: stdout and summary.json agree");
    }
    // pack --import: the table only without -q, the JSON with --json
    let tiny = support::tiny_column();
    let text: String = tiny
        .particles
        .iter()
        .map(|p| {
            format!(
                "{} {} {} {}\n",
                p.center[0], p.center[1], p.center[2], p.radius
            )
        })
        .collect();
    env.write("tiny.txt", &text);
    let o = env.run(&["-q", "pack", "--import", "tiny.txt"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(stdout(&o), "");
    let o = env.run(&["-q", "pack", "--import", "tiny.txt", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(v["stats"].is_object(), "{v}");
    let o = env.run(&["pack", "--import", "tiny.txt"]);
    assert!(
        stdout(&o).starts_with("packing: tiny.txt"),
        "{}",
        stdout(&o)
    );
}

/// After `freeze --resume`, "90.26 s wall (29.98 s total)" put this session's time in
/// brackets as the total. A resumed run says "this session X s, in all Y s wall".
#[test]
fn a_resumed_run_labels_this_sessions_time_and_the_whole_runs() {
    let env = Env::new();
    tiny(&env);
    let o = env.run(&[
        "freeze",
        "--scene",
        "s.toml",
        "--out",
        "r",
        "--no-plots",
        "--stop-after",
        "5",
    ]);
    assert_eq!(code(&o), 130, "{}", stderr(&o));
    assert!(
        !stderr(&o).contains("Ctrl-C"),
        "a stop by --stop-after: {}",
        stderr(&o)
    );
    let o = env.run(&["freeze", "--resume", "r"]);
    let e = stderr(&o);
    assert_eq!(code(&o), 0, "{e}");
    let line = e
        .lines()
        .find(|l| l.starts_with("freeze: implicit scheme"))
        .unwrap();
    let after = line
        .split_once("this session ")
        .map(|x| x.1)
        .unwrap_or_else(|| panic!("{line}"));
    let (session, rest) = after
        .split_once(" s, in all ")
        .unwrap_or_else(|| panic!("{line}"));
    let (all, _) = rest
        .split_once(" s wall, ")
        .unwrap_or_else(|| panic!("{line}"));
    session.parse::<f64>().unwrap();
    let all: f64 = all.parse().unwrap();
    let summary = json(&env.path("r/summary.json"));
    let recorded = summary["wall_time_s"].as_f64().unwrap();
    assert!(
        (all - recorded).abs() <= 0.005,
        "{line}: in all = summary.json's {recorded}"
    );
    assert!(!line.contains("total"), "{line}");
}

/// `freeze --resume nodir` said "has no checkpoint.bin" for a directory that does not exist;
/// a scene given as a packing got "expected value at line 1 column 1" and no more.
#[test]
fn a_missing_resume_directory_and_a_scene_given_as_a_packing_say_what_they_are() {
    let env = Env::new();
    tiny(&env);
    let o = env.run(&["freeze", "--resume", "nodir"]);
    assert_eq!(code(&o), 2);
    assert!(
        stderr(&o).contains("--resume nodir: does not exist")
            && !stderr(&o).contains("checkpoint.bin"),
        "{}",
        stderr(&o)
    );
    let o = env.run(&["freeze", "--resume", "s.toml"]);
    assert_eq!(code(&o), 2);
    assert!(
        stderr(&o).contains("--resume s.toml: is not a directory"),
        "{}",
        stderr(&o)
    );
    for args in [
        vec![
            "freeze",
            "--scene",
            "s.toml",
            "--packing",
            "s.toml",
            "--out",
            "run",
        ],
        vec!["stats", "s.toml"],
    ] {
        let o = env.run(&args);
        let e = stderr(&o);
        assert_eq!(code(&o), 2, "{e}");
        assert!(
            e.contains("s.toml: not a valid packing file")
                && e.contains("reads like TOML: a scene?"),
            "{e}"
        );
        assert!(!env.path("run").exists());
    }
    // a broken JSON packing gets no such hint
    env.write("bad.json", "{\"schema_version\": ");
    let o = env.run(&["stats", "bad.json"]);
    assert_eq!(code(&o), 2);
    assert!(!stderr(&o).contains("TOML"), "{}", stderr(&o));
}

/// `--out` of a finished run was replaced without a word (a 40 h run lost). It is refused
/// (exit 2, the run untouched) unless `--force`; an unfinished run's directory is still
/// started again without it.
#[test]
fn a_finished_run_is_replaced_only_with_force() {
    let env = Env::new();
    tiny(&env);
    let run = ["freeze", "--scene", "s.toml", "--out", "r", "--no-plots"];
    let o = env.run(&[&run[..], &["--set", "time.duration_min=8"]].concat());
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let before = std::fs::read(env.path("r/summary.json")).unwrap();
    let o = env.run(&run);
    let e = stderr(&o);
    assert_eq!(code(&o), 2, "{e}");
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    assert!(
        e.contains("--out r: holds a finished run") && e.contains("--force"),
        "{e}"
    );
    assert_eq!(std::fs::read(env.path("r/summary.json")).unwrap(), before);
    let o = env.run(&[&run[..], &["--force"]].concat());
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let after = json(&env.path("r/summary.json"));
    assert_eq!(after["duration_s"], 7200.0, "replaced by the 120 min run");
    // an unfinished run (stopped, with its checkpoint) is no finished run
    let o = env.run(&[
        "freeze",
        "--scene",
        "s.toml",
        "--out",
        "u",
        "--stop-after",
        "2",
    ]);
    assert_eq!(code(&o), 130, "{}", stderr(&o));
    let o = env.run(&["freeze", "--scene", "s.toml", "--out", "u", "--no-plots"]);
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
    tiny(&env);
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
    tiny(&env);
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
    tiny(&env);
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
    tiny(&env);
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
