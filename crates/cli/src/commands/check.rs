//! `frostdem check`: validate a scene (and build its network on its packing) without running it,
//! with a warning for each valid value that often makes a run fail (`Scene::warnings`).

use crate::args::CheckArgs;
use crate::progress::{Verbosity, log};
use crate::setup::{PackingChoice, packing_choice};
use anyhow::{Context, Result};
use frostdem_thermohydro::{Scene, Simulation};

/// `frostdem check SCENE`.
pub fn run(a: CheckArgs, v: Verbosity) -> Result<()> {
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
    for w in scene.warnings() {
        log(v, format!("{}: warning: {w}", a.scene.display()));
    }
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
