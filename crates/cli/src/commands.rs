//! The commands: each turns its arguments into validated configurations and calls the libraries.

use crate::args::{CacheArgs, Cli, Command, PackArgs, SchemeArg, StatsArgs};
use crate::progress::{Progress, Verbosity, log};
use anyhow::{Context, Result, bail};
use frostdem_format::PackingFile;
use frostdem_packing::{Cache, CacheOutcome, GenPhase, GenProgress, PackingParams};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Runs the parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    let v = if cli.quiet {
        Verbosity::Quiet
    } else if cli.verbose {
        Verbosity::Verbose
    } else {
        Verbosity::Normal
    };
    match cli.command {
        Command::Reproduce(a) => crate::commands_run::reproduce(a, v),
        Command::Pack(a) => pack(a, v),
        Command::Freeze(a) => crate::commands_run::freeze(a, v),
        Command::Stats(a) => stats(a, v),
        Command::Scene(a) => crate::commands_run::scene(a),
        Command::Check(a) => crate::commands_run::check(a, v),
        Command::Accuracy(a) => crate::accuracy::run(a, v),
        Command::Sweep(a) => crate::sweep::run(a, v),
        Command::Plot(a) => crate::commands_run::plot(a, v),
        Command::Calibrate(a) => crate::calibrate::run(a, v),
    }
}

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
                let p = frostdem_packing::generate(params, *seed, &mut on_progress)?;
                (p, None, CacheOutcome::Miss)
            } else {
                let dir = match &cache.cache_dir {
                    Some(d) => d.clone(),
                    None => Cache::default_dir().context("no cache directory: set XDG_CACHE_HOME or HOME, or pass --cache-dir or --no-cache")?,
                };
                let (p, path, outcome) =
                    Cache::new(dir).get_or_generate(params, *seed, &mut on_progress)?;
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

/// Splits a `[packing.generate]` table into generator parameters and the optional `seed` key
/// (the seed is not a generator parameter: it is part of the cache key beside them).
pub fn params_from_generate_table(
    generate: &toml::Table,
    source: &Path,
) -> Result<(PackingParams, Option<u64>)> {
    let mut table = generate.clone();
    let seed = match table.remove("seed") {
        None => None,
        Some(s) => Some(
            s.as_integer()
                .filter(|s| *s >= 0)
                .map(|s| s as u64)
                .with_context(|| {
                    format!(
                        "{}: field `packing.generate.seed`: must be a non-negative integer",
                        source.display()
                    )
                })?,
        ),
    };
    Ok((PackingParams::from_toml_table(&table, source)?, seed))
}

/// Reads `[packing.generate]` (generator parameters and optional `seed`) from a scene file, for
/// `frostdem pack --scene`.
fn pack_params_from_scene(path: &Path) -> Result<(PackingParams, Option<u64>)> {
    let scene = frostdem_thermohydro::Scene::from_file(path)?;
    match &scene.packing {
        frostdem_thermohydro::PackingSource::Generate(table) => {
            params_from_generate_table(table, path)
        }
        frostdem_thermohydro::PackingSource::Path(p) => bail!(
            "{}: field `packing`: names the packing file {}; `frostdem pack --scene` needs a [packing.generate] section",
            path.display(),
            p.display()
        ),
    }
}

fn pack(a: PackArgs, v: Verbosity) -> Result<()> {
    let (params, scene_seed) = match &a.scene {
        Some(path) => pack_params_from_scene(path)?,
        None => (PackingParams::default(), None),
    };
    let seed = a.seed.or(scene_seed).unwrap_or(DEFAULT_SEED);
    let (packing, path) = match &a.import {
        Some(file) => {
            let opt = frostdem_packing::ImportOptions {
                cylinder_diameter_m: a.cylinder_diameter,
                top_cut_m: a.top_cut,
                ..frostdem_packing::ImportOptions::default()
            };
            let p = frostdem_packing::import_packing(file, &opt)?;
            log(
                v,
                format!(
                    "packing: imported {} spheres from {}, {} kept in the cylinder; no contact forces: contact radii from the overlaps (heat.contact_radius = \"overlap\" in effect)",
                    p.summary.get("particles_read").copied().unwrap_or(f64::NAN),
                    file.display(),
                    p.particles.len()
                ),
            );
            (p, file.clone())
        }
        None => {
            let choice = PackingChoice::Generate(Box::new(params), seed);
            obtain_packing(&choice, &a.cache, v)?
        }
    };
    if let Some(out) = &a.out {
        frostdem_format::write_packing(out, &packing)?;
        log(v, format!("packing written to {}", out.display()));
    }
    if let Some(dir) = &a.vtk {
        crate::stats_cmd::write_packing_vtk(&packing, dir)?;
        log(
            v,
            format!(
                "ParaView files: {0}/packing.vtp, {0}/network.vtp",
                dir.display()
            ),
        );
    }
    let stats = crate::stats_cmd::packing_stats(
        &packing,
        &path,
        None,
        None,
        frostdem_thermohydro::scene::ContactRadius::Auto,
    )?;
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({ "path": path, "stats": stats }))?
        );
    } else {
        println!("packing: {}", path.display());
        print!("{}", crate::stats_cmd::table(&[stats]));
    }
    Ok(())
}

fn stats(a: StatsArgs, _v: Verbosity) -> Result<()> {
    crate::stats_cmd::run(&a)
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
