//! `--set KEY=VALUE`: scene overrides on the command line (`freeze`, `check`, `reproduce`,
//! `accuracy`, `scene --resolve`). The keys and the checks are the scene's
//! ([`frostdem_thermohydro::scene_overrides`]).

use anyhow::{Result, anyhow};
use clap::Args;
use frostdem_thermohydro::Override;

/// The repeatable `--set` option.
#[derive(Debug, Args, Clone, Default)]
pub struct SetArgs {
    /// Override a scene parameter: a dotted key as `frostdem scene --default` prints it and a
    /// TOML value, e.g. `--set heat.conductivity=1.5 --set time.scheme=implicit`; repeatable,
    /// later wins; checked like the scene file (an unknown key, a wrong type or an out-of-range
    /// value is an error naming the key).
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
}

impl SetArgs {
    /// The parsed overrides, in command-line order.
    pub fn parse(&self) -> Result<Vec<Override>> {
        self.set
            .iter()
            .map(|s| Override::parse(s).map_err(|m| anyhow!("--set {m}")))
            .collect()
    }
}
