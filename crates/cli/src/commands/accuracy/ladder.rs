//! The step and tolerance ladders of `frostdem accuracy`: defaults, `--quick`, and the checks of
//! ladders given on the command line (steps above the output interval are refused, since the
//! run loop would shorten them to it).

use crate::args::AccuracyArgs;
use crate::progress::{Verbosity, log};
use anyhow::{Result, bail};

/// The ladders of a study: implicit steps [s], explicit steps [s] (`None`: the default explicit
/// ladder, chosen after a 2 s run) and adaptive tolerances.
pub type Ladders = (Vec<f64>, Option<Vec<f64>>, Vec<f64>);

/// The ladders of a study whose scene records every `interval_s` [s].
pub fn ladders(a: &AccuracyArgs, interval_s: f64, v: Verbosity) -> Result<Ladders> {
    let implicit = match &a.implicit_dt {
        Some(x) => refuse_above_interval(
            "--implicit-dt",
            check_ladder("--implicit-dt", x)?,
            interval_s,
        )?,
        None if a.quick => quick_implicit_ladder(interval_s),
        None => cap_default_ladder(default_implicit_ladder(), interval_s, v),
    };
    let explicit = match &a.explicit_dt {
        Some(x) => Some(refuse_above_interval(
            "--explicit-dt",
            check_ladder("--explicit-dt", x)?,
            interval_s,
        )?),
        None if a.quick => Some(vec![QUICK_EXPLICIT_DT_S.min(interval_s)]),
        None => None,
    };
    let adaptive = match &a.adaptive_tol {
        Some(x) if x.is_empty() => vec![],
        Some(x) => check_tolerances("--adaptive-tol", x)?,
        None if a.quick => QUICK_ADAPTIVE_LADDER.to_vec(),
        None => DEFAULT_ADAPTIVE_LADDER.to_vec(),
    };
    Ok((implicit, explicit, adaptive))
}

/// Default adaptive ladder (tolerances, see `accuracy::apply_tolerance`).
pub const DEFAULT_ADAPTIVE_LADDER: [f64; 3] = [1e-3, 1e-4, 1e-5];

/// Default implicit ladder: 3600 s halved down to ≥ 10 s (3600, 1800, …, 14.0625 s).
pub fn default_implicit_ladder() -> Vec<f64> {
    let mut v = vec![];
    let mut dt = 3600.0;
    while dt >= 10.0 {
        v.push(dt);
        dt *= 0.5;
    }
    v
}

/// The explicit step of `--quick` [s] (the paper's).
pub const QUICK_EXPLICIT_DT_S: f64 = 2.0;

/// The adaptive tolerances of `--quick`.
pub const QUICK_ADAPTIVE_LADDER: [f64; 2] = [1e-3, 1e-4];

/// The implicit ladder of `--quick`: the output interval, 1/2 and 1/4 of it (three steps, the
/// fewest that show an order twice) [s].
pub fn quick_implicit_ladder(interval_s: f64) -> Vec<f64> {
    vec![interval_s, interval_s / 2.0, interval_s / 4.0]
}

/// The run loop ends every step at the next output record, so a step above the output
/// interval runs as the interval: a ladder of such steps would repeat one run. Refuses them.
pub fn refuse_above_interval(flag: &str, ladder: Vec<f64>, interval_s: f64) -> Result<Vec<f64>> {
    let above: Vec<String> = ladder
        .iter()
        .filter(|&&dt| dt > interval_s * (1.0 + 1e-12))
        .map(|dt| format!("{dt}"))
        .collect();
    if !above.is_empty() {
        bail!(
            "{flag}: {} s above the scene's output interval ({interval_s} s = output.interval_min); \
             the run loop shortens every step to the interval, so these would repeat the {interval_s} s run; \
             give steps ≤ {interval_s} s, or raise the interval (--set output.interval_min=…)",
            above.join(", ")
        );
    }
    Ok(ladder)
}

/// The default ladder without the steps above the output interval (they would run as the
/// interval, see [`refuse_above_interval`]), saying which were left out; at least the interval
/// itself remains.
pub fn cap_default_ladder(ladder: Vec<f64>, interval_s: f64, v: Verbosity) -> Vec<f64> {
    let (kept, dropped): (Vec<f64>, Vec<f64>) = ladder
        .into_iter()
        .partition(|&dt| dt <= interval_s * (1.0 + 1e-12));
    let mut kept = kept;
    if !dropped.is_empty() {
        if kept.first().is_none_or(|&d| d < interval_s * (1.0 - 1e-12)) {
            kept.insert(0, interval_s);
        }
        log(
            v,
            format!(
                "implicit ladder capped at the output interval ({interval_s} s): {} s left out (they would run as {interval_s} s steps)",
                dropped
                    .iter()
                    .map(|d| format!("{d}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        );
    }
    kept
}

/// Checks a ladder given on the command line: every step finite and > 0; sorted, deduplicated,
/// largest first. `flag` names the option in the error.
pub fn check_ladder(flag: &str, v: &[f64]) -> Result<Vec<f64>> {
    if v.is_empty() {
        bail!("{flag}: give at least one time step");
    }
    for &x in v {
        if !(x.is_finite() && x > 0.0) {
            bail!("{flag}: time step {x} s is invalid; every step must be a finite number > 0");
        }
    }
    let mut s = v.to_vec();
    s.sort_by(|a, b| b.total_cmp(a));
    s.dedup();
    Ok(s)
}

/// Checks an adaptive tolerance ladder: every value finite and in (0, 1); sorted largest first.
pub fn check_tolerances(flag: &str, v: &[f64]) -> Result<Vec<f64>> {
    for &x in v {
        if !(x > 0.0 && x < 1.0) {
            bail!("{flag}: tolerance {x} is invalid; every tolerance must lie in (0, 1)");
        }
    }
    let mut s = v.to_vec();
    s.sort_by(|a, b| b.total_cmp(a));
    s.dedup();
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_above_the_interval_are_refused_and_the_default_is_capped() {
        let e = refuse_above_interval("--implicit-dt", vec![900.0, 600.0], 600.0).unwrap_err();
        assert!(e.to_string().contains("900"), "{e}");
        assert!(refuse_above_interval("--implicit-dt", vec![600.0, 300.0], 600.0).is_ok());
        let capped = cap_default_ladder(default_implicit_ladder(), 600.0, Verbosity::Quiet);
        assert_eq!(
            capped[0], 600.0,
            "the interval itself is the top rung: {capped:?}"
        );
        assert!(capped.iter().all(|&d| d <= 600.0));
        assert_eq!(quick_implicit_ladder(240.0), vec![240.0, 120.0, 60.0]);
    }
}
