//! `frostdem scene`: the default scene, or a scene file resolved, as documented TOML.

use crate::args::SceneArgs;
use anyhow::{Context, Result};
use frostdem_thermohydro::Scene;
use std::path::Path;

/// `frostdem scene --default` and `frostdem scene --resolve FILE`.
pub fn run(a: SceneArgs) -> Result<()> {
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
