//! The commands that run or inspect freezing scenes: `freeze`, `scene`, `check` (and the
//! helpers `reproduce`, in `crate::reproduce_run`, shares).

use crate::args::{CheckArgs, FreezeArgs, SceneArgs};
use crate::checkpointing::{self, Start};
use crate::commands::{
    DEFAULT_SEED, PackingChoice, obtain_packing, params_from_generate_table, scheme_of,
};
use crate::progress::{Progress, Verbosity, log};
pub use crate::reproduce_run::{paper_faces, reproduce};
use anyhow::{Context, Result};
use frostdem_thermohydro::{
    PackingSource, RunObserver, RunOutcome, RunResult, Scene, Simulation, output,
};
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

pub(crate) fn apply_overrides(
    scene: &mut Scene,
    path: &Path,
    scheme: Option<crate::args::SchemeArg>,
    dt: Option<f64>,
) -> Result<()> {
    if let Some(s) = scheme {
        scene.time.scheme = scheme_of(s);
        if let Some(m) = crate::commands::implicit_method_of(s) {
            scene.time.implicit_method = m;
        }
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
pub(crate) fn run_with_progress_in(
    multi: Option<&indicatif::MultiProgress>,
    sim: &mut Simulation,
    label: &str,
    v: Verbosity,
) -> Result<RunResult> {
    match run_observed_with_progress(multi, sim, label, v, None, "")? {
        RunOutcome::Finished(r) => Ok(*r),
        RunOutcome::Stopped { .. } => unreachable!("only a checkpointing observer stops a run"),
    }
}

/// The progress bar (and the `-v` record lines) as a run observer, passing records, steps and
/// checkpoints on to `inner` (a checkpointing run's directory observer) if there is one.
struct BarObserver<'a> {
    bar: Progress,
    label: String,
    v: Verbosity,
    inner: Option<&'a mut dyn RunObserver>,
}

impl RunObserver for BarObserver<'_> {
    fn on_record(
        &mut self,
        series: &frostdem_thermohydro::Series<'_>,
    ) -> Result<(), frostdem_thermohydro::SolverError> {
        let p = series.progress;
        if self.v == Verbosity::Verbose {
            self.bar
                .println(format!("{}: {}", self.label, record_line(p)));
        }
        let msg = format!(
            "steps {} (+{} sub, {} retries)",
            p.steps, p.substeps, p.retries
        );
        self.bar.update(
            (p.time_s / 60.0) as u64,
            (p.end_s / 60.0).ceil() as u64,
            &msg,
        );
        match self.inner.as_mut() {
            Some(o) => o.on_record(series),
            None => Ok(()),
        }
    }

    fn after_step(&mut self, time_s: f64) -> frostdem_thermohydro::Control {
        match self.inner.as_mut() {
            Some(o) => o.after_step(time_s),
            None => frostdem_thermohydro::Control::Continue,
        }
    }

    fn save_checkpoint(
        &mut self,
        image: &[u8],
        time_s: f64,
    ) -> Result<(), frostdem_thermohydro::SolverError> {
        match self.inner.as_mut() {
            Some(o) => o.save_checkpoint(image, time_s),
            None => Ok(()),
        }
    }
}

/// Runs one simulation with a progress bar in simulated minutes and the observer `inner`
/// (checkpoints tagged with `identity`); prints the summary line when it finishes.
pub(crate) fn run_observed_with_progress(
    multi: Option<&indicatif::MultiProgress>,
    sim: &mut Simulation,
    label: &str,
    v: Verbosity,
    inner: Option<&mut dyn RunObserver>,
    identity: &str,
) -> Result<RunOutcome> {
    let end_min = (sim.scene.time.duration_s() / 60.0).ceil() as u64;
    let bar = Progress::new_in(multi, v, label, end_min, "min");
    let started = Instant::now();
    let mut obs = BarObserver {
        bar,
        label: label.to_string(),
        v,
        inner,
    };
    let outcome = sim.run_observed(&mut obs, identity);
    let bar = obs.bar;
    let result = match outcome {
        Ok(RunOutcome::Finished(r)) => r,
        Ok(stopped) => {
            bar.finish();
            return Ok(stopped);
        }
        Err(e) => {
            bar.finish();
            return Err(e.into());
        }
    };
    // The summary goes above the group's other bars, before this bar leaves the group.
    // The adaptive scheme has no fixed step: its range of steps instead.
    let step = if result.scheme == frostdem_thermohydro::Scheme::Adaptive.name() {
        format!(
            "steps {:.3}–{:.0} s",
            result.stats.min_step_s, result.stats.max_step_s
        )
    } else {
        format!("dt {} s", result.dt_s)
    };
    bar.println(format!(
        "{label}: {} scheme, {step}, {} steps ({} integrator steps), {:.2} s wall ({:.2} s total), energy residual {:.1e}, water residual {:.1e}",
        result.scheme,
        result.stats.steps,
        result.stats.substeps,
        result.wall_time_s,
        started.elapsed().as_secs_f64(),
        result.energy_residual_rel,
        result.water_residual_rel
    ));
    bar.finish();
    Ok(RunOutcome::Finished(result))
}

/// Runs `sim` writing its series and checkpoints into `dir` (already begun with
/// [`checkpointing::begin`]); a stop (Ctrl-C, `--stop-after`) becomes
/// [`checkpointing::Interrupted`] saying how to resume (`how`). A run that fails (a solver
/// error) before any checkpoint of a fresh start removes `dir` (no partial output); one with a
/// checkpoint (a long run, or a resumed one) keeps its series for diagnosis, marked failed.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_checkpointed(
    dir: &Path,
    resumed: bool,
    sim: &mut Simulation,
    identity: &str,
    how: &str,
    stop_after: Option<u64>,
    label: &str,
    v: Verbosity,
) -> Result<RunResult> {
    let _active = checkpointing::ActiveGuard::new();
    let z0 = sim.model.net.z_bottom;
    let scene = sim.scene.clone();
    let mut obs = checkpointing::DirObserver::new(dir, &scene, z0, how, stop_after);
    let outcome = match run_observed_with_progress(None, sim, label, v, Some(&mut obs), identity) {
        Ok(o) => o,
        Err(e) => {
            if obs.written.0 == 0 && !resumed {
                // nothing to resume from: no partial output, as for any other error
                let _ = std::fs::remove_dir_all(dir);
            } else {
                checkpointing::mark_failed(dir, &e);
            }
            return Err(e);
        }
    };
    let (n, bytes, secs) = obs.written;
    if n > 0 {
        log(
            v,
            format!(
                "{label}: {n} checkpoint(s) written into {}, the last {:.2} MB in {:.3} s",
                dir.display(),
                bytes as f64 / 1e6,
                secs
            ),
        );
    }
    match outcome {
        RunOutcome::Finished(r) => Ok(*r),
        RunOutcome::Stopped { time_s } => Err(checkpointing::Interrupted(format!(
            "{label}: stopped at t = {} min; checkpoint {} written; resume with {how}",
            time_s / 60.0,
            dir.join(frostdem_thermohydro::checkpoint::FILE_NAME)
                .display()
        ))
        .into()),
    }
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
fn packing_field(scene: &Scene, scene_path: &Path, a: &FreezeArgs) -> String {
    match (&a.packing, &scene.packing) {
        (Some(_), _) => "--packing".into(),
        (None, PackingSource::Path(_)) => format!("{}: field packing.path", scene_path.display()),
        (None, PackingSource::Generate(_)) => {
            format!("{}: field packing.generate", scene_path.display())
        }
    }
}

/// The command that resumes the run in `dir`.
fn resume_command(dir: &Path) -> String {
    format!("`frostdem freeze --resume {}`", dir.display())
}

/// `frostdem freeze`.
pub fn freeze(a: FreezeArgs, v: Verbosity) -> Result<()> {
    if let Some(dir) = &a.resume {
        return freeze_resume(dir, &a, v);
    }
    let scene_path = a
        .scene
        .clone()
        .ok_or_else(|| anyhow::anyhow!("--scene: is required (or --resume DIR)"))?;
    let mut scene = load_scene(&scene_path, &a.set, a.scheme, a.dt)?;
    let choice = packing_choice(&scene, &scene_path, a.packing.as_ref())?;
    // `--out` is checked before anything runs.
    output::check_out_dir(&a.out).context("--out")?;
    let (packing, packing_path) = obtain_packing(&choice, &a.cache, v)
        .with_context(|| packing_field(&scene, &scene_path, &a))?;
    if let Some(p) = &a.packing {
        // The saved scene.toml names the packing the run used.
        scene.packing = PackingSource::Path(p.clone());
    }
    scene
        .validate_on_packing(&scene_path, &packing)
        .with_context(|| format!("on packing {}", packing_path.display()))?;
    let mut sim = Simulation::new(&scene, &packing).with_context(|| {
        format!(
            "scene {} on packing {}",
            scene_path.display(),
            packing_path.display()
        )
    })?;
    let saved = output::saved_scene(&scene);
    let identity = checkpointing::identity(&saved, &packing_path)?;
    let how = resume_command(&a.out);
    if a.out
        .join(frostdem_thermohydro::checkpoint::FILE_NAME)
        .is_file()
    {
        log(
            v,
            format!(
                "freeze: {} held an unfinished run with a checkpoint; starting a new run there (`--resume` continues one instead)",
                a.out.display()
            ),
        );
    }
    checkpointing::begin(&a.out, &saved, Start::Fresh, None, &how)?;
    let result = run_checkpointed(
        &a.out,
        false,
        &mut sim,
        &identity,
        &how,
        a.stop_after,
        "freeze",
        v,
    )?;
    write_run_and_figures(&a.out, &scene, &result, &sim, !a.no_plots)?;
    log(v, format!("results in {}", a.out.display()));
    println!("{}", serde_json::to_string_pretty(&headline(&result))?);
    Ok(())
}

/// `frostdem freeze --resume DIR`: the run in DIR continued from its checkpoint, with the scene
/// it saved (`DIR/scene.toml`) and the packing that names; its outputs go into DIR.
fn freeze_resume(dir: &Path, a: &FreezeArgs, v: Verbosity) -> Result<()> {
    let ck = dir.join(frostdem_thermohydro::checkpoint::FILE_NAME);
    if !ck.is_file() {
        if dir.join("summary.json").is_file() && !dir.join(output::INCOMPLETE_FILE).exists() {
            anyhow::bail!(
                "--resume {}: the run in it has finished (summary.json, no INCOMPLETE); nothing to resume",
                dir.display()
            );
        }
        anyhow::bail!(
            "--resume {}: has no {} (a run writes one every output.checkpoint_min minutes of wall clock and on Ctrl-C)",
            dir.display(),
            frostdem_thermohydro::checkpoint::FILE_NAME
        );
    }
    let scene_path = dir.join("scene.toml");
    let scene = Scene::from_file(&scene_path)?;
    let (packing, packing_path) = checkpointing::packing_of(&scene, &scene_path, &a.cache, v)?;
    scene
        .validate_on_packing(&scene_path, &packing)
        .with_context(|| format!("on packing {}", packing_path.display()))?;
    let mut sim = Simulation::new(&scene, &packing).with_context(|| {
        format!(
            "scene {} on packing {}",
            scene_path.display(),
            packing_path.display()
        )
    })?;
    let identity = checkpointing::identity(&scene, &packing_path)?;
    let t = sim.resume(&ck, &identity)?;
    log(
        v,
        format!(
            "freeze: resuming {} from its checkpoint at t = {} min",
            dir.display(),
            t / 60.0
        ),
    );
    let how = resume_command(dir);
    checkpointing::begin(dir, &scene, Start::Resumed, Some(t), &how)?;
    let result = run_checkpointed(
        dir,
        true,
        &mut sim,
        &identity,
        &how,
        a.stop_after,
        "freeze",
        v,
    )?;
    write_run_and_figures(dir, &scene, &result, &sim, !a.no_plots)?;
    log(v, format!("results in {}", dir.display()));
    println!("{}", serde_json::to_string_pretty(&headline(&result))?);
    Ok(())
}

/// Writes a run's directory (`output::write_run_with`) and, with `plots`, its figures into its
/// `plots/`, drawn from the files just written (`crate::run_files`), all or nothing.
pub fn write_run_and_figures(
    dir: &Path,
    scene: &Scene,
    result: &RunResult,
    sim: &Simulation,
    plots: bool,
) -> Result<()> {
    let label = dir
        .file_name()
        .map_or_else(|| "run".to_string(), |n| n.to_string_lossy().into_owned());
    output::write_run_with(dir, scene, result, sim, &mut |staging| {
        if !plots {
            return Ok(());
        }
        let figures = || -> Result<()> {
            let curves = crate::run_files::read_run(staging, &label)?;
            crate::figures::write_run_figures(&staging.join("plots"), &curves)
        };
        figures().map_err(|e| frostdem_thermohydro::SolverError::Io {
            path: dir.join("plots"),
            source: std::io::Error::other(format!("{e:#}")),
        })
    })?;
    Ok(())
}

/// `frostdem plot DIR [DIR...]`.
pub fn plot(a: crate::args::PlotArgs, v: Verbosity) -> Result<()> {
    let mut runs = Vec::new();
    for dir in &a.runs {
        let label = dir.file_name().map_or_else(
            || dir.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        runs.push(crate::run_files::read_run(dir, &label)?);
    }
    // Two runs of the same directory name (e.g. `a/run b/run`): label by the whole path.
    let mut names: Vec<&str> = runs.iter().map(|r| r.label.as_str()).collect();
    names.sort_unstable();
    if names.windows(2).any(|w| w[0] == w[1]) {
        for (r, dir) in runs.iter_mut().zip(&a.runs) {
            r.label = dir.display().to_string();
        }
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("--out {}", a.out.display()))?;
    let stems = crate::figures::write_overlay_figures(&a.out, &runs)?;
    log(
        v,
        format!(
            "{} figures of {} runs in {} ({})",
            stems.len(),
            runs.len(),
            a.out.display(),
            stems.join(", ")
        ),
    );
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
