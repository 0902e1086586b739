//! Restarted flexible GMRES (right preconditioned) for the non-symmetric Newton systems of the
//! monolithic implicit step, as a Params / Info / Error triple (faer's style).
//!
//! Solves A x = b from the initial `x` by FGMRES(m): Arnoldi with modified Gram–Schmidt on the
//! preconditioned directions z_j = M⁻¹ v_j (kept, so M may change between iterations), Givens
//! rotations for the least-squares problem, restart after m directions. Converged when
//! ‖b − A x‖₂ ≤ tol ‖b‖₂. The vector work (Gram–Schmidt, updates) runs in two fixed halves, on
//! the two threads of the [`super::team`] when it runs, with the same arithmetic either way.

use super::team::{SharedMut, halves};

/// An operator and its preconditioner, both applied in place on flat vectors.
pub trait Operator {
    /// Number of unknowns.
    fn len(&self) -> usize;
    /// Whether the operator has no unknowns.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// y = A x.
    fn apply(&mut self, x: &[f64], y: &mut [f64]);
    /// z = M⁻¹ r (an approximate inverse of A).
    fn precondition(&mut self, r: &[f64], z: &mut [f64]);
    /// z = M⁻¹ r, then y = A z (one FGMRES direction; an operator may share work between the
    /// two, the result must equal the two calls').
    fn precondition_apply(&mut self, r: &[f64], z: &mut [f64], y: &mut [f64]) {
        self.precondition(r, z);
        self.apply(z, y);
    }
    /// v = s ⊙ src (the next Arnoldi vector, formed from its unnormalised `src` and
    /// s = 1/‖src‖₂), then [`Operator::precondition_apply`] on v: z = M⁻¹ v, y = A z. An
    /// operator may form v inside its preconditioner's pass over the rows; v must hold the
    /// products src_i s, the result must equal the default's.
    fn precondition_apply_scaled(
        &mut self,
        src: &[f64],
        s: f64,
        v: &mut [f64],
        z: &mut [f64],
        y: &mut [f64],
    ) {
        scale_into(src, s, v);
        self.precondition_apply(v, z, y);
    }
    /// Whether the solve is to be abandoned (a stop was requested): [`gmres_in_place`] reads it
    /// before every iteration and then returns [`GmresError::Stopped`]. Default: never.
    fn stop_requested(&self) -> bool {
        false
    }
}

/// GMRES parameters. The default (`GmresParams::default()`, implemented beside the adaptive
/// integrator's parameters) is what the adaptive integrator runs with on a default scene:
/// `time.linear_tol`, `time.linear_max_iter` and its restart length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GmresParams {
    /// Relative residual tolerance ‖b − A x‖₂ ≤ tol ‖b‖₂ [-] (an inexact Newton correction;
    /// the implicit step's final conservative update makes the balances exact).
    pub tol: f64,
    /// Absolute residual tolerance [-, the system's scaled units]: the solve also stops once
    /// ‖b − A x‖₂ ≤ `abs_tol`, i.e. the relative tolerance used is max(`tol`, `abs_tol`/‖b‖₂)
    /// (0: the relative test alone; a start already within it is returned unchanged).
    pub abs_tol: f64,
    /// Directions before a restart.
    pub restart: usize,
    /// Iteration limit (all cycles).
    pub max_iter: usize,
}

/// What a converged GMRES solve did.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct GmresInfo {
    /// Iterations (matrix–vector products) taken.
    pub iterations: usize,
    /// Final relative residual estimate ‖r‖₂/‖b‖₂.
    pub residual: f64,
}

/// GMRES failure.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GmresError {
    /// The residual did not reach the tolerance within the iteration limit.
    #[error(
        "GMRES did not converge: relative residual {residual:e} > tol {tol:e} after {iterations} iterations"
    )]
    NoConvergence {
        /// Iterations taken.
        iterations: usize,
        /// Relative residual reached.
        residual: f64,
        /// The tolerance asked for.
        tol: f64,
    },
    /// A non-finite value appeared (the operator or the preconditioner produced NaN or ∞).
    #[error("GMRES broke down: non-finite value after {iterations} iterations")]
    Breakdown {
        /// Iterations taken.
        iterations: usize,
    },
    /// The operator asked for the solve to stop ([`Operator::stop_requested`]).
    #[error("GMRES stopped on request after {iterations} iterations")]
    Stopped {
        /// Iterations taken.
        iterations: usize,
    },
}

impl GmresError {
    /// The iterations the failed solve took.
    pub fn iterations(&self) -> usize {
        match *self {
            GmresError::NoConvergence { iterations, .. }
            | GmresError::Breakdown { iterations }
            | GmresError::Stopped { iterations } => iterations,
        }
    }
}

impl GmresWork {
    /// Applies the previous Givens rotations to column k of the Hessenberg matrix H (stored
    /// row-major with m columns), then the new rotation that zeroes H[k+1][k], and rotates the
    /// least-squares right-hand side g with it; false if the column is not finite.
    fn rotate_column(&mut self, k: usize, m: usize) -> bool {
        let hix = |i: usize, j: usize| i * m + j;
        for i in 0..k {
            let (a, bb) = (self.h[hix(i, k)], self.h[hix(i + 1, k)]);
            self.h[hix(i, k)] = self.cs[i] * a + self.sn[i] * bb;
            self.h[hix(i + 1, k)] = -self.sn[i] * a + self.cs[i] * bb;
        }
        let (a, bb) = (self.h[hix(k, k)], self.h[hix(k + 1, k)]);
        let r = a.hypot(bb);
        if !r.is_finite() {
            return false;
        }
        let (c, s) = if r == 0.0 {
            (1.0, 0.0)
        } else {
            (a / r, bb / r)
        };
        self.cs[k] = c;
        self.sn[k] = s;
        self.h[hix(k, k)] = r;
        self.h[hix(k + 1, k)] = 0.0;
        self.g[k + 1] = -s * self.g[k];
        self.g[k] *= c;
        true
    }

    /// The cycle's correction: back substitution H y = g over its k directions, then
    /// x += Σ_j y_j z_j (in the two halves of [`pdot`]).
    fn correct(&mut self, x: &mut [f64], k: usize, m: usize) {
        let hix = |i: usize, j: usize| i * m + j;
        for i in (0..k).rev() {
            let mut s = self.g[i];
            for j in i + 1..k {
                s -= self.h[hix(i, j)] * self.y[j];
            }
            let d = self.h[hix(i, i)];
            self.y[i] = if d != 0.0 { s / d } else { 0.0 };
        }
        let n = x.len();
        let (y, z) = (&self.y, &self.z);
        let xs = SharedMut::new(x);
        halves(n, n / 2, |r| {
            // SAFETY: the half this call was handed
            let xr = unsafe { xs.chunk(r.clone()) };
            for j in 0..k {
                let yj = y[j];
                for (xv, zv) in xr.iter_mut().zip(&z[j][r.clone()]) {
                    *xv += yj * zv;
                }
            }
        });
    }
}

/// Work arrays of [`gmres_in_place`] (allocated once, reused).
#[derive(Clone, Debug, Default)]
pub struct GmresWork {
    v: Vec<Vec<f64>>,
    z: Vec<Vec<f64>>,
    w: Vec<f64>,
    /// The vector A z of an iteration whose v_k is formed from `w` (swapped with `w` after).
    w_next: Vec<f64>,
    h: Vec<f64>,
    cs: Vec<f64>,
    sn: Vec<f64>,
    g: Vec<f64>,
    y: Vec<f64>,
    /// The Gram–Schmidt coefficients of the current column.
    hcol: Vec<f64>,
}

impl GmresWork {
    fn ensure(&mut self, n: usize, m: usize) {
        if self.w.len() != n || self.v.len() != m + 1 {
            self.v = vec![vec![0.0; n]; m + 1];
            self.z = vec![vec![0.0; n]; m];
            self.w = vec![0.0; n];
            self.w_next = vec![0.0; n];
            self.h = vec![0.0; (m + 1) * m];
            self.cs = vec![0.0; m];
            self.sn = vec![0.0; m];
            self.g = vec![0.0; m + 1];
            self.y = vec![0.0; m];
            self.hcol = vec![0.0; m + 1];
        }
    }
}

/// Where the next Arnoldi vector's unnormalised values are: the right-hand side b (a cycle
/// from a zero start) or the work vector w (the cycle's residual, or the last Gram–Schmidt
/// result).
#[derive(Clone, Copy)]
enum Unscaled {
    B,
    W,
}

/// v_i = src_i s for every i, in the two halves of [`pdot`].
pub fn scale_into(src: &[f64], s: f64, v: &mut [f64]) {
    let n = v.len();
    let vs = SharedMut::new(v);
    halves(n, n / 2, |r| {
        // SAFETY: the half this call was handed
        let vr = unsafe { vs.chunk(r.clone()) };
        for (vv, sv) in vr.iter_mut().zip(&src[r]) {
            *vv = sv * s;
        }
    });
}

#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// a · b as the sum of its two halves' dot products (split at len/2; on the two threads of
/// the team when it runs, the same sum either way).
fn pdot(a: &[f64], b: &[f64]) -> f64 {
    let (x, y) = halves(a.len(), a.len() / 2, |r| dot(&a[r.clone()], &b[r]));
    x + y
}

/// Modified Gram–Schmidt of `w` against `v[0..=k]` in two halves: h_i = w · v_i, then
/// w −= h_i v_i, each update fused with the next dot product in one pass per half (one
/// two-thread section per basis vector); returns ‖w‖ after the last update. The halves are
/// those of [`pdot`].
fn orthogonalise(w: &mut [f64], v: &[Vec<f64>], k: usize, h: &mut [f64]) -> f64 {
    let n = w.len();
    let mid = n / 2;
    let mut hi = pdot(w, &v[0]);
    let ws = SharedMut::new(w);
    for i in 0..=k {
        h[i] = hi;
        let vi = &v[i];
        let next = (i < k).then(|| &v[i + 1][..]);
        let (a, b) = halves(n, mid, |r| {
            // SAFETY: the half this call was handed
            let wr = unsafe { ws.chunk(r.clone()) };
            let vr = &vi[r.clone()];
            let mut acc = 0.0;
            match next {
                Some(vn) => {
                    let vn = &vn[r];
                    for j in 0..wr.len() {
                        wr[j] -= hi * vr[j];
                        acc += wr[j] * vn[j];
                    }
                }
                None => {
                    for j in 0..wr.len() {
                        wr[j] -= hi * vr[j];
                        acc += wr[j] * wr[j];
                    }
                }
            }
            acc
        });
        hi = a + b;
    }
    hi.sqrt()
}

/// Solves A x = b by right-preconditioned restarted FGMRES, starting from and overwriting `x`.
/// A zero right-hand side returns x = 0 at once.
pub fn gmres_in_place<A: Operator>(
    op: &mut A,
    b: &[f64],
    x: &mut [f64],
    params: &GmresParams,
    wk: &mut GmresWork,
) -> Result<GmresInfo, GmresError> {
    let n = b.len();
    let m = params.restart.max(1);
    wk.ensure(n, m);
    let bnorm = dot(b, b).sqrt();
    if bnorm == 0.0 {
        x.iter_mut().for_each(|v| *v = 0.0);
        return Ok(GmresInfo::default());
    }
    if !bnorm.is_finite() {
        return Err(GmresError::Breakdown { iterations: 0 });
    }
    // the relative tolerance the absolute one implies for this right-hand side (exactly
    // `params.tol` when `abs_tol` = 0)
    let tol = params.tol.max(params.abs_tol / bnorm);
    let hix = |i: usize, j: usize| i * m + j;
    let mut its = 0usize;
    let mut res;
    // a zero start (the Newton corrections' usual one) needs no operator call for r = b
    let mut x_zero = x.iter().all(|&v| v == 0.0);
    loop {
        // r = b − A x (into w; from a zero start r = b itself), whose scaled copy v_0 the
        // first iteration forms (`next`)
        let r_in = if x_zero { Unscaled::B } else { Unscaled::W };
        let beta = if x_zero {
            x_zero = false;
            pdot(b, b).sqrt()
        } else {
            op.apply(x, &mut wk.w);
            for i in 0..n {
                wk.w[i] = b[i] - wk.w[i];
            }
            pdot(&wk.w, &wk.w).sqrt()
        };
        res = beta / bnorm;
        if !res.is_finite() {
            return Err(GmresError::Breakdown { iterations: its });
        }
        if res <= tol {
            return Ok(GmresInfo {
                iterations: its,
                residual: res,
            });
        }
        if its >= params.max_iter {
            return Err(GmresError::NoConvergence {
                iterations: its,
                residual: res,
                tol,
            });
        }
        // v_k = s · (its unnormalised values) is formed by the operator inside its
        // preconditioner's pass over them: r at the cycle's start, then the last
        // Gram–Schmidt result w
        let mut next = (r_in, 1.0 / beta);
        wk.g.iter_mut().for_each(|v| *v = 0.0);
        wk.g[0] = beta;
        let mut k = 0usize;
        while k < m && its < params.max_iter {
            if op.stop_requested() {
                return Err(GmresError::Stopped { iterations: its });
            }
            match next {
                (Unscaled::B, s) => {
                    op.precondition_apply_scaled(b, s, &mut wk.v[k], &mut wk.z[k], &mut wk.w)
                }
                (Unscaled::W, s) => {
                    // the source is w; A z goes into the spare vector, which becomes w
                    op.precondition_apply_scaled(
                        &wk.w,
                        s,
                        &mut wk.v[k],
                        &mut wk.z[k],
                        &mut wk.w_next,
                    );
                    std::mem::swap(&mut wk.w, &mut wk.w_next);
                }
            }
            let hcol = &mut wk.hcol;
            let hk1 = orthogonalise(&mut wk.w, &wk.v, k, hcol);
            for i in 0..=k {
                wk.h[hix(i, k)] = hcol[i];
            }
            wk.h[hix(k + 1, k)] = hk1;
            if !wk.rotate_column(k, m) {
                return Err(GmresError::Breakdown { iterations: its });
            }
            its += 1;
            k += 1;
            res = wk.g[k].abs() / bnorm;
            if res <= tol || hk1 == 0.0 {
                break;
            }
            // v_{k+1} = w/h_{k+1,k} (h > 0 here: a non-finite one failed the rotation), formed
            // by the next iteration if there is one
            next = (Unscaled::W, 1.0 / hk1);
        }
        wk.correct(x, k, m);
        if res <= tol {
            // the recurrence's estimate; the true residual is checked at the loop head
            // only when another cycle is needed
            if res.is_finite() {
                return Ok(GmresInfo {
                    iterations: its,
                    residual: res,
                });
            }
            return Err(GmresError::Breakdown { iterations: its });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dense non-symmetric test operator with a Jacobi preconditioner.
    struct Dense {
        a: Vec<Vec<f64>>,
    }
    impl Operator for Dense {
        fn len(&self) -> usize {
            self.a.len()
        }
        fn apply(&mut self, x: &[f64], y: &mut [f64]) {
            for (i, row) in self.a.iter().enumerate() {
                y[i] = row.iter().zip(x).map(|(a, b)| a * b).sum();
            }
        }
        fn precondition(&mut self, r: &[f64], z: &mut [f64]) {
            for i in 0..r.len() {
                z[i] = r[i] / self.a[i][i];
            }
        }
    }

    #[test]
    fn gmres_solves_a_nonsymmetric_system_across_restarts() {
        let n = 60;
        let mut a = vec![vec![0.0; n]; n];
        for i in 0..n {
            a[i][i] = 4.0 + i as f64 * 0.01;
            if i + 1 < n {
                a[i][i + 1] = -1.3;
            }
            if i > 0 {
                a[i][i - 1] = -0.7;
            }
            a[i][(i * 7) % n] += 0.2;
        }
        let xs: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut op = Dense { a };
        let mut b = vec![0.0; n];
        op.apply(&xs, &mut b);
        let mut x = vec![0.0; n];
        let p = GmresParams {
            tol: 1e-12,
            abs_tol: 0.0,
            restart: 5,
            max_iter: 500,
        };
        let info = gmres_in_place(&mut op, &b, &mut x, &p, &mut GmresWork::default()).unwrap();
        assert!(info.iterations > 5, "restarted at least once: {info:?}");
        let err = x
            .iter()
            .zip(&xs)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-10, "error {err}");
        let p = GmresParams {
            tol: 1e-12,
            abs_tol: 0.0,
            restart: 5,
            max_iter: 3,
        };
        let mut x = vec![0.0; n];
        let e = gmres_in_place(&mut op, &b, &mut x, &p, &mut GmresWork::default()).unwrap_err();
        assert!(
            matches!(e, GmresError::NoConvergence { iterations: 3, .. }),
            "{e}"
        );
    }

    /// The absolute tolerance: the solve stops once the true residual is below it (before the
    /// relative test would), and a right-hand side already within it gives x = 0 with no
    /// iteration.
    #[test]
    fn gmres_absolute_tolerance_stops_at_the_residual_it_names() {
        let n = 50;
        let mut a = vec![vec![0.0; n]; n];
        for i in 0..n {
            a[i][i] = 2.5 + (i as f64 * 0.3).cos();
            if i + 1 < n {
                a[i][i + 1] = -1.1;
            }
            if i > 0 {
                a[i][i - 1] = -0.9;
            }
        }
        let mut op = Dense { a };
        let b: Vec<f64> = (0..n).map(|i| 1.0 + (i as f64 * 0.61).sin()).collect();
        let bnorm = dot(&b, &b).sqrt();
        let solve = |op: &mut Dense, abs_tol: f64| {
            let p = GmresParams {
                tol: 1e-12,
                abs_tol,
                restart: 40,
                max_iter: 500,
            };
            let mut x = vec![0.0; n];
            let info = gmres_in_place(op, &b, &mut x, &p, &mut GmresWork::default()).unwrap();
            (x, info)
        };
        let (_, strict) = solve(&mut op, 0.0);
        assert!(strict.residual <= 1e-12, "{strict:?}");
        let target = 1e-3 * bnorm;
        let (x_abs, loose) = solve(&mut op, target);
        assert!(
            loose.iterations < strict.iterations,
            "{loose:?} against {strict:?}"
        );
        let mut ax = vec![0.0; n];
        op.apply(&x_abs, &mut ax);
        let r: f64 = b
            .iter()
            .zip(&ax)
            .map(|(u, v)| (u - v).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            r <= target * (1.0 + 1e-9),
            "true residual {r:e} above {target:e}"
        );
        assert!(
            r > 1e-12 * bnorm,
            "it should not have solved to the relative tolerance"
        );
        let (x0, none) = solve(&mut op, 2.0 * bnorm);
        assert_eq!(none.iterations, 0);
        assert!(x0.iter().all(|&v| v == 0.0));
    }
}
