//! Integration tests of `--set` and `frostdem sweep` (local pool, resume, Slurm job arrays),
//! driving the real binary in a temporary directory on the tiny packing fixture.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant, SystemTime};

mod support;
use support::{Env, code, python_module_available, stderr, stdout, vtk_reader_available};

/// A fixture file by its path under the repository's `fixtures/`, canonical, as text.
fn fixture(rel: &str) -> String {
    support::fixture(rel)
        .canonicalize()
        .unwrap()
        .display()
        .to_string()
}

/// The base scene of the sweep tests (tiny packing, all processes, implicit at 60 s).
fn base_scene() -> String {
    fixture("scenes/sweep-tiny.toml")
}

/// The run directories of a sweep directory whose `run.json` says ok.
fn finished(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir.join("runs")) else {
        return vec![];
    };
    let mut v: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            std::fs::read_to_string(p.join("run.json"))
                .map(|t| t.contains("\"status\": \"ok\""))
                .unwrap_or(false)
        })
        .collect();
    v.sort();
    v
}

/// `results.csv` as a list of maps from column to cell.
fn results(dir: &Path) -> Vec<HashMap<String, String>> {
    let mut r = csv::Reader::from_path(dir.join("results.csv")).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(str::to_string).collect();
    r.records()
        .map(|rec| {
            header
                .iter()
                .cloned()
                .zip(rec.unwrap().iter().map(str::to_string))
                .collect()
        })
        .collect()
}

fn mtime(p: &Path) -> SystemTime {
    std::fs::metadata(p).unwrap().modified().unwrap()
}

#[test]
fn set_overrides_reach_the_scene_and_the_run() {
    let env = Env::new();
    let scene = base_scene();
    let o = env.run(&[
        "scene",
        "--resolve",
        &scene,
        "--set",
        "heat.conductivity=2.5",
        "--set",
        "time.scheme=explicit",
        "--set",
        "output.sensor_heights_m=[0.01]",
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let text = stdout(&o);
    for line in [
        "conductivity = 2.5",
        "scheme = \"explicit\"",
        "sensor_heights_m = [0.01]",
        "temperature_c = -7.0",
    ] {
        assert!(text.contains(line), "resolved scene lacks {line}:\n{text}");
    }
    // The printed scene is a scene: check accepts it as it is.
    env.write("resolved.toml", &text);
    let o = env.run(&["check", "resolved.toml"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    // A run sees the override: 10 min instead of the file's 30.
    let o = env.run(&[
        "freeze",
        "--scene",
        &scene,
        "--out",
        "run",
        "--set",
        "time.duration_min=10",
        "-q",
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(env.path("run/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["duration_s"], 600.0);
    assert_eq!(summary["stats"]["steps"], 10);
}

#[test]
fn set_errors_exit_2_naming_the_key_and_write_nothing() {
    let env = Env::new();
    let scene = base_scene();
    let tiny = fixture("tiny-column.json");
    let cases = [
        ("heat.conductivty=1.0", "heat.conductivty", "unknown field"),
        ("nosuch.key=1", "nosuch.key", "unknown field"),
        (
            "heat.conductivity=fast",
            "heat.conductivity",
            "invalid type",
        ),
        ("time.max_newton=2.5", "time.max_newton", "invalid type"),
        (
            "heat.conductivity=-1",
            "heat.conductivity",
            "is -1; must be in (0, ",
        ),
        (
            "plates.top.temperature_c=-500",
            "plates.top.temperature_c",
            "must be in",
        ),
        (
            "plates.top.temperature_c.x=1",
            "plates.top.temperature_c.x",
            "not a table",
        ),
        ("heat.conductivity", "heat.conductivity", "KEY=VALUE"),
    ];
    for (set, key, what) in cases {
        for cmd in [
            vec!["check", scene.as_str()],
            vec!["freeze", "--scene", scene.as_str(), "--out", "out-freeze"],
            vec!["accuracy", "--scene", scene.as_str(), "--out", "out-acc"],
            vec!["reproduce", "--packing", tiny.as_str(), "--out", "out-rep"],
            vec!["scene", "--resolve", scene.as_str()],
        ] {
            let mut args = cmd.clone();
            args.extend(["--set", set]);
            let o = env.run(&args);
            let e = stderr(&o);
            assert_eq!(code(&o), 2, "{args:?}: {e}");
            assert!(e.contains(key) && e.contains(what), "{args:?}: {e}");
            assert!(stdout(&o).is_empty(), "{args:?}: {}", stdout(&o));
        }
    }
    for d in ["out-freeze", "out-acc", "out-rep"] {
        assert!(!env.path(d).exists(), "{d} was created");
    }
    // `reproduce` runs the paper's packing (or --packing): the packing is not a --set key there.
    let o = env.run(&[
        "reproduce",
        "--packing",
        &tiny,
        "--out",
        "out-rep",
        "--set",
        "packing.generate.seed=2",
    ]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("packing"), "{}", stderr(&o));
}

/// A sweep file over the base scene: cold end × K_s, plus fixed overrides.
fn sweep_file(env: &Env, name: &str, cold: usize, ks: usize, minutes: f64) -> PathBuf {
    env.write(
        name,
        &format!(
            "scene = {:?}\nplot = [\"front_end_m\", \"tf_min_h0.014m\"]\n\n[set]\ntime.duration_min = {minutes}\n\n\
             [[param]]\nkey = \"plates.top.temperature_c\"\nlinear = {{ from = -10.0, to = -5.0, count = {cold} }}\n\n\
             [[param]]\nkey = \"water.hydraulic_conductivity\"\nlog = {{ from = 1e-10, to = 1e-8, count = {ks} }}\n",
            base_scene()
        ),
    )
}

#[test]
fn a_sweep_killed_half_way_resumes_without_rerunning_finished_runs() {
    let env = Env::new();
    let file = sweep_file(&env, "grid.toml", 5, 4, 60.0);
    let file = file.to_str().unwrap();
    let out = env.path("grid");
    let log = std::fs::File::create(env.path("first.log")).unwrap();
    let mut child = env
        .command(&["sweep", file, "--out", out.to_str().unwrap(), "--jobs", "1"])
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .unwrap();
    // Kill it (SIGKILL: no chance to clean up) once a few runs have finished.
    let t0 = Instant::now();
    loop {
        if finished(&out).len() >= 4 {
            break;
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!(
                "the sweep ended ({status}) before it could be killed: {}",
                std::fs::read_to_string(env.path("first.log")).unwrap()
            );
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "no run finished");
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = finished(&out);
    let n = before.len();
    assert!(
        (4..20).contains(&n),
        "{n} of 20 runs finished when killed: not half way"
    );
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(plan["runs"].as_array().unwrap().len(), 20);
    assert!(!out.join("results.csv").exists());
    let marks: Vec<(PathBuf, String, SystemTime)> = before
        .iter()
        .map(|d| {
            (
                d.clone(),
                std::fs::read_to_string(d.join("run.json")).unwrap(),
                mtime(&d.join("summary.json")),
            )
        })
        .collect();
    // Restart: only the unfinished runs run.
    let o = env.run(&["sweep", file, "--out", out.to_str().unwrap(), "--jobs", "2"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(
        stderr(&o).contains(&format!(
            "{n} already finished (skipped), {} to run",
            20 - n
        )),
        "{}",
        stderr(&o)
    );
    assert_eq!(finished(&out).len(), 20);
    for (d, record, t) in &marks {
        assert_eq!(
            &std::fs::read_to_string(d.join("run.json")).unwrap(),
            record,
            "{} was rerun",
            d.display()
        );
        assert_eq!(
            mtime(&d.join("summary.json")),
            *t,
            "{} was rewritten",
            d.display()
        );
    }
    // A third invocation runs nothing.
    let o = env.run(&["sweep", file, "--out", out.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(stderr(&o).contains("20 already finished (skipped), 0 to run"));
    // One row per run, parameters as given, outputs that obey the physics.
    let rows = results(&out);
    assert_eq!(rows.len(), 20);
    let mut ids: Vec<&str> = rows.iter().map(|r| r["id"].as_str()).collect();
    ids.sort();
    ids.dedup();
    assert_eq!(ids.len(), 20, "run ids are not distinct");
    for r in &rows {
        assert_eq!(r["status"], "ok", "{r:?}");
        assert!(
            r["energy_residual_rel"].parse::<f64>().unwrap() < 1e-10,
            "{r:?}"
        );
        assert!(
            r["water_residual_rel"].parse::<f64>().unwrap() < 1e-10,
            "{r:?}"
        );
        assert_eq!(r["steps"], "60");
        let (t1, t2) = (
            r["tf_min_h0.017m"].parse::<f64>().unwrap(),
            r["tf_min_h0.011m"].parse::<f64>().unwrap(),
        );
        // Freezing goes down from the cold top: the upper sensor reaches T_f first.
        assert!(0.0 < t1 && t1 < t2 && t2 <= 60.0, "{r:?}");
    }
    let colds: Vec<f64> = rows
        .iter()
        .map(|r| r["plates.top.temperature_c"].parse().unwrap())
        .collect();
    assert_eq!(colds[..5], [-10.0, -10.0, -10.0, -10.0, -8.75]);
    assert_eq!(rows[0]["water.hydraulic_conductivity"], "1e-10");
    assert_eq!(rows[1]["water.hydraulic_conductivity"], "4.64158883361e-10");
    assert_eq!(rows[3]["water.hydraulic_conductivity"], "1e-8");
    // At each K_s, a colder end drives the front further down (a lower front height).
    for k in 0..4 {
        let fronts: Vec<f64> = (0..5)
            .map(|c| rows[c * 4 + k]["front_end_m"].parse().unwrap())
            .collect();
        assert!(
            fronts.windows(2).all(|w| w[0] < w[1]),
            "front heights against cold end at K_s #{k}: {fronts:?}"
        );
    }
    for stem in [
        "front_end_m--plates_top_temperature_c",
        "tf_min_h0_014m--water_hydraulic_conductivity",
    ] {
        assert!(out.join(format!("plots/{stem}.svg")).is_file(), "{stem}");
        assert!(out.join(format!("plots/{stem}.png")).is_file(), "{stem}");
    }
    // results.csv loads as is in pandas and in ParaView's CSV reader (VTK's
    // vtkDelimitedTextReader): 20 rows, numeric outputs
    let csv_path = out.join("results.csv");
    let csv_arg = csv_path.to_str().unwrap();
    let python = |script: &str| {
        let o = std::process::Command::new("python3")
            .args(["-c", script, csv_arg])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    if python_module_available("pandas") {
        python(
            "import sys, pandas as pd\n\
             df = pd.read_csv(sys.argv[1])\n\
             assert len(df) == 20, len(df)\n\
             assert df['front_end_m'].dtype.kind == 'f', df.dtypes\n\
             assert (df['status'] == 'ok').all()\n\
             assert df['water.hydraulic_conductivity'].min() == 1e-10",
        );
    }
    if vtk_reader_available() {
        python(
            "import sys, vtk\n\
             r = vtk.vtkDelimitedTextReader()\n\
             r.SetFileName(sys.argv[1]); r.SetHaveHeaders(True); r.SetDetectNumericColumns(True)\n\
             r.Update(); t = r.GetOutput()\n\
             assert t.GetNumberOfRows() == 20, t.GetNumberOfRows()\n\
             c = t.GetColumnByName('front_end_m')\n\
             assert c is not None and c.IsNumeric(), c",
        );
    }
    // The directory names are content hashes of the resolved scenes: the same runs planned
    // elsewhere get the same names.
    let o = env.run(&["sweep", file, "--out", "elsewhere", "--plan-only"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    for r in &rows {
        assert!(
            stdout(&o).contains(&format!("runs/{}", r["id"])),
            "{}",
            stdout(&o)
        );
    }
}

#[test]
fn bad_sweep_files_name_the_field_exit_2_and_write_nothing() {
    let env = Env::new();
    let scene = base_scene();
    let cases = [
        (
            "[[param]]\nkey = \"heat.conductivty\"\nvalues = [1.0, 2.0]\n",
            "heat.conductivty",
        ),
        (
            "[[param]]\nkey = \"heat.conductivity\"\nvalues = [1.0, -2.0]\n",
            "heat.conductivity",
        ),
        (
            "[[param]]\nkey = \"water.hydraulic_conductivity\"\nlog = { from = 0.0, to = 1e-8, count = 3 }\n",
            "param[0].log.from",
        ),
        (
            "[[param]]\nkey = \"heat.conductivity\"\nvalues = [1.0]\nlinear = { from = 1.0, to = 2.0, count = 2 }\n",
            "param[0]",
        ),
        (
            "combine = \"zip\"\n[[param]]\nkey = \"heat.conductivity\"\nvalues = [1.0, 2.0]\n[[param]]\nkey = \"water.fx_n\"\nvalues = [0.2]\n",
            "param[1]",
        ),
        ("plot = [\"nonsense\"]\n", "plot[0]"),
        ("seeds = [1, 2]\n", "seeds"),
        ("colour = 3\n", "colour"),
        (
            "[[param]]\nkey = \"heat.conductivity\"\nvalues = [1.0, 1.0]\n",
            "same scene",
        ),
    ];
    for (i, (body, field)) in cases.iter().enumerate() {
        let text = format!("scene = {scene:?}\n{body}");
        let name = format!("bad{i}.toml");
        env.write(&name, &text);
        let o = env.run(&["sweep", &name, "--out", "out"]);
        assert_eq!(code(&o), 2, "{text}: {}", stderr(&o));
        assert!(stderr(&o).contains(field), "{text}: {}", stderr(&o));
        assert!(!env.path("out").exists(), "{text}: wrote output");
    }
    env.write("ok.toml", &format!("scene = {scene:?}\n"));
    for bad in [["--jobs", "0"], ["--threads-per-run", "0"]] {
        let o = env.run(&["sweep", "ok.toml", "--out", "out", bad[0], bad[1]]);
        assert_eq!(code(&o), 2, "{bad:?}");
        assert!(stderr(&o).contains(bad[0]), "{}", stderr(&o));
        assert!(!env.path("out").exists(), "{bad:?}: wrote output");
    }
    let o = env.run(&["sweep", "--help"]);
    assert_eq!(code(&o), 0);
    for what in [
        "--slurm",
        "--jobs",
        "collect",
        "content hash",
        "[default: 1]",
    ] {
        assert!(
            stdout(&o).contains(what),
            "sweep --help lacks {what}: {}",
            stdout(&o)
        );
    }
    let o = env.run(&["sweep", "collect", "no-such-dir"]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("sweep.json"), "{}", stderr(&o));
}

/// Polls until `ok` runs of `dir` have finished, or the time is up.
fn wait_for(dir: &Path, ok: usize, limit: Duration) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        if finished(dir).len() >= ok {
            return true;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    false
}

#[test]
fn the_slurm_script_runs_each_task_and_collect_gathers_them_without_slurm() {
    // The generated job-array script, run by bash as Slurm would run each array task.
    let env = Env::new();
    let file = sweep_file(&env, "three.toml", 3, 1, 10.0);
    let out = env.path("three");
    let o = env
        .command(&[
            "sweep",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--slurm",
            "--partition",
            "debug",
            "--time",
            "5:00",
            "--mem",
            "1G",
            "--max-running",
            "2",
        ])
        .env("PATH", "/nonexistent")
        .output()
        .unwrap();
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let script = out.join("slurm/sweep.sbatch");
    assert!(
        stdout(&o).contains(&format!("sbatch --parsable '{}'", script.display())),
        "{}",
        stdout(&o)
    );
    let text = std::fs::read_to_string(&script).unwrap();
    for line in [
        "#SBATCH --array=0-2%2",
        "#SBATCH --partition=debug",
        "#SBATCH --time=5:00",
        "#SBATCH --mem=1G",
        "--task \"$SLURM_ARRAY_TASK_ID\"",
    ] {
        assert!(text.contains(line), "script lacks {line}:\n{text}");
    }
    assert!(finished(&out).is_empty(), "--slurm ran runs itself");
    for i in ["2", "0", "1"] {
        let o = Command::new("/bin/bash")
            .arg(&script)
            .env("SLURM_ARRAY_TASK_ID", i)
            .env("XDG_CACHE_HOME", env.path("cache"))
            .output()
            .unwrap();
        assert_eq!(code(&o), 0, "task {i}: {}", stderr(&o));
    }
    // A task index beyond the run list is an error naming it.
    let o = Command::new("/bin/bash")
        .arg(&script)
        .env("SLURM_ARRAY_TASK_ID", "3")
        .output()
        .unwrap();
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("--task 3"), "{}", stderr(&o));
    let o = env.run(&["sweep", "collect", out.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let rows = results(&out);
    assert_eq!(rows.len(), 3);
    assert!(rows.iter().all(|r| r["status"] == "ok"), "{rows:?}");
    // A task of a complete run does nothing.
    let before =
        std::fs::read_to_string(out.join(format!("runs/{}/run.json", rows[0]["id"]))).unwrap();
    let o = Command::new("/bin/bash")
        .arg(&script)
        .env("SLURM_ARRAY_TASK_ID", "0")
        .output()
        .unwrap();
    assert_eq!(code(&o), 0);
    assert!(
        stderr(&o).contains("is complete; skipped"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read_to_string(out.join(format!("runs/{}/run.json", rows[0]["id"]))).unwrap(),
        before
    );
}

#[test]
fn a_three_run_sweep_through_a_real_local_slurm() {
    let sbatch_ok = Command::new("sbatch")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !sbatch_ok {
        eprintln!(
            "SKIPPED a_three_run_sweep_through_a_real_local_slurm: `sbatch` is not on the PATH (bash .ci/slurm-setup.sh starts a single-node Slurm)"
        );
        return;
    }
    let state = Command::new("sinfo")
        .args(["-h", "-o", "%T"])
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
        .unwrap_or_default();
    if !["idle", "mixed", "allocated", "completing"]
        .iter()
        .any(|s| state.contains(s))
    {
        eprintln!(
            "SKIPPED a_three_run_sweep_through_a_real_local_slurm: sbatch is there but no node is up (sinfo: {:?}); bash .ci/slurm-setup.sh starts one",
            state.trim()
        );
        return;
    }
    let env = Env::new();
    let file = sweep_file(&env, "slurm3.toml", 3, 1, 10.0);
    let out = env.path("slurm3");
    let o = env.run(&[
        "sweep",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--slurm",
        "--time",
        "5:00",
        "--mem",
        "1G",
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let job = stdout(&o).trim().to_string();
    assert!(job.parse::<u64>().is_ok(), "not a job id: {job:?}");
    assert!(
        wait_for(&out, 3, Duration::from_secs(180)),
        "the Slurm job {job} did not finish its 3 runs in 180 s; see {}",
        out.join("slurm").display()
    );
    for i in 0..3 {
        let log = out.join(format!("slurm/task-{job}_{i}.log"));
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        assert!(text.contains(" ok in "), "{}: {text}", log.display());
    }
    let o = env.run(&["sweep", "collect", out.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let rows = results(&out);
    assert_eq!(rows.len(), 3);
    assert!(rows.iter().all(|r| r["status"] == "ok"), "{rows:?}");
    // The collect job queued after the array would run in a deleted directory: cancel it.
    let ids = std::fs::read_to_string(out.join("slurm/job-id")).unwrap();
    let collect_job = ids.lines().nth(1).unwrap_or_default();
    let _ = Command::new("scancel").arg(collect_job).status();
}

#[test]
fn failed_runs_are_recorded_skipped_on_resume_and_rerun_on_request() {
    let env = Env::new();
    // Explicit at 60 s with `strict` refuses (the step is far above the stability limit);
    // implicit runs: one ok row, one failed row.
    env.write(
        "mixed.toml",
        &format!(
            "scene = {:?}\n[set]\ntime.strict = true\ntime.duration_min = 10.0\n\
             [[param]]\nkey = \"time.scheme\"\nvalues = [\"implicit\", \"explicit\"]\n",
            base_scene()
        ),
    );
    let o = env.run(&["sweep", "mixed.toml", "--out", "mixed"]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(stderr(&o).contains("1 of 2 runs failed"), "{}", stderr(&o));
    let rows = results(&env.path("mixed"));
    assert_eq!(rows[0]["time.scheme"], "implicit");
    assert_eq!(rows[0]["status"], "ok");
    assert_eq!(rows[1]["status"], "failed");
    assert!(rows[1]["error"].contains("strict"), "{:?}", rows[1]);
    let failed_record = env.path(&format!("mixed/runs/{}/run.json", rows[1]["id"]));
    let first = std::fs::read_to_string(&failed_record).unwrap();
    // Resume: a failed run is finished too; it is not retried unless asked.
    let o = env.run(&["sweep", "mixed.toml", "--out", "mixed"]);
    assert_eq!(code(&o), 2);
    assert!(
        stderr(&o).contains("2 already finished (skipped), 0 to run"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read_to_string(&failed_record).unwrap(), first);
    let o = env.run(&["sweep", "mixed.toml", "--out", "mixed", "--retry-failed"]);
    assert_eq!(code(&o), 2);
    assert!(
        stderr(&o).contains("1 already finished (skipped), 1 to run"),
        "{}",
        stderr(&o)
    );
    assert_ne!(
        std::fs::read_to_string(&failed_record).unwrap(),
        first,
        "not rerun"
    );
}

/// The per-sensor T_f columns are `tf_min_h<height>m` (height above the sample's bottom face);
/// a plot list with the old name `tf_min_z<height>m` still plans, as the new column.
#[test]
fn the_old_tf_min_z_name_plots_the_tf_min_h_column() {
    let env = Env::new();
    env.write(
        "old.toml",
        &format!(
            "scene = {:?}\nplot = [\"tf_min_z0.014m\"]\n[[param]]\nkey = \"heat.conductivity\"\nvalues = [1.0, 1.5]\n",
            base_scene()
        ),
    );
    let o = env.run(&["sweep", "old.toml", "--out", "old", "--plan-only"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(env.path("old").join("sweep.json")).unwrap())
            .unwrap();
    assert_eq!(plan["plot"], serde_json::json!(["tf_min_h0.014m"]));
}

#[test]
fn packing_seeds_cross_the_parameters_and_reach_the_run_scenes() {
    let env = Env::new();
    // A base scene whose packing is generated (the tiny column's parameters).
    let base = std::fs::read_to_string(base_scene()).unwrap().replace(
        "[packing]\npath = \"../tiny-column.json\"\n",
        "[packing.generate]\nbox_size_m = [0.015, 0.015, 0.0417]\ncylinder_diameter_m = 0.015\n\
         target_height_m = 0.03\nparticle_count = 240\n",
    );
    assert!(base.contains("[packing.generate]"));
    env.write("gen.toml", &base);
    env.write(
        "seeds.toml",
        "scene = \"gen.toml\"\nseeds = [5, 6, 7]\n[[param]]\nkey = \"heat.conductivity\"\nvalues = [1.0, 1.5]\n",
    );
    let o = env.run(&["sweep", "seeds.toml", "--out", "seeds", "--plan-only"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let lines: Vec<String> = stdout(&o).lines().map(str::to_string).collect();
    assert_eq!(lines.len(), 6, "{lines:?}");
    // Seeds vary fastest.
    assert!(
        lines[0].ends_with("heat.conductivity=1.0, packing.generate.seed=5"),
        "{lines:?}"
    );
    assert!(
        lines[5].ends_with("heat.conductivity=1.5, packing.generate.seed=7"),
        "{lines:?}"
    );
    for (i, line) in lines.iter().enumerate() {
        let dir = line.split('\t').nth(1).unwrap();
        let scene =
            std::fs::read_to_string(env.path("seeds").join(dir).join("scene.toml")).unwrap();
        let seed = [5, 6, 7][i % 3];
        assert!(scene.contains(&format!("seed = {seed}")), "{dir}: {scene}");
        assert!(scene.contains("particle_count = 240"), "{dir}: {scene}");
    }
    // Nothing ran.
    assert!(finished(&env.path("seeds")).is_empty());
}

/// `results.csv` states its units and its height frame in its header line (issue 15: "one time
/// unit per file family stated in the header"), without `#` lines that plain readers would take
/// for the header: every output column's name ends in its unit, every height comes as height
/// above the sample's bottom face and as absolute z, and each row has its run's faces. The
/// swept bottom plate moves the face between the rows, so the z columns must use each run's own.
#[test]
fn results_csv_names_every_unit_and_gives_heights_in_both_frames() {
    let env = Env::new();
    env.write(
        "faces.toml",
        &format!(
            "scene = {:?}\n[[param]]\nkey = \"plates.bottom.height_m\"\nvalues = [0.004, 0.006]\n",
            base_scene()
        ),
    );
    let o = env.run(&["-q", "sweep", "faces.toml", "--out", "faces", "--no-plots"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let text = std::fs::read_to_string(env.path("faces/results.csv")).unwrap();
    assert!(
        text.starts_with("run,id,status,"),
        "no line before the header: {text}"
    );
    assert!(!text.lines().any(|l| l.starts_with('#')), "{text}");
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let bare = [
        "run",
        "id",
        "status",
        "plates.bottom.height_m",
        "steps",
        "host",
        "error",
        "dir",
    ];
    for col in &header {
        let with_unit = ["_m", "_pct", "_rel", "_j", "_s"]
            .iter()
            .any(|u| col.ends_with(u))
            || (col.starts_with("tf_min_h") && col.ends_with('m'));
        assert!(
            with_unit || bare.contains(col),
            "`{col}` names no unit: {header:?}"
        );
    }
    let rows = results(&env.path("faces"));
    assert_eq!(rows.len(), 2);
    let f = |r: &HashMap<String, String>, k: &str| -> f64 {
        r[k].parse()
            .unwrap_or_else(|_| panic!("{k} = {:?} in {r:?}", r.get(k)))
    };
    let mut bottoms = Vec::new();
    for r in &rows {
        let summary: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(env.path("faces").join(&r["dir"]).join("summary.json"))
                .unwrap(),
        )
        .unwrap();
        let z0 = f(r, "sample_bottom_z_m");
        assert_eq!(z0, summary["sample_bottom_z_m"].as_f64().unwrap(), "{r:?}");
        assert_eq!(
            f(r, "sample_top_z_m"),
            summary["sample_top_z_m"].as_f64().unwrap(),
            "{r:?}"
        );
        // The sample starts at the plate face (the lowest sample particle's centre above it).
        assert!(
            z0 >= f(r, "plates.bottom.height_m") && z0 < f(r, "sample_top_z_m"),
            "{r:?}"
        );
        for (h, z) in [
            ("front_end_m", "front_end_z_m"),
            ("front_max_m", "front_max_z_m"),
            ("max_water_height_m", "max_water_z_m"),
        ] {
            assert!(
                (f(r, z) - (f(r, h) + z0)).abs() < 1e-12,
                "{z} = {h} + bottom: {r:?}"
            );
        }
        assert!(
            (f(r, "front_end_z_m") - summary["front_z_end_m"].as_f64().unwrap()).abs() < 1e-12,
            "{r:?}"
        );
        assert!(
            (f(r, "max_water_z_m") - summary["max_water_z_m"].as_f64().unwrap()).abs() < 1e-12,
            "{r:?}"
        );
        bottoms.push(z0);
    }
    assert!(
        bottoms[1] > bottoms[0],
        "the swept plate moved the face: {bottoms:?}"
    );
    if python_module_available("pandas") {
        let o = std::process::Command::new("python3")
            .args([
                "-c",
                "import sys, pandas as pd\n\
                 df = pd.read_csv(sys.argv[1])\n\
                 assert list(df.columns[:3]) == ['run', 'id', 'status'], df.columns\n\
                 d = df['front_end_z_m'] - df['front_end_m'] - df['sample_bottom_z_m']\n\
                 assert d.abs().max() < 1e-12, d",
                env.path("faces/results.csv").to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
}
