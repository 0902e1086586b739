//! Per-element and per-row work of one Newton iterate of the adaptive step: the phase-change
//! closure of every element, the fluxes (heads, migration zones, conduction, migration and
//! the heat it carries, plates) and the balance projection after Newton (with the pore-full
//! block made exact there).

use super::{ACTIVITY_MAX_FLIPS, Work};
use crate::heat::{conduction_rows, frozen_factor, heat_capacity};
use crate::integrators::PAR_ELEMS;
use crate::linalg::team::{SharedMut, for_blocks, halves};
use crate::model::Model;
use crate::phase_change::{CoupledClosure, equilibrate_coupled};
use crate::water::{
    activity, advected_heat, apply_cuts, cut_plate_overfill, half_conductance,
    half_impedance_slopes, head, lens_head, migration_rows, pair_conductance, pair_flux,
    relative_conductivity, return_overfill_from,
};

/// `body(start, a, b, …)` on every block of [`PAR_ELEMS`] elements of `0..n`, where `start` is
/// the block's first element and `a, b, …` are the block's parts of the slices given as
/// `a = &mut ws.a, b = &mut ws.b, …` (each borrowed mutably for the whole loop); the blocks are
/// claimed in turn by the two threads of the team ([`for_blocks`]), the arithmetic per element
/// the same either way. Evaluates to the sum of what the calls return (`u64`, e.g. closure
/// iterations).
macro_rules! in_element_blocks {
    ($n:expr, $body:expr, $($name:ident = $slice:expr),+ $(,)?) => {{
        $(let $name = SharedMut::new($slice);)+
        for_blocks($n, PAR_ELEMS, |r| {
            // SAFETY: `for_blocks` hands each block's range to one call only, so no two calls
            // share an element of any slice
            unsafe { ($body)(r.start, $($name.chunk(r.clone())),+) }
        })
    }};
}

/// Element i's shares (δe [J/m³], δW [-]) of its component's energy and water residuals in
/// [`project_balances`]: δe = R_e,c cap_i wt_i / Σ V cap wt (0 without heat), δW = R_W,c ww_i /
/// Σ V ww, with the sums in `ws.comp_sums` (the water weight sum over the elements the
/// projection keeps, [`cap_water_projection`]).
#[inline]
fn projection_shares(model: &Model, ws: &Work, i: usize) -> (f64, f64) {
    let s = ws.comp_sums[ws.comp[i] as usize];
    let de = if model.heat {
        s[0] * ws.cap[i] * ws.wt[i] / s[2]
    } else {
        0.0
    };
    (de, s[1] * ws.ww[i] / s[3])
}

/// Adds the plate heat flows at the work arrays' temperatures `ws.t` and plate values to
/// `ws.rate_e` (over the boundary elements) and puts their (bottom, top, side) totals [W] into
/// `ws.plate_q`.
fn add_plate_heat(model: &Model, ws: &mut Work) {
    ws.plate_q = model.add_plate_heat(&ws.plate_now, &ws.fk, &ws.t, &mut ws.rate_e, &ws.boundary);
}

/// Projects the iterate (e_it, W_it) onto the step's energy and water balances, one connected
/// component c of the contact network at a time. With the residual sums
/// R_e,c = Σ_{i∈c} [V_i (e_i − ê_i) − γ q_i] [J] and R_W,c = Σ_{i∈c} V_i (W_i − Ŵ_i) [m³], where
/// q_i [W] is element i's plate heat flow (positive into the element) at the iterate's
/// temperatures `ws.t` (the last Newton update's linearisation, T + ∂T/∂e δe + ∂T/∂W δW: the
/// iterate's fluxes are not evaluated again) — the internal fluxes cancel pairwise in a
/// component's sum of V (e − ê) − γ F; with open plates R_W,c also takes out γ Q_ib, their
/// water flow at the last evaluated heads (and q_i includes the heat that water carries) —
///
///   e_i ← e_i − R_e,c C_i w_T,i / Σ_{j∈c} V_j C_j w_T,j,   W_i ← W_i − R_W,c w_W,i / Σ_{j∈c} V_j w_W,j,
///
/// so every component's Σ V (e − ê) = γ Σ q and Σ V (W − Ŵ) = 0 hold to round-off, each element
/// of a component moving by the same number of error-weight units (C_i w_T,i is element i's
/// temperature weight in enthalpy units), and an element without contacts keeps its own
/// balance. The boundary totals (bottom, top, side) of the q_i go into `ws.plate_q` for the step's
/// boundary heat, so the heat booked is the heat the projection balanced. The sums are what
/// Newton's iteration error leaves, a fraction of the tolerance. (Setting each element from its
/// own fluxes, e_i = ê_i + γ F_e,i/V_i, moves it by its residual instead: Newton's iteration
/// error times γλ ≈ 10² in the stiff conduction modes, which then needed a residual test and
/// about twice the Newton iterations.)
pub(super) fn project_balances(model: &Model, ws: &mut Work, gamma: f64) {
    let net = &model.net;
    // the plate flows per element into rate_e (scratch after Newton)
    ws.rate_e.fill(0.0);
    add_plate_heat(model, ws);
    let open = model.water && !model.plates.open.is_empty();
    if open {
        // the open plates' flows at the last evaluated heads (rate_w is scratch here), the heat
        // their water carries at the iterate's temperatures
        ws.rate_w.fill(0.0);
        ws.plate_v = open_plate_flows(model, ws);
    }
    let sums = &mut ws.comp_sums;
    sums.iter_mut().for_each(|s| *s = [0.0; 4]);
    for i in 0..net.n {
        let v = net.volume[i];
        let s = &mut sums[ws.comp[i] as usize];
        s[0] += v * (ws.e_it[i] - ws.e_hat[i]) - gamma * ws.rate_e[i];
        s[1] += v * (ws.w_it[i] - ws.w_hat[i]);
        if open {
            s[1] -= gamma * ws.rate_w[i];
        }
        s[2] += v * ws.cap[i] * ws.wt[i];
        s[3] += v * ws.ww[i];
    }
    let capped = model.water && cap_water_projection(model, ws);
    {
        // element by element in the two halves of the team (no sums: the same bits either way)
        let (e_it, w_it, th_proj) = (
            SharedMut::new(&mut ws.e_it),
            SharedMut::new(&mut ws.w_it),
            SharedMut::new(&mut ws.th_proj),
        );
        let (sums, comp, cap, wt, ww) = (&ws.comp_sums, &ws.comp, &ws.cap, &ws.wt, &ws.ww);
        let (capped_i, th, cl) = (&ws.capped, &ws.th, &ws.cl);
        halves(net.n, net.n / 2, |r| {
            // SAFETY: the half this call was handed
            let (e_it, w_it, th_proj) = unsafe {
                (
                    e_it.chunk(r.clone()),
                    w_it.chunk(r.clone()),
                    th_proj.chunk(r.clone()),
                )
            };
            for (k, i) in r.enumerate() {
                // projection_shares, on the fields
                let sc = sums[comp[i] as usize];
                let de = if model.heat {
                    sc[0] * cap[i] * wt[i] / sc[2]
                } else {
                    0.0
                };
                let dw = sc[1] * ww[i] / sc[3];
                if model.heat {
                    e_it[k] -= de;
                }
                if model.water {
                    let dw = if capped && capped_i[i] { 0.0 } else { dw };
                    w_it[k] -= dw;
                    th_proj[k] = th[i] - cl[i][2] * de - cl[i][3] * dw;
                }
            }
        });
    }
    if open {
        cut_open_plate_overfill(model, ws, gamma);
    }
    if model.water {
        hand_back_overfill(model, ws, gamma);
    }
}

/// Adds the open plates' water flows at the work arrays' heads, half-conductances and pore-full
/// flags (`Model::add_plate_water`) to `rate_w`, the heat their water carries to `rate_e` and
/// `plate_q`, and keeps per element their (C_ib, Q_ib) for the Newton matrix
/// (`sys.plate_water`) and Q_ib per face (`plate_in`, for [`cut_open_plate_overfill`]); returns
/// the (bottom, top) water totals [m³/s].
fn open_plate_flows(model: &Model, ws: &mut Work) -> [f64; 2] {
    let Work {
        plate_now,
        half,
        phi,
        full,
        t,
        rate_w,
        rate_e,
        plate_in,
        sys,
        plate_q,
        ..
    } = ws;
    let pw = &mut sys.plate_water;
    pw.fill([0.0; 2]);
    plate_in.fill([0.0; 2]);
    let (v, adv) = model.add_plate_water(
        plate_now,
        half,
        phi,
        Some(full),
        t,
        rate_w,
        None,
        Some(rate_e),
        |b, i, c, q| {
            pw[i][0] += c;
            pw[i][1] += q;
            plate_in[i][b] = q;
        },
    );
    plate_q[0] += adv[0];
    plate_q[1] += adv[1];
    v
}

/// The pore-full block at the open plates ([`cut_plate_overfill`]): an element touching an open
/// plate that the projected step leaves above its room ([`adaptive_excess`]) hands back to the
/// plate what the plate brought it over the step (γ Q_ib), up to its excess, with the heat that
/// water carried (ρ_w c_w T_b per volume); the plate's booked water and heat (`plate_v`,
/// `plate_q`) lose the same amounts, so both balances stay closed.
fn cut_open_plate_overfill(model: &Model, ws: &mut Work, gamma: f64) {
    let cuts = {
        let ws = &*ws;
        cut_plate_overfill(
            &model.plates.open,
            |b, i| gamma * ws.plate_in[i][b],
            |i| adaptive_excess(model, ws, gamma, i, 0.0),
        )
    };
    let temps = ws.plate_now.faces_c();
    for c in &cuts {
        let (i, vol) = (c.element, c.volume_m3);
        let v = model.net.volume[i];
        ws.w_it[i] -= vol / v;
        ws.th_proj[i] -= ws.cl[i][3].clamp(0.0, 1.0) * vol / v;
        ws.plate_in[i][c.face] -= vol / gamma;
        ws.plate_v[c.face] -= vol / gamma;
        if model.heat {
            let a = advected_heat(model.mat.c_liq, temps[c.face], vol);
            ws.e_it[i] -= a / v;
            ws.plate_q[c.face] -= a / gamma;
        }
    }
}

/// Leaves out of the water projection of [`project_balances`] each element that its share
/// would put above θ_s (θ_l moved along the closure's derivatives, as in [`adaptive_excess`]),
/// the share going to the other elements of its component instead (their weight sum in
/// `comp_sums[c][3]`, the left-out elements in `capped`), repeated until no further element
/// crosses; returns whether any was left out (otherwise nothing is changed). Only a share that
/// adds water can overfill: it is Newton's iteration error, but an element at θ_s inside a block
/// of full elements (its inflow closed, no neighbour above its head) cannot hand it back
/// upstream, and at w0 = 38.8 % such an element walked up to 2.6e-12 above θ_s over the run.
/// A component whose every element is left out keeps the plain projection (the balance first).
fn cap_water_projection(model: &Model, ws: &mut Work) -> bool {
    let (net, ts) = (&model.net, model.mat.theta_s);
    let crosses = |ws: &Work, i: usize| {
        let (de, dw) = projection_shares(model, ws, i);
        dw < 0.0 && ws.th[i] - ws.cl[i][2] * de - ws.cl[i][3] * dw > ts
    };
    if !(0..net.n).any(|i| crosses(ws, i)) {
        return false;
    }
    let ncomp = ws.comp_sums.len();
    let all: Vec<f64> = ws.comp_sums.iter().map(|c| c[3]).collect();
    let mut plain = vec![false; ncomp];
    ws.capped.fill(false);
    loop {
        let mut changed = false;
        for i in 0..net.n {
            if !ws.capped[i] && !plain[ws.comp[i] as usize] && crosses(ws, i) {
                ws.capped[i] = true;
                changed = true;
            }
        }
        if !changed {
            return true;
        }
        let mut kept = vec![0.0f64; ncomp];
        for i in 0..net.n {
            if !ws.capped[i] {
                kept[ws.comp[i] as usize] += net.volume[i] * ws.ww[i];
            }
        }
        for c in 0..ncomp {
            if kept[c] > 0.0 {
                ws.comp_sums[c][3] = kept[c];
            } else {
                plain[c] = true;
                ws.comp_sums[c][3] = all[c];
            }
        }
        for i in 0..net.n {
            if plain[ws.comp[i] as usize] {
                ws.capped[i] = false;
            }
        }
    }
}

/// The pore-full block at the end of the step (`water::return_overfill`): water that the step put
/// into an element beyond its room (its migration over γ, with the fluxes of the final iterate,
/// or the BDF2 history term a2 (W_n − W_{n−1}) of an element that was filling) goes back to its
/// upstream neighbours, in proportion to the flow each pair carries into it or would carry
/// without the pore-full flag (K_s ĥ_i ĥ_j G (φ_j − φ_i) γ), with the heat it carried (the
/// sender's temperature, upwind as in `migration_rows`). Without it, an element not full at the
/// start of the step kept its inflow open throughout, and one flagged full kept filling by the
/// history term: θ_l ended up to 4.0e-4 above θ_s (w0 = 38.5 %). Antisymmetric transfers: both
/// balances stay closed. A step in which no element overfills is unchanged.
fn hand_back_overfill(model: &Model, ws: &mut Work, gamma: f64) {
    let net = &model.net;
    let k_s = model.mat.k_sat;
    let share = |i: usize, k: usize| {
        let j = net.col[k] as usize;
        let c = pair_conductance(
            gamma * k_s,
            ws.half[i],
            ws.half[j],
            net.g[net.csr_pair[k] as usize],
        );
        pair_flux(c, ws.phi[i], ws.phi[j])
    };
    // the elements over their room before any hand-back, found in the two halves of the team
    // (in order: the same cuts as the serial scan)
    let (a, b) = halves(net.n, net.n / 2, |r| {
        r.filter(|&i| adaptive_excess(model, ws, gamma, i, 0.0) > 0.0)
            .collect::<Vec<_>>()
    });
    let over = a.into_iter().chain(b);
    let cuts = return_overfill_from(&net.row_ptr, &net.col, &ws.phi, over, share, |i, back| {
        adaptive_excess(model, ws, gamma, i, back)
    });
    let heat = model.heat.then_some((model.mat.c_liq, &ws.t[..]));
    apply_cuts(&cuts, &net.volume, &mut ws.w_it, None, heat, &mut ws.e_it);
}

/// The volume [m³] by which element i, at the projected iterate plus `back` [m³] handed back
/// to it, is above its room, with θ_l moved along the closure's ∂θ_l/∂W from its last
/// evaluation (exact for an unfrozen element, θ_l = W − f Î):
/// - θ_l ≤ θ_s (converted to water through ∂θ_l/∂W);
/// - θ_l + θ_i ≤ φ (through ∂(θ_l + θ_i)/∂W): for an element without ice the whole excess; for
///   one with ice and not pore-full at the start of the step at most the volume migration
///   brought it in this step (freezing may expand the water beyond the pore space: no heave);
///   none for a frozen element flagged full (its inflow is closed), nor for an ice-lens element
///   (`ws.lens`: the water beyond its pore space is its segregated ice).
fn adaptive_excess(model: &Model, ws: &Work, gamma: f64, i: usize, back: f64) -> f64 {
    let m = &model.mat;
    let net = &model.net;
    let v = net.volume[i];
    let r = m.rho_w / m.rho_i;
    let dw = back / v;
    let dth = ws.cl[i][3].clamp(0.0, 1.0);
    let th = ws.th_proj[i] + dth * dw;
    let w = ws.w_it[i] + dw;
    let ice = (w - th).max(0.0);
    let over_s = if dth > 0.0 {
        v * (th - m.theta_s) / dth
    } else {
        f64::NEG_INFINITY
    };
    let over_pores = v * (th + r * ice - m.porosity) / (dth + r * (1.0 - dth));
    let over_pores = if ws.lens[i] {
        // an ice lens: the water beyond its pore space stays there and freezes
        f64::NEG_INFINITY
    } else if ice <= 0.0 {
        over_pores
    } else if ws.full[i] {
        f64::NEG_INFINITY
    } else {
        let brought: f64 = (net.row_ptr[i] as usize..net.row_ptr[i + 1] as usize)
            .map(|k| (gamma * ws.sys.coef[k][2]).max(0.0))
            .sum();
        over_pores.min(brought)
    };
    over_s.max(over_pores)
}

/// The connected components of the CSR graph: the component of each element (numbered from 0
/// in order of their first element) and their count.
pub(super) fn components(row_ptr: &[u32], col: &[u32]) -> (Vec<u32>, usize) {
    let n = row_ptr.len() - 1;
    let mut comp = vec![u32::MAX; n];
    let mut count = 0u32;
    let mut stack = Vec::new();
    for start in 0..n {
        if comp[start] != u32::MAX {
            continue;
        }
        comp[start] = count;
        stack.push(start);
        while let Some(i) = stack.pop() {
            for &j in &col[row_ptr[i] as usize..row_ptr[i + 1] as usize] {
                if comp[j as usize] == u32::MAX {
                    comp[j as usize] = count;
                    stack.push(j as usize);
                }
            }
        }
        count += 1;
    }
    (comp, count as usize)
}

/// The closure of every element at the iterate (e_it, w_it): θ_l, T and the closure
/// derivatives `cl` = (∂T/∂e, ∂T/∂W, ∂θ/∂e, ∂θ/∂W), and the sensible heat capacity `cap`.
/// Returns the closure iterations.
pub(super) fn close(model: &Model, ws: &mut Work, f: f64) -> u64 {
    let m = &model.mat;
    let n = model.net.n;
    let has_w = model.has_water_state();
    let eps = m.onset_width;
    let (e, w, ih, tf) = (&ws.e_it, &ws.w_it, &ws.i_hat, &ws.t_fixed);
    let body = |start: usize,
                th: &mut [f64],
                t: &mut [f64],
                cl: &mut [[f64; 4]],
                cap: &mut [f64]|
     -> u64 {
        let mut its = 0u64;
        for k in 0..th.len() {
            let i = start + k;
            let r: CoupledClosure = if !has_w {
                let c = m.c_heat_only;
                CoupledClosure {
                    theta_l: 0.0,
                    t: e[i] / c,
                    dt_de: 1.0 / c,
                    dt_dw: 0.0,
                    dth_de: 0.0,
                    dth_dw: 0.0,
                    iterations: 0,
                }
            } else if !model.heat {
                let wi = w[i];
                let (old, dold) = old_of(wi, ih[i]);
                let (th_, dth) = if model.phase {
                    let (u, _, uw) = m.curve.unfrozen_smooth(tf[i], wi, eps);
                    (
                        (f * old + (1.0 - f) * u).clamp(0.0, wi),
                        f * dold + (1.0 - f) * uw,
                    )
                } else {
                    (wi, 1.0)
                };
                CoupledClosure {
                    theta_l: th_,
                    t: tf[i],
                    dt_de: 0.0,
                    dt_dw: 0.0,
                    dth_de: 0.0,
                    dth_dw: dth,
                    iterations: 0,
                }
            } else if !model.phase {
                let wi = w[i];
                let c = heat_capacity(m, wi, wi);
                let ti = e[i] / c;
                CoupledClosure {
                    theta_l: wi,
                    t: ti,
                    dt_de: 1.0 / c,
                    dt_dw: -ti * m.c_liq / c,
                    dth_de: 0.0,
                    dth_dw: 1.0,
                    iterations: 0,
                }
            } else {
                let wi = w[i];
                let (old, dold) = old_of(wi, ih[i]);
                equilibrate_coupled(m, eps, e[i], wi, old, dold, f, th[k])
            };
            th[k] = r.theta_l;
            t[k] = r.t;
            cl[k] = [r.dt_de, r.dt_dw, r.dth_de, r.dth_dw];
            cap[k] = if has_w {
                heat_capacity(m, w[i], r.theta_l)
            } else {
                m.c_heat_only
            };
            its += r.iterations as u64;
        }
        its
    };
    // in blocks claimed in turn by the two threads of the team (the closure's iteration count
    // varies by element)
    in_element_blocks!(
        n,
        body,
        th = &mut ws.th,
        t = &mut ws.t,
        cl = &mut ws.cl,
        cap = &mut ws.cap,
    )
}

/// Marks an element whose sharp activity has not been evaluated in the current attempt.
pub(super) const ACT_UNSET: u8 = 2;

/// The sharp migration activity `a` (0 or 1) of one element at a Newton iterate, with
/// switch locking: the first [`ACTIVITY_MAX_FLIPS`] flips of an attempt are taken, a further one
/// is refused and the element keeps its last value for the rest of the attempt. An element in a
/// sliding mode (active it cools below T_s, inactive it warms above) has no implicit solution on
/// either side of the switch; locked, Newton converges to a state within the iteration's reach
/// of T_s (a Filippov selection a ∈ {0, 1} at T ≈ T_s), and the error test judges the step.
#[inline]
fn locked_activity(a: f64, last: &mut u8, flips: &mut u8) -> f64 {
    let now = u8::from(a > 0.0);
    if *last == ACT_UNSET {
        *last = now;
    } else if now != *last {
        if *flips < ACTIVITY_MAX_FLIPS {
            *flips += 1;
            *last = now;
        } else {
            return f64::from(*last);
        }
    }
    a
}

/// θ_old = W − Î of the ice equation, kept in [0, W], and ∂θ_old/∂W.
#[inline]
fn old_of(w: f64, i_hat: f64) -> (f64, f64) {
    let old = w - i_hat.max(0.0);
    if old < 0.0 { (0.0, 0.0) } else { (old, 1.0) }
}

/// Per element at the iterate: the migration activity a(T) (sharp switches locked, see
/// `locked_activity`), the half-conductance ĥ = a · 10^(F θ_ice/2) (10^(F Q/2) on the ice
/// share; times √k_r(θ_l) with Mualem) and its log-derivatives ∂ ln ĥ/∂T, ∂ ln ĥ/∂(W − θ_l) and
/// ∂ ln ĥ/∂θ_l (`water::half_impedance_slopes`, Mualem's ½ d ln k_r/dθ_l), and,
/// where it migrates, the total head φ and dφ/dθ_l
/// (`water::head`; for an ice-lens element flagged at the start of the step, the suction
/// shifted by `water::lens_suction` through `water::lens_head`, a constant in the head while s > (ρ_w/ρ_i) σ); zeros where
/// it does not.
fn zones_and_heads(model: &Model, ws: &mut Work) {
    let (net, m, n) = (&model.net, &model.mat, model.net.n);
    let (th, t, w, c, lens) = (&ws.th, &ws.t, &ws.w_it, &net.center, &ws.lens);
    let mualem = m.mualem_l.is_some();
    let body = |start: usize,
                phi: &mut [f64],
                dphi: &mut [f64],
                half: &mut [f64],
                dlt: &mut [f64],
                dli: &mut [f64],
                dll: &mut [f64],
                act: &mut [u8],
                flips: &mut [u8]|
     -> u64 {
        for k in 0..phi.len() {
            let i = start + k;
            let (mut a, da) = activity(t[i], m.t_seg, m.seg_width);
            if m.seg_width <= 0.0 {
                a = locked_activity(a, &mut act[k], &mut flips[k]);
            }
            if a > 0.0 {
                let ice = m.ice(w[i], th[i]);
                half[k] = half_conductance(m, a, ice, th[i]);
                dlt[k] = da / a;
                // ∂ ln √I/∂θ_i (×ρ_w/ρ_i per unit of W − θ_l) and ∂ ln √I/∂θ_l (0 on the ice
                // content; both move on the ice share), plus ½ d ln k_r/dθ_l with Mualem
                let (si, sl) = if ice > 0.0 {
                    half_impedance_slopes(m, ice, th[i])
                } else {
                    (0.0, 0.0)
                };
                dli[k] = si * m.rho_w / m.rho_i;
                dll[k] = if mualem {
                    sl + 0.5 * relative_conductivity(m, th[i]).1
                } else {
                    sl
                };
                let (pv, dp) = match m.lens_shift_pa {
                    // an ice-lens element: φ = −max(0, s − (ρ_w/ρ_i) σ)/(ρ_w g) + z
                    Some(shift) if lens[i] => lens_head(m, th[i], c[i][2], shift),
                    _ => head(m, th[i], c[i][2]),
                };
                phi[k] = pv;
                dphi[k] = dp;
            } else {
                half[k] = 0.0;
                dphi[k] = 0.0;
                dlt[k] = 0.0;
                dli[k] = 0.0;
                dll[k] = 0.0;
            }
        }
        0
    };
    // in blocks claimed in turn by the two threads of the team
    in_element_blocks!(
        n,
        body,
        phi = &mut ws.phi,
        dphi = &mut ws.dphi,
        half = &mut ws.half,
        dlt = &mut ws.dlh_t,
        dli = &mut ws.dlh_i,
        dll = &mut ws.dlh_l,
        act = &mut ws.act,
        flips = &mut ws.flips,
    );
}

/// Fluxes at the iterate: heads, activity and impedance per element, then one pass over the
/// pairs for the water conductances `cw`, water rates `rate_w` [m³/s], conduction and advected
/// heat `rate_e` [W] (positive into the element), plus the plate flows.
pub(super) fn fluxes(model: &Model, ws: &mut Work) {
    let net = &model.net;
    let m = &model.mat;
    let n = net.n;
    let has_w = model.has_water_state();
    if let Some(ratio) = model.kfr_ratio {
        for i in 0..n {
            ws.fk[i] = frozen_factor(ratio, ws.w_it[i], ws.th[i]);
        }
    }
    if model.water {
        zones_and_heads(model, ws);
    }
    // conduction and migration row by row (in blocks of rows, see below);
    // the Newton matrix's conductances and flows come with them
    let heat = model.heat;
    let fk = model.kfr_ratio.map(|_| &ws.fk[..]);
    let full = has_w.then_some(&ws.full[..]);
    let (t, half, phi) = (&ws.t, &ws.half, &ws.phi);
    let advect = heat.then_some((m.c_liq, &t[..]));
    let rows = |lo: usize, re: &mut [f64], rw: &mut [f64], coef: &mut [[f64; 3]]| {
        if heat {
            conduction_rows(
                &net.row_ptr,
                &net.col,
                &net.csr_pair,
                &net.h,
                fk,
                t,
                lo,
                re,
                |k, hk| coef[k][0] = hk,
            );
        } else {
            re.fill(0.0);
        }
        if model.water {
            migration_rows(
                &net.row_ptr,
                &net.col,
                &net.csr_pair,
                m.k_sat,
                &net.g,
                half,
                phi,
                full,
                advect,
                lo,
                rw,
                re,
                |k, c, q| {
                    coef[k][1] = c;
                    coef[k][2] = q;
                },
            );
        } else {
            rw.fill(0.0);
        }
    };
    // in blocks of rows claimed in turn by the two threads (migration runs only in the
    // unfrozen rows, so the cost per row varies); each row's arithmetic is the same either way
    let (re, rw, coef) = (
        SharedMut::new(&mut ws.rate_e),
        SharedMut::new(&mut ws.rate_w),
        SharedMut::new(&mut ws.sys.coef),
    );
    for_blocks(n, PAR_ELEMS, |r| {
        let (k0, k1) = (net.row_ptr[r.start] as usize, net.row_ptr[r.end] as usize);
        // SAFETY: `for_blocks` hands each block of rows (and so its entries) to one call only
        let (re, rw, coef) =
            unsafe { (re.chunk(r.clone()), rw.chunk(r.clone()), coef.chunk(k0..k1)) };
        rows(r.start, re, rw, coef);
        0
    });
    add_plate_heat(model, ws);
    if model.water && !model.plates.open.is_empty() {
        // the open plates after the pairs, and their (C_ib, Q_ib) for the Newton matrix
        open_plate_flows(model, ws);
    }
}
