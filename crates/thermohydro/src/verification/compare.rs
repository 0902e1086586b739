//! Comparing two runs: linear interpolation onto the reference's record times, RMS and max
//! norms of the differences, Richardson extrapolation of a first-order pair and the observed
//! convergence order (`frostdem accuracy`, docs/accuracy.md).

use crate::{Profile, RunResult};

/// Two profile heights are the same slice when they differ by less than this [m]: both profiles
/// come from the same slicing of the same packing, so shared heights agree to rounding (1e-12 m
/// is far below any slice width, ≥ 1e-4 m, and far above the rounding of a height ≈ 0.1 m).
pub const SAME_HEIGHT_M: f64 = 1e-12;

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
            .position(|x| (x - h).abs() < SAME_HEIGHT_M)
        {
            *v = 2.0 * *v - coarse.water_profile_fine.values[k];
        }
    }
    r
}

/// Differences of two profiles at the heights they share (both come from the same slicing, so
/// the heights agree exactly; a height present in only one is skipped).
fn profile_diffs(a: &Profile, b: &Profile) -> Vec<f64> {
    let mut out = Vec::new();
    for (h, v) in a.heights_m.iter().zip(&a.values) {
        if let Some(k) = b
            .heights_m
            .iter()
            .position(|x| (x - h).abs() < SAME_HEIGHT_M)
        {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Simulation;
    use crate::scene::Scene;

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
        scene.packing = crate::PackingSource::Path("x.json".into());
        scene.plates = Default::default();
        scene.heat.conductance = crate::scene::ConductanceMode::HertzPaper;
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
        r.water_profile_fine = crate::Profile {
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
}
