//! The commands that run or inspect freezing scenes: `freeze`, `reproduce`, `scene`, `check`.

use crate::args::{CacheArgs, CheckArgs, FreezeArgs, ReproduceArgs, SceneArgs};
use crate::commands::{
    DEFAULT_SEED, PackingChoice, obtain_packing, params_from_generate_table, scheme_of,
};
use crate::progress::{Progress, Verbosity, log};
use crate::reproduce::{PAPER, Test, report_markdown, write_plots};
use anyhow::{Context, Result};
use frostdem_format::PackingFile;
use frostdem_packing::PackingParams;
use frostdem_thermohydro::{PackingSource, RunResult, Scene, Simulation, output};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The packing a scene asks for, unless `--packing` overrides it.
pub fn packing_choice(
    scene: &Scene,
    scene_path: &Path,
    override_path: Option<&PathBuf>,
) -> Result<PackingChoice> {
    if let Some(p) = override_path {
        return Ok(PackingChoice::File(p.clone()));
    }

    Ok(match &scene.packing {
        PackingSource::Path(p) => PackingChoice::File(p.clone()),
        PackingSource::Generate(table) => {
            let (params, seed) = params_from_generate_table(table, scene_path)?;
            PackingChoice::Generate(Box::new(params), seed.unwrap_or(DEFAULT_SEED))
        }
    })
}

/// Reads a scene file, applies the `--set` overrides to its TOML tree, validates it, and applies
/// `--scheme`/`--dt`.
pub fn load_scene(
    path: &Path,
    set: &crate::overrides::SetArgs,
    scheme: Option<crate::args::SchemeArg>,
    dt: Option<f64>,
) -> Result<Scene> {
    let mut scene = Scene::from_file_with_overrides(path, &set.parse()?)?;
    apply_overrides(&mut scene, path, scheme, dt)?;
    Ok(scene)
}

fn apply_overrides(
    scene: &mut Scene,
    path: &Path,
    scheme: Option<crate::args::SchemeArg>,
    dt: Option<f64>,
) -> Result<()> {
    if let Some(s) = scheme {
        scene.time.scheme = scheme_of(s);
    }
    if let Some(dt) = dt {
        scene.time.dt_s = dt;
    }
    // The overrides are range-checked like the file's own values; the message names `--dt` via the field.
    scene
        .validate_at(path)
        .context("after applying --scheme/--dt")?;
    Ok(())
}

/// Runs one simulation with a progress bar in simulated minutes.
pub fn run_with_progress(sim: &mut Simulation, label: &str, v: Verbosity) -> Result<RunResult> {
    run_with_progress_in(None, sim, label, v)
}

/// [`run_with_progress`] with the bar in a group of bars shown together.
fn run_with_progress_in(
    multi: Option<&indicatif::MultiProgress>,
    sim: &mut Simulation,
    label: &str,
    v: Verbosity,
) -> Result<RunResult> {
    let end_min = (sim.scene.time.duration_s() / 60.0).ceil() as u64;
    let mut bar = Progress::new_in(multi, v, label, end_min, "min");
    let started = Instant::now();
    let result = sim.run(&mut |p| {
        if v == Verbosity::Verbose {
            eprintln!("{label}: {}", record_line(p));
        }
        let msg = format!(
            "steps {} (+{} sub, {} retries)",
            p.steps, p.substeps, p.retries
        );
        bar.update(
            (p.time_s / 60.0) as u64,
            (p.end_s / 60.0).ceil() as u64,
            &msg,
        );
    });
    bar.finish();
    let result = result?;
    log(
        v,
        format!(
            "{label}: {} scheme, dt {} s, {} steps, {:.2} s wall ({:.2} s total), energy residual {:.1e}, water residual {:.1e}",
            result.scheme,
            result.dt_s,
            result.stats.steps,
            result.wall_time_s,
            started.elapsed().as_secs_f64(),
            result.energy_residual_rel,
            result.water_residual_rel
        ),
    );
    Ok(result)
}

/// One `-v` line per output record: time, front, balance residuals, extremes and the
/// integrator's counters.
fn record_line(p: &frostdem_thermohydro::Progress) -> String {
    let front = if p.front_height_m.is_finite() {
        format!("{:.4} m", p.front_height_m)
    } else {
        "none".into()
    };
    let mut line = format!("t = {:.1} min, front {front}", p.time_s / 60.0);
    if let Some(d) = &p.record {
        line.push_str(&format!(
            ", energy residual {:.2e}, water residual {:.2e}, T {:.3} … {:.3} °C, θ_i max {:.4}, steps {} (sub-steps {}, retries {}), Newton {}, CG {}",
            d.energy_residual_rel,
            d.water_residual_rel,
            d.t_min_c,
            d.t_max_c,
            d.theta_i_max,
            d.steps,
            d.substeps,
            d.retries,
            d.newton_iterations,
            d.cg_iterations
        ));
    }
    line
}

/// What names the packing of a `freeze`, for its errors: `--packing` or the scene's field.
fn packing_field(scene: &Scene, a: &FreezeArgs) -> String {
    match (&a.packing, &scene.packing) {
        (Some(_), _) => "--packing".into(),
        (None, PackingSource::Path(_)) => format!("{}: field packing.path", a.scene.display()),
        (None, PackingSource::Generate(_)) => {
            format!("{}: field packing.generate", a.scene.display())
        }
    }
}

/// `frostdem freeze`.
pub fn freeze(a: FreezeArgs, v: Verbosity) -> Result<()> {
    let mut scene = load_scene(&a.scene, &a.set, a.scheme, a.dt)?;
    let choice = packing_choice(&scene, &a.scene, a.packing.as_ref())?;
    // `--out` is checked before anything runs.
    output::check_out_dir(&a.out).context("--out")?;
    let (packing, packing_path) =
        obtain_packing(&choice, &a.cache, v).with_context(|| packing_field(&scene, &a))?;
    if let Some(p) = &a.packing {
        // The saved scene.toml names the packing the run used.
        scene.packing = PackingSource::Path(p.clone());
    }
    scene
        .validate_on_packing(&a.scene, &packing)
        .with_context(|| format!("on packing {}", packing_path.display()))?;
    let mut sim = Simulation::new(&scene, &packing).with_context(|| {
        format!(
            "scene {} on packing {}",
            a.scene.display(),
            packing_path.display()
        )
    })?;
    let result = run_with_progress(&mut sim, "freeze", v)?;
    output::write_run(&a.out, &scene, &result, &sim)?;
    log(v, format!("results in {}", a.out.display()));
    println!("{}", serde_json::to_string_pretty(&headline(&result))?);
    Ok(())
}

fn headline(r: &RunResult) -> serde_json::Value {
    serde_json::json!({
        "scheme": r.scheme,
        "dt_s": r.dt_s,
        "max_water_content_pct": r.max_water_content_pct,
        "max_water_height_m": r.max_water_height_m,
        "front_end_m": r.front_height_m.last(),
        "energy_residual_rel": r.energy_residual_rel,
        "water_residual_rel": r.water_residual_rel,
        "wall_time_s": r.wall_time_s,
        "steps": r.stats.steps,
    })
}

/// The paper's packing, or the one `--packing` names.
fn reproduce_packing(
    packing: Option<&PathBuf>,
    cache: &CacheArgs,
    v: Verbosity,
) -> Result<(PackingFile, PathBuf)> {
    let choice = match packing {
        Some(p) => PackingChoice::File(p.clone()),
        None => PackingChoice::Generate(Box::new(PackingParams::default()), DEFAULT_SEED),
    };
    obtain_packing(&choice, cache, v)
}

/// The paper's plates are the lowest 1 cm and the highest 2 cm of a 0.18 m column. On a packing of
/// another height (a user's own, or a small test column) the top plate is moved to keep its 2 cm.
fn adapt_plates(scene: &mut Scene, packing: &PackingFile, v: Verbosity) {
    let height = packing.container.column_height;
    if let Some(top) = scene.plates.top.as_mut() {
        let wanted = height - 0.02;
        if (top.height_m - wanted).abs() > 0.002 {
            log(
                v,
                format!(
                    "packing column is {height:.4} m high: top plate moved from z > {} m to z > {wanted:.4} m",
                    top.height_m
                ),
            );
            top.height_m = wanted;
        }
    }
    // Sensors above the (shorter) sample are dropped: they would see no element.
    let z_bottom = scene.plates.bottom.as_ref().map_or(0.0, |b| b.height_m);
    let z_top = scene.plates.top.as_ref().map_or(height, |t| t.height_m);
    let sample = z_top - z_bottom;
    let before = scene.output.sensor_heights_m.len();
    scene
        .output
        .sensor_heights_m
        .retain(|&h| (0.0..=sample).contains(&h));
    if scene.output.sensor_heights_m.len() < before {
        log(
            v,
            format!(
                "sample is {sample:.4} m high: {} sensors above it dropped",
                before - scene.output.sensor_heights_m.len()
            ),
        );
    }
}

/// Default time step of `frostdem reproduce` [s]: backward Euler at this step runs the three
/// 40 h tests in a few minutes on 2 cores; `docs/accuracy.md` gives its error against a
/// converged reference (the paper's explicit 2 s step takes 50 min or more per 40 h test on the default packing here:
/// a run did 32.1 % in 1002 s, docs/benchmarks.md).
pub const REPRODUCE_DT_S: f64 = 300.0;

/// `frostdem reproduce`.
pub fn reproduce(a: ReproduceArgs, v: Verbosity) -> Result<()> {
    let started = Instant::now();
    let overrides = a.set.parse()?;
    if let Some(o) = overrides
        .iter()
        .find(|o| o.key.split('.').next() == Some("packing"))
    {
        anyhow::bail!(
            "--set {}: `reproduce` runs the paper's packing or the one --packing names; the packing cannot be set",
            o.display()
        );
    }
    // Check the overrides before the (possibly minutes-long) packing generation.
    Scene::paper(-7.0).with_overrides(&overrides, Path::new("(the paper's scene)"))?;
    let (packing, packing_path) = reproduce_packing(a.packing.as_ref(), &a.cache, v)?;
    // Validate every scene and build every simulation before anything is written.
    let mut sims = Vec::new();
    for row in PAPER {
        let mut scene = Scene::paper(row.cold_end_c);
        scene.packing = PackingSource::Path(packing_path.clone());
        adapt_plates(&mut scene, &packing, v);
        if let Some(m) = a.minutes {
            scene.time.duration_h = None;
            scene.time.duration_min = Some(m);
        }
        if !overrides.is_empty() {
            scene = scene.with_overrides(&overrides, Path::new("(the paper's scene)"))?;
        }
        let scheme = a.scheme.or(Some(crate::args::SchemeArg::Adaptive));
        // the fixed-step schemes take 300 s unless told otherwise; the adaptive one its tolerance
        let dt =
            a.dt.or((scheme != Some(crate::args::SchemeArg::Adaptive)).then_some(REPRODUCE_DT_S));
        apply_overrides(&mut scene, Path::new("(the paper's scene)"), scheme, dt)?;
        let sim = Simulation::new(&scene, &packing)
            .with_context(|| format!("the paper's scene at {} °C", row.cold_end_c))?;
        let dir = a.out.join(format!("cold-end-{}c", -row.cold_end_c as i64));
        output::check_out_dir(&dir).context("--out")?;
        sims.push((row, scene, sim));
    }
    // The three tests are independent: run them at the same time (the solver's inner loops are
    // mostly serial, so this is what uses both cores of a small machine).
    let multi = indicatif::MultiProgress::new();
    let outcomes: Vec<Result<RunResult>> = std::thread::scope(|scope| {
        let handles: Vec<_> = sims
            .iter_mut()
            .map(|(row, _, sim)| {
                let label = format!("{} °C", row.cold_end_c);
                let multi = &multi;
                // One thread each: the solver's rayon loops would otherwise oversubscribe the
                // cores three times over (rayon's idle workers spin), which halved throughput.
                scope.spawn(
                    move || match rayon::ThreadPoolBuilder::new().num_threads(1).build() {
                        Ok(pool) => {
                            pool.install(|| run_with_progress_in(Some(multi), sim, &label, v))
                        }
                        Err(_) => run_with_progress_in(Some(multi), sim, &label, v),
                    },
                )
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(anyhow::anyhow!("a freezing run panicked")))
            })
            .collect()
    });
    let mut results = Vec::new();
    for ((row, scene, sim), outcome) in sims.iter().zip(outcomes) {
        let result =
            outcome.with_context(|| format!("the paper's scene at {} °C", row.cold_end_c))?;
        let dir = format!("cold-end-{}c", -row.cold_end_c as i64);
        output::write_run(&a.out.join(&dir), scene, &result, sim)?;
        results.push((*row, result, dir));
    }
    let tests: Vec<Test> = results
        .iter()
        .map(|(row, r, dir)| Test {
            paper: *row,
            result: r,
            dir: dir.clone(),
        })
        .collect();
    let plots = write_plots(&a.out.join("plots"), &tests)?;
    let total = started.elapsed().as_secs_f64();
    let first = &tests[0].result;
    let header = format!(
        "Packing: `{}` ({} sample elements; network conductivity k_eff = {:.3} W/(m·K), unscaled Hertz {:.4} W/(m·K), factor {:.1}).\n\
         Scheme: {}, {}, {} min simulated per test. Whole command: {:.1} s on this machine \
         (`frostdem reproduce`, version {}).\n",
        packing_path.display(),
        first.elements,
        first.k_eff,
        first.k_eff_hertz,
        first.conductance_factor,
        first.scheme,
        step_description(&sims[0].1, first),
        first.duration_s / 60.0,
        total,
        env!("CARGO_PKG_VERSION"),
    );
    let md = report_markdown(&tests, &header, &plots);
    let report = a.out.join("report.md");
    frostdem_format::write_atomic(&report, md.as_bytes())
        .with_context(|| format!("{}: cannot write", report.display()))?;
    log(
        v,
        format!("report: {} ({total:.1} s in all)", report.display()),
    );
    Ok(())
}

/// How a run chose its steps, for reports: the fixed step, or the adaptive tolerances and the
/// steps taken.
pub fn step_description(scene: &Scene, r: &RunResult) -> String {
    let t = &scene.time;
    if t.scheme == frostdem_thermohydro::Scheme::Adaptive {
        format!(
            "local error tolerance rtol {:e}, atol {:e} K (temperature) and {:e} (water), \
             {} steps of {:.3}–{:.0} s",
            t.rtol,
            t.atol_temperature_k,
            t.atol_water,
            r.stats.substeps,
            r.stats.min_step_s,
            r.stats.max_step_s
        )
    } else {
        format!("time step {} s", t.dt_s)
    }
}

/// `frostdem scene --default` and `frostdem scene --resolve FILE`.
pub fn scene(a: SceneArgs) -> Result<()> {
    let overrides = a.set.parse()?;
    let scene = match &a.resolve {
        Some(path) => Scene::from_file_with_overrides(path, &overrides)?,
        None => {
            let scene = Scene::paper(a.cold_end);
            scene.validate().context("--cold-end")?;
            scene.with_overrides(&overrides, Path::new("(the default scene)"))?
        }
    };
    print!("{}", scene.to_documented_toml());
    Ok(())
}

/// `frostdem check SCENE`.
pub fn check(a: CheckArgs, v: Verbosity) -> Result<()> {
    if let Ok(bytes) = std::fs::read(&a.scene)
        && bytes.iter().find(|b| !b.is_ascii_whitespace()) == Some(&b'{')
        && serde_json::from_slice::<serde_json::Value>(&bytes).is_ok()
    {
        anyhow::bail!(
            "{}: is a JSON file (a packing?); `frostdem check` takes a scene file (TOML, see `frostdem scene --default`); `frostdem stats {}` reads a packing",
            a.scene.display(),
            a.scene.display()
        );
    }
    let scene = Scene::from_file_with_overrides(&a.scene, &a.set.parse()?)?;
    match packing_choice(&scene, &a.scene, None)? {
        PackingChoice::File(p) => {
            let packing = frostdem_format::read_packing(&p)
                .with_context(|| format!("{}: field packing.path", a.scene.display()))?;
            scene.validate_on_packing(&a.scene, &packing)?;
            Simulation::new(&scene, &packing).with_context(|| {
                format!("scene {} on packing {}", a.scene.display(), p.display())
            })?;
            log(
                v,
                format!(
                    "{}: ok (packing {} with {} particles; network built)",
                    a.scene.display(),
                    p.display(),
                    packing.particles.len()
                ),
            );
        }
        PackingChoice::Generate(params, seed) => {
            params.validate()?;
            log(
                v,
                format!(
                    "{}: ok (packing generator parameters valid, seed {seed}; nothing generated: the plates and sensors are checked against the packing when `frostdem freeze` obtains it)",
                    a.scene.display()
                ),
            );
        }
    }
    Ok(())
}
