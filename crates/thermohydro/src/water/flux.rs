//! The pair terms of water migration (MODEL §6) and the passes over the contact network that
//! every scheme calls: the conductance C_ij = K_s ĥ_i ĥ_j G_ij of a pair, its flux
//! Q_ij = C_ij (φ_j − φ_i) (positive into i), the flow's direction with the pore-full block,
//! and the sensible heat ρ_w c_w T_up Q the water carries (T_up the upwind temperature).
//!
//! Two passes compute them over the network: [`Migration::pass`] pair by pair (each pair once,
//! ±Q into its two ends; the fixed-step schemes) and [`migration_rows`] row by row (each pair
//! from both of its ends, with exactly opposite flows, so that rows can run on different
//! threads; the adaptive scheme's Newton iterate). The pair loop multiplies the conductance's
//! factors left to right, ((K_s ĥ_i) ĥ_j) G ([`pair_conductance`]); the row loop forms the
//! product ĥ_i ĥ_j first (it skips a pair whose product is 0) and multiplies
//! (K_s (ĥ_i ĥ_j)) G ([`conductance_of_product`]), as does the ParaView output. The two orders
//! agree to within a rounding (≤ 2 ulp) and each is kept so that each scheme's results stay
//! what they are.

use super::{half_conductance, head, migrates, pore_full};
use crate::material::Material;
use crate::network::Network;

/// Water conductance C [m²/s] of a pair from its ends' half-conductances ĥ_i, ĥ_j [-]
/// ([`super::half_conductance`]) and its geometric factor G [m]: C = k ĥ_i ĥ_j G, evaluated
/// left to right. `k` = K_s [m/s] gives the conductance; a time factor folded in
/// (k = γ K_s [m s/s]) gives the volume per unit head over a step γ [s].
#[inline]
pub fn pair_conductance(k: f64, half_i: f64, half_j: f64, g: f64) -> f64 {
    k * half_i * half_j * g
}

/// Water conductance C = K_s (ĥ_i ĥ_j) G [m²/s] of a pair from the product `hh` = ĥ_i ĥ_j [-]
/// of its ends' half-conductances (the row loop and the output form it first), K_s [m/s] and
/// G [m]: the same conductance as [`pair_conductance`], the factors grouped differently.
#[inline]
pub fn conductance_of_product(k_s: f64, hh: f64, g: f64) -> f64 {
    k_s * hh * g
}

/// Water flux Q [m³/s] of a pair with conductance `c` [m²/s] from element j into element i
/// (positive into i): Q = C (φ_j − φ_i), heads φ [m]. Antisymmetric: swapping the ends gives −Q
/// exactly.
#[inline]
pub fn pair_flux(c: f64, phi_i: f64, phi_j: f64) -> f64 {
    c * (phi_j - phi_i)
}

/// Whether the flow of pair (i, j) runs into i (from j): φ_j > φ_i, and for equal heads the
/// pair's orientation decides (into the end with the larger index), the same from both ends.
#[inline]
pub fn flows_into_first(phi_i: f64, phi_j: f64, i: usize, j: usize) -> bool {
    phi_j > phi_i || (phi_j == phi_i && i > j)
}

/// Whether the flow of pair (i, j) would enter a pore-full element (`full`, per element): the
/// receiver is i if `into_i`, else j. Such a pair's conductance is 0 (MODEL §6).
#[inline]
pub fn inflow_blocked(full: &[bool], into_i: bool, i: usize, j: usize) -> bool {
    if into_i { full[i] } else { full[j] }
}

/// The upwind temperature of a pair's flow [°C]: T_j for a flow into i (`into_i`), T_i
/// otherwise.
#[inline]
pub fn upwind(into_i: bool, t_i: f64, t_j: f64) -> f64 {
    if into_i { t_j } else { t_i }
}

/// Sensible heat [W] (or [J] for a volume) that a flux `q` [m³/s] (or [m³]) carries at the
/// upwind temperature `t_up` [°C]: ρ_w c_w T_up Q, with `c_liq` = ρ_w c_w [J/(m³ K)]; positive
/// into the element the flux is positive into.
#[inline]
pub fn advected_heat(c_liq: f64, t_up: f64, q: f64) -> f64 {
    c_liq * t_up * q
}

/// The conduction that [`Migration::pass`] adds in the same pass over the pairs:
/// h_p f_p (T_j − T_i) [W] into i, with the pair conductances `h` [W/K] and, if given, the pair
/// factors `kfr` (frozen conductivity; `crate::heat::harmonic` of the element factors).
#[derive(Clone, Copy, Debug)]
pub struct Conduction<'a> {
    /// Pair heat conductances h_p [W/K].
    pub h: &'a [f64],
    /// Pair frozen-conductivity factors f_p [-] (none: 1).
    pub kfr: Option<&'a [f64]>,
}

/// The water migration of a step, per element and per pair of the network: which elements
/// migrate, their half-conductances, pore-full flags and heads, and the pair conductances. The
/// fixed-step schemes fill it with [`Migration::zones`] (at the start of the step),
/// [`Migration::heads`] (at each iterate) and [`Migration::pass`], and read the rates from it.
#[derive(Clone, Debug)]
pub struct Migration {
    /// Per element: migrates (T ≥ T_s at the start of the step, [`super::migrates`]).
    pub active: Vec<bool>,
    /// Per element: half-conductance ĥ [-] ([`super::half_conductance`]; 0 where inactive).
    pub half: Vec<f64>,
    /// Per element: pore space full ([`super::pore_full`]); its inflow is closed.
    pub full: Vec<bool>,
    /// Per element: total head φ [m] (set where active).
    pub phi: Vec<f64>,
    /// Per element: dφ/dθ_l [m] (set where active).
    pub dphi: Vec<f64>,
    /// Per pair: water conductance C_p [m²/s] of the last [`Migration::pass`] (0 if blocked).
    pub c: Vec<f64>,
    /// Per element: Σ_p C_p over its pairs [m²/s] (the last [`Migration::pass`]).
    pub c_sum: Vec<f64>,
}

impl Migration {
    /// Arrays for `n` elements and `np` pairs (every element migrating, nothing full).
    pub fn new(n: usize, np: usize) -> Self {
        Migration {
            active: vec![false; n],
            half: vec![1.0; n],
            full: vec![false; n],
            phi: vec![0.0; n],
            dphi: vec![0.0; n],
            c: vec![0.0; np],
            c_sum: vec![0.0; n],
        }
    }

    /// Per-element prerequisites of a step from the temperatures `t` [°C], water contents `w`
    /// and liquid contents `theta_l` at its start: the migrating zone ([`super::migrates`]),
    /// the half-conductances (activity 1 or 0, [`super::half_conductance`]) and the pore-full
    /// flags ([`super::pore_full`]). Returns the number of pore-full elements.
    pub fn zones(&mut self, m: &Material, t: &[f64], w: &[f64], theta_l: &[f64]) -> u64 {
        self.zones_in_blocks(m, t, w, theta_l, None)
    }

    /// [`Migration::zones`], with `block` = Some(b) in parallel blocks of b elements (each
    /// element's values are computed alike either way, so the results are the same bits).
    pub fn zones_in_blocks(
        &mut self,
        m: &Material,
        t: &[f64],
        w: &[f64],
        theta_l: &[f64],
        block: Option<usize>,
    ) -> u64 {
        use rayon::prelude::*;
        let body = |lo: usize, active: &mut [bool], half: &mut [f64], full: &mut [bool]| {
            let mut nfull = 0;
            for k in 0..active.len() {
                let i = lo + k;
                let ice = m.ice(w[i], theta_l[i]);
                active[k] = migrates(m, t[i]);
                // 0 for an element that does not migrate, so that C_p = K_s half_i half_j G_p
                // vanishes for every pair with such an end
                let a = if active[k] { 1.0 } else { 0.0 };
                half[k] = half_conductance(m, a, ice, theta_l[i]);
                full[k] = pore_full(m, theta_l[i], ice);
                nfull += full[k] as u64;
            }
            nfull
        };
        match block {
            Some(b) => self
                .active
                .par_chunks_mut(b)
                .zip(self.half.par_chunks_mut(b))
                .zip(self.full.par_chunks_mut(b))
                .enumerate()
                .map(|(k, ((a, h), f))| body(k * b, a, h, f))
                .sum(),
            None => body(0, &mut self.active, &mut self.half, &mut self.full),
        }
    }

    /// Heads φ_i and φ'_i ([`super::head`]) of the migrating elements at liquid contents
    /// `theta`, elevations from the element centres `center` [m]; with `block` = Some(b) in
    /// parallel blocks of b elements (the suction costs two powers and an exponential per
    /// element; the arithmetic per element is the same either way).
    pub fn heads(
        &mut self,
        m: &Material,
        center: &[[f64; 3]],
        theta: &[f64],
        block: Option<usize>,
    ) {
        use rayon::prelude::*;
        let act = &self.active;
        let body = |start: usize, phi: &mut [f64], dphi: &mut [f64]| {
            for k in 0..phi.len() {
                let i = start + k;
                if act[i] {
                    let (p, dp) = head(m, theta[i], center[i][2]);
                    phi[k] = p;
                    dphi[k] = dp;
                }
            }
        };
        if let Some(b) = block {
            self.phi
                .par_chunks_mut(b)
                .zip(self.dphi.par_chunks_mut(b))
                .enumerate()
                .for_each(|(k, (p, d))| body(k * b, p, d));
        } else {
            body(0, &mut self.phi, &mut self.dphi);
        }
    }

    /// One pass over the pairs p = (i, j) of `net`: the water conductances
    /// C_p = [`pair_conductance`](K_s, ĥ_i, ĥ_j, G_p) (0 if the flow would enter a pore-full
    /// element, [`inflow_blocked`]) into `c` with their per-element sums `c_sum`, and the water
    /// fluxes Q_p = C_p (φ_j − φ_i) [m³/s] (positive into i) into `rate_w` (which this zeroes
    /// first). With `advect` = Some(ρ_w c_w) the advected sensible heat
    /// ρ_w c_w T_up Q ([`advected_heat`], T_up [`upwind`]) and with `conduct` the conduction
    /// h_p f_p (T_j − T_i) go into `rate_e` [W] in the same pass (zeroed first; untouched
    /// with neither), ± into the pair's two ends. Needs [`Migration::zones`] and
    /// [`Migration::heads`] for this state. The second end's values of a pair a few dozen
    /// ahead are prefetched (a hint: the same results).
    #[allow(clippy::too_many_arguments)]
    pub fn pass(
        &mut self,
        net: &Network,
        k_s: f64,
        t: &[f64],
        advect: Option<f64>,
        conduct: Option<Conduction<'_>>,
        rate_w: &mut [f64],
        rate_e: &mut [f64],
    ) {
        let ends = Ends {
            half: &self.half,
            full: &self.full,
            phi: &self.phi,
            t,
        };
        let mut out = Own {
            lo: 0,
            c_sum: &mut self.c_sum,
            rate_w,
            rate_e,
        };
        out.zero(advect.is_some() || conduct.is_some());
        own_pairs(
            net,
            0..net.g.len(),
            &mut self.c,
            k_s,
            ends,
            advect,
            conduct,
            out,
        );
    }

    /// [`Migration::pass`] on rayon's threads, one part of the elements each ([`PairParts`],
    /// each zeroing its own elements of the outputs):
    /// each part runs the pair loop over the pairs with an end in it, in increasing pair index,
    /// and adds a pair's terms (C_p, +Q_p and +a_p into i, −Q_p and −a_p out of j, formed as the
    /// pair loop forms them) only into its own ends; a pair that joins two parts is computed by
    /// both, and C_p is written by the part of its first end i. Every element thus takes its
    /// pairs' terms in the pair loop's order, so `c`, `c_sum`, `rate_w` and `rate_e` get the
    /// pair loop's bits on any number of threads. A part visits the pairs entering it from
    /// earlier parts, then its own range of pairs straight from the network's arrays (the same
    /// order, the network's pairs being in increasing (i, j)), prefetching the second ends'
    /// values as [`Migration::pass`] does. `parts` must be [`PairParts::new`] of `net`.
    #[allow(clippy::too_many_arguments)]
    pub fn pass_parts(
        &mut self,
        net: &Network,
        parts: &PairParts,
        k_s: f64,
        t: &[f64],
        advect: Option<f64>,
        conduct: Option<Conduction<'_>>,
        rate_w: &mut [f64],
        rate_e: &mut [f64],
    ) {
        use rayon::prelude::*;
        let n = net.n;
        assert!(
            parts.bounds.last() == Some(&n) && parts.pair_count == net.g.len(),
            "the pair parts of another network"
        );
        assert!(self.c.len() == net.g.len() && rate_w.len() == n && rate_e.len() == n);
        let Migration {
            half,
            full,
            phi,
            c,
            c_sum,
            ..
        } = self;
        let heat = advect.is_some() || conduct.is_some();
        // each part's slices of the per-element outputs
        let mut work = Vec::with_capacity(parts.len());
        let (mut cs, mut rw, mut re) = (&mut c_sum[..], rate_w, rate_e);
        for k in 0..parts.len() {
            let len = parts.bounds[k + 1] - parts.bounds[k];
            let (a, cs_rest) = std::mem::take(&mut cs).split_at_mut(len);
            let (b, rw_rest) = std::mem::take(&mut rw).split_at_mut(len);
            let (d, re_rest) = std::mem::take(&mut re).split_at_mut(len);
            (cs, rw, re) = (cs_rest, rw_rest, re_rest);
            work.push((k, a, b, d));
        }
        // each part's own range of the conductances (the ranges follow each other from 0)
        let mut c_rest = &mut c[..];
        let mut c_parts = Vec::with_capacity(parts.len());
        for r in &parts.first {
            let (own, rest) = std::mem::take(&mut c_rest).split_at_mut(r.len());
            c_rest = rest;
            c_parts.push(own);
        }
        work.into_par_iter()
            .zip(c_parts)
            .for_each(|((k, cs, rw, re), c_own)| {
                let lo = parts.bounds[k];
                let mut out = Own {
                    lo,
                    c_sum: cs,
                    rate_w: rw,
                    rate_e: re,
                };
                out.zero(heat);
                // the pairs from earlier parts: only their second end is here
                for &p in &parts.entering[k] {
                    let p = p as usize;
                    let (i, j) = (net.pair_i[p] as usize, net.pair_j[p] as usize);
                    let (into_i, cp, q) = pair_water(k_s, net.g[p], half, full, phi, i, j);
                    let a = heat.then(|| pair_heat(advect, conduct, t, p, i, j, into_i, q));
                    let sums = (&mut *out.c_sum, &mut *out.rate_w, &mut *out.rate_e);
                    add_own_ends(sums, lo, (i, false), (j, true), cp, q, a);
                }
                // the pairs whose first end is here, in order
                let ends = Ends { half, full, phi, t };
                let r = parts.first[k].clone();
                own_pairs(net, r, c_own, k_s, ends, advect, conduct, out);
            });
    }

    /// Adds the water fluxes Q_p = C_p (φ_j − φ_i) of the conductances of the last
    /// [`Migration::pass`] at the current heads to `rate_w` [m³/s] and, with `advect` =
    /// Some(ρ_w c_w), their advected sensible heat ρ_w c_w T_up Q (T_up upwind of Q's sign) to
    /// `rate_e` [W]; pairs with C_p = 0 are skipped.
    pub fn add_fluxes(
        &self,
        net: &Network,
        t: &[f64],
        advect: Option<f64>,
        rate_w: &mut [f64],
        rate_e: &mut [f64],
    ) {
        for p in 0..net.g.len() {
            let c = self.c[p];
            if c == 0.0 {
                continue;
            }
            let (i, j) = (net.pair_i[p] as usize, net.pair_j[p] as usize);
            let q = pair_flux(c, self.phi[i], self.phi[j]);
            rate_w[i] += q;
            rate_w[j] -= q;
            if let Some(cl) = advect {
                let a = advected_heat(cl, upwind(q > 0.0, t[i], t[j]), q);
                rate_e[i] += a;
                rate_e[j] -= a;
            }
        }
    }
}

/// The per-element values a pair pass reads at both ends of a pair: half-conductances ĥ,
/// pore-full flags, heads φ [m] and temperatures T [°C] (every element's).
#[derive(Clone, Copy)]
struct Ends<'a> {
    half: &'a [f64],
    full: &'a [bool],
    phi: &'a [f64],
    t: &'a [f64],
}

/// The per-element sums a pair pass adds into, for the elements `lo .. lo + len` (at `e − lo`):
/// Σ C_p, the water rates and the heat rates.
struct Own<'a> {
    lo: usize,
    c_sum: &'a mut [f64],
    rate_w: &'a mut [f64],
    rate_e: &'a mut [f64],
}

impl Own<'_> {
    /// Zeroes the sums before a pass adds into them (the heat rates only with `heat`: without
    /// heat no pass touches them).
    fn zero(&mut self, heat: bool) {
        self.c_sum.fill(0.0);
        self.rate_w.fill(0.0);
        if heat {
            self.rate_e.fill(0.0);
        }
    }
}

/// The pair loop over `pairs` (increasing), whose first ends are all in `out`'s elements: C_p
/// into `c` (at p − pairs.start), and each pair's terms ([`pair_water`], [`pair_heat`] with
/// `advect` or `conduct`) into its first end and, when it is one of `out`'s, its second
/// ([`add_own_ends`]). The serial pass runs it over every pair with all the elements, a part of
/// [`Migration::pass_parts`] over its own range: one function (not inlined), so both compile
/// alike (at commit 54c52d7, with the range loop inlined in the part's closure, the parted pass
/// on one thread took 1.13 × the serial pass's time: docs/benchmarks.md).
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn own_pairs(
    net: &Network,
    pairs: std::ops::Range<usize>,
    c: &mut [f64],
    k_s: f64,
    e: Ends<'_>,
    advect: Option<f64>,
    conduct: Option<Conduction<'_>>,
    out: Own<'_>,
) {
    let heat = advect.is_some() || conduct.is_some();
    let Own {
        lo,
        c_sum: cs,
        rate_w: rw,
        rate_e: re,
    } = out;
    let hi = lo + cs.len();
    let ends = net.pair_i[pairs.clone()]
        .iter()
        .zip(&net.pair_j[pairs.clone()]);
    for ((p, (&i, &j)), c_p) in pairs.zip(ends).zip(c.iter_mut()) {
        let (i, j) = (i as usize, j as usize);
        if let Some(&jf) = net.pair_j.get(p + PREFETCH_PAIRS) {
            let jf = jf as usize;
            prefetch_ends(&[e.half, e.phi, e.t], jf);
            if jf < hi {
                prefetch_ends(&[cs, rw, re], jf - lo);
            }
        }
        // i < j for every pair of the network: a tie flows into j
        let (into_i, cp, q) = pair_water(k_s, net.g[p], e.half, e.full, e.phi, i, j);
        *c_p = cp;
        let a = heat.then(|| pair_heat(advect, conduct, e.t, p, i, j, into_i, q));
        add_own_ends((cs, rw, re), lo, (i, true), (j, j < hi), cp, q, a);
    }
}

/// Pairs ahead of the current one whose second end's values the pair passes ask the memory for
/// ([`prefetch_ends`]): the second ends jump about in the element order (a packing numbers its
/// particles by stage and layer), so the hardware prefetcher cannot follow them and the passes
/// would wait on those loads (docs/benchmarks.md, the explicit run on the 10⁶ packing).
const PREFETCH_PAIRS: usize = 32;

/// Asks the memory system for element `e`'s entry of each array (a hint: no value read or
/// changed, nothing for an index past an array's end; nothing on other targets than x86-64).
#[inline(always)]
fn prefetch_ends(arrays: &[&[f64]], e: usize) {
    #[cfg(target_arch = "x86_64")]
    for a in arrays {
        if let Some(x) = a.get(e) {
            // SAFETY: a prefetch of a valid reference's address; it reads nothing
            #[allow(unused_unsafe)]
            unsafe {
                use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
                _mm_prefetch::<_MM_HINT_T0>((x as *const f64).cast::<i8>());
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (arrays, e);
}

/// The water terms of pair p = (i, j) at the heads `phi` [m] that both pair passes add
/// ([`Migration::pass`], [`Migration::pass_parts`]): (whether the flow runs into i
/// ([`flows_into_first`]), C_p = [`pair_conductance`](K_s, ĥ_i, ĥ_j, G_p) [m²/s], 0 if the flow
/// would enter a pore-full element ([`inflow_blocked`]), Q_p = C_p (φ_j − φ_i) [m³/s], positive
/// into i), with `k_s` = K_s [m/s] and `g` = G_p [m].
#[inline(always)]
fn pair_water(
    k_s: f64,
    g: f64,
    half: &[f64],
    full: &[bool],
    phi: &[f64],
    i: usize,
    j: usize,
) -> (bool, f64, f64) {
    let (phi_i, phi_j) = (phi[i], phi[j]);
    let into_i = flows_into_first(phi_i, phi_j, i, j);
    let c = if inflow_blocked(full, into_i, i, j) {
        0.0
    } else {
        pair_conductance(k_s, half[i], half[j], g)
    };
    (into_i, c, pair_flux(c, phi_i, phi_j))
}

/// Adds pair (i, j)'s terms into the ends that a part of [`Migration::pass_parts`] owns, its
/// elements `lo ..` at `e − lo` of its slices `(c_sum, rate_w, rate_e)`: C_p, +Q_p and +a_p
/// into i when `own_i`, C_p, −Q_p and −a_p out of j when `own_j` (the pair loop's signs; a_p
/// = `heat`, none without heat).
#[inline(always)]
fn add_own_ends(
    (cs, rw, re): (&mut [f64], &mut [f64], &mut [f64]),
    lo: usize,
    (i, own_i): (usize, bool),
    (j, own_j): (usize, bool),
    cp: f64,
    q: f64,
    heat: Option<f64>,
) {
    if own_i {
        cs[i - lo] += cp;
        rw[i - lo] += q;
        if let Some(a) = heat {
            re[i - lo] += a;
        }
    }
    if own_j {
        cs[j - lo] += cp;
        rw[j - lo] -= q;
        if let Some(a) = heat {
            re[j - lo] -= a;
        }
    }
}

/// The heat [W] into i of pair p = (i, j) that both pair passes add: with `advect` = Some(ρ_w
/// c_w) the advected heat ρ_w c_w T_up Q_p ([`advected_heat`], T_up [`upwind`] of the flow
/// direction `into_i`), plus with `conduct` the conduction h_p f_p (T_j − T_i), at the
/// temperatures `t` [°C]; 0 with neither.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn pair_heat(
    advect: Option<f64>,
    conduct: Option<Conduction<'_>>,
    t: &[f64],
    p: usize,
    i: usize,
    j: usize,
    into_i: bool,
    q: f64,
) -> f64 {
    let mut a = 0.0;
    if let Some(cl) = advect {
        a = advected_heat(cl, upwind(into_i, t[i], t[j]), q);
    }
    if let Some(k) = conduct {
        let h = if let Some(f) = k.kfr {
            k.h[p] * f[p]
        } else {
            k.h[p]
        };
        a += h * (t[j] - t[i]);
    }
    a
}

/// The elements of a network cut into parts of consecutive indices for
/// [`Migration::pass_parts`], with the pairs that have an end in each part. The network's pairs
/// are in increasing (i, j) (`Network::build` orders them), so the pairs whose first end is in
/// a part are one range of pair indices, and the pairs entering it from an earlier part (first
/// end before it, second end in it) all precede that range. The cuts balance the parts' pair
/// ends; on a packing numbered roughly by height few pairs join two parts. A pair's two ends
/// are distinct elements.
#[derive(Clone, Debug)]
pub struct PairParts {
    /// Part k holds the elements `bounds[k] .. bounds[k + 1]` (parts + 1 increasing bounds, the
    /// last the element count).
    bounds: Vec<usize>,
    /// Per part: the pairs whose first end is in it (one range; the ranges follow each other).
    first: Vec<std::ops::Range<usize>>,
    /// Per part: the pairs entering it from an earlier part, increasing.
    entering: Vec<Vec<u32>>,
    /// The network's pair count (a check that the parts are of the network they are used on).
    pair_count: usize,
}

impl PairParts {
    /// `parts` parts (at least 1, at most the element count) of `net`'s elements with about
    /// equal numbers of pair ends.
    pub fn new(net: &Network, parts: usize) -> Self {
        let n = net.n;
        let parts = parts.clamp(1, n.max(1));
        let mut deg = vec![0u64; n];
        for (p, (&i, &j)) in net.pair_i.iter().zip(&net.pair_j).enumerate() {
            assert_ne!(i, j, "pair {p} joins element {i} to itself");
            deg[i as usize] += 1;
            deg[j as usize] += 1;
        }
        let total: u64 = deg.iter().sum();
        let mut bounds = vec![0usize];
        let mut acc = 0u64;
        for (e, d) in deg.iter().enumerate() {
            acc += d;
            // cut after element e once the ends so far reach the next share
            if bounds.len() < parts && acc * parts as u64 >= total * bounds.len() as u64 {
                bounds.push(e + 1);
            }
        }
        // the parts left (the last, and any the shares skipped) end at n
        while bounds.len() <= parts {
            bounds.push(n);
        }
        let part_of = |e: usize| bounds.partition_point(|&b| b <= e) - 1;
        assert!(
            net.pair_i.windows(2).all(|w| w[0] <= w[1]),
            "the pairs' first ends decrease: a network not ordered as `Network::build` orders it"
        );
        let first = (0..parts)
            .map(|k| {
                let start = net.pair_i.partition_point(|&i| (i as usize) < bounds[k]);
                let end = net
                    .pair_i
                    .partition_point(|&i| (i as usize) < bounds[k + 1]);
                start..end
            })
            .collect();
        let mut entering = vec![Vec::new(); parts];
        for (p, (&i, &j)) in net.pair_i.iter().zip(&net.pair_j).enumerate() {
            let (a, b) = (part_of(i as usize), part_of(j as usize));
            if b != a {
                entering[b].push(p as u32);
            }
        }
        PairParts {
            bounds,
            first,
            entering,
            pair_count: net.g.len(),
        }
    }

    /// The number of parts.
    fn len(&self) -> usize {
        self.bounds.len() - 1
    }
}

/// Migration into the rows `lo .. lo + rate_w.len()` of the contact graph, row by row (each
/// pair is evaluated from both of its ends, with exactly opposite flows, so the rows can be
/// computed on different threads):
///
///   Q_k = C_k (φ_j − φ_i) [m³/s],   C_k = K_s (ĥ_i ĥ_j) G_p [m²/s],   j = col(k), p = csr_pair(k),
///
/// with ĥ the elements' half-conductances `half` (activity times half-impedance; a pair with
/// ĥ_i ĥ_j = 0 exchanges nothing) and C_k = 0 when the flow would enter a pore-full element
/// (`full`; for equal heads the pair's orientation decides, the same from both ends). Writes
/// rate_w[i − lo] = Σ_k Q_k (positive into i), adds the heat the water carries,
/// ρ_w c_w T_up Q_k with T_up = T_j for a flow into i and T_i otherwise (`advect` = (ρ_w c_w
/// [J/(m³ K)], T [°C])), to rate_e[i − lo] [W], and hands each entry's (C_k, Q_k) to `jac`
/// (entry index k − row_ptr[lo]) for the Newton matrix.
#[allow(clippy::too_many_arguments)]
pub fn migration_rows(
    row_ptr: &[u32],
    col: &[u32],
    csr_pair: &[u32],
    k_s: f64,
    g: &[f64],
    half: &[f64],
    phi: &[f64],
    full: Option<&[bool]>,
    advect: Option<(f64, &[f64])>,
    lo: usize,
    rate_w: &mut [f64],
    rate_e: &mut [f64],
    mut jac: impl FnMut(usize, f64, f64),
) {
    let k0 = row_ptr[lo] as usize;
    for r in 0..rate_w.len() {
        let i = lo + r;
        let (mut qi, mut ei) = (0.0, 0.0);
        for k in row_ptr[i] as usize..row_ptr[i + 1] as usize {
            let j = col[k] as usize;
            let hh = half[i] * half[j];
            if hh <= 0.0 {
                jac(k - k0, 0.0, 0.0);
                continue;
            }
            let (phi_i, phi_j) = (phi[i], phi[j]);
            let into_i = flows_into_first(phi_i, phi_j, i, j);
            let blocked = full.is_some_and(|f| inflow_blocked(f, into_i, i, j));
            let c = if blocked {
                0.0
            } else {
                conductance_of_product(k_s, hh, g[csr_pair[k] as usize])
            };
            let q = pair_flux(c, phi_i, phi_j);
            jac(k - k0, c, q);
            qi += q;
            if let Some((cl, t)) = advect {
                ei += advected_heat(cl, upwind(into_i, t[i], t[j]), q);
            }
        }
        rate_w[r] = qi;
        rate_e[r] += ei;
    }
}

/// The water flows between the open plates `open` and the elements touching them (MODEL §6
/// with the plate as a neighbour that holds no ice and always migrates, ĥ_b = 1):
///
///   Q_ib = C_ib (φ_b − φ_i) [m³/s] (positive into element i),
///   C_ib = [`pair_conductance`](k, ĥ_i, 1, G_ib) = k ĥ_i G_ib [m²/s],
///
/// with φ_b the plate's total head [m] ([`crate::boundary::OpenFace::head_m`]), φ_i and ĥ_i the
/// element's head and half-conductance (`phi`, `half`), G_ib = h_ib/K, and C_ib = 0 where the
/// flow would enter a pore-full element (`full`, as [`inflow_blocked`]) or the element does not
/// migrate (ĥ_i = 0). `k` = K_s [m/s] (or γ K_s for a volume over a step γ). Calls
/// `each(face, i, C_ib, Q_ib)` for every element touching an open plate (`face` the index of
/// [`crate::boundary::Face::index`]) and returns the (bottom, top) totals Σ_i Q_ib [m³/s].
pub fn plate_flows(
    open: &[crate::boundary::OpenFace],
    k: f64,
    half: &[f64],
    phi: &[f64],
    full: Option<&[bool]>,
    mut each: impl FnMut(usize, usize, f64, f64),
) -> [f64; 2] {
    let mut total = [0.0; 2];
    for f in open {
        let b = f.face.index();
        for (&i, &g) in f.elements.iter().zip(&f.g) {
            let i = i as usize;
            // nothing where the element does not migrate or its full pore space closes an
            // inflow
            let closed = half[i] <= 0.0 || (full.is_some_and(|fl| fl[i]) && f.head_m > phi[i]);
            let (c, q) = if closed {
                (0.0, 0.0)
            } else {
                let c = pair_conductance(k, half[i], 1.0, g);
                (c, pair_flux(c, phi[i], f.head_m))
            };
            each(b, i, c, q);
            total[b] += q;
        }
    }
    total
}

/// The temperature [°C] the water of a plate flow `q` [m³/s] (positive into the element)
/// carries: the plate's `t_plate` for an inflow, the element's `t_i` for an outflow (upwind).
#[inline]
pub fn plate_upwind(q: f64, t_plate: f64, t_i: f64) -> f64 {
    if q > 0.0 { t_plate } else { t_i }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network::NetworkParams;

    /// A lattice's network with a migrating state whose heads vary from element to element (so
    /// flows run both ways), some elements pore-full and some not migrating.
    fn lattice_state(reverse_contacts: bool) -> (Network, Migration, Vec<f64>) {
        let mut packing = frostdem_format::cubic_lattice(6, 5, 9, 0.0015);
        if reverse_contacts {
            packing.contacts.reverse();
        }
        let net = Network::build(&packing, &NetworkParams::default()).expect("a network");
        let n = net.n;
        let mut mig = Migration::new(n, net.g.len());
        let mut t = vec![0.0; n];
        for i in 0..n {
            let z = net.center[i][2];
            mig.active[i] = i % 7 != 3;
            mig.half[i] = if mig.active[i] {
                0.4 + 0.5 * (i as f64 * 0.61).sin().abs()
            } else {
                0.0
            };
            mig.full[i] = i % 11 == 5;
            mig.phi[i] = -10.0 * z + 0.02 * (i as f64 * 0.37).sin();
            t[i] = 1.0 - 50.0 * z + 0.1 * (i as f64 * 0.23).cos();
        }
        (net, mig, t)
    }

    /// The parted pass gives the pair loop's bits in C_p, Σ C_p, the water and the heat rates
    /// on two and three parts; a packing whose contacts come in reverse order gives the same
    /// network, its pairs in increasing (i, j) with their conductances (`Network::build` orders
    /// them), so the same parts and bits.
    #[test]
    fn the_parted_pass_has_the_pair_loops_bits_on_any_packing_order() {
        let (sorted, ..) = lattice_state(false);
        for reverse in [false, true] {
            let (net, mut serial, t) = lattice_state(reverse);
            let n = net.n;
            assert!(net.pair_i.len() > 100);
            assert_eq!((&net.pair_i, &net.pair_j), (&sorted.pair_i, &sorted.pair_j));
            assert_eq!(
                net.h.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                sorted.h.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            );
            let conduct = || {
                Some(Conduction {
                    h: &net.h,
                    kfr: None,
                })
            };
            let (mut rw, mut re) = (vec![0.0; n], vec![0.0; n]);
            serial.pass(&net, 1e-9, &t, Some(4.18e6), conduct(), &mut rw, &mut re);
            assert!(rw.iter().any(|&q| q > 0.0) && rw.iter().any(|&q| q < 0.0));
            for parts in [2, 3] {
                let pp = PairParts::new(&net, parts);
                assert!(
                    pp.entering.iter().skip(1).all(|e| !e.is_empty()),
                    "pairs join parts"
                );
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(parts)
                    .build()
                    .unwrap();
                let mut mig = serial.clone();
                mig.c.iter_mut().for_each(|c| *c = f64::NAN);
                let (mut rw2, mut re2) = (vec![f64::NAN; n], vec![f64::NAN; n]);
                pool.install(|| {
                    mig.pass_parts(
                        &net,
                        &pp,
                        1e-9,
                        &t,
                        Some(4.18e6),
                        conduct(),
                        &mut rw2,
                        &mut re2,
                    )
                });
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                let what = format!("{parts} parts, reverse {reverse}");
                assert_eq!(bits(&mig.c), bits(&serial.c), "C_p, {what}");
                assert_eq!(bits(&mig.c_sum), bits(&serial.c_sum), "Σ C_p, {what}");
                assert_eq!(bits(&rw2), bits(&rw), "water rates, {what}");
                assert_eq!(bits(&re2), bits(&re), "heat rates, {what}");
            }
        }
    }
}
