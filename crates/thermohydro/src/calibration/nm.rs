//! Nelder–Mead (argmin 0.11's `NelderMead`) on the same misfit S = ½ Σ r², a derivative-free
//! alternative to [`super::lm`] for misfits that are not smooth at the finite-difference step.
//!
//! Internal coordinates as in [`super::lm`]; the box is enforced by evaluating the model at the
//! point clamped into it and adding 1e3 · |u − clamp(u)|² to S, so the simplex is pushed back
//! inside. The start simplex is u0 and u0 + s_k e_k, s_k = `start_step` internal units (towards
//! the box's inside). At the end the Jacobian is evaluated by forward differences at the best
//! point (one batch, as in [`super::lm`]) for the standard errors.

use super::CalibrationError;
use super::lm::{Batch, EvalKind, LmOutcome, batch_for, cost_of, invert, normal_equations, unpack};
use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use std::cell::RefCell;

/// Options of [`nelder_mead`].
#[derive(Clone, Debug, PartialEq)]
pub struct NmOptions {
    /// Budget of model evaluations of the simplex search: (max − n − 1)/2 iterations (most
    /// take one or two; the final Jacobian batch comes on top).
    pub max_evaluations: usize,
    /// Stop when the standard deviation of S over the simplex is below this (default 1e-3).
    pub sd_tolerance: f64,
    /// Size of the start simplex in internal units (default 0.3: 35 % on a log scale).
    pub start_step: f64,
}

impl Default for NmOptions {
    fn default() -> Self {
        NmOptions {
            max_evaluations: 40,
            sd_tolerance: 1e-3,
            start_step: 0.3,
        }
    }
}

type Eval<'a> = &'a mut dyn FnMut(&[(Vec<f64>, EvalKind)]) -> Batch;

/// The misfit as argmin's cost function; remembers the best evaluated point.
struct Misfit<'a, 'b> {
    eval: RefCell<&'b mut Eval<'a>>,
    bounds: Vec<(f64, f64)>,
    count: RefCell<usize>,
    best: RefCell<Option<(Vec<f64>, f64)>>,
    first: RefCell<Option<f64>>,
}

impl CostFunction for Misfit<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, u: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        let uc: Vec<f64> = u
            .iter()
            .zip(&self.bounds)
            .map(|(x, (lo, hi))| x.clamp(*lo, *hi))
            .collect();
        let penalty: f64 = 1e3
            * u.iter()
                .zip(&uc)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>();
        let kind = if *self.count.borrow() == 0 {
            EvalKind::Start
        } else {
            EvalKind::Trial
        };
        *self.count.borrow_mut() += 1;
        let res = (self.eval.borrow_mut())(&[(uc.clone(), kind)]);
        let s = match res.into_iter().next() {
            Some(Ok(r)) if r.iter().all(|x| x.is_finite()) => cost_of(&r),
            _ => return Ok(1e300),
        };
        if self.first.borrow().is_none() {
            *self.first.borrow_mut() = Some(s);
        }
        let better = self.best.borrow().as_ref().is_none_or(|(_, b)| s < *b);
        if better {
            *self.best.borrow_mut() = Some((uc, s));
        }
        Ok(s + penalty)
    }
}

/// Fits by Nelder–Mead (see the module doc); `eval` as for [`super::levenberg_marquardt`]
/// (batches of one point, then one Jacobian batch at the best point).
pub fn nelder_mead(
    u0: &[f64],
    bounds: &[(f64, f64)],
    steps: &[f64],
    opts: &NmOptions,
    eval: Eval<'_>,
) -> Result<LmOutcome, CalibrationError> {
    let n = u0.len();
    let u0: Vec<f64> = u0
        .iter()
        .zip(bounds)
        .map(|(x, (lo, hi))| x.clamp(*lo, *hi))
        .collect();
    let mut simplex = vec![u0.clone()];
    for k in 0..n {
        let mut v = u0.clone();
        v[k] += if v[k] + opts.start_step <= bounds[k].1 {
            opts.start_step
        } else {
            -opts.start_step
        };
        simplex.push(v);
    }
    let mut eval = eval;
    let (u, cost_start, evaluations, iterations, reason) = {
        let problem = Misfit {
            eval: RefCell::new(&mut eval),
            bounds: bounds.to_vec(),
            count: RefCell::new(0),
            best: RefCell::new(None),
            first: RefCell::new(None),
        };
        let solver = NelderMead::new(simplex)
            .with_sd_tolerance(opts.sd_tolerance)
            .map_err(|e| CalibrationError::Run(format!("Nelder–Mead: {e}")))?;
        // n + 1 evaluations for the start simplex, then mostly one or two per iteration
        let iters = (opts.max_evaluations.saturating_sub(n + 1) / 2).max(1) as u64;
        let res = Executor::new(problem, solver)
            .configure(|s| s.max_iters(iters))
            .run()
            .map_err(|e| CalibrationError::Run(format!("Nelder–Mead: {e}")))?;
        let reason = format!("{}", res.state().get_termination_status());
        let iterations = res.state().get_iter() as usize;
        let problem = res.problem.problem.expect("the problem is handed back");
        let evaluations = *problem.count.borrow();
        let cost_start = problem.first.borrow().unwrap_or(f64::NAN);
        let best = problem.best.borrow().clone();
        let (u, _) =
            best.ok_or_else(|| CalibrationError::Run("Nelder–Mead evaluated no point".into()))?;
        (u, cost_start, evaluations, iterations, reason)
    };
    let (pts, hs) = batch_for(&u, bounds, steps, EvalKind::Trial);
    let (r, j, why) = unpack(eval(&pts), &hs);
    let (Some(r), Some(j)) = (r, j) else {
        return Err(CalibrationError::Run(format!(
            "Jacobian at the Nelder–Mead point: {why}"
        )));
    };
    let (a, _) = normal_equations(&j, &r, n);
    Ok(LmOutcome {
        cost: cost_of(&r),
        u,
        residuals: r,
        cost_start,
        jacobian: j,
        covariance: invert(&a),
        evaluations: evaluations + pts.len(),
        iterations,
        converged: reason.contains("converged") || reason.contains("tolerance"),
        reason,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exponential fit of the LM test: Nelder–Mead reaches the parameters (to its simplex
    /// tolerance) and respects an active bound.
    #[test]
    fn nelder_mead_recovers_an_exponential() {
        let model = crate::calibration::exponential_residuals;
        let mut eval = |pts: &[(Vec<f64>, EvalKind)]| -> Batch {
            pts.iter().map(|(u, _)| Ok(model(u))).collect()
        };
        let o = NmOptions {
            max_evaluations: 400,
            sd_tolerance: 1e-10,
            ..NmOptions::default()
        };
        let out = nelder_mead(
            &[1.5, 1.0],
            &[(0.0, 10.0), (0.01, 5.0)],
            &[1e-6, 1e-6],
            &o,
            &mut eval,
        )
        .unwrap();
        assert!(
            (out.u[0] - 2.0).abs() < 1e-3 && (out.u[1] - 0.7).abs() < 1e-3,
            "{out:?}"
        );
        assert!(out.cost < 1e-3 * out.cost_start);
        let out = nelder_mead(
            &[1.5, 1.5],
            &[(0.0, 10.0), (1.0, 5.0)],
            &[1e-6, 1e-6],
            &o,
            &mut eval,
        )
        .unwrap();
        assert!(out.u[1] >= 1.0 && out.u[1] < 1.0 + 1e-3, "{:?}", out.u);
    }
}
