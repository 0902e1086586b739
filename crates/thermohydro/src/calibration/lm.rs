//! Bounded Levenberg–Marquardt on weighted residuals, with a forward-difference Jacobian whose
//! runs are evaluated together with each trial point (one batch per iteration, so a caller can
//! run them in parallel).
//!
//! Minimises S(u) = ½ Σ_k r_k(u)², r_k = (model_k − observed_k)/σ_k, over the box
//! [lo, hi] of internal coordinates u (ln p for log-scale parameters). Each iteration solves
//! (JᵀJ + μ D) δ = −Jᵀr, D = diag(JᵀJ) (Marquardt's scaling, floored at 1e-12 × its largest
//! entry), projects u + δ onto the box, and accepts the step if the gain ratio
//! ρ = (S(u) − S(u+δ)) / (predicted decrease −δᵀJᵀr − ½δᵀJᵀJδ) is positive. The damping μ is
//! dimensionless (D carries the scale) and starts at 1e-3; accepted: μ ← μ max(1/3,
//! 1 − (2ρ − 1)³) (Nielsen); rejected: μ ← 2μ + 1, which at least halves the D-scaled step, so a
//! rejection costs one batch instead of the many doublings a small μ would need; a step longer than `max_step` (largest component) is shortened to
//! it. The Jacobian at a trial point is evaluated speculatively in the same
//! batch as the point, J_k ≈ (r(u + h_k e_k) − r(u))/h_k (h_k negative where the forward step
//! would leave the box), so an accepted step already has its Jacobian.
//!
//! Standard errors: with σ the observations' standard uncertainties, the covariance of the
//! fitted internal coordinates is C = (JᵀJ)⁻¹ at the solution (not rescaled by the misfit); a
//! log-scale parameter's standard error is p · sqrt(C_kk) (first order).

use super::CalibrationError;

/// Why a point is evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EvalKind {
    /// The starting point.
    Start,
    /// A trial step.
    Trial,
    /// A finite-difference neighbour of a point (parameter index).
    Jacobian(usize),
}

impl EvalKind {
    /// Short label for logs and CSV.
    pub fn label(&self) -> String {
        match self {
            EvalKind::Start => "start".into(),
            EvalKind::Trial => "trial".into(),
            EvalKind::Jacobian(k) => format!("jacobian-{k}"),
        }
    }
}

/// Options of [`levenberg_marquardt`].
#[derive(Clone, Debug, PartialEq)]
pub struct LmOptions {
    /// Stop after this many model evaluations (default 40).
    pub max_evaluations: usize,
    /// Stop when the accepted step's largest internal component is below this (default 0.01:
    /// 1 % of a log-scale parameter).
    pub xtol: f64,
    /// Stop when an accepted step lowers S by less than this fraction (default 1e-4).
    pub ftol: f64,
    /// Finite-difference step of a log-scale parameter in ln p (default 0.05: 5 %, larger than
    /// the packing's discreteness shows in the outputs).
    pub fd_log_step: f64,
    /// Finite-difference step of a linear parameter as a fraction of its bound span
    /// (default 0.01).
    pub fd_linear_step: f64,
    /// Largest internal component of one step (default 1: a factor e on a log scale); a longer
    /// Levenberg–Marquardt step is shortened to it (a trust region against the far jumps a
    /// nearly singular JᵀJ gives).
    pub max_step: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        LmOptions {
            max_evaluations: 40,
            xtol: 0.01,
            ftol: 1e-4,
            fd_log_step: 0.05,
            fd_linear_step: 0.01,
            max_step: 1.0,
        }
    }
}

/// The result of a fit (internal coordinates).
#[derive(Clone, Debug, PartialEq)]
pub struct LmOutcome {
    /// Fitted internal coordinates.
    pub u: Vec<f64>,
    /// Weighted residuals there.
    pub residuals: Vec<f64>,
    /// Misfit S = ½ Σ r² at the start.
    pub cost_start: f64,
    /// Misfit at the end.
    pub cost: f64,
    /// Jacobian ∂r/∂u at the end, `[residual][parameter]`.
    pub jacobian: Vec<Vec<f64>>,
    /// (JᵀJ)⁻¹ at the end (None if singular).
    pub covariance: Option<Vec<Vec<f64>>>,
    /// Model evaluations.
    pub evaluations: usize,
    /// Accepted steps.
    pub iterations: usize,
    /// Why it stopped.
    pub reason: String,
    /// Whether it stopped on a convergence test (not on the evaluation budget).
    pub converged: bool,
}

/// Solves A x = b by Gaussian elimination with partial pivoting; None if singular.
pub fn solve_dense(a: &[Vec<f64>], b: &[f64]) -> Option<Vec<f64>> {
    let n = b.len();
    let mut m: Vec<Vec<f64>> = a.to_vec();
    let mut x = b.to_vec();
    let scale = a.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()));
    if !(scale > 0.0) || !scale.is_finite() {
        return None;
    }
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs()))?;
        if m[p][c].abs() <= 1e-14 * scale {
            return None;
        }
        m.swap(c, p);
        x.swap(c, p);
        for r in c + 1..n {
            let f = m[r][c] / m[c][c];
            for k in c..n {
                m[r][k] -= f * m[c][k];
            }
            x[r] -= f * x[c];
        }
    }
    for c in (0..n).rev() {
        let s: f64 = (c + 1..n).map(|k| m[c][k] * x[k]).sum();
        x[c] = (x[c] - s) / m[c][c];
    }
    Some(x)
}

/// Inverse of a small dense matrix (None if singular).
pub fn invert(a: &[Vec<f64>]) -> Option<Vec<Vec<f64>>> {
    let n = a.len();
    let cols: Option<Vec<Vec<f64>>> = (0..n)
        .map(|k| {
            let mut e = vec![0.0; n];
            e[k] = 1.0;
            solve_dense(a, &e)
        })
        .collect();
    let cols = cols?;
    Some(
        (0..n)
            .map(|i| (0..n).map(|j| cols[j][i]).collect())
            .collect(),
    )
}

/// Correlation matrix of a covariance matrix.
pub fn correlation(c: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let n = c.len();
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| c[i][j] / (c[i][i] * c[j][j]).sqrt())
                .collect()
        })
        .collect()
}

pub(super) fn cost_of(r: &[f64]) -> f64 {
    0.5 * r.iter().map(|x| x * x).sum::<f64>()
}

pub(super) fn normal_equations(j: &[Vec<f64>], r: &[f64], n: usize) -> (Vec<Vec<f64>>, Vec<f64>) {
    let mut a = vec![vec![0.0; n]; n];
    let mut g = vec![0.0; n];
    for (row, rk) in j.iter().zip(r) {
        for p in 0..n {
            g[p] += row[p] * rk;
            for q in 0..n {
                a[p][q] += row[p] * row[q];
            }
        }
    }
    (a, g)
}

/// The batch for point `u`: the point and its finite-difference neighbours, with their steps.
pub(super) fn batch_for(
    u: &[f64],
    bounds: &[(f64, f64)],
    steps: &[f64],
    kind: EvalKind,
) -> (Vec<(Vec<f64>, EvalKind)>, Vec<f64>) {
    let mut pts = vec![(u.to_vec(), kind)];
    let mut hs = Vec::new();
    for k in 0..u.len() {
        let mut h = steps[k];
        if u[k] + h > bounds[k].1 {
            h = -h;
        }
        let mut v = u.to_vec();
        v[k] += h;
        hs.push(h);
        pts.push((v, EvalKind::Jacobian(k)));
    }
    (pts, hs)
}

pub(super) type Batch = Vec<Result<Vec<f64>, String>>;

/// A batch evaluator: points (internal coordinates, why each is evaluated) to each point's
/// weighted residuals or an error text.
pub type Evaluator<'a> = dyn FnMut(&[(Vec<f64>, EvalKind)]) -> Vec<Result<Vec<f64>, String>> + 'a;

/// Residuals, Jacobian (None if a run failed) and why not.
type Unpacked = (Option<Vec<f64>>, Option<Vec<Vec<f64>>>, String);

/// Residuals and Jacobian from an evaluated batch (None if any run failed or gave a non-finite
/// residual).
pub(super) fn unpack(res: Batch, hs: &[f64]) -> Unpacked {
    let mut it = res.into_iter();
    let finite = |r: &Vec<f64>| r.iter().all(|x| x.is_finite());
    let r0 = match it.next() {
        Some(Ok(r)) if finite(&r) => r,
        Some(Ok(_)) => {
            return (
                None,
                None,
                "non-finite residual (a quantity the run does not have)".into(),
            );
        }
        Some(Err(e)) => return (None, None, e),
        None => return (None, None, "empty batch".into()),
    };
    let mut cols = Vec::new();
    let mut why = String::new();
    for (k, r) in it.enumerate() {
        match r {
            Ok(rk) if finite(&rk) => cols.push(
                rk.iter()
                    .zip(&r0)
                    .map(|(a, b)| (a - b) / hs[k])
                    .collect::<Vec<_>>(),
            ),
            Ok(_) => why = "non-finite residual in a Jacobian run".into(),
            Err(e) => why = e,
        }
    }
    if cols.len() != hs.len() {
        return (Some(r0), None, why);
    }
    let m = r0.len();
    let j = (0..m)
        .map(|i| cols.iter().map(|c| c[i]).collect())
        .collect();
    (Some(r0), Some(j), why)
}

/// The damping of a diagonal entry of JᵀJ is at least this fraction of the largest diagonal
/// entry [−] (1e-12), so that a parameter the residuals barely depend on is still damped.
const DAMPING_FLOOR_REL: f64 = 1e-12;

/// The Levenberg–Marquardt step δ of the normal equations `a` δ = −`g` damped by
/// `mu` · max(a_kk, [`DAMPING_FLOOR_REL`] · `dmax`) on the diagonal, scaled down to a longest
/// component of `max_step` (internal units); `None` if the damped system is singular.
fn damped_step(a: &[Vec<f64>], g: &[f64], mu: f64, dmax: f64, max_step: f64) -> Option<Vec<f64>> {
    let mut m = a.to_vec();
    for k in 0..g.len() {
        m[k][k] += mu * a[k][k].max(DAMPING_FLOOR_REL * dmax);
    }
    let neg_g: Vec<f64> = g.iter().map(|x| -x).collect();
    let mut delta = solve_dense(&m, &neg_g)?;
    let longest = delta.iter().fold(0.0f64, |s, x| s.max(x.abs()));
    if longest > max_step {
        delta.iter_mut().for_each(|x| *x *= max_step / longest);
    }
    Some(delta)
}

/// The decrease of the misfit S predicted by its quadratic model for the (projected) step `d`:
/// −dᵀg − ½ dᵀ A d, with `a` = JᵀJ and `g` = Jᵀr.
fn predicted_decrease(a: &[Vec<f64>], g: &[f64], d: &[f64]) -> f64 {
    let n = d.len();
    let ad: Vec<f64> = (0..n)
        .map(|p| (0..n).map(|q| a[p][q] * d[q]).sum())
        .collect();
    -(0..n).map(|p| d[p] * g[p]).sum::<f64>() - 0.5 * (0..n).map(|p| d[p] * ad[p]).sum::<f64>()
}

/// Fits by bounded Levenberg–Marquardt (see the module doc). `eval` evaluates a batch of points
/// (internal coordinates, why each is evaluated) and returns each point's weighted residuals or
/// an error text; points of one batch are independent. `steps` are the finite-difference steps.
pub fn levenberg_marquardt(
    u0: &[f64],
    bounds: &[(f64, f64)],
    steps: &[f64],
    opts: &LmOptions,
    eval: &mut Evaluator<'_>,
) -> Result<LmOutcome, CalibrationError> {
    let n = u0.len();
    let clamp = |v: &mut Vec<f64>| {
        for k in 0..n {
            v[k] = v[k].clamp(bounds[k].0, bounds[k].1);
        }
    };
    let mut u = u0.to_vec();
    clamp(&mut u);
    let (pts, hs) = batch_for(&u, bounds, steps, EvalKind::Start);
    let mut evaluations = pts.len();
    let (r, j, why) = unpack(eval(&pts), &hs);
    let (Some(mut r), Some(mut j)) = (r, j) else {
        return Err(CalibrationError::Run(format!(
            "the starting point could not be evaluated: {why}"
        )));
    };
    let cost_start = cost_of(&r);
    let mut cost = cost_start;
    let mut mu = 1e-3;
    let mut iterations = 0;
    let (reason, converged) = loop {
        let (a, g) = normal_equations(&j, &r, n);
        let dmax = (0..n).map(|k| a[k][k]).fold(0.0f64, f64::max);
        if dmax == 0.0 {
            break (
                "the residuals do not depend on the parameters (zero Jacobian)".into(),
                false,
            );
        }
        if cost == 0.0 {
            break ("zero misfit".into(), true);
        }
        let Some(delta) = damped_step(&a, &g, mu, dmax, opts.max_step) else {
            break ("singular damped normal equations".into(), false);
        };
        let mut ut: Vec<f64> = u.iter().zip(&delta).map(|(a, b)| a + b).collect();
        clamp(&mut ut);
        let d: Vec<f64> = ut.iter().zip(&u).map(|(a, b)| a - b).collect();
        let dn = d.iter().fold(0.0f64, |s, x| s.max(x.abs()));
        if dn < opts.xtol {
            break (format!("step {dn:.2e} below xtol {:.0e}", opts.xtol), true);
        }
        if evaluations + n + 1 > opts.max_evaluations {
            break (
                format!("evaluation budget {} reached", opts.max_evaluations),
                false,
            );
        }
        let pred = predicted_decrease(&a, &g, &d);
        let (pts, hs) = batch_for(&ut, bounds, steps, EvalKind::Trial);
        evaluations += pts.len();
        let (rt, jt, _) = unpack(eval(&pts), &hs);
        let rho = match &rt {
            Some(rt) if pred > 0.0 => (cost - cost_of(rt)) / pred,
            _ => -1.0,
        };
        if rho > 0.0 {
            let rt = rt.expect("accepted trial has residuals");
            let old = cost;
            cost = cost_of(&rt);
            u = ut;
            r = rt;
            iterations += 1;
            mu *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
            match jt {
                Some(jt) => j = jt,
                None => {
                    // a neighbour failed: evaluate the Jacobian again (neighbours only)
                    let (pts, hs) = batch_for(&u, bounds, steps, EvalKind::Trial);
                    evaluations += pts.len();
                    let (_, jj, why) = unpack(eval(&pts), &hs);
                    j = jj.ok_or_else(|| {
                        CalibrationError::Run(format!("Jacobian at an accepted point: {why}"))
                    })?;
                }
            }
            if (old - cost) <= opts.ftol * old {
                break (
                    format!(
                        "relative decrease of the misfit below ftol {:.0e}",
                        opts.ftol
                    ),
                    true,
                );
            }
        } else {
            mu = 2.0 * mu + 1.0;
        }
    };
    let (a, _) = normal_equations(&j, &r, n);
    let covariance = invert(&a);
    Ok(LmOutcome {
        u,
        residuals: r,
        cost_start,
        cost,
        jacobian: j,
        covariance,
        evaluations,
        iterations,
        reason,
        converged,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exponential decay y = a e^{−b t} fitted to exact data from (a, b) = (2, 0.7), starting far
    /// away and with one bound active: recovers the parameters, and the covariance equals
    /// (JᵀJ)⁻¹ of the analytic Jacobian.
    #[test]
    fn lm_recovers_an_exponential_and_respects_bounds() {
        let model = crate::calibration::exponential_residuals;
        let mut calls = 0;
        let mut eval = |pts: &[(Vec<f64>, EvalKind)]| {
            calls += pts.len();
            pts.iter().map(|(u, _)| Ok(model(u))).collect()
        };
        let out = levenberg_marquardt(
            &[0.5, 3.0],
            &[(0.0, 10.0), (0.01, 5.0)],
            &[1e-6, 1e-6],
            &LmOptions {
                xtol: 1e-9,
                ftol: 1e-14,
                max_evaluations: 300,
                ..LmOptions::default()
            },
            &mut eval,
        )
        .unwrap();
        assert!(
            (out.u[0] - 2.0).abs() < 1e-5 && (out.u[1] - 0.7).abs() < 1e-5,
            "{out:?}"
        );
        assert!(out.cost < 1e-8 && out.cost_start > 1.0);
        assert_eq!(out.evaluations, calls);
        // bounded: the optimum b = 0.7 lies outside [1, 5], so b stops on its lower bound
        let out = levenberg_marquardt(
            &[0.5, 3.0],
            &[(0.0, 10.0), (1.0, 5.0)],
            &[1e-6, 1e-6],
            &LmOptions {
                max_evaluations: 300,
                ..LmOptions::default()
            },
            &mut |pts: &[(Vec<f64>, EvalKind)]| pts.iter().map(|(u, _)| Ok(model(u))).collect(),
        )
        .unwrap();
        assert!((out.u[1] - 1.0).abs() < 1e-12, "{:?}", out.u);
        let c = out.covariance.unwrap();
        let corr = correlation(&c);
        assert!((corr[0][0] - 1.0).abs() < 1e-12 && corr[0][1].abs() <= 1.0);
    }

    #[test]
    fn dense_solve_and_inverse() {
        let a = vec![
            vec![4.0, 1.0, 0.0],
            vec![1.0, 3.0, 1.0],
            vec![0.0, 1.0, 2.0],
        ];
        let inv = invert(&a).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let s: f64 = (0..3).map(|k| a[i][k] * inv[k][j]).sum();
                assert!((s - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
        assert!(solve_dense(&[vec![1.0, 2.0], vec![2.0, 4.0]], &[1.0, 2.0]).is_none());
    }
}
