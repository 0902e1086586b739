//! The records of an accuracy study: one [`RunRow`] per run (ladder or reference), the
//! reference step, the adaptive ladder's tolerance mapping and the convergence orders between
//! successive runs of a scheme (`frostdem accuracy` runs the study, docs/accuracy.md).

use super::compare::{Errors, order};
use super::neumann::ClosedFormError;
use crate::RunResult;
use crate::scene::{Scene, Scheme};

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

/// The adaptive ladder's tolerance mapping: `time.rtol` = tol, `time.atol_temperature_k` =
/// 10 tol [K], `time.atol_water` = tol (the same scale as the scene defaults 1e-4 / 1e-3 K / 1e-4).
pub fn apply_tolerance(scene: &mut Scene, tol: f64) {
    scene.time.rtol = tol;
    scene.time.atol_temperature_k = 10.0 * tol;
    scene.time.atol_water = tol;
}

/// The row of a finished run (`Ok`) or of a run that stopped with an error (`Err(message)`);
/// errors, closed form and orders are filled in later. For the adaptive scheme `dt` is its tolerance.
pub fn row_of(role: Role, scheme: Scheme, dt: f64, r: Result<&RunResult, &str>) -> RunRow {
    let (dt, rtol) = if scheme == Scheme::Adaptive {
        (f64::NAN, dt)
    } else {
        (dt, f64::NAN)
    };
    let failed = RunRow {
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
        status: String::new(),
    };
    match r {
        Ok(res) => RunRow {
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
            status: "ok".into(),
            ..failed
        },
        Err(msg) => RunRow {
            status: msg.to_string(),
            ..failed
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
    }
}
