//! `frostdem accuracy`: error against run time.
//!
//! A scene is run with each scheme at a ladder of time steps and every run is compared with a
//! reference converged in time. Two reference runs use backward Euler at `dt_ref` and
//! `dt_ref/2` (`dt_ref` = a quarter of the smallest implicit step of the ladder; always
//! backward Euler, while the implicit ladder uses the scene's `time.implicit_method`). Their
//! difference is the reference's step-halving check, printed and reported (for a first-order
//! scheme it estimates the error of the `dt_ref/2` run). The reference every error is measured
//! against is their Richardson extrapolation u* = 2 u(dt_ref/2) − u(dt_ref) ([`richardson`]),
//! which removes the first-order term of backward Euler; where the explicit ladder's errors stop
//! falling with its step, they have reached the floor of this reference.
//!
//! Errors of a run against the reference (see [`compare`]):
//! - sensors: RMS and max over every (sensor, record time) of |T_run − T_ref| [°C], the run's
//!   series linearly interpolated onto the reference's record times;
//! - front: RMS and max of |X_run − X_ref| [m] over the record times where both have a front,
//!   and the number of times where only one of them has one (a mismatch);
//! - water: RMS and max over the fine slices of the final total water content [%];
//! - the run's own energy and water balance residuals.
//!
//! Where a closed form exists it is used too: a scene with heat and phase change only (no water
//! migration), the isothermal step curve, k_ph = ∞, a cold top plate and no bottom plate is the
//! one-phase-boundary Neumann (Stefan) problem on a semi-infinite column (see
//! [`NeumannCase`]); every run's front depth is compared with X(t) = 2λ sqrt(α_s t).
//!
//! Convergence order of each scheme from successive runs (sorted by their mean step
//! Δt_eff = duration / integrator steps, which also accounts for explicit sub-stepping):
//! p = ln(e(Δt₁)/e(Δt₂)) / ln(Δt₁/Δt₂), which is log2(e(2h)/e(h)) for halvings.
//!
//! Outputs (each written atomically): `accuracy.csv` (one row per run, units in the column
//! names), the table on stdout, `work-precision.svg/png` (sensor RMS error against wall time,
//! log–log, one curve per scheme) and `work-precision-front.svg/png` (the same for the front).

use crate::args::AccuracyArgs;
use crate::commands::obtain_packing;
mod ladder;
use crate::commands_run::{load_scene, packing_choice, run_with_progress};
use crate::progress::{Verbosity, log};
use anyhow::{Context, Result};
use frostdem_format::PackingFile;
use frostdem_report::plot::{Chart, Series, write_chart};
use frostdem_thermohydro::scene::{CurveKind, ImplicitMethod, Scene, Scheme};
use frostdem_thermohydro::verification::neumann_lambda;
use frostdem_thermohydro::{RunResult, Simulation};
pub use ladder::*;
use std::fmt::Write as _;

/// What a run is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// A step of the ladder being studied.
    Ladder,
    /// The reference run at `dt_ref` (its difference to [`Role::Reference`] is the reference's
    /// step-halving check).
    ReferenceCoarse,
    /// The finer reference run, implicit at `dt_ref/2`; with [`Role::ReferenceCoarse`] it gives
    /// the extrapolated reference every error is measured against.
    Reference,
}

impl Role {
    /// Name used in the CSV and table.
    pub fn name(self) -> &'static str {
        match self {
            Role::Ladder => "ladder",
            Role::ReferenceCoarse => "reference-check",
            Role::Reference => "reference",
        }
    }
}

/// Errors of one run against the reference.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Errors {
    /// RMS of the sensor temperature differences over sensors and record times [°C].
    pub sensor_rms_c: f64,
    /// Max of the sensor temperature differences [°C].
    pub sensor_max_c: f64,
    /// Number of (sensor, time) pairs compared.
    pub sensor_compared: usize,
    /// RMS of the front height differences where both have a front [m] (NaN if none).
    pub front_rms_m: f64,
    /// Max of the front height differences [m] (NaN if none).
    pub front_max_m: f64,
    /// Record times where both have a front.
    pub front_compared: usize,
    /// Record times where exactly one of the two has a front.
    pub front_mismatches: usize,
    /// RMS over fine slices of the final total water content difference [%] (NaN without water).
    pub water_rms_pct: f64,
    /// Max over fine slices of the final total water content difference [%].
    pub water_max_pct: f64,
}

/// Error of a run's front against a closed form.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ClosedFormError {
    /// RMS of the front depth difference over the compared times [m].
    pub rms_m: f64,
    /// Max of the front depth difference [m].
    pub max_m: f64,
    /// Largest relative difference |X − X_exact|/X_exact.
    pub max_rel: f64,
}

/// One run of the study and what was measured.
#[derive(Clone, Debug, PartialEq)]
pub struct RunRow {
    /// Ladder or reference.
    pub role: Role,
    /// Scheme.
    pub scheme: Scheme,
    /// Requested step [s] (fixed-step schemes; the adaptive scheme's scene step, unused).
    pub dt_s: f64,
    /// Adaptive scheme: relative tolerance of the run (atol = 10 rtol K and rtol for water);
    /// NaN for the fixed-step schemes.
    pub rtol: f64,
    /// Mean step actually taken: duration / integrator steps [s] (NaN if the run failed).
    pub effective_dt_s: f64,
    /// Wall time of the stepping loop [s].
    pub wall_time_s: f64,
    /// Steps of the requested size.
    pub steps: u64,
    /// Integrator steps (explicit sub-steps, implicit steps incl. halved ones).
    pub substeps: u64,
    /// Implicit step halvings.
    pub retries: u64,
    /// Final relative energy balance residual of the run.
    pub energy_residual_rel: f64,
    /// Final relative water balance residual of the run.
    pub water_residual_rel: f64,
    /// Errors against the reference (None for the reference itself or a failed run).
    pub errors: Option<Errors>,
    /// Error of the front against the closed form, where there is one.
    pub closed_form: Option<ClosedFormError>,
    /// Convergence order from the previous (coarser) run of the same scheme: sensors, front, water.
    pub order: [f64; 3],
    /// "ok", or the error that stopped the run.
    pub status: String,
}

/// Linear interpolation of (xs, ys) at x (xs increasing); clamped to the end values outside.
/// NaN values propagate (a NaN neighbour gives NaN).
pub fn interp(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    if xs.is_empty() {
        return f64::NAN;
    }
    if x <= xs[0] {
        return ys[0];
    }
    if x >= xs[xs.len() - 1] {
        return ys[ys.len() - 1];
    }
    let k = xs.partition_point(|&t| t <= x);
    let (x0, x1) = (xs[k - 1], xs[k]);
    if x1 == x0 {
        return ys[k];
    }
    let s = (x - x0) / (x1 - x0);
    if s == 0.0 {
        return ys[k - 1];
    }
    ys[k - 1] + s * (ys[k] - ys[k - 1])
}

/// RMS, max of |d| over the finite values of `diffs`, and their count (NaN, NaN, 0 if none).
pub fn rms_max(diffs: impl IntoIterator<Item = f64>) -> (f64, f64, usize) {
    let (mut s, mut m, mut n) = (0.0, 0.0f64, 0usize);
    for d in diffs {
        if d.is_finite() {
            s += d * d;
            m = m.max(d.abs());
            n += 1;
        }
    }
    if n == 0 {
        (f64::NAN, f64::NAN, 0)
    } else {
        ((s / n as f64).sqrt(), m, n)
    }
}

/// Errors of `run` against `reference` (both on the same packing and scene apart from the
/// scheme and step): the run's records are interpolated onto the reference's record times.
pub fn compare(run: &RunResult, reference: &RunResult) -> Errors {
    let tr = &reference.times_s;
    let mut sens = Vec::new();
    for (k, ref_series) in reference.sensor_temps_c.iter().enumerate() {
        let Some(series) = run.sensor_temps_c.get(k) else {
            continue;
        };
        for (t, r) in tr.iter().zip(ref_series) {
            sens.push(interp(&run.times_s, series, *t) - r);
        }
    }
    let (sensor_rms_c, sensor_max_c, sensor_compared) = rms_max(sens);
    let mut front = Vec::new();
    let mut mismatches = 0;
    for (t, r) in tr.iter().zip(&reference.front_height_m) {
        let x = interp(&run.times_s, &run.front_height_m, *t);
        match (x.is_finite(), r.is_finite()) {
            (true, true) => front.push(x - r),
            (false, false) => {}
            _ => mismatches += 1,
        }
    }
    let (front_rms_m, front_max_m, front_compared) = rms_max(front);
    let water = profile_diffs(&run.water_profile_fine, &reference.water_profile_fine);
    let (water_rms_pct, water_max_pct, _) = rms_max(water);
    Errors {
        sensor_rms_c,
        sensor_max_c,
        sensor_compared,
        front_rms_m,
        front_max_m,
        front_compared,
        front_mismatches: mismatches,
        water_rms_pct,
        water_max_pct,
    }
}

/// Richardson extrapolation of two backward-Euler runs at steps h (`coarse`) and h/2 (`fine`):
/// every recorded value becomes 2 u_fine − u_coarse (coarse series interpolated onto the fine
/// record times). A front present in only one run keeps the fine run's value; a profile height
/// present in only one keeps the fine value. Everything else is the fine run's.
pub fn richardson(fine: &RunResult, coarse: &RunResult) -> RunResult {
    let mut r = fine.clone();
    for (k, series) in r.sensor_temps_c.iter_mut().enumerate() {
        let Some(cs) = coarse.sensor_temps_c.get(k) else {
            continue;
        };
        for (t, v) in fine.times_s.iter().zip(series.iter_mut()) {
            let c = interp(&coarse.times_s, cs, *t);
            if c.is_finite() && v.is_finite() {
                *v = 2.0 * *v - c;
            }
        }
    }
    for (t, v) in fine.times_s.iter().zip(r.front_height_m.iter_mut()) {
        let c = interp(&coarse.times_s, &coarse.front_height_m, *t);
        if c.is_finite() && v.is_finite() {
            *v = 2.0 * *v - c;
        }
    }
    for (h, v) in r
        .water_profile_fine
        .heights_m
        .iter()
        .zip(r.water_profile_fine.values.iter_mut())
    {
        if let Some(k) = coarse
            .water_profile_fine
            .heights_m
            .iter()
            .position(|x| (x - h).abs() < 1e-12)
        {
            *v = 2.0 * *v - coarse.water_profile_fine.values[k];
        }
    }
    r
}

/// Differences of two profiles at the heights they share (both come from the same slicing, so
/// the heights agree exactly; a height present in only one is skipped).
fn profile_diffs(a: &frostdem_thermohydro::Profile, b: &frostdem_thermohydro::Profile) -> Vec<f64> {
    let mut out = Vec::new();
    for (h, v) in a.heights_m.iter().zip(&a.values) {
        if let Some(k) = b.heights_m.iter().position(|x| (x - h).abs() < 1e-12) {
            out.push(v - b.values[k]);
        }
    }
    out
}

/// Observed convergence order p = ln(e1/e2)/ln(h1/h2) between a coarser run (h1, e1) and a
/// finer one (h2, e2); NaN unless both errors are positive and finite and h1 ≠ h2.
pub fn order(h1: f64, e1: f64, h2: f64, e2: f64) -> f64 {
    if !(e1 > 0.0 && e2 > 0.0 && e1.is_finite() && e2.is_finite() && h1 > 0.0 && h2 > 0.0)
        || h1 == h2
    {
        return f64::NAN;
    }
    (e1 / e2).ln() / (h1 / h2).ln()
}

/// Fills [`RunRow::order`] of the ladder rows: per scheme, rows sorted by decreasing effective
/// step, each row's order is taken against the previous (coarser) one.
pub fn fill_orders(rows: &mut [RunRow]) {
    for scheme in [Scheme::Explicit, Scheme::Implicit, Scheme::Adaptive] {
        let mut idx: Vec<usize> = (0..rows.len())
            .filter(|&i| {
                rows[i].role == Role::Ladder && rows[i].scheme == scheme && rows[i].errors.is_some()
            })
            .collect();
        idx.sort_by(|&a, &b| rows[b].effective_dt_s.total_cmp(&rows[a].effective_dt_s));
        for w in idx.windows(2) {
            let (a, b) = (&rows[w[0]], &rows[w[1]]);
            let (ea, eb) = (
                a.errors.clone().unwrap_or_default(),
                b.errors.clone().unwrap_or_default(),
            );
            let (ha, hb) = (a.effective_dt_s, b.effective_dt_s);
            let p = [
                order(ha, ea.sensor_rms_c, hb, eb.sensor_rms_c),
                order(ha, ea.front_rms_m, hb, eb.front_rms_m),
                order(ha, ea.water_rms_pct, hb, eb.water_rms_pct),
            ];
            rows[w[1]].order = p;
        }
    }
}

/// The reference step dt_ref [s]: a quarter of the smallest implicit ladder step. The reference
/// run uses dt_ref/2, the check run dt_ref.
pub fn reference_dt(implicit: &[f64]) -> f64 {
    implicit.iter().copied().fold(f64::INFINITY, f64::min) / 4.0
}

/// The one-phase-boundary Neumann problem a scene may represent: a column initially at
/// T_i > T_f, cooled from the top by a plate at T_c < T_f, heat and phase change only, the
/// isothermal step curve, k_ph = ∞, no bottom plate (insulated, far away). Front depth below
/// the plate's effective surface: X = 2λ sqrt(α_s t), λ from the two-phase Neumann equation
/// e^{−λ²}/erf λ − ν (T_i − T_f)/(T_f − T_c) e^{−λ²ν²}/erfc(λν) = λ sqrt(π) L_v/(C_s (T_f − T_c)),
/// ν = sqrt(α_s/α_l), α = K/C, L_v = ρ_w L_f θ0 (all water freezes at T_f).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NeumannCase {
    /// λ [-].
    pub lambda: f64,
    /// Frozen diffusivity α_s = K/C_s [m²/s].
    pub alpha_s: f64,
    /// Distance from the sample's top face up to the centre of the lowest top-plate particle,
    /// where the plate temperature acts [m] (added to the frozen depth).
    pub offset_m: f64,
}

impl NeumannCase {
    /// The case, if the scene is one (otherwise None).
    pub fn detect(scene: &Scene, packing: &PackingFile) -> Option<NeumannCase> {
        let p = &scene.processes;
        let top = scene.plates.top.as_ref()?;
        let pc = &scene.phase_change;
        let tf = pc.freezing_temperature_c;
        let ti = scene.initial.temperature_c;
        if !(p.heat && p.phase_change && !p.water_migration)
            || scene.plates.bottom.is_some()
            || pc.curve != CurveKind::Step
            || !pc.k_ph.is_infinite()
            || !(ti > tf && top.temperature_c < tf)
        {
            return None;
        }
        let zp = packing
            .particles
            .iter()
            .map(|q| q.center[2])
            .filter(|&z| z > top.height_m)
            .fold(f64::INFINITY, f64::min);
        if !zp.is_finite() {
            return None;
        }
        let m = frostdem_thermohydro::model::Material::from_scene(scene);
        let w = m.theta0;
        let cs = m.c_dry + m.c_ice_eq * w;
        let cl = m.c_dry + m.c_liq * w;
        let k = scene.heat.conductivity;
        let lambda = neumann_lambda(cs, cl, k, m.latent * w, top.temperature_c, tf, ti);
        Some(NeumannCase {
            lambda,
            alpha_s: k / cs,
            offset_m: zp - top.height_m,
        })
    }

    /// Exact front depth [m] below the plate's effective surface at time t [s].
    pub fn depth(&self, t: f64) -> f64 {
        2.0 * self.lambda * (self.alpha_s * t).sqrt()
    }
}

/// Front depth of a finished run at each snapshot: the frozen volume per cross-section,
/// Σ V_i f_i / A with f_i = ice share of the element's water, plus the plate offset; compared
/// with the closed form at the snapshot times t > 0.
pub fn neumann_error(
    case: &NeumannCase,
    sim: &Simulation,
    result: &RunResult,
) -> Option<ClosedFormError> {
    let net = &sim.model.net;
    let m = &sim.model.mat;
    let mut d = Vec::new();
    let mut max_rel = 0.0f64;
    for s in &result.snapshots {
        if s.time_s <= 0.0 || s.theta_i.len() != net.n {
            continue;
        }
        let frozen: f64 = (0..net.n)
            .map(|i| {
                let ice_l = m.rho_i / m.rho_w * s.theta_i[i];
                let w = s.theta_l[i] + ice_l;
                if w > 0.0 {
                    net.volume[i] * ice_l / w
                } else {
                    0.0
                }
            })
            .sum();
        let x = case.offset_m + frozen / net.area;
        let exact = case.depth(s.time_s);
        d.push(x - exact);
        max_rel = max_rel.max(((x - exact) / exact).abs());
    }
    let (rms_m, max_m, n) = rms_max(d);
    (n > 0).then_some(ClosedFormError {
        rms_m,
        max_m,
        max_rel,
    })
}

fn fmt_num(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.6e}")
    } else {
        String::new()
    }
}

/// The CSV text of the study (one row per run; units in the column names; empty = not
/// applicable).
pub fn csv_text(rows: &[RunRow]) -> String {
    let mut o = String::from(
        "role,scheme,dt_s,rtol,effective_dt_s,wall_time_s,steps,substeps,retries,\
sensor_rms_c,sensor_max_c,sensor_compared,front_rms_m,front_max_m,front_compared,front_mismatches,\
water_rms_pct,water_max_pct,energy_residual_rel,water_residual_rel,\
closed_form_front_rms_m,closed_form_front_max_m,closed_form_front_max_rel,\
order_sensor,order_front,order_water,status\n",
    );
    for r in rows {
        let e = r.errors.clone();
        let g = |f: fn(&Errors) -> f64| e.as_ref().map(f).map(fmt_num).unwrap_or_default();
        let gi = |f: fn(&Errors) -> usize| e.as_ref().map(|x| f(x).to_string()).unwrap_or_default();
        let c = |f: fn(&ClosedFormError) -> f64| {
            r.closed_form
                .as_ref()
                .map(f)
                .map(fmt_num)
                .unwrap_or_default()
        };
        let status = r.status.replace(['"', '\n'], " ");
        let _ = writeln!(
            o,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},\"{}\"",
            r.role.name(),
            r.scheme.name(),
            r.dt_s,
            fmt_num(r.rtol),
            fmt_num(r.effective_dt_s),
            fmt_num(r.wall_time_s),
            r.steps,
            r.substeps,
            r.retries,
            g(|e| e.sensor_rms_c),
            g(|e| e.sensor_max_c),
            gi(|e| e.sensor_compared),
            g(|e| e.front_rms_m),
            g(|e| e.front_max_m),
            gi(|e| e.front_compared),
            gi(|e| e.front_mismatches),
            g(|e| e.water_rms_pct),
            g(|e| e.water_max_pct),
            fmt_num(r.energy_residual_rel),
            fmt_num(r.water_residual_rel),
            c(|x| x.rms_m),
            c(|x| x.max_m),
            c(|x| x.max_rel),
            fmt_num(r.order[0]),
            fmt_num(r.order[1]),
            fmt_num(r.order[2]),
            status
        );
    }
    o
}

fn short(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.3e}")
    } else {
        "-".into()
    }
}

/// The table printed to stdout: one line per run.
pub fn table_text(rows: &[RunRow]) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{:<16} {:<8} {:>10} {:>10} {:>9} {:>9} {:>10} {:>10} {:>10} {:>4} {:>10} {:>9} {:>9} {:>10} {:>6} {:>6} {:>6}",
        "role",
        "scheme",
        "dt_s",
        "dt_eff_s",
        "wall_s",
        "substeps",
        "sens_rms_C",
        "sens_max_C",
        "front_rms_m",
        "mis",
        "water_rms%",
        "energy_r",
        "water_r",
        "exact_rms_m",
        "p_sens",
        "p_frnt",
        "p_wat"
    );
    for r in rows {
        let e = r.errors.clone().unwrap_or(Errors {
            sensor_rms_c: f64::NAN,
            sensor_max_c: f64::NAN,
            front_rms_m: f64::NAN,
            front_max_m: f64::NAN,
            water_rms_pct: f64::NAN,
            water_max_pct: f64::NAN,
            ..Errors::default()
        });
        let p = |x: f64| {
            if x.is_finite() {
                format!("{x:.2}")
            } else {
                "-".into()
            }
        };
        let _ = writeln!(
            o,
            "{:<16} {:<8} {:>10} {:>10} {:>9.3} {:>9} {:>10} {:>10} {:>10} {:>4} {:>10} {:>9} {:>9} {:>10} {:>6} {:>6} {:>6}{}",
            r.role.name(),
            r.scheme.name(),
            if r.rtol.is_finite() {
                format!("tol {:e}", r.rtol)
            } else {
                format!("{}", r.dt_s)
            },
            short(r.effective_dt_s),
            r.wall_time_s,
            r.substeps,
            short(e.sensor_rms_c),
            short(e.sensor_max_c),
            short(e.front_rms_m),
            if r.errors.is_some() {
                e.front_mismatches.to_string()
            } else {
                "-".into()
            },
            short(e.water_rms_pct),
            short(r.energy_residual_rel),
            short(r.water_residual_rel),
            r.closed_form
                .map(|c| short(c.rms_m))
                .unwrap_or_else(|| "-".into()),
            p(r.order[0]),
            p(r.order[1]),
            p(r.order[2]),
            if r.status == "ok" {
                String::new()
            } else {
                format!("  [{}]", r.status)
            }
        );
    }
    o
}

/// Work–precision chart: error (from `err`) against wall time, log–log, one curve per scheme
/// (ladder runs with a positive error only), the two reference runs as separate points (their
/// error is against their own extrapolation, i.e. the step-halving difference); `implicit_label`
/// names the implicit curve.
pub fn work_precision_chart(
    rows: &[RunRow],
    title: &str,
    y_label: &str,
    implicit_label: &str,
    err: fn(&Errors) -> f64,
) -> Chart {
    let mut chart = Chart::new(title, "wall time [s]", y_label);
    chart.x_log = true;
    chart.y_log = true;
    for scheme in [Scheme::Explicit, Scheme::Implicit, Scheme::Adaptive] {
        let mut pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.role == Role::Ladder && r.scheme == scheme)
            .filter_map(|r| r.errors.as_ref().map(|e| (r.wall_time_s.max(1e-4), err(e))))
            .filter(|(_, e)| e.is_finite() && *e > 0.0)
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        if !pts.is_empty() {
            chart.series.push(Series::line_points(
                match scheme {
                    Scheme::Explicit => "explicit (forward Euler)",
                    Scheme::Implicit => implicit_label,
                    Scheme::Adaptive => "adaptive (BDF2, error control)",
                },
                pts,
            ));
        }
    }
    let check: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.role != Role::Ladder)
        .filter_map(|r| r.errors.as_ref().map(|e| (r.wall_time_s.max(1e-4), err(e))))
        .filter(|(_, e)| e.is_finite() && *e > 0.0)
        .collect();
    if !check.is_empty() {
        chart.series.push(Series::points(
            "reference runs dt_ref, dt_ref/2 (implicit)",
            check,
        ));
    }
    chart
}

/// Runs one simulation; a failure of the run is returned as Err(message) (not fatal for ladder
/// runs: a refusal of the strict explicit scheme is a result).
fn run_one(
    scene: &Scene,
    packing: &PackingFile,
    scheme: Scheme,
    dt: f64,
    v: Verbosity,
) -> Result<(RunResult, Simulation), String> {
    let mut s = scene.clone();
    s.time.scheme = scheme;
    let label = if scheme == Scheme::Adaptive {
        apply_tolerance(&mut s, dt);
        format!("adaptive tol={dt:e}")
    } else {
        s.time.dt_s = dt;
        format!("{} dt={dt}s", scheme.name())
    };
    let mut sim = Simulation::new(&s, packing).map_err(|e| e.to_string())?;
    let r = run_with_progress(&mut sim, &label, v).map_err(|e| format!("{e:#}"))?;
    Ok((r, sim))
}

/// The adaptive ladder's tolerance mapping: `time.rtol` = tol, `time.atol_temperature_k` =
/// 10 tol [K], `time.atol_water` = tol (the same scale as the scene defaults 1e-4 / 1e-3 K / 1e-4).
pub fn apply_tolerance(scene: &mut Scene, tol: f64) {
    scene.time.rtol = tol;
    scene.time.atol_temperature_k = 10.0 * tol;
    scene.time.atol_water = tol;
}

fn row_of(role: Role, scheme: Scheme, dt: f64, r: Result<&RunResult, &str>) -> RunRow {
    let (dt, rtol) = if scheme == Scheme::Adaptive {
        (f64::NAN, dt)
    } else {
        (dt, f64::NAN)
    };
    match r {
        Ok(res) => RunRow {
            role,
            scheme,
            rtol,
            dt_s: dt,
            effective_dt_s: if res.stats.substeps > 0 {
                res.duration_s / res.stats.substeps as f64
            } else {
                f64::NAN
            },
            wall_time_s: res.wall_time_s,
            steps: res.stats.steps,
            substeps: res.stats.substeps,
            retries: res.stats.retries,
            energy_residual_rel: res.energy_residual_rel,
            water_residual_rel: res.water_residual_rel,
            errors: None,
            closed_form: None,
            order: [f64::NAN; 3],
            status: "ok".into(),
        },
        Err(msg) => RunRow {
            role,
            scheme,
            rtol,
            dt_s: dt,
            effective_dt_s: f64::NAN,
            wall_time_s: f64::NAN,
            steps: 0,
            substeps: 0,
            retries: 0,
            energy_residual_rel: f64::NAN,
            water_residual_rel: f64::NAN,
            errors: None,
            closed_form: None,
            order: [f64::NAN; 3],
            status: msg.to_string(),
        },
    }
}

/// Runs `frostdem accuracy`.
pub fn run(a: AccuracyArgs, v: Verbosity) -> Result<()> {
    let mut scene = load_scene(&a.scene, &a.set, None, None)?;
    let interval_s = scene.output.interval_min * 60.0;
    let (implicit, explicit, adaptive) = ladders(&a, interval_s, v)?;
    let choice = packing_choice(&scene, &a.scene, a.packing.as_ref())?;
    let (packing, packing_path) = obtain_packing(&choice, &a.cache, v)?;
    let neumann = NeumannCase::detect(&scene, &packing);
    // Snapshots only where the closed form needs them (every record); otherwise only the end.
    let interval_min = scene.output.interval_min;
    let duration_min = scene.time.duration_s() / 60.0;
    scene.output.snapshot_min = if neumann.is_some() {
        (1..)
            .map(|k| k as f64 * interval_min)
            .take_while(|&t| t <= duration_min + 1e-9)
            .collect()
    } else {
        vec![]
    };
    // Build once up front so that a packing/scene mismatch is one clear error before any run.
    Simulation::new(&scene, &packing).with_context(|| {
        format!(
            "scene {} on packing {}",
            a.scene.display(),
            packing_path.display()
        )
    })?;
    let dt_ref = reference_dt(&implicit);
    log(
        v,
        format!(
            "reference: implicit at {} s (check run at {dt_ref} s)",
            dt_ref / 2.0
        ),
    );
    // The reference is always backward Euler (the extrapolation assumes a first-order error),
    // whatever `time.implicit_method` the scene's implicit ladder uses.
    let mut ref_scene = scene.clone();
    ref_scene.time.implicit_method = ImplicitMethod::BackwardEuler;
    let fine = run_one(&ref_scene, &packing, Scheme::Implicit, dt_ref / 2.0, v).map_err(|m| {
        anyhow::anyhow!(
            "the reference run (implicit, dt {} s) failed: {m}",
            dt_ref / 2.0
        )
    })?;
    let coarse = run_one(&ref_scene, &packing, Scheme::Implicit, dt_ref, v).map_err(|m| {
        anyhow::anyhow!("the reference check run (implicit, dt {dt_ref} s) failed: {m}")
    })?;
    let halving = compare(&coarse.0, &fine.0);
    let reference = richardson(&fine.0, &coarse.0);
    let reference = &reference;
    let elements = fine.0.elements;
    let mut rows: Vec<RunRow> = Vec::new();
    let push = |role: Role,
                scheme: Scheme,
                dt: f64,
                r: Result<(RunResult, Simulation), String>,
                rows: &mut Vec<RunRow>| {
        let mut row = row_of(
            role,
            scheme,
            dt,
            r.as_ref().map(|x| &x.0).map_err(|m| m.as_str()),
        );
        if let Ok((res, sim)) = &r {
            row.errors = Some(compare(res, reference));
            if let Some(c) = &neumann {
                row.closed_form = neumann_error(c, sim, res);
            }
        }
        rows.push(row);
    };
    push(
        Role::ReferenceCoarse,
        Scheme::Implicit,
        dt_ref,
        Ok(coarse),
        &mut rows,
    );
    push(
        Role::Reference,
        Scheme::Implicit,
        dt_ref / 2.0,
        Ok(fine),
        &mut rows,
    );
    // Explicit ladder (default: 2 s, then fractions of the smallest limit that run met).
    let explicit_steps = match explicit {
        Some(x) => x,
        None => {
            let r = run_one(&scene, &packing, Scheme::Explicit, 2.0, v);
            let lim = r
                .as_ref()
                .ok()
                .map(|(res, _)| res.stats.min_heat_limit_s.min(res.stats.min_water_limit_s));
            push(Role::Ladder, Scheme::Explicit, 2.0, r, &mut rows);
            match lim {
                Some(l) if l.is_finite() && l > 0.0 => {
                    log(
                        v,
                        format!("explicit: smallest stability limit met at 2 s: {l:.4e} s"),
                    );
                    let round = |x: f64| {
                        let p = 10f64.powf(x.log10().floor() - 2.0);
                        (x / p).floor() * p
                    };
                    let l = round(l);
                    vec![l / 2.0, l / 4.0, l / 8.0]
                }
                _ => vec![],
            }
        }
    };
    for dt in explicit_steps {
        let r = run_one(&scene, &packing, Scheme::Explicit, dt, v);
        push(Role::Ladder, Scheme::Explicit, dt, r, &mut rows);
    }
    for &dt in &implicit {
        let r = run_one(&scene, &packing, Scheme::Implicit, dt, v);
        push(Role::Ladder, Scheme::Implicit, dt, r, &mut rows);
    }
    for &tol in &adaptive {
        let r = run_one(&scene, &packing, Scheme::Adaptive, tol, v);
        push(Role::Ladder, Scheme::Adaptive, tol, r, &mut rows);
    }
    fill_orders(&mut rows);
    let out = &a.out;
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create the output directory", out.display()))?;
    let csv = out.join("accuracy.csv");
    frostdem_format::write_atomic(&csv, csv_text(&rows).as_bytes())
        .with_context(|| format!("{}: cannot write", csv.display()))?;
    let implicit_label = match scene.time.implicit_method {
        ImplicitMethod::BackwardEuler => "implicit (backward Euler)",
        ImplicitMethod::Bdf2 => "implicit (BDF2)",
    };
    let chart = work_precision_chart(
        &rows,
        "Work–precision: sensor temperatures",
        "sensor RMS error vs reference [°C]",
        implicit_label,
        |e| e.sensor_rms_c,
    );
    write_chart(&out.join("work-precision"), &chart)
        .with_context(|| format!("{}: cannot write the plot", out.display()))?;
    let chart = work_precision_chart(
        &rows,
        "Work–precision: freezing front",
        "front RMS error vs reference [m]",
        implicit_label,
        |e| e.front_rms_m,
    );
    write_chart(&out.join("work-precision-front"), &chart)
        .with_context(|| format!("{}: cannot write the plot", out.display()))?;
    println!(
        "accuracy: scene {}, packing {} ({} elements), {} min simulated, records every {} min",
        a.scene.display(),
        packing_path.display(),
        elements,
        duration_min,
        interval_min
    );
    println!(
        "reference: Richardson extrapolation of implicit runs at {dt_ref} s and {} s; their step-halving difference: sensors RMS {} / max {} °C, front RMS {} m ({} mismatches), water RMS {} %",
        dt_ref / 2.0,
        short(halving.sensor_rms_c),
        short(halving.sensor_max_c),
        short(halving.front_rms_m),
        halving.front_mismatches,
        short(halving.water_rms_pct)
    );
    if let Some(c) = &neumann {
        println!(
            "closed form: Neumann front X = 2λ sqrt(α_s t), λ = {:.6}, α_s = {:.4e} m²/s, plate offset {:.4e} m",
            c.lambda, c.alpha_s, c.offset_m
        );
    }
    print!("{}", table_text(&rows));
    log(
        v,
        format!(
            "accuracy: {} runs; results in {}",
            rows.len(),
            out.display()
        ),
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interp_is_linear_and_clamped() {
        let xs = [0.0, 10.0, 20.0];
        let ys = [1.0, 3.0, f64::NAN];
        assert_eq!(interp(&xs, &ys, 5.0), 2.0);
        assert_eq!(interp(&xs, &ys, 10.0), 3.0);
        assert_eq!(interp(&xs, &ys, -1.0), 1.0);
        assert!(interp(&xs, &ys, 15.0).is_nan(), "a NaN neighbour gives NaN");
    }

    #[test]
    fn rms_max_skips_non_finite() {
        let (r, m, n) = rms_max([3.0, -4.0, f64::NAN]);
        assert_eq!(n, 2);
        assert!((r - (12.5f64).sqrt()).abs() < 1e-15);
        assert_eq!(m, 4.0);
        assert!(rms_max([f64::NAN]).0.is_nan());
    }

    #[test]
    fn order_of_power_laws() {
        // e = C h^p
        for p in [1.0, 2.0] {
            let e = |h: f64| 0.3 * h.powf(p);
            assert!((order(8.0, e(8.0), 4.0, e(4.0)) - p).abs() < 1e-12);
            assert!((order(9.0, e(9.0), 2.0, e(2.0)) - p).abs() < 1e-12);
        }
        assert!(order(2.0, 0.0, 1.0, 1.0).is_nan());
    }

    fn result(
        times: Vec<f64>,
        sensors: Vec<Vec<f64>>,
        front: Vec<f64>,
        water: Vec<f64>,
    ) -> RunResult {
        let probe = frostdem_format::chain(4, 1.5e-3);
        let mut scene = Scene::paper(-7.0);
        scene.packing = frostdem_thermohydro::PackingSource::Path("x.json".into());
        scene.plates = Default::default();
        scene.heat.conductance = frostdem_thermohydro::scene::ConductanceMode::HertzPaper;
        scene.time.duration_h = None;
        scene.time.duration_min = Some(1.0);
        scene.output.sensor_heights_m = vec![];
        let mut r = Simulation::new(&scene, &probe)
            .unwrap()
            .run(&mut |_| {})
            .unwrap();
        r.times_s = times;
        r.sensor_temps_c = sensors;
        r.front_height_m = front;
        r.water_profile_fine = frostdem_thermohydro::Profile {
            heights_m: (0..water.len()).map(|k| k as f64 * 0.002).collect(),
            values: water,
        };
        r
    }

    #[test]
    fn compare_interpolates_and_counts_front_mismatches() {
        let reference = result(
            vec![0.0, 60.0, 120.0],
            vec![vec![10.0, 5.0, 0.0]],
            vec![f64::NAN, 0.05, 0.04],
            vec![20.0, 21.0],
        );
        // the run recorded at 0, 120 s only: linear in between
        let run = result(
            vec![0.0, 120.0],
            vec![vec![10.0, 1.0]],
            vec![f64::NAN, f64::NAN],
            vec![20.5, 20.0],
        );
        let e = compare(&run, &reference);
        // sensor differences: 0, 5.5 − 5 = 0.5, 1
        assert_eq!(e.sensor_compared, 3);
        assert!((e.sensor_max_c - 1.0).abs() < 1e-12);
        assert!((e.sensor_rms_c - ((0.25 + 1.0) / 3.0f64).sqrt()).abs() < 1e-12);
        assert_eq!(
            e.front_mismatches, 2,
            "the run has no front at 60 and 120 s"
        );
        assert_eq!(e.front_compared, 0);
        assert!(e.front_rms_m.is_nan());
        assert!((e.water_max_pct - 1.0).abs() < 1e-12);
        // identical runs have zero error
        let z = compare(&reference, &reference);
        assert_eq!(z.sensor_max_c, 0.0);
        assert_eq!(z.front_max_m, 0.0);
        assert_eq!(z.front_compared, 2);
    }

    #[test]
    fn richardson_removes_a_first_order_error() {
        // u(h) = exact + C h: the extrapolation of h and h/2 is exact.
        let exact = |t: f64| 10.0 - t / 60.0;
        let run = |h: f64| {
            let times = vec![0.0, 60.0, 120.0];
            let s: Vec<f64> = times
                .iter()
                .map(|&t| exact(t) + 0.3 * h * t / 120.0)
                .collect();
            let f: Vec<f64> = vec![f64::NAN, 0.05 + 1e-4 * h, 0.04 + 1e-4 * h];
            result(times, vec![s], f, vec![20.0 + 0.01 * h, 21.0 - 0.02 * h])
        };
        let x = richardson(&run(1.0), &run(2.0));
        for (t, v) in x.times_s.iter().zip(&x.sensor_temps_c[0]) {
            assert!((v - exact(*t)).abs() < 1e-12, "{v} vs {}", exact(*t));
        }
        assert!(x.front_height_m[0].is_nan());
        assert!(
            (x.front_height_m[1] - 0.05).abs() < 1e-15
                && (x.front_height_m[2] - 0.04).abs() < 1e-15
        );
        assert!(
            (x.water_profile_fine.values[0] - 20.0).abs() < 1e-12
                && (x.water_profile_fine.values[1] - 21.0).abs() < 1e-12
        );
    }

    #[test]
    fn orders_follow_the_effective_step() {
        let mk = |dt: f64, e: f64| RunRow {
            rtol: f64::NAN,
            role: Role::Ladder,
            scheme: Scheme::Implicit,
            dt_s: dt,
            effective_dt_s: dt,
            wall_time_s: 1.0 / dt,
            steps: 1,
            substeps: 1,
            retries: 0,
            energy_residual_rel: 0.0,
            water_residual_rel: 0.0,
            errors: Some(Errors {
                sensor_rms_c: e,
                front_rms_m: e * e,
                water_rms_pct: f64::NAN,
                ..Errors::default()
            }),
            closed_form: None,
            order: [f64::NAN; 3],
            status: "ok".into(),
        };
        let mut rows = vec![mk(10.0, 0.1), mk(40.0, 0.4), mk(20.0, 0.2)];
        fill_orders(&mut rows);
        assert!(rows[1].order[0].is_nan(), "the coarsest has no order");
        assert!((rows[2].order[0] - 1.0).abs() < 1e-12 && (rows[0].order[0] - 1.0).abs() < 1e-12);
        assert!((rows[0].order[1] - 2.0).abs() < 1e-12);
        assert!(rows[0].order[2].is_nan());
        let csv = csv_text(&rows);
        assert_eq!(csv.lines().count(), 4);
        let header_cols = csv.lines().next().unwrap().split(',').count();
        assert!(
            csv.lines().all(|l| l.split(',').count() == header_cols),
            "{csv}"
        );
    }

    #[test]
    fn ladders_are_checked() {
        assert!(
            check_ladder("--implicit-dt", &[10.0, -1.0])
                .unwrap_err()
                .to_string()
                .contains("--implicit-dt")
        );
        assert!(check_ladder("--explicit-dt", &[f64::NAN]).is_err());
        assert_eq!(
            check_ladder("--x", &[1.0, 4.0, 2.0, 4.0]).unwrap(),
            vec![4.0, 2.0, 1.0]
        );
        let d = default_implicit_ladder();
        assert_eq!(d[0], 3600.0);
        assert!(d.windows(2).all(|w| w[0] == 2.0 * w[1]) && *d.last().unwrap() >= 10.0);
        assert_eq!(reference_dt(&[40.0, 10.0, 20.0]), 2.5);
    }
}
