//! The two-field (energy, water) Newton matrix of the monolithic implicit step and its
//! point-block symmetric Gauss–Seidel preconditioner.
//!
//! Unknowns per element i: u_i = (δe_i/(C_i w_T,i), δW_i/w_W,i), the Newton corrections of the
//! enthalpy density and of the water content in units of their error weights; rows scaled the
//! same way, so the volume terms become the identity. The matrix is
//!
//! (J u)_i = u_i + s_i ⊙ ( Σ_i ⊙ z_i − Σ_{k ∈ row i} c_k ⊙ z_col(k) ),  z_j = Ã_j u_j,
//!
//! with Ã_j the element's local 2 × 2 map from u_j to (δT_j, δφ_j) (the linearised phase-change
//! closure and water retention), c_k = (h_k, C_k) the heat [W/K] and water [m²/s] conductances of
//! CSR entry k, Σ_i = (Σ_k h_k + h_plate,i, Σ_k C_k) their row sums plus the plate conductance,
//! and s_i the row scales (γ/(V_i C_i w_T,i), γ/(V_i w_W,i)). Each field's coupling is a weighted graph
//! Laplacian; the fields meet only inside the 2 × 2 blocks.
//!
//! Preconditioner: symmetric Gauss–Seidel on the 2 × 2 blocks, M = (D + L) D⁻¹ (D + U),
//! D_i = I + diag(s_i) diag(Σ_i) Ã_i; rows sorted by column, so each sweep stops at the
//! diagonal.

use super::gmres::Operator;

/// 2 × 2 matrix, row-major [a00, a01, a10, a11].
pub type Mat2 = [f64; 4];

#[inline]
fn mul2(a: &Mat2, x: [f64; 2]) -> [f64; 2] {
    [a[0] * x[0] + a[1] * x[1], a[2] * x[0] + a[3] * x[1]]
}

#[inline]
fn inv2(a: &Mat2) -> Mat2 {
    let det = a[0] * a[3] - a[1] * a[2];
    let r = 1.0 / det;
    [a[3] * r, -a[1] * r, -a[2] * r, a[0] * r]
}

/// The block matrix (see the module doc) over a CSR graph it borrows.
#[derive(Clone, Debug, Default)]
pub struct BlockSystem {
    /// Conductances (heat [W/K], water [m²/s]) of each CSR entry.
    pub coef: Vec<[f64; 2]>,
    /// Plate conductance of each element's heat row [W/K].
    pub plate: Vec<f64>,
    /// Row scales s_i.
    pub scale: Vec<[f64; 2]>,
    /// Local maps Ã_i.
    pub amap: Vec<Mat2>,
    dinv: Vec<Mat2>,
    z: Vec<[f64; 2]>,
    rsum: Vec<[f64; 2]>,
}

/// The CSR graph a [`BlockSystem`] acts on (rows sorted by column, no diagonal entries).
#[derive(Clone, Copy, Debug)]
pub struct Graph<'a> {
    /// Row pointers (n + 1).
    pub row_ptr: &'a [u32],
    /// Column of each entry.
    pub col: &'a [u32],
}

impl BlockSystem {
    /// A system for `n` elements and `nnz` CSR entries (all zero).
    pub fn new(n: usize, nnz: usize) -> Self {
        BlockSystem {
            coef: vec![[0.0; 2]; nnz],
            plate: vec![0.0; n],
            scale: vec![[0.0; 2]; n],
            amap: vec![[0.0; 4]; n],
            dinv: vec![[1.0, 0.0, 0.0, 1.0]; n],
            z: vec![[0.0; 2]; n],
            rsum: vec![[0.0; 2]; n],
        }
    }

    /// Computes the row sums and the inverse diagonal blocks; call after filling the fields and
    /// before [`BlockOperator`] use.
    pub fn factor(&mut self, g: &Graph) {
        let n = self.plate.len();
        for i in 0..n {
            let mut s = [self.plate[i], 0.0];
            for k in g.row_ptr[i] as usize..g.row_ptr[i + 1] as usize {
                s[0] += self.coef[k][0];
                s[1] += self.coef[k][1];
            }
            self.rsum[i] = s;
            let (a, sc) = (&self.amap[i], self.scale[i]);
            let r0 = sc[0] * s[0];
            let r1 = sc[1] * s[1];
            let d = [1.0 + r0 * a[0], r0 * a[1], r1 * a[2], 1.0 + r1 * a[3]];
            self.dinv[i] = inv2(&d);
        }
    }
}

/// A [`BlockSystem`] on its graph, as a GMRES [`Operator`] on flat vectors (u_i at 2i, 2i + 1).
pub struct BlockOperator<'a> {
    /// The matrix.
    pub sys: &'a mut BlockSystem,
    /// Its graph.
    pub graph: Graph<'a>,
}

impl Operator for BlockOperator<'_> {
    fn len(&self) -> usize {
        2 * self.sys.plate.len()
    }

    fn apply(&mut self, x: &[f64], y: &mut [f64]) {
        let s = &mut *self.sys;
        let g = &self.graph;
        let n = s.plate.len();
        for j in 0..n {
            s.z[j] = mul2(&s.amap[j], [x[2 * j], x[2 * j + 1]]);
        }
        for i in 0..n {
            let zi = s.z[i];
            let rs = s.rsum[i];
            let mut a = [rs[0] * zi[0], rs[1] * zi[1]];
            for k in g.row_ptr[i] as usize..g.row_ptr[i + 1] as usize {
                let zj = s.z[g.col[k] as usize];
                let c = s.coef[k];
                a[0] -= c[0] * zj[0];
                a[1] -= c[1] * zj[1];
            }
            let sc = s.scale[i];
            y[2 * i] = x[2 * i] + sc[0] * a[0];
            y[2 * i + 1] = x[2 * i + 1] + sc[1] * a[1];
        }
    }

    fn precondition(&mut self, r: &[f64], out: &mut [f64]) {
        let s = &mut *self.sys;
        let g = &self.graph;
        let n = s.plate.len();
        // forward: y_i = D_i⁻¹ (r_i + s_i ⊙ Σ_{j<i} c ⊙ z_j), z_i = Ã_i y_i
        for i in 0..n {
            let mut a = [0.0, 0.0];
            for k in g.row_ptr[i] as usize..g.row_ptr[i + 1] as usize {
                let j = g.col[k] as usize;
                if j >= i {
                    break;
                }
                let zj = s.z[j];
                let c = s.coef[k];
                a[0] += c[0] * zj[0];
                a[1] += c[1] * zj[1];
            }
            let sc = s.scale[i];
            let y = mul2(
                &s.dinv[i],
                [r[2 * i] + sc[0] * a[0], r[2 * i + 1] + sc[1] * a[1]],
            );
            out[2 * i] = y[0];
            out[2 * i + 1] = y[1];
            s.z[i] = mul2(&s.amap[i], y);
        }
        // backward: x_i = y_i + D_i⁻¹ (s_i ⊙ Σ_{j>i} c ⊙ z_j), z_i = Ã_i x_i
        for i in (0..n).rev() {
            let mut a = [0.0, 0.0];
            for k in (g.row_ptr[i] as usize..g.row_ptr[i + 1] as usize).rev() {
                let j = g.col[k] as usize;
                if j <= i {
                    break;
                }
                let zj = s.z[j];
                let c = s.coef[k];
                a[0] += c[0] * zj[0];
                a[1] += c[1] * zj[1];
            }
            let sc = s.scale[i];
            let d = mul2(&s.dinv[i], [sc[0] * a[0], sc[1] * a[1]]);
            let x = [out[2 * i] + d[0], out[2 * i + 1] + d[1]];
            out[2 * i] = x[0];
            out[2 * i + 1] = x[1];
            s.z[i] = mul2(&s.amap[i], x);
        }
    }
}
