//! The explicit scheme (forward Euler, the paper's): sub-steps below the stability limits,
//! or a refusal naming the limit in strict mode (formulas in the parent module's doc).

use super::*;
use crate::water::{
    Conduction, PairParts, advected_heat, apply_cuts, cut_plate_overfill, fill_time, free_room,
    pair_flux, return_overfill, return_overfill_from, within_fill_time,
};

/// Three per-element values the sub-step's update writes ((e, T, dT/de) or (e, W, θ_l)), as the
/// zipped iterators hand them over.
type Written<'a> = ((&'a mut f64, &'a mut f64), &'a mut f64);

/// The per-element inputs of the heat update: (rate [W], volume [m³]).
type HeatRates<'a> = (&'a f64, &'a f64);

/// The per-element inputs of the water update: ((heat rate [W], water rate [m³/s]), volume [m³]).
type Rates<'a> = ((&'a f64, &'a f64), &'a f64);

/// Whether `pred` holds for any of the values `x`: with `block` = Some(b) in parallel blocks of
/// b values (rayon's unordered `any` over the blocks, which stops early; each block one scan
/// without a branch per value), else one such scan of all. The element itself is then looked
/// for serially, on the rare path.
fn any_element(x: &[f64], block: Option<usize>, pred: impl Fn(f64) -> bool + Sync) -> bool {
    use rayon::prelude::*;
    match block {
        Some(b) => x
            .par_chunks(b)
            .any(|c| c.iter().fold(false, |acc, &v| acc | pred(v))),
        None => x.iter().fold(false, |acc, &v| acc | pred(v)),
    }
}

/// The smallest value of `f(i)` over the elements `0..n` and the first element that takes it
/// ((∞, 0) if no value is below ∞; NaN never counts), with `block` = Some(b) scanned in
/// parallel blocks of b elements ([`first_min_and_min`] with no second value).
fn first_min(n: usize, block: Option<usize>, f: impl Fn(usize) -> f64 + Sync) -> (f64, usize) {
    first_min_and_min(n, block, |i| (f(i), f64::INFINITY)).0
}

/// The smallest first value of `f(i)` over the elements `0..n` with the first element that
/// takes it ((∞, 0) if none is below ∞; NaN never counts), and the plain minimum of its second
/// value (∞ if none is below), in one scan; with `block` = Some(b) in parallel blocks of b
/// elements whose results are reduced keeping the left one on a tie (a strict `<` keeps the
/// first element either way) and the smaller minimum: the same pair as the serial scan.
fn first_min_and_min(
    n: usize,
    block: Option<usize>,
    f: impl Fn(usize) -> (f64, f64) + Sync,
) -> ((f64, usize), f64) {
    let scan = |lo: usize, hi: usize| {
        let (mut best, mut low) = ((f64::INFINITY, 0usize), f64::INFINITY);
        for i in lo..hi {
            let (v, u) = f(i);
            if v < best.0 {
                best = (v, i);
            }
            low = low.min(u);
        }
        (best, low)
    };
    match block {
        None => scan(0, n),
        Some(b) => {
            use rayon::prelude::*;
            // the left block's result on a tie: associative, so any split gives the first
            (0..n.div_ceil(b))
                .into_par_iter()
                .map(|k| scan(k * b, ((k + 1) * b).min(n)))
                .reduce(
                    || ((f64::INFINITY, 0), f64::INFINITY),
                    |l, r| (if r.0.0 < l.0.0 { r.0 } else { l.0 }, l.1.min(r.1)),
                )
        }
    }
}

/// The explicit sub-step's limits from one state: the stability limits (heat, water) [s] with
/// the element that sets each (sample index), and the smallest fill time [s] of the elements
/// that are not pore-full ([`fill_time`] of their room and water rate; a sub-step
/// [`within_fill_time`] of it overfills none of them, so its pore-full hand-back has nothing
/// to cut). The fill time is found in the heat limit's scan, which reads the same contents
/// (heat, water migration and the water state on, no frozen conductivity); otherwise it is 0
/// (no sub-step is within it: the sub-step scans its elements).
struct Limits {
    /// The heat limit [s] and the element that sets it.
    heat: (f64, usize),
    /// The water limit [s] and the element that sets it.
    water: (f64, usize),
    /// The smallest fill time [s] (0: not found).
    fill_s: f64,
}

/// Explicit stability limits (heat, water) [s] with the element that sets each (sample index),
/// with `block` = Some(b) over parallel blocks of b elements (the same result, [`first_min`]).
/// Water limits need the step's migration (`Migration::zones`, `heads`, `pass`) for this state.
fn explicit_limits(model: &Model, s: &State, ws: &Workspace, block: Option<usize>) -> Limits {
    let m = &model.mat;
    let net = &model.net;
    let mut heat = (f64::INFINITY, 0usize);
    let mut fill_s = 0.0;
    if model.heat && model.water && model.has_water_state() && model.kfr_ratio.is_none() {
        // the heat limit V C/Σh and the fill time of each element in one scan
        let (w, th, vol, sum_h) = (&s.w[..], &s.theta_l[..], &net.volume[..], &ws.sum_h[..]);
        let (rate_w, full) = (&ws.rate_w[..], &ws.mig.full[..]);
        (heat, fill_s) = first_min_and_min(net.n, block, |i| {
            let (wi, thi, v, sh) = (w[i], th[i], vol[i], sum_h[i]);
            let lim = if sh > 0.0 {
                v * heat_capacity(m, wi, thi) / sh
            } else {
                f64::INFINITY
            };
            let fill = if full[i] {
                f64::INFINITY
            } else {
                fill_time(free_room(m, v, thi, m.ice(wi, thi)), rate_w[i])
            };
            (lim, fill)
        });
    } else if model.heat {
        // which plates exist (plate_diag reads no temperature) and their conductances
        let (pv, pc) = (model.plate_values(s.time_s), model.plate_conductances());
        let fk = plate_fk(model, ws);
        heat = first_min(net.n, block, |i| {
            let c = if model.has_water_state() {
                heat_capacity(m, s.w[i], s.theta_l[i])
            } else {
                m.c_heat_only
            };
            // Σ_j h_ij + Σ_b h_ib [W/K]: precomputed, or with the frozen-conductivity factors
            let sh = if model.kfr_ratio.is_some() {
                let mut x = plate_diag(&pv, &pc, fk, i);
                for k in net.row_ptr[i] as usize..net.row_ptr[i + 1] as usize {
                    let p = net.csr_pair[k] as usize;
                    x += net.h[p] * ws.kfr[p];
                }
                x
            } else {
                ws.sum_h[i]
            };
            if sh > 0.0 {
                net.volume[i] * c / sh
            } else {
                f64::INFINITY
            }
        });
    }
    let mut water = (f64::INFINITY, 0usize);
    if model.water {
        let mig = &ws.mig;
        water = first_min(net.n, block, |i| {
            let d = mig.dphi[i] * mig.c_sum[i];
            if mig.active[i] && d > 0.0 {
                net.volume[i] / d
            } else {
                f64::INFINITY
            }
        });
    }
    Limits {
        heat,
        water,
        fill_s,
    }
}

/// The volume [m³] by which element i's sub-step of size `h` (net inflow h · rate_w, from the
/// state `s` before the update) plus `back` [m³] handed back to it would leave it above its
/// room: θ_l ≤ max(θ_s, θ_l) and θ_l + θ_i ≤ φ (migration changes θ_l and W alike, not θ_i).
/// A pore-full element (its inflow is closed) has no limit.
fn explicit_excess(model: &Model, s: &State, ws: &Workspace, h: f64, i: usize, back: f64) -> f64 {
    if ws.mig.full[i] {
        return f64::NEG_INFINITY;
    }
    let th = s.theta_l[i];
    let room = free_room(
        &model.mat,
        model.net.volume[i],
        th,
        model.mat.ice(s.w[i], th),
    );
    h * ws.rate_w[i] + back - room
}

impl Stepper {
    pub(super) fn advance_explicit(
        &mut self,
        model: &Model,
        s: &mut State,
        dt: f64,
        p: &ExplicitParams,
    ) -> Result<(), SolverError> {
        let mut remaining = dt;
        let mut nsub = 0u64;
        let mut first = true;
        // heat without water migration: the conduction rows (`heat_rows.rs`), the same bits as
        // the pair loop; with no water state at all the heat limit is computed once
        let rows = model.heat && !model.water && model.kfr_ratio.is_none();
        if rows && self.ws.heat_rows.is_none() {
            self.ws.heat_rows = Some(heat_rows::HeatRows::new(model, PAR_ELEMS));
        }
        let fixed_limit = rows && !model.has_water_state();
        // from `rows_min_elements` elements on several threads, the water pass runs in parts of
        // the elements and the element loops in blocks on rayon's threads (the same bits)
        let block = self.ws.rows_block(model.net.n);
        if model.water && block.is_some() && self.ws.pair_parts.is_none() {
            let parts = rayon::current_num_threads();
            self.ws.pair_parts = Some(PairParts::new(&model.net, parts));
        }
        while remaining > 0.0 {
            let ws = &mut self.ws;
            if model.has_water_state() {
                update_kfr(model, s, ws);
            }
            // Rates first (they do not depend on the sub-step), then the limits from the
            // conductances of the same pass, then the sub-step.
            // forward Euler: the plate temperatures at the sub-step's start
            let pv = model.plate_values(s.time_s + (dt - remaining));
            let (plate_w, plate_v) = self.explicit_rates(model, s, &pv, rows, block);
            let ws = &mut self.ws;
            let limits = match ws.heat_rows.as_ref().and_then(|r| r.heat_limit) {
                Some(heat) if fixed_limit => Limits {
                    heat,
                    water: (f64::INFINITY, 0),
                    fill_s: 0.0,
                },
                _ => {
                    let l = explicit_limits(model, s, ws, block);
                    if let (true, Some(r)) = (fixed_limit, ws.heat_rows.as_mut()) {
                        r.heat_limit = Some(l.heat);
                    }
                    l
                }
            };
            let ((lh, ih), (lw, iw)) = (limits.heat, limits.water);
            self.stats.min_heat_limit_s = self.stats.min_heat_limit_s.min(lh);
            self.stats.min_water_limit_s = self.stats.min_water_limit_s.min(lw);
            let (lim, who, proc_) = if lh <= lw {
                (lh, ih, "heat")
            } else {
                (lw, iw, "water")
            };
            let allowed = p.safety * lim;
            if first && p.strict && dt > allowed {
                return Err(SolverError::Stability {
                    process: proc_,
                    dt_s: dt,
                    limit_s: lim,
                    allowed_s: allowed,
                    particle: model.net.particle[who] as usize,
                    time_s: s.time_s,
                });
            }
            first = false;
            let h = if remaining <= allowed {
                remaining
            } else {
                let k = (remaining / allowed).ceil();
                if nsub as f64 + k > p.max_substeps as f64 {
                    return Err(SolverError::TooManySubsteps {
                        process: proc_,
                        dt_s: dt,
                        limit_s: lim,
                        needed: nsub as f64 + k,
                        max: p.max_substeps,
                        particle: model.net.particle[who] as usize,
                        time_s: s.time_s,
                    });
                }
                remaining / k
            };
            let fill = limits.fill_s;
            self.explicit_substep(model, s, h, plate_w, plate_v, &pv, fill, block)?;
            nsub += 1;
            remaining -= h;
            if remaining < STEP_END_REL_TOL * dt {
                break;
            }
        }
        self.stats.substeps += nsub;
        self.stats.max_substeps_per_step = self.stats.max_substeps_per_step.max(nsub);
        Ok(())
    }

    /// The rates of one explicit sub-step from the state `s` at the plate values `pv`, into the
    /// workspace: the heat rates `rate_e` [W], and with water migration the zones, heads, pair
    /// conductances and water rates `rate_w` [m³/s] (the open plates' after the pairs); `rows`:
    /// heat alone by the conduction rows. Returns the boundary heat flows (bottom, top, side)
    /// [W], the open plates' advected heat included, and the open plates' water flows (bottom,
    /// top) [m³/s]. They do not depend on the sub-step's size.
    fn explicit_rates(
        &mut self,
        model: &Model,
        s: &State,
        pv: &crate::boundary::PlateValues,
        rows: bool,
        block: Option<usize>,
    ) -> ([f64; 3], [f64; 2]) {
        let ws = &mut self.ws;
        let (mut plate_v, mut plate_adv) = ([0.0; 2], [0.0; 2]);
        let mut plate_w = [0.0; 3];
        if let (true, Some(r)) = (rows, &ws.heat_rows) {
            // every rate written, the plates' included
            plate_w = r.heat_flows(pv, &s.t, &mut ws.rate_e, block.is_some());
        } else if model.water {
            let (m, net) = (&model.mat, &model.net);
            let nfull = ws.mig.zones_in_blocks(m, &s.t, &s.w, &s.theta_l, block);
            self.stats.max_pore_full = self.stats.max_pore_full.max(nfull);
            ws.mig.heads(m, &net.center, &s.theta_l, par_block(net.n));
            let conduct = model.heat.then(|| Conduction {
                h: &net.h,
                kfr: model.kfr_ratio.map(|_| &ws.kfr[..]),
            });
            let advect = model.heat.then_some(m.c_liq);
            let (rw, re) = (&mut ws.rate_w, &mut ws.rate_e);
            // both passes write rate_e with heat (the parts each their own elements, on
            // their threads); without heat nothing reads it
            match (block, &ws.pair_parts) {
                (Some(_), Some(pp)) => ws
                    .mig
                    .pass_parts(net, pp, m.k_sat, &s.t, advect, conduct, rw, re),
                _ => ws.mig.pass(net, m.k_sat, &s.t, advect, conduct, rw, re),
            }
            if !model.plates.open.is_empty() {
                // the open plates after the pairs, into the same rates and conductance sums
                let mig = &mut ws.mig;
                let pin = &mut ws.plate_in;
                (plate_v, plate_adv) = model.add_plate_water(
                    pv,
                    &mig.half,
                    &mig.phi,
                    Some(&mig.full),
                    &s.t,
                    &mut ws.rate_w,
                    Some(&mut mig.c_sum),
                    Some(&mut ws.rate_e),
                    |b, i, _, q| pin[i][b] = q,
                );
            }
        } else {
            ws.rate_e.iter_mut().for_each(|x| *x = 0.0);
            if model.heat {
                let kfr = model.kfr_ratio.map(|_| &ws.kfr[..]);
                let net = &model.net;
                add_conduction(&net.pair_i, &net.pair_j, &net.h, kfr, &s.t, &mut ws.rate_e);
            }
        }
        if !rows {
            plate_w = model.add_plate_heat(pv, &ws.fk, &s.t, &mut ws.rate_e, &ws.boundary);
        }
        plate_w[0] += plate_adv[0];
        plate_w[1] += plate_adv[1];
        (plate_w, plate_v)
    }

    /// One forward-Euler sub-step of size h from the rates in the workspace (computed for this
    /// state by `advance_explicit`); `plate_w` = the boundary heat flows (bottom, top, side) [W],
    /// `plate_v` = the open plates' water flows (bottom, top) [m³/s] at the plate values `pv`;
    /// `fill_s` = the state's smallest fill time [s] (`Limits::fill_s`: a sub-step within it
    /// skips the pore-full scan, which would find nothing to cut);
    /// `block` = Some(b): the element loops in parallel blocks of b elements (the same bits).
    #[allow(clippy::too_many_arguments)]
    fn explicit_substep(
        &mut self,
        model: &Model,
        s: &mut State,
        h: f64,
        mut plate_w: [f64; 3],
        mut plate_v: [f64; 2],
        pv: &crate::boundary::PlateValues,
        fill_s: f64,
        block: Option<usize>,
    ) -> Result<(), SolverError> {
        use rayon::prelude::*;
        let net = &model.net;
        if model.water && !model.plates.open.is_empty() {
            // what an open plate would put into an element beyond its room goes back to it
            // first (`water::cut_plate_overfill`), with the plate's heat
            let ws = &self.ws;
            let cuts = cut_plate_overfill(
                &model.plates.open,
                |b, i| h * ws.plate_in[i][b],
                |i| explicit_excess(model, s, ws, h, i, 0.0),
            );
            let ws = &mut self.ws;
            let temps = pv.faces_c();
            for c in &cuts {
                let q = c.volume_m3 / h;
                ws.rate_w[c.element] -= q;
                ws.plate_in[c.element][c.face] -= q;
                plate_v[c.face] -= q;
                if model.heat {
                    let a = advected_heat(model.mat.c_liq, temps[c.face], q);
                    ws.rate_e[c.element] -= a;
                    plate_w[c.face] -= a;
                }
            }
            ws.plate_heat.add_water(s, plate_v.map(|q| h * q));
        }
        let ws = &mut self.ws;
        // a non-finite rate stops the step before it touches the state, so that the failure's
        // explanation (failure.rs) sees the state the rates came from; the element is looked
        // for only when there is one
        let nonfinite = |r: &[f64]| any_element(r, block, |x| !x.is_finite());
        let bad = (model.heat && nonfinite(&ws.rate_e)) || (model.water && nonfinite(&ws.rate_w));
        if bad {
            for i in 0..net.n {
                let (qe, qw) = (ws.rate_e[i], ws.rate_w[i]);
                if (model.heat && !qe.is_finite()) || (model.water && !qw.is_finite()) {
                    return Err(SolverError::OutOfRange {
                        time_s: s.time_s,
                        particle: net.particle[i] as usize,
                        message: format!(
                            "explicit step: the flows into the element are {qe} W (heat) and {qw} m³/s (water)"
                        ),
                    });
                }
            }
        }
        if model.heat {
            // compensated: the running sums grow without bound at a steady state (plate_heat.rs)
            ws.plate_heat.add(s, plate_w.map(|q| h * q));
            if !model.has_water_state() {
                // heat alone: the update and `close_all`'s T = e/C, dT/de = 1/C in one pass
                // (in blocks on rayon's threads with `block`: the same bits)
                let c = model.mat.c_heat_only;
                let update = |(((e, t), d), (q, v)): (Written<'_>, HeatRates<'_>)| {
                    *e += h * q / v;
                    *t = *e / c;
                    *d = 1.0 / c;
                };
                match block {
                    Some(b) => {
                        let it = s.e.par_iter_mut().zip(&mut s.t).zip(&mut ws.dtde);
                        let rates = ws.rate_e.par_iter().zip(&net.volume);
                        it.zip(rates).with_min_len(b).for_each(update)
                    }
                    None => {
                        let it = s.e.iter_mut().zip(&mut s.t).zip(&mut ws.dtde);
                        it.zip(ws.rate_e.iter().zip(&net.volume)).for_each(update)
                    }
                }
                return Ok(());
            }
            if !model.water {
                let update = |(e, (q, v)): (&mut f64, (&f64, &f64))| *e += h * q / v;
                let it = ws.rate_e.iter().zip(&net.volume);
                match block {
                    Some(b) => {
                        let it = ws.rate_e.par_iter().zip(&net.volume);
                        s.e.par_iter_mut().zip(it).with_min_len(b).for_each(update)
                    }
                    None => s.e.iter_mut().zip(it).for_each(update),
                }
            }
        }
        if model.water {
            // the inflow that would overfill an element goes back upstream
            // (`water::pore_full`), from the state before the update (W and θ_l: the energy
            // is not read, so its update can share the water's pass below)
            let phi = &ws.mig.phi;
            let inflow = |i: usize, k: usize| {
                let j = net.col[k] as usize;
                pair_flux(h * ws.mig.c[net.csr_pair[k] as usize], phi[i], phi[j])
            };
            let excess = |i: usize, back: f64| explicit_excess(model, s, ws, h, i, back);
            // no element that takes water can fill within the sub-step: nothing to scan (the
            // open plates' cuts above only lower the rates the fill time came from)
            let cuts = match block {
                _ if within_fill_time(h, fill_s) => Vec::new(),
                Some(b) => {
                    let over: Vec<usize> = (0..net.n)
                        .into_par_iter()
                        .with_min_len(b)
                        .filter(|&i| excess(i, 0.0) > 0.0)
                        .collect();
                    let over = over.into_iter();
                    return_overfill_from(&net.row_ptr, &net.col, phi, over, inflow, excess)
                }
                None => return_overfill(&net.row_ptr, &net.col, phi, inflow, excess),
            };
            // one pass: e += h q_e/V (with heat), W and θ_l += h Q/V, and whether θ_l ≤ 0
            let heat = model.heat;
            let dry = |x: f64| !(x > 0.0);
            let update = |(((e, w), th), ((qe, qw), v)): (Written<'_>, Rates<'_>)| {
                if heat {
                    *e += h * qe / v;
                }
                let dw = h * qw / v;
                *w += dw;
                *th += dw;
                dry(*th)
            };
            // the elements lo .. lo + e.len() in one loop (the whole arrays, or one block)
            let (re, rw, vol) = (&ws.rate_e[..], &ws.rate_w[..], &net.volume[..]);
            let elements = |lo: usize, e: &mut [f64], w: &mut [f64], th: &mut [f64]| {
                let hi = lo + e.len();
                let rates = re[lo..hi].iter().zip(&rw[lo..hi]).zip(&vol[lo..hi]);
                let state = e.iter_mut().zip(w).zip(th);
                state.zip(rates).map(update).fold(false, |a, b| a | b)
            };
            let any_dry_updated = match block {
                Some(b) => {
                    s.e.par_chunks_mut(b)
                        .zip(s.w.par_chunks_mut(b))
                        .zip(s.theta_l.par_chunks_mut(b))
                        .enumerate()
                        .map(|(k, ((e, w), th))| elements(k * b, e, w, th))
                        .reduce(|| false, |a, b| a | b)
                }
                None => elements(0, &mut s.e, &mut s.w, &mut s.theta_l),
            };
            // the cut water with the heat it carried (upwind: the sender's temperature)
            let heat = model.heat.then_some((model.mat.c_liq, &s.t[..]));
            let th = Some(&mut s.theta_l[..]);
            apply_cuts(&cuts, &net.volume, &mut s.w, th, heat, &mut s.e);
            // as for the non-finite rates: the first dry element is looked for only when there
            // is one (after cuts, which move water, scanned again)
            let any_dry = if cuts.is_empty() {
                any_dry_updated
            } else {
                any_element(&s.theta_l, block, dry)
            };
            if let Some(i) = any_dry
                .then(|| s.theta_l.iter().position(|&x| dry(x)))
                .flatten()
            {
                return Err(SolverError::OutOfRange {
                    time_s: s.time_s,
                    particle: net.particle[i] as usize,
                    message: format!("explicit water step made θ_l = {} ≤ 0", s.theta_l[i]),
                });
            }
        }
        // the phase change relaxes from the liquid content after migration (the state's own
        // θ_l, read by the closure before it is replaced)
        let f = relaxation_factor(model.mat.k_ph, h);
        self.stats.closure_iterations += close_all_from(model, s, ws, f, true);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::scene::{PackingSource, Plate, Scene, Scheme};
    use crate::{RunResult, Simulation};
    use frostdem_format::{PackingFile, Particle, packing_from_particles};

    /// A jittered simple-cubic lattice of `nx × nx × nz` particles of radius ≈ 1.5 mm, the
    /// neighbours overlapping by ≈ 1 % of the radius (deterministic jitter), contacts listed in
    /// the generator's order.
    fn lattice(nx: usize, nz: usize) -> PackingFile {
        let r = 1.5e-3;
        let d = 1.98 * r;
        let mut seed = 777u64;
        let mut jitter = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2e-5
        };
        let mut ps = Vec::with_capacity(nx * nx * nz);
        for k in 0..nz {
            for j in 0..nx {
                for i in 0..nx {
                    let x = [i, j, k].map(|a| r + a as f64 * d);
                    ps.push(Particle {
                        center: [x[0] + jitter(), x[1] + jitter(), x[2] + jitter()],
                        radius: r * (1.0 + jitter() * 10.0),
                    });
                }
            }
        }
        packing_from_particles(ps, 1e-9, "lattice")
    }

    /// The paper's −7 °C physics, explicit, for 15 min on the lattice from the initial water
    /// content [%] and temperature [°C] `start`, on `threads` of
    /// rayon's threads; `rows_min` lowers the size from which the sub-step runs in parts and
    /// blocks on them (None: the default, so serial at this size). Also returns whether the
    /// pair parts were built.
    fn run(
        packing: &PackingFile,
        top: f64,
        threads: usize,
        rows_min: Option<usize>,
        (initial_water_pct, initial_c): (f64, f64),
    ) -> (RunResult, bool) {
        let mut s = Scene::paper(-7.0);
        s.packing = PackingSource::Path("lattice.json".into());
        s.plates.bottom = Some(Plate::fixed(0.002, 1.0));
        s.plates.top = Some(Plate::fixed(top - 0.002, -7.0));
        s.time.scheme = Scheme::Explicit;
        s.time.dt_s = 60.0;
        s.time.duration_h = Some(0.25);
        s.initial.temperature_c = initial_c;
        s.initial.water_content_pct = initial_water_pct;
        s.output.interval_min = 5.0;
        s.output.snapshot_min = vec![];
        s.output.sensor_heights_m = vec![0.03, 0.02, 0.01];
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut sim = Simulation::new(&s, packing).expect("scene");
            if let Some(m) = rows_min {
                sim.stepper.ws.rows_min_elements = m;
            }
            let r = sim.run(&mut |_| {}).expect("run");
            (r, sim.stepper.ws.pair_parts.is_some())
        })
    }

    /// The paper's −7 °C scene, explicit, on a [`lattice`] of `nz` layers (plates 2 mm inside
    /// its bottom and top), no snapshots, one sensor at 1 cm.
    fn explicit_scene(nz: usize) -> Scene {
        let top = (nz as f64 - 1.0) * 1.98 * 1.5e-3 + 1.5e-3;
        let mut sc = Scene::paper(-7.0);
        sc.packing = PackingSource::Path("lattice.json".into());
        sc.plates.bottom = Some(Plate::fixed(0.002, 1.0));
        sc.plates.top = Some(Plate::fixed(top - 0.002, -7.0));
        sc.time.scheme = Scheme::Explicit;
        sc.output.snapshot_min = vec![];
        sc.output.sensor_heights_m = vec![0.01];
        sc
    }

    /// The limits' fill time is the smallest over the elements: a sub-step within it leaves
    /// every element within its room (the excess the pore-full scan tests is not above 0
    /// anywhere), one a millionth longer overfills one; serial and in blocks alike. On the wet
    /// frozen lattice once a pore has filled (within half an hour).
    #[test]
    fn the_fill_time_is_the_first_overfill_of_the_sub_step() {
        let packing = lattice(8, 12);
        let mut sc = explicit_scene(12);
        sc.initial.temperature_c = -1.5;
        sc.initial.water_content_pct = 37.0;
        let mut sim = Simulation::new(&sc, &packing).expect("scene");
        let mut state = sim.state.clone();
        let (model, n) = (&sim.model, sim.model.net.n);
        // minute by minute until a pore is full (the zones of the last sub-step's start)
        for _ in 0..30 {
            sim.stepper
                .advance(model, &mut state, 60.0)
                .expect("a minute");
            if sim.stepper.ws.mig.full.iter().any(|&f| f) {
                break;
            }
        }
        let pv = model.plate_values(state.time_s);
        sim.stepper.explicit_rates(model, &state, &pv, false, None);
        let ws = &sim.stepper.ws;
        let l = super::explicit_limits(model, &state, ws, None);
        let b = super::explicit_limits(model, &state, ws, Some(8));
        assert_eq!(
            (l.heat, l.water, l.fill_s.to_bits()),
            (b.heat, b.water, b.fill_s.to_bits())
        );
        assert!(ws.mig.full.iter().any(|&f| f), "no pore-full element");
        assert!(l.fill_s > 0.0 && l.fill_s.is_finite(), "{}", l.fill_s);
        let overfilling = |h: f64| {
            (0..n)
                .filter(|&i| super::explicit_excess(model, &state, ws, h, i, 0.0) > 0.0)
                .count()
        };
        let h = l.fill_s * (1.0 - 4.0 * f64::EPSILON);
        assert!(super::within_fill_time(h, l.fill_s));
        assert_eq!(overfilling(h), 0);
        assert!(!super::within_fill_time(l.fill_s * (1.0 + 1e-6), l.fill_s));
        assert!(overfilling(l.fill_s * (1.0 + 1e-6)) >= 1);
    }

    /// A sub-step whose water rates take more than an element holds is refused with the element
    /// named and its θ_l ≤ 0, by the one pass over the elements that updates them, serially and
    /// in blocks on two threads alike; rates that leave every element some water pass.
    #[test]
    fn a_sub_step_that_dries_an_element_is_refused_naming_it() {
        let packing = lattice(6, 8);
        let sc = explicit_scene(8);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(|| {
            let mut sim = Simulation::new(&sc, &packing).expect("scene");
            let n = sim.model.net.n;
            let k = n / 2;
            let h = 10.0;
            let pv = sim.model.plate_values(0.0);
            for (block, drains) in [(None, 2.0), (Some(8), 2.0), (None, 0.5), (Some(8), 0.5)] {
                let mut state = sim.state.clone();
                let ws = &mut sim.stepper.ws;
                ws.rate_e.iter_mut().for_each(|x| *x = 0.0);
                ws.rate_w.iter_mut().for_each(|x| *x = 0.0);
                // element k loses `drains` times its liquid water over the sub-step
                ws.rate_w[k] = -drains * state.theta_l[k] * sim.model.net.volume[k] / h;
                let r = sim.stepper.explicit_substep(
                    &sim.model, &mut state, h, [0.0; 3], [0.0; 2], &pv, 0.0, block,
                );
                if drains > 1.0 {
                    match r {
                        Err(crate::SolverError::OutOfRange {
                            particle, message, ..
                        }) => {
                            assert_eq!(particle, sim.model.net.particle[k] as usize, "{block:?}");
                            assert!(message.contains("≤ 0"), "{message}");
                        }
                        other => panic!("{block:?}: {other:?}"),
                    }
                } else {
                    assert!(r.is_ok(), "{block:?}: {r:?}");
                    assert!(state.theta_l[k] > 0.0 && state.w[k] < sim.state.w[k]);
                }
            }
        });
    }

    /// The explicit sub-step with water migration run on two and three threads (the water pass
    /// in two and three parts of the elements, whose boundary pairs each part computes, and the
    /// element loops in blocks; the size from which it does so lowered to this 5,400-element
    /// lattice) gives the serial sub-step's results to the last bit: the step counts and
    /// stability limits, the sensors, the water profile, the pore-full count and the balances.
    /// The second start is wet and frozen below −1 °C, so pores fill and their inflows close.
    #[test]
    fn the_water_sub_step_in_parts_on_threads_has_the_serial_bits() {
        let (nx, nz) = (15, 24);
        let packing = lattice(nx, nz);
        let top = (nz as f64 - 1.0) * 1.98 * 1.5e-3 + 1.5e-3;
        for start in [(26.0, -0.5), (37.0, -1.5)] {
            let water = start.0;
            let (a, rows_a) = run(&packing, top, 1, None, start);
            let (b, rows_b) = run(&packing, top, 2, Some(0), start);
            let (c, rows_c) = run(&packing, top, 2, None, start);
            let (d, rows_d) = run(&packing, top, 3, Some(0), start);
            assert!(
                !rows_a && rows_b && !rows_c && rows_d,
                "parts only when asked"
            );
            assert!(a.stats.substeps > 10 * a.stats.steps, "{:?}", a.stats);
            assert!(a.energy_residual_rel.abs() < 1e-12 && a.water_residual_rel.abs() < 1e-12);
            if water > 30.0 {
                assert!(a.stats.max_pore_full > 0, "pores fill: {:?}", a.stats);
            }
            let bits = |r: &RunResult| -> Vec<u64> {
                let mut v: Vec<u64> = r
                    .sensor_temps_c
                    .iter()
                    .flatten()
                    .map(|x| x.to_bits())
                    .collect();
                v.extend(r.water_profile_fine.values.iter().map(|x| x.to_bits()));
                v.extend(r.temperature_profile.values.iter().map(|x| x.to_bits()));
                v.push(r.energy_residual_rel.to_bits());
                v.push(r.water_residual_rel.to_bits());
                v
            };
            let others = [
                (&b, "two parts"),
                (&c, "two threads, serial below the size"),
                (&d, "three parts"),
            ];
            for (x, name) in others {
                assert_eq!(a.stats, x.stats, "{name}, w0 {water} %");
                assert!(bits(&a) == bits(x), "{name}, w0 {water} %: other bits");
            }
        }
    }
}
