//! The two-field (energy, water) Newton matrix of the monolithic implicit step and its
//! point-block symmetric Gauss–Seidel preconditioner.
//!
//! Unknowns per element i: u_i = (δe_i/(C_i w_T,i), δW_i/w_W,i), the Newton corrections of the
//! enthalpy density and of the water content in units of their error weights; rows scaled the
//! same way, so the volume terms become the identity. With z_j = Ã_j u_j the element's local
//! 3 × 2 map from u_j to (δT_j, δφ_j, δ ln ĥ_j) (the linearised phase-change closure, water
//! retention, and the log of the half-conductance ĥ = a(T) 10^(F θ_ice/2) of the migration
//! zones and the ice impedance), the matrix is
//!
//! (J u)_i,T = u_i,T + s_i,T ( Σ_i,T z_i,T − Σ_{k ∈ row i} h_k z_col(k),T )
//! (J u)_i,W = u_i,W + s_i,W ( Σ_i,W z_i,W − Σ_k C_k z_col(k),W − R_i z_i,ĥ − Σ_k Q_k z_col(k),ĥ )
//!
//! with h_k [W/K] and C_k [m²/s] the heat and water conductances of CSR entry k, Q_k [m³/s] its
//! water flow into row i (a flow Q_ij = C_ij (φ_j − φ_i) with C_ij ∝ ĥ_i ĥ_j has
//! δQ_ij = C_ij (δφ_j − δφ_i) + Q_ij (δ ln ĥ_i + δ ln ĥ_j)), Σ_i = (Σ_k h_k + h_plate,i,
//! Σ_k C_k + C_ib) the row sums plus the plate conductances (heat, and water for an open plate),
//! R_i = Σ_k Q_k + Q_ib the net inflow, and s_i the
//! row scales (γ/(V_i C_i w_T,i), γ/(V_i w_W,i)). Each field's coupling is a weighted graph
//! Laplacian; the fields meet inside the element blocks and through the Q_k ĥ terms.
//!
//! Preconditioner: symmetric Gauss–Seidel on the 2 × 2 blocks of the matrix without its Q ĥ
//! terms (R_i has either sign and can make a diagonal block singular), M = (D + L) D⁻¹ (D + U),
//! D_i = I + diag(s_i) M_i, M_i = (Σ_i,T Ã_i,T ; Σ_i,W Ã_i,W); rows sorted by column, so each
//! sweep stops at the diagonal. The sweeps run on two contiguous domains of rows,
//! [0, mid) and [mid, n), each ignoring its couplings to the other (block Jacobi between two
//! Gauss–Seidel domains; on the paper packing, whose elements are numbered roughly by
//! height, 1.1 % of the contacts cross the middle). The two domains, and the two halves of
//! the operator's rows, run on two threads when rayon has them; the arithmetic is the same
//! on one thread, so the result does not depend on the thread count.

use super::amg::Amg;
use super::bsr2::{Bsr2, Mat2, inv2, mul2};
use super::gmres::{Operator, scale_into};
use super::team::{self, SharedMut, halves};

/// 3 × 2 matrix, row-major [a00, a01, a10, a11, a20, a21] (an element's local map Ã).
pub type Mat32 = [f64; 6];

#[inline]
fn mul32(a: &Mat32, x: [f64; 2]) -> [f64; 3] {
    [
        a[0] * x[0] + a[1] * x[1],
        a[2] * x[0] + a[3] * x[1],
        a[4] * x[0] + a[5] * x[1],
    ]
}

/// The block matrix (see the module doc) over a CSR graph it borrows.
#[derive(Clone, Debug, Default)]
pub struct BlockSystem {
    /// Per CSR entry: heat conductance h_k [W/K], water conductance C_k [m²/s] (in head units:
    /// flow per metre of head) and the water flow Q_k into the row's element [m³/s].
    pub coef: Vec<[f64; 3]>,
    /// Plate conductance of each element's heat row [W/K].
    pub plate: Vec<f64>,
    /// Per element: the open plates' water conductance C_ib [m²/s] and inflow Q_ib [m³/s]
    /// (a neighbour at a fixed head with ĥ_b = 1: δQ_ib = −C_ib δφ_i + Q_ib δ ln ĥ_i, added to
    /// the row's Σ_W and R_i); empty for a closed system.
    pub plate_water: Vec<[f64; 2]>,
    /// Row scales s_i.
    pub scale: Vec<[f64; 2]>,
    /// Local maps Ã_i (rows δT, δφ, δ ln ĥ per unit of u_i).
    pub amap: Vec<Mat32>,
    dblk: Vec<Mat2>,
    dinv: Vec<Mat2>,
    z: Vec<[f64; 3]>,
    rsum: Vec<[f64; 3]>,
    /// First row of the second domain (see the module doc).
    mid: usize,
    /// Per row, the CSR entries each Gauss–Seidel sweep visits: forward [r[0], r[1]) (the
    /// columns below the row inside its domain), backward [r[1], r[2]) (above the row, inside
    /// its domain); filled from the graph on the first [`BlockSystem::factor`].
    sweep_ranges: Vec<[u32; 3]>,
    /// Per CSR entry, the preconditioner's scaled coupling (s_i,T h_k, s_i,W C_k) in single
    /// precision (half the bytes the sweeps stream; filled by [`BlockSystem::factor`]).
    pcoef: Vec<[f32; 2]>,
}

/// The CSR graph a [`BlockSystem`] acts on (rows sorted by column, no diagonal entries).
#[derive(Clone, Copy, Debug)]
pub struct Graph<'a> {
    /// Row pointers (n + 1).
    pub row_ptr: &'a [u32],
    /// Column of each entry.
    pub col: &'a [u32],
}

/// Smallest system split into two domains (below it one Gauss–Seidel domain, one thread).
pub const SPLIT_MIN_ROWS: usize = 4096;

impl BlockSystem {
    /// A system for the `n` rows of a CSR graph with row pointers `row_ptr` (all coefficients
    /// zero); the domains split at the row that halves the entries (none below
    /// [`SPLIT_MIN_ROWS`] rows).
    pub fn new(row_ptr: &[u32]) -> Self {
        let n = row_ptr.len() - 1;
        let nnz = row_ptr[n] as usize;
        let mid = if n >= SPLIT_MIN_ROWS {
            row_ptr.partition_point(|&p| (p as usize) < nnz / 2).min(n)
        } else {
            n
        };
        BlockSystem {
            mid,
            coef: vec![[0.0; 3]; nnz],
            plate: vec![0.0; n],
            plate_water: Vec::new(),
            scale: vec![[0.0; 2]; n],
            amap: vec![[0.0; 6]; n],
            dblk: vec![[1.0, 0.0, 0.0, 1.0]; n],
            dinv: vec![[1.0, 0.0, 0.0, 1.0]; n],
            z: vec![[0.0; 3]; n],
            rsum: vec![[0.0; 3]; n],
            sweep_ranges: Vec::new(),
            pcoef: vec![[0.0; 2]; nnz],
        }
    }

    /// First row of the second Gauss–Seidel domain (the rows split there; `n` if one domain).
    pub fn mid(&self) -> usize {
        self.mid
    }

    /// Computes the row sums and the inverse diagonal blocks; call after filling the fields and
    /// before [`BlockOperator`] use.
    pub fn factor(&mut self, g: &Graph) {
        let n = self.plate.len();
        if self.sweep_ranges.len() != n {
            let mid = self.mid;
            self.sweep_ranges = (0..n)
                .map(|i| {
                    let (a, b) = (g.row_ptr[i] as usize, g.row_ptr[i + 1] as usize);
                    let cols = &g.col[a..b];
                    let first_at_least = |c: usize| a + cols.partition_point(|&j| (j as usize) < c);
                    let diag = a + cols.partition_point(|&j| (j as usize) <= i);
                    let (f0, b1) = if i < mid {
                        (a, first_at_least(mid))
                    } else {
                        (first_at_least(mid), b)
                    };
                    [f0 as u32, diag as u32, b1 as u32]
                })
                .collect();
        }
        let (rsum, dblk, dinv, pcoef) = (
            SharedMut::new(&mut self.rsum),
            SharedMut::new(&mut self.dblk),
            SharedMut::new(&mut self.dinv),
            SharedMut::new(&mut self.pcoef),
        );
        let (plate, coef, amap, scale) = (&self.plate, &self.coef, &self.amap, &self.scale);
        let pw = &self.plate_water;
        halves(n, self.mid, |r| {
            let k0 = g.row_ptr[r.start] as usize;
            let k1 = g.row_ptr[r.end] as usize;
            // SAFETY: the half this call was handed (its rows and their entries)
            let (rsum, dblk, dinv, pcoef) = unsafe {
                (
                    rsum.chunk(r.clone()),
                    dblk.chunk(r.clone()),
                    dinv.chunk(r.clone()),
                    pcoef.chunk(k0..k1),
                )
            };
            for (k, i) in r.enumerate() {
                let sc = scale[i];
                let mut s = match pw.get(i) {
                    Some(p) => [plate[i], p[0], p[1]],
                    None => [plate[i], 0.0, 0.0],
                };
                let (a0, a1) = (g.row_ptr[i] as usize, g.row_ptr[i + 1] as usize);
                // the row's entries as slices: one bounds check per row, not per entry
                for (c, pc) in coef[a0..a1].iter().zip(&mut pcoef[a0 - k0..a1 - k0]) {
                    s[0] += c[0];
                    s[1] += c[1];
                    s[2] += c[2];
                    *pc = [(sc[0] * c[0]) as f32, (sc[1] * c[1]) as f32];
                }
                rsum[k] = s;
                let a = &amap[i];
                let r0 = sc[0] * s[0];
                let r1 = sc[1] * s[1];
                // the preconditioner's diagonal block leaves out the −R_i Ã_i,ĥ term: R_i (the
                // net inflow) has either sign and can make the block singular (seen as FGMRES
                // blowing up to 1e60 on the paper scene with k_ph = ∞); the operator keeps it
                let d = [1.0 + r0 * a[0], r0 * a[1], r1 * a[2], 1.0 + r1 * a[3]];
                dblk[k] = d;
                dinv[k] = inv2(&d);
            }
        });
    }
}

impl BlockSystem {
    /// Writes the preconditioner's matrix (the Newton matrix without its Q ĥ terms, see the
    /// module doc) in explicit 2 × 2 block-CSR form into `m` (on the same graph; call after
    /// [`BlockSystem::factor`]): diagonal blocks D_i, and for entry k (row i, column j)
    /// B_k = −diag(s_i) (h_k Ã_j,T ; C_k Ã_j,W).
    pub fn to_bsr(&self, g: &Graph, m: &mut Bsr2) {
        let n = self.plate.len();
        m.diag.copy_from_slice(&self.dblk);
        for i in 0..n {
            let sc = self.scale[i];
            for k in g.row_ptr[i] as usize..g.row_ptr[i + 1] as usize {
                let a = &self.amap[g.col[k] as usize];
                let c = self.coef[k];
                m.off[k] = [
                    (-sc[0] * c[0] * a[0]) as f32,
                    (-sc[0] * c[0] * a[1]) as f32,
                    (-sc[1] * c[1] * a[2]) as f32,
                    (-sc[1] * c[1] * a[3]) as f32,
                ];
            }
        }
    }
}

/// a += (s_T h_k z_T, s_W C_k z_W): the preconditioner's scaled off-diagonal coupling of one CSR
/// entry (without its Q ĥ term, see the module doc).
#[inline]
fn add_coupling(a: &mut [f64; 2], c: &[f32; 2], z: &[f64; 3]) {
    a[0] += f64::from(c[0]) * z[0];
    a[1] += f64::from(c[1]) * z[1];
}

/// A [`BlockSystem`] on its graph, as a GMRES [`Operator`] on flat vectors (u_i at 2i, 2i + 1).
pub struct BlockOperator<'a> {
    /// The matrix.
    pub sys: &'a mut BlockSystem,
    /// Its graph.
    pub graph: Graph<'a>,
    /// The AMG preconditioner (its fine level filled by [`BlockSystem::to_bsr`] and updated);
    /// `None`: block symmetric Gauss–Seidel.
    pub amg: Option<&'a mut Amg>,
    /// A stop flag read before every FGMRES iteration ([`Operator::stop_requested`]); `None`:
    /// none.
    pub stop: Option<&'a std::sync::atomic::AtomicBool>,
}

impl BlockOperator<'_> {
    /// y = u + s ⊙ (the coupling rows) with z = Ã x already in `sys.z` (the second half of
    /// [`Operator::apply`]).
    fn apply_rows(&mut self, x: &[f64], y: &mut [f64]) {
        let s = &*self.sys;
        let g = &self.graph;
        let mid = s.mid;
        let (z, rsum, coef, scale) = (&s.z, &s.rsum, &s.coef, &s.scale);
        let rows = |y: &mut [f64], lo: usize| {
            for r in 0..y.len() / 2 {
                let i = lo + r;
                let zi = z[i];
                let rs = rsum[i];
                let mut a = [rs[0] * zi[0], rs[1] * zi[1] - rs[2] * zi[2]];
                let (k0, k1) = (g.row_ptr[i] as usize, g.row_ptr[i + 1] as usize);
                // the row's entries as slices: one bounds check per row, not three per entry
                for (&j, c) in g.col[k0..k1].iter().zip(&coef[k0..k1]) {
                    let zj = z[j as usize];
                    a[0] -= c[0] * zj[0];
                    a[1] -= c[1] * zj[1] + c[2] * zj[2];
                }
                let sc = scale[i];
                y[2 * r] = x[2 * i] + sc[0] * a[0];
                y[2 * r + 1] = x[2 * i + 1] + sc[1] * a[1];
            }
        };
        let (y0, y1) = y.split_at_mut(2 * mid);
        team::join(|| rows(y0, 0), || rows(y1, mid));
    }
}

impl Operator for BlockOperator<'_> {
    fn len(&self) -> usize {
        2 * self.sys.plate.len()
    }

    fn stop_requested(&self) -> bool {
        self.stop
            .is_some_and(|f| f.load(std::sync::atomic::Ordering::Relaxed))
    }

    fn apply(&mut self, x: &[f64], y: &mut [f64]) {
        let s = &mut *self.sys;
        let mid = s.mid;
        let amap = &s.amap;
        let (z0, z1) = s.z.split_at_mut(mid);
        let local = |z: &mut [[f64; 3]], lo: usize| {
            for (k, zk) in z.iter_mut().enumerate() {
                let j = lo + k;
                *zk = mul32(&amap[j], [x[2 * j], x[2 * j + 1]]);
            }
        };
        team::join(|| local(z0, 0), || local(z1, mid));
        self.apply_rows(x, y);
    }

    fn precondition_apply(&mut self, r: &[f64], out: &mut [f64], y: &mut [f64]) {
        self.precondition(r, out);
        if self.amg.is_some() {
            self.apply(out, y);
        } else {
            // the Gauss–Seidel sweeps leave z_i = Ã_i out_i in every row
            self.apply_rows(out, y);
        }
    }

    fn precondition_apply_scaled(
        &mut self,
        src: &[f64],
        sc: f64,
        v: &mut [f64],
        out: &mut [f64],
        y: &mut [f64],
    ) {
        if self.amg.is_some() {
            scale_into(src, sc, v);
            self.precondition_apply(v, out, y);
        } else {
            // the forward sweep forms v row by row as it reads it
            self.sweeps(src, sc, Some(v), out);
            self.apply_rows(out, y);
        }
    }

    fn precondition(&mut self, r: &[f64], out: &mut [f64]) {
        if let Some(amg) = self.amg.as_deref_mut() {
            amg.apply(r, out);
            return;
        }
        // r · 1 is r itself, bit for bit
        self.sweeps(r, 1.0, None, out);
    }
}

impl BlockOperator<'_> {
    /// The block symmetric Gauss–Seidel sweeps on r = sc · src (see the module doc), into
    /// `out`; with `v`, the forward sweep also stores r there (v_i = src_i sc).
    fn sweeps(&mut self, src: &[f64], sc: f64, v: Option<&mut [f64]>, out: &mut [f64]) {
        let s = &mut *self.sys;
        let g = &self.graph;
        let (n, mid) = (s.plate.len(), s.mid);
        let (pc, dinv, amap) = (&s.pcoef, &s.dinv, &s.amap);
        let ranges = &s.sweep_ranges;
        // one Gauss–Seidel domain, rows [lo, hi): `out` and `z` hold its rows only
        let sweep = |lo: usize,
                     hi: usize,
                     out: &mut [f64],
                     z: &mut [[f64; 3]],
                     mut v: Option<&mut [f64]>| {
            // forward: y_i = D_i⁻¹ (r_i + s_i ⊙ Σ_{lo≤j<i} c ⊙ z_j), z_i = Ã_i y_i
            for i in lo..hi {
                let mut a = [0.0, 0.0];
                let rg = ranges[i];
                let (k0, k1) = (rg[0] as usize, rg[1] as usize);
                for (c, &j) in pc[k0..k1].iter().zip(&g.col[k0..k1]) {
                    add_coupling(&mut a, c, &z[j as usize - lo]);
                }
                let r = [src[2 * i] * sc, src[2 * i + 1] * sc];
                if let Some(v) = v.as_deref_mut() {
                    v[2 * (i - lo)] = r[0];
                    v[2 * (i - lo) + 1] = r[1];
                }
                let y = mul2(&dinv[i], [r[0] + a[0], r[1] + a[1]]);
                out[2 * (i - lo)] = y[0];
                out[2 * (i - lo) + 1] = y[1];
                z[i - lo] = mul32(&amap[i], y);
            }
            // backward: x_i = y_i + D_i⁻¹ (s_i ⊙ Σ_{i<j<hi} c ⊙ z_j), z_i = Ã_i x_i (the row's
            // entries summed from its end)
            for i in (lo..hi).rev() {
                let mut a = [0.0, 0.0];
                let rg = ranges[i];
                let (k1, k2) = (rg[1] as usize, rg[2] as usize);
                for (c, &j) in pc[k1..k2].iter().zip(&g.col[k1..k2]).rev() {
                    add_coupling(&mut a, c, &z[j as usize - lo]);
                }
                let d = mul2(&dinv[i], a);
                let (o0, o1) = (2 * (i - lo), 2 * (i - lo) + 1);
                let x = [out[o0] + d[0], out[o1] + d[1]];
                out[o0] = x[0];
                out[o1] = x[1];
                z[i - lo] = mul32(&amap[i], x);
            }
        };
        let (out0, out1) = out.split_at_mut(2 * mid);
        let (z0, z1) = s.z.split_at_mut(mid);
        let (v0, v1) = match v {
            Some(v) => {
                let (a, b) = v.split_at_mut(2 * mid);
                (Some(a), Some(b))
            }
            None => (None, None),
        };
        team::join(
            || sweep(0, mid, out0, z0, v0),
            || sweep(mid, n, out1, z1, v1),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::gmres::{GmresParams, GmresWork, gmres_in_place};

    /// A pseudo-random value in [0, 1) from an integer (a hash, so that the tests need no
    /// generator).
    fn u(k: u64) -> f64 {
        let mut x = k.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03;
        x ^= x >> 29;
        x = x.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        x ^= x >> 32;
        (x >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The 6-neighbour graph of an nx × ny × nz lattice (rows sorted by column) and a
    /// system on it with symmetric conductances, water flows of either sign and plates under
    /// the bottom layer: 16 × 16 × 20 = 5,120 rows, so two Gauss–Seidel domains.
    fn lattice_system() -> (Vec<u32>, Vec<u32>, BlockSystem) {
        let (nx, ny, nz) = (16usize, 16usize, 20usize);
        let id = |x: usize, y: usize, z: usize| (z * ny + y) * nx + x;
        let n = nx * ny * nz;
        let (mut row_ptr, mut col) = (vec![0u32], Vec::new());
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    let mut nb = Vec::new();
                    if z > 0 {
                        nb.push(id(x, y, z - 1));
                    }
                    if y > 0 {
                        nb.push(id(x, y - 1, z));
                    }
                    if x > 0 {
                        nb.push(id(x - 1, y, z));
                    }
                    if x + 1 < nx {
                        nb.push(id(x + 1, y, z));
                    }
                    if y + 1 < ny {
                        nb.push(id(x, y + 1, z));
                    }
                    if z + 1 < nz {
                        nb.push(id(x, y, z + 1));
                    }
                    col.extend(nb.iter().map(|&j| j as u32));
                    row_ptr.push(col.len() as u32);
                }
            }
        }
        let mut sys = BlockSystem::new(&row_ptr);
        assert!(sys.mid() > 0 && sys.mid() < n, "two domains");
        for i in 0..n {
            for k in row_ptr[i] as usize..row_ptr[i + 1] as usize {
                let j = col[k] as usize;
                let key = (i.min(j) * n + i.max(j)) as u64;
                let q = 0.02 * (u(3 * key + 2) - 0.5);
                sys.coef[k] = [
                    0.5 + u(3 * key),
                    0.1 + 0.2 * u(3 * key + 1),
                    if i < j { q } else { -q },
                ];
            }
            sys.plate[i] = if i < nx * ny { 0.8 } else { 0.0 };
            let k = 10 * i as u64 + 7 * n as u64;
            sys.scale[i] = [0.2 + 0.3 * u(k), 0.1 + 0.4 * u(k + 1)];
            sys.amap[i] = [
                0.5 + u(k + 2),
                0.1 * u(k + 3),
                0.05 * u(k + 4),
                0.8 + 0.4 * u(k + 5),
                0.01 * u(k + 6),
                0.02 * u(k + 7),
            ];
        }
        sys.factor(&Graph {
            row_ptr: &row_ptr,
            col: &col,
        });
        (row_ptr, col, sys)
    }

    /// The system as an FGMRES operator preconditioned by block SGS.
    fn sgs_operator<'a>(
        row_ptr: &'a [u32],
        col: &'a [u32],
        sys: &'a mut BlockSystem,
    ) -> BlockOperator<'a> {
        BlockOperator {
            sys,
            graph: Graph { row_ptr, col },
            amg: None,
            stop: None,
        }
    }

    #[test]
    fn the_fused_scaling_has_the_bits_of_scaling_first() {
        let (row_ptr, col, mut sys) = lattice_system();
        let n2 = 2 * sys.plate.len();
        let src: Vec<f64> = (0..n2).map(|i| u(i as u64 + 99) - 0.3).collect();
        let s = 1.0 / src.iter().map(|x| x * x).sum::<f64>().sqrt();
        let mut op = sgs_operator(&row_ptr, &col, &mut sys);
        let (mut v1, mut z1, mut y1) = (vec![0.0; n2], vec![0.0; n2], vec![0.0; n2]);
        scale_into(&src, s, &mut v1);
        op.precondition_apply(&v1, &mut z1, &mut y1);
        let (mut v2, mut z2, mut y2) = (vec![9.0; n2], vec![0.0; n2], vec![0.0; n2]);
        op.precondition_apply_scaled(&src, s, &mut v2, &mut z2, &mut y2);
        let bits = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
        assert!(bits(&v1, &v2), "v = s src, formed in the sweep");
        assert!(bits(&z1, &z2), "the preconditioned vector");
        assert!(bits(&y1, &y2), "A z");
        // the preconditioner does something: z is not v
        assert!(z1.iter().zip(&v1).any(|(a, b)| (a - b).abs() > 1e-3));
    }

    #[test]
    fn fgmres_on_the_block_system_reaches_the_true_residual_it_reports() {
        let (row_ptr, col, mut sys) = lattice_system();
        let n2 = 2 * sys.plate.len();
        let mut op = sgs_operator(&row_ptr, &col, &mut sys);
        let b: Vec<f64> = (0..n2).map(|i| (i as f64 * 0.013).sin() + 0.1).collect();
        let mut x = vec![0.0; n2];
        let p = GmresParams {
            tol: 1e-10,
            abs_tol: 0.0,
            restart: 4,
            max_iter: 400,
        };
        let info = gmres_in_place(&mut op, &b, &mut x, &p, &mut GmresWork::default()).unwrap();
        assert!(info.iterations > 4, "restarted at least once: {info:?}");
        let mut ax = vec![0.0; n2];
        op.apply(&x, &mut ax);
        let (mut r2, mut b2) = (0.0, 0.0);
        for i in 0..n2 {
            r2 += (b[i] - ax[i]).powi(2);
            b2 += b[i] * b[i];
        }
        let rel = (r2 / b2).sqrt();
        assert!(rel <= 1e-10, "true relative residual {rel:e} ({info:?})");
        // the recurrence's residual is the true one only if every Arnoldi vector v_k is the
        // normalised w (A Z_k = V_{k+1} H_k); one scaled by 1.01 puts them 35 % apart
        assert!(
            (rel - info.residual).abs() <= 1e-4 * rel,
            "the recurrence's residual {:e} against the true {rel:e}",
            info.residual
        );
    }
}
