//! `frostdem freeze`: one freezing run from a scene file.

use crate::args::FreezeArgs;
use crate::progress::{Verbosity, log};
use crate::setup::{
    load_scene, obtain_packing, packing_choice, run_with_progress, write_run_and_figures,
};
use anyhow::{Context, Result};
use frostdem_thermohydro::{PackingSource, RunResult, Scene, Simulation, output};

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
pub fn run(a: FreezeArgs, v: Verbosity) -> Result<()> {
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
    write_run_and_figures(&a.out, &scene, &result, &sim, !a.no_plots)?;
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
