//! The 2 × 2 block-CSR matrix of the monolithic implicit step's preconditioner ([`super::amg`]):
//! single-precision off-diagonal blocks, double-precision diagonal blocks with their inverses,
//! and the block Gauss–Seidel sweeps the V-cycle smooths with.

/// 2 × 2 matrix, row-major [a00, a01, a10, a11].
pub type Mat2 = [f64; 4];

/// y = A x for a 2 × 2 block.
#[inline]
pub(crate) fn mul2(a: &Mat2, x: [f64; 2]) -> [f64; 2] {
    [a[0] * x[0] + a[1] * x[1], a[2] * x[0] + a[3] * x[1]]
}

/// The inverse of a 2 × 2 block.
#[inline]
pub(crate) fn inv2(a: &Mat2) -> Mat2 {
    let det = a[0] * a[3] - a[1] * a[2];
    let r = 1.0 / det;
    [a[3] * r, -a[1] * r, -a[2] * r, a[0] * r]
}

/// A 2 × 2 block in single precision.
pub type Mat2f = [f32; 4];

#[inline]
pub(super) fn mul2f(a: &Mat2f, x: [f64; 2]) -> [f64; 2] {
    [
        a[0] as f64 * x[0] + a[1] as f64 * x[1],
        a[2] as f64 * x[0] + a[3] as f64 * x[1],
    ]
}

#[inline]
pub(super) fn add2f(a: &mut Mat2f, b: &Mat2f) {
    for k in 0..4 {
        a[k] += b[k];
    }
}

#[inline]
pub(super) fn add2m(a: &mut Mat2, b: &Mat2f) {
    for k in 0..4 {
        a[k] += b[k] as f64;
    }
}

#[inline]
pub(super) fn add2(a: &mut Mat2, b: &Mat2) {
    for k in 0..4 {
        a[k] += b[k];
    }
}

/// A square matrix of 2 × 2 blocks in CSR form: off-diagonal blocks per entry (columns sorted,
/// no diagonal entries) and the diagonal blocks apart.
#[derive(Clone, Debug, Default)]
pub struct Bsr2 {
    /// Row pointers (n + 1).
    pub row_ptr: Vec<u32>,
    /// Column of each off-diagonal entry.
    pub col: Vec<u32>,
    /// Off-diagonal blocks, in single precision (a preconditioner's matrix: half the memory
    /// traffic of its sweeps).
    pub off: Vec<Mat2f>,
    /// Diagonal blocks.
    pub diag: Vec<Mat2>,
    dinv: Vec<Mat2>,
}

impl Bsr2 {
    /// Block rows.
    pub fn n(&self) -> usize {
        self.diag.len()
    }

    /// A zero matrix on a graph.
    pub fn on_graph(row_ptr: Vec<u32>, col: Vec<u32>) -> Self {
        let n = row_ptr.len() - 1;
        let nnz = col.len();
        Bsr2 {
            row_ptr,
            col,
            off: vec![[0.0f32; 4]; nnz],
            diag: vec![[0.0; 4]; n],
            dinv: vec![[0.0; 4]; n],
        }
    }

    /// Inverts the diagonal blocks (after the values change).
    pub fn factor_diagonal(&mut self) {
        for (d, a) in self.dinv.iter_mut().zip(&self.diag) {
            *d = inv2(a);
        }
    }

    #[inline]
    fn xi(x: &[f64], i: usize) -> [f64; 2] {
        [x[2 * i], x[2 * i + 1]]
    }

    /// y = A x.
    pub fn matvec(&self, x: &[f64], y: &mut [f64]) {
        for i in 0..self.n() {
            let mut a = mul2(&self.diag[i], Self::xi(x, i));
            for k in self.row_ptr[i] as usize..self.row_ptr[i + 1] as usize {
                let b = mul2f(&self.off[k], Self::xi(x, self.col[k] as usize));
                a[0] += b[0];
                a[1] += b[1];
            }
            y[2 * i] = a[0];
            y[2 * i + 1] = a[1];
        }
    }

    /// Solves (D + L) x = r (a forward Gauss–Seidel sweep from x = 0).
    pub(super) fn forward_from_zero(&self, r: &[f64], x: &mut [f64]) {
        for i in 0..self.n() {
            let mut a = Self::xi(r, i);
            for k in self.row_ptr[i] as usize..self.row_ptr[i + 1] as usize {
                let j = self.col[k] as usize;
                if j >= i {
                    break;
                }
                let b = mul2f(&self.off[k], Self::xi(x, j));
                a[0] -= b[0];
                a[1] -= b[1];
            }
            let y = mul2(&self.dinv[i], a);
            x[2 * i] = y[0];
            x[2 * i + 1] = y[1];
        }
    }

    /// res = r − A x for an x with (D + L) x = r, i.e. res = −U x.
    pub(super) fn upper_residual(&self, x: &[f64], res: &mut [f64]) {
        for i in 0..self.n() {
            let mut a = [0.0, 0.0];
            for k in (self.row_ptr[i] as usize..self.row_ptr[i + 1] as usize).rev() {
                let j = self.col[k] as usize;
                if j <= i {
                    break;
                }
                let b = mul2f(&self.off[k], Self::xi(x, j));
                a[0] -= b[0];
                a[1] -= b[1];
            }
            res[2 * i] = a[0];
            res[2 * i + 1] = a[1];
        }
    }

    /// One backward Gauss–Seidel sweep on A x = r, in place:
    /// x_i ← D_i⁻¹ (r_i − Σ_{j ≠ i} A_ij x_j), i = n − 1, …, 0.
    pub(super) fn backward_sweep(&self, r: &[f64], x: &mut [f64]) {
        for i in (0..self.n()).rev() {
            let mut a = Self::xi(r, i);
            for k in self.row_ptr[i] as usize..self.row_ptr[i + 1] as usize {
                let b = mul2f(&self.off[k], Self::xi(x, self.col[k] as usize));
                a[0] -= b[0];
                a[1] -= b[1];
            }
            let y = mul2(&self.dinv[i], a);
            x[2 * i] = y[0];
            x[2 * i + 1] = y[1];
        }
    }
}
