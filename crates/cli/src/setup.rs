//! What the commands share: the packing a scene or `--packing` asks for, the scene with the
//! command line's overrides, a run with its progress bar, a run's directory with its figures and
//! the paper's plate geometry. A leaf of the binary: it imports only the argument types,
//! `progress`, the figure writers and the libraries; every command imports it, and no command
//! imports another command's entry point.

use crate::args::{CacheArgs, SchemeArg};
use crate::checkpointing;
use crate::progress::{Progress, Verbosity, log};
use anyhow::{Context, Result};
use frostdem_format::PackingFile;
use frostdem_packing::{Cache, CacheOutcome, GenPhase, GenProgress, PackingParams};
use frostdem_thermohydro::{
    Override, PackingSource, RunObserver, RunOutcome, RunResult, Scene, Simulation, output,
};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The default seed of the paper's packing.
pub const DEFAULT_SEED: u64 = 1;

/// Where a packing comes from once arguments and scene are resolved.
pub enum PackingChoice {
    /// A packing file given by path.
    File(PathBuf),
    /// Generator parameters (through the cache unless `--no-cache`).
    Generate(Box<PackingParams>, u64),
}

/// Fetches or generates a packing, with a progress bar for the deposition stages.
pub fn obtain_packing(
    choice: &PackingChoice,
    cache: &CacheArgs,
    v: Verbosity,
) -> Result<(PackingFile, PathBuf)> {
    match choice {
        PackingChoice::File(path) => {
            let p = frostdem_format::read_packing(path)?;
            if let Some(w) = p.params_hash_warning() {
                log(v, format!("{}: warning: {w}", path.display()));
            }
            Ok((p, path.clone()))
        }
        PackingChoice::Generate(params, seed) => {
            let mut bar = Progress::new(v, "deposition", params.stages as u64, "stages");
            let mut last_phase = None;
            let mut on_progress = |g: &GenProgress| {
                let msg = format!(
                    "{:?}, {} particles, {} moving, t = {:.2} s, KE = {:.2e} J",
                    g.phase, g.particles, g.moving_particles, g.sim_time_s, g.kinetic_energy_j
                );
                let done = match g.phase {
                    GenPhase::Deposit => g.stage.saturating_sub(1) as u64,
                    _ => g.stages as u64,
                };
                bar.update(done, g.stages as u64, &msg);
                if v == Verbosity::Verbose && last_phase != Some((g.phase, g.stage)) {
                    last_phase = Some((g.phase, g.stage));
                    eprintln!("pack: {msg}");
                }
            };
            let started = Instant::now();
            let result = if cache.no_cache {
                params.validate()?;
                crate::memory::check_generation(params)?;
                let p = frostdem_packing::generate(params, *seed, &mut on_progress)?;
                (p, None, CacheOutcome::Miss)
            } else {
                let dir = match &cache.cache_dir {
                    Some(d) => d.clone(),
                    None => Cache::default_dir().context("no cache directory: set XDG_CACHE_HOME or HOME, or pass --cache-dir or --no-cache")?,
                };
                let mut guard =
                    || crate::memory::check_generation(params).map_err(|e| format!("{e:#}"));
                let (p, path, outcome) = Cache::new(dir).get_or_generate_guarded(
                    params,
                    *seed,
                    &mut guard,
                    &mut on_progress,
                )?;
                (p, Some(path), outcome)
            };
            bar.finish();
            let (packing, path, outcome) = result;
            match &outcome {
                CacheOutcome::Hit => log(
                    v,
                    format!(
                        "packing: cache hit ({:.2} s)",
                        started.elapsed().as_secs_f64()
                    ),
                ),
                CacheOutcome::Miss => log(
                    v,
                    format!(
                        "packing: generated in {:.1} s",
                        started.elapsed().as_secs_f64()
                    ),
                ),
                CacheOutcome::Regenerated { reason } => log(
                    v,
                    format!(
                        "packing: cached file refused ({reason}); regenerated in {:.1} s",
                        started.elapsed().as_secs_f64()
                    ),
                ),
            }
            let path = path.unwrap_or_else(|| PathBuf::from("(not cached)"));
            Ok((packing, path))
        }
    }
}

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
            let (params, seed) = PackingParams::from_generate_table(table, scene_path)?;
            PackingChoice::Generate(Box::new(params), seed.unwrap_or(DEFAULT_SEED))
        }
    })
}

/// The packing a saved scene names, for a resumed run: its file (or the cached generated one).
pub fn packing_of(
    scene: &Scene,
    scene_path: &Path,
    cache: &CacheArgs,
    v: Verbosity,
) -> Result<(PackingFile, PathBuf)> {
    let choice = packing_choice(scene, scene_path, None)?;
    obtain_packing(&choice, cache, v)
        .with_context(|| format!("{}: field packing", scene_path.display()))
}

/// Reads a scene file and resolves it once: its TOML parsed into a table, the `--set`
/// overrides, then `--scheme` and `--dt` ([`flag_overrides`]) applied to the table, the scene
/// read and validated from it (errors name `path` and the option a bad value came from). `--dt`
/// is not applied when the scheme is the adaptive one, which chooses its own steps: the second
/// value is then the `--dt` ignored, for the caller's warning.
pub fn load_scene(
    path: &Path,
    set: &crate::overrides::SetArgs,
    scheme: Option<SchemeArg>,
    dt: Option<f64>,
) -> Result<(Scene, Option<f64>)> {
    use frostdem_thermohydro::scene_overrides::{apply_to_table, attribute, scheme_in};
    let mut root = Scene::read_table(path)?;
    let mut overrides = set.parse()?;
    overrides.extend(flag_overrides(scheme, None));
    apply_to_table(&mut root, &overrides, path)?;
    let ignored = dt.filter(|_| scheme_in(&root) == Some(frostdem_thermohydro::Scheme::Adaptive));
    if ignored.is_none() {
        let dt = flag_overrides(None, dt);
        apply_to_table(&mut root, &dt, path)?;
        overrides.extend(dt);
    }
    let scene = Scene::from_table(root, path).map_err(|e| attribute(e, &overrides))?;
    Ok((scene, ignored))
}

/// The overrides `--scheme` and `--dt` make: `time.scheme` (and `time.implicit_method` for
/// `implicit` and `bdf2`) and `time.dt_s`, each naming its option in errors.
pub fn flag_overrides(scheme: Option<SchemeArg>, dt: Option<f64>) -> Vec<Override> {
    let mut o = Vec::new();
    if let Some(s) = scheme {
        let name = clap::ValueEnum::to_possible_value(&s).map(|v| v.get_name().to_string());
        let option = format!("--scheme {}", name.unwrap_or_default());
        let scheme = toml::Value::try_from(scheme_of(s)).expect("a scheme is a TOML string");
        o.push(Override::from_option(&option, "time.scheme", scheme));
        if let Some(m) = implicit_method_of(s) {
            let method = toml::Value::try_from(m).expect("a method is a TOML string");
            o.push(Override::from_option(
                &option,
                "time.implicit_method",
                method,
            ));
        }
    }
    if let Some(dt) = dt {
        o.push(Override::from_option(
            &format!("--dt {}", toml::Value::Float(dt)),
            "time.dt_s",
            toml::Value::Float(dt),
        ));
    }
    o
}

/// A scene built in code (the paper's, a calibrated one) with the command line's overrides
/// (`--set`, then [`flag_overrides`]) applied and validated once; `label` names it in errors.
pub fn override_scene(
    scene: Scene,
    label: &Path,
    overrides: &[Override],
    scheme: Option<SchemeArg>,
    dt: Option<f64>,
) -> Result<Scene> {
    let mut all = overrides.to_vec();
    all.extend(flag_overrides(scheme, dt));
    if all.is_empty() {
        scene.validate_at(label)?;
        return Ok(scene);
    }
    Ok(scene.with_overrides(&all, label)?)
}

/// Runs one simulation with a progress bar in simulated minutes.
pub fn run_with_progress(sim: &mut Simulation, label: &str, v: Verbosity) -> Result<RunResult> {
    run_with_progress_in(None, sim, label, v)
}

/// [`run_with_progress`] with the bar in a group of bars shown together.
pub fn run_with_progress_in(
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
        let record = format!("{}: {}", self.label, record_line(p));
        if self.v == Verbosity::Verbose {
            self.bar.println(record);
        } else {
            crate::run_log::line(&record);
        }
        crate::run_log::flush();
        let mut msg = format!(
            "steps {} (+{} sub, {} retries)",
            p.steps, p.substeps, p.retries
        );
        if let Some(slow) = &p.slow {
            // retries dominate: say so on the bar, with the field to look at
            msg.push_str(&format!(" — slow, likely {}", slow.likely.field));
        }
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

    fn stop_flag(&self) -> Option<&std::sync::atomic::AtomicBool> {
        self.inner.as_ref().and_then(|o| o.stop_flag())
    }

    fn save_checkpoint(
        &mut self,
        image: &[u8],
        time_s: f64,
    ) -> Result<(), frostdem_thermohydro::SolverError> {
        match self.inner.as_mut() {
            Some(o) => {
                o.save_checkpoint(image, time_s)?;
                // the transcript as far as the checkpoint, for a run resumed from it
                crate::run_log::flush_now();
                Ok(())
            }
            None => Ok(()),
        }
    }
}

/// Runs one simulation with a progress bar in simulated minutes and the observer `inner`
/// (checkpoints tagged with `identity`); prints the summary line when it finishes.
pub fn run_observed_with_progress(
    multi: Option<&indicatif::MultiProgress>,
    sim: &mut Simulation,
    label: &str,
    v: Verbosity,
    inner: Option<&mut dyn RunObserver>,
    identity: &str,
) -> Result<RunOutcome> {
    let end_min = (sim.scene.time.duration_s() / 60.0).ceil() as u64;
    let bar = Progress::new_in(multi, v, label, end_min, "min");
    // a resumed run starts at its checkpoint's time; its wall time sums all its sessions
    let resumed = sim.state.time_s > 0.0;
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
    let session_s = started.elapsed().as_secs_f64();
    let wall = if resumed {
        format!(
            "this session {session_s:.2} s, in all {:.2} s wall",
            result.wall_time_s
        )
    } else {
        format!("{:.2} s wall ({session_s:.2} s total)", result.wall_time_s)
    };
    bar.println(format!(
        "{label}: {} scheme, {step}, {} steps ({} integrator steps), {wall}, energy residual {:.1e}, water residual {:.1e}",
        result.scheme,
        result.stats.steps,
        result.stats.substeps,
        result.energy_residual_rel,
        result.water_residual_rel
    ));
    if let Some(slow) = &result.slow_run {
        bar.println(format!("{label}: {slow}"));
    }
    bar.finish();
    Ok(RunOutcome::Finished(result))
}

/// Runs `sim` writing its series and checkpoints into `dir` (already begun with
/// [`checkpointing::begin`]); a stop (Ctrl-C, `--stop-after`) becomes
/// [`checkpointing::Interrupted`] saying how to resume (`how`). A run that fails (a solver
/// error) before any checkpoint of a fresh start removes `dir` (no partial output); one with a
/// checkpoint (a long run, or a resumed one) keeps its series for diagnosis, marked failed.
#[allow(clippy::too_many_arguments)]
pub fn run_checkpointed(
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
            "{label}: stopped{} at t = {} min; checkpoint {} written; resume with {how}",
            checkpointing::signal_name().map_or(String::new(), |s| format!(" by {s}")),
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

/// Writes a run's directory (`output::write_run_with`) with the run's transcript, if one is
/// kept (`crate::run_log`), and, with `plots`, its figures into its `plots/`, drawn from the
/// files just written (`crate::run_files`), all or nothing.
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
        // the transcript (a `freeze` run's) is committed with the outputs
        crate::run_log::write_into(staging).map_err(|source| {
            frostdem_thermohydro::SolverError::Io {
                path: staging.join(crate::run_log::FILE_NAME),
                source,
            }
        })?;
        if !plots {
            return Ok(());
        }
        let figures = || -> Result<()> {
            let curves = crate::run_files::read_run(staging, &label)?;
            crate::figures::write_run_figures(&staging.join("plots"), &curves)
        };
        figures().map_err(|e| frostdem_thermohydro::SolverError::Io {
            path: dir.join("plots"),
            source: std::io::Error::other(crate::one_line(&e)),
        })
    })?;
    Ok(())
}

/// Maps the CLI scheme to the solver's.
pub fn scheme_of(s: SchemeArg) -> frostdem_thermohydro::Scheme {
    match s {
        SchemeArg::Explicit => frostdem_thermohydro::Scheme::Explicit,
        SchemeArg::Implicit => frostdem_thermohydro::Scheme::Implicit,
        SchemeArg::Adaptive => frostdem_thermohydro::Scheme::Adaptive,
        SchemeArg::Bdf2 => frostdem_thermohydro::Scheme::Implicit,
    }
}

/// The implicit method a CLI scheme sets (`None`: the scene's stays).
pub fn implicit_method_of(s: SchemeArg) -> Option<frostdem_thermohydro::scene::ImplicitMethod> {
    use frostdem_thermohydro::scene::ImplicitMethod;
    match s {
        SchemeArg::Implicit => Some(ImplicitMethod::BackwardEuler),
        SchemeArg::Bdf2 => Some(ImplicitMethod::Bdf2),
        SchemeArg::Explicit | SchemeArg::Adaptive => None,
    }
}

/// The paper's top face: z = 0.16 m [m] (MODEL.md §1: a 0.18 m column whose top plate is its
/// highest 2 cm).
pub const PAPER_TOP_FACE_M: f64 = 0.16;
/// The paper's top plate thickness [m]: on a column of another height the top face is this far
/// below the column's top.
pub const PAPER_TOP_PLATE_M: f64 = 0.02;
/// How close [m] a column's own top face (height − [`PAPER_TOP_PLATE_M`]) must be to
/// [`PAPER_TOP_FACE_M`] for the paper's face to be kept: 2 mm, about one particle radius
/// (1.5 mm), so that a regenerated paper column keeps the paper's plates.
pub const PAPER_FACE_MATCH_M: f64 = 0.002;
/// The paper's bottom face: z = 0.01 m [m] (the bottom plate is the lowest 1 cm).
pub const PAPER_BOTTOM_FACE_M: f64 = 0.01;
/// Columns at least this high [m] (half the paper's 0.18 m) get the paper's faces; shorter
/// ones its proportions.
pub const PAPER_HALF_COLUMN_M: f64 = 0.09;

/// The top face `reproduce` puts on a column `height` [m] high: the paper's
/// [`PAPER_TOP_FACE_M`] while the column's own (height − [`PAPER_TOP_PLATE_M`]) is within
/// [`PAPER_FACE_MATCH_M`] of it, else the column's own.
pub fn reproduce_top_face(height: f64) -> f64 {
    let wanted = height - PAPER_TOP_PLATE_M;
    if (PAPER_TOP_FACE_M - wanted).abs() > PAPER_FACE_MATCH_M {
        wanted
    } else {
        PAPER_TOP_FACE_M
    }
}

/// The sample's faces (bottom z, top z) [m] that `stats`, `pack` and `pack --vtk` assume for a
/// column `height` [m] high: those `reproduce` runs (bottom face [`PAPER_BOTTOM_FACE_M`], top
/// face [`reproduce_top_face`]) for a column of at least [`PAPER_HALF_COLUMN_M`], so that their
/// sample counts agree; for shorter columns the paper's proportions (bottom 1/18, top plate 1/9
/// of the height), which leave a sample in any column.
pub fn paper_faces(height: f64) -> (f64, f64) {
    if height >= PAPER_HALF_COLUMN_M {
        (PAPER_BOTTOM_FACE_M, reproduce_top_face(height))
    } else {
        (height / 18.0, height - height / 9.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's scene asks for the paper's packing: its `[packing.generate]` table
    /// (thermohydro's `paper_packing_table`) resolves to `PackingParams::paper()` (the packing
    /// crate's), the packing `frostdem pack` makes without a scene. An empty table is the
    /// gravity recipe (`PackingParams::default()`).
    #[test]
    fn the_paper_scene_asks_for_the_paper_packing() {
        let scene = Scene::paper(-7.0);
        let PackingSource::Generate(table) = &scene.packing else {
            panic!("the paper's scene generates its packing");
        };
        let (params, seed) = PackingParams::from_generate_table(table, Path::new("paper")).unwrap();
        assert_eq!(params, PackingParams::paper());
        assert_eq!(seed, None);
        let (base, _) =
            PackingParams::from_generate_table(&toml::Table::new(), Path::new("e")).unwrap();
        assert_eq!(base, PackingParams::default());
        assert_ne!(base.compaction, PackingParams::paper().compaction);
    }
}

#[cfg(test)]
mod fixture_tests {
    use frostdem_thermohydro::Scene;

    /// fixtures/scenes/paper-default.toml is `frostdem scene --default` (after its one-line
    /// header): the paper's scene, packing recipe included, as the binary prints it.
    #[test]
    fn the_paper_default_fixture_is_the_paper_scene() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../fixtures/scenes/paper-default.toml"
        );
        let text = std::fs::read_to_string(path).unwrap();
        let (_, body) = text.split_once('\n').unwrap();
        assert_eq!(
            body,
            Scene::paper(-7.0).to_documented_toml(),
            "regenerate: (head -1 {path}; frostdem scene --default) > new"
        );
    }

    /// fixtures/scenes/scale-*.toml are the paper's scene (the −7 °C 40 h test, every default)
    /// on the paper's packing widened to N deposited particles (`PackingParams::paper_widened`),
    /// without snapshots; the box keeps the paper's particles per floor area within the 0.1 mm
    /// rounding of its side, and the widened recipe at 44,000 is the paper's own.
    #[test]
    fn the_scale_scenes_are_the_paper_scene_on_widened_packings() {
        use frostdem_packing::PackingParams;
        use frostdem_thermohydro::PackingSource;
        use std::path::Path;
        assert_eq!(
            PackingParams::paper_widened(PackingParams::PAPER_PARTICLE_COUNT),
            PackingParams::paper()
        );
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/scenes");
        for (name, n) in [
            ("1e4", 10_000),
            ("3e4", 30_000),
            ("1e5", 100_000),
            ("3e5", 300_000),
            ("1e6", 1_000_000),
        ] {
            let path = Path::new(dir).join(format!("scale-{name}.toml"));
            let scene = Scene::from_file(&path).unwrap();
            let PackingSource::Generate(table) = &scene.packing else {
                panic!("{name}: the scale scene generates its packing");
            };
            let (params, seed) = PackingParams::from_generate_table(table, &path).unwrap();
            assert_eq!(params, PackingParams::paper_widened(n), "{name}");
            assert_eq!(seed, None, "{name}");
            // particles per floor area: the paper's 44,000 / (0.075 m)², within the rounding
            let density = |p: &PackingParams| {
                f64::from(p.particle_count) / (p.box_size_m[0] * p.box_size_m[1])
            };
            let rel = density(&params) / density(&PackingParams::paper()) - 1.0;
            assert!(
                rel.abs() < 2.0 * 0.5e-4 / params.box_size_m[0] + 1e-12,
                "{name}: {rel}"
            );
            let mut expected = Scene::paper(-7.0);
            expected.packing = scene.packing.clone();
            expected.output.snapshot_min = Vec::new();
            assert_eq!(scene, expected, "{name}");
        }
    }
}

/// Couples `sim` (built from `scene` on `packing`) to the scene's mechanics, for a frost-heave
/// run (`[mechanics]`, MODEL §11); a scene without `[mechanics]` leaves it the solver alone,
/// as before. Before [`Simulation::resume`]: the checkpoint's mechanics are checked against it.
/// An error if the scene's mechanics cannot be built on the packing.
pub fn couple_mechanics(
    sim: &mut Simulation,
    scene: &Scene,
    packing: &PackingFile,
) -> anyhow::Result<()> {
    if let Some(m) = frostdem_heave::mechanics_from_scene(scene, packing) {
        sim.set_mechanics(m.map_err(|e| anyhow::anyhow!("mechanics: {e}"))?);
    }
    Ok(())
}
