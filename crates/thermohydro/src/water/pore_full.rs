//! The pore-full block (MODEL §6: an element whose pore space is full takes no inflow), made
//! exact at the end of a step: water that a step's migration would put into an element beyond
//! its room ([`free_room`]) is handed back to the elements it came from.
//!
//! The schemes flag pore-full elements ([`super::pore_full`]) at the start of a step and close
//! their inflow ([`super::inflow_blocked`]). An element just short of full keeps its inflow
//! open for the whole step, so one step's inflow can overfill it. [`return_overfill`] cuts the
//! inflows of an element whose step would leave it above its room (θ_l ≤ θ_s and θ_l + θ_i ≤ φ
//! for what migration brings) by the excess, pair by pair in proportion to their volumes; the
//! cut water goes back to the elements that sent it (as if that part of the flow had stopped
//! when the element filled). Those upstream elements may then be over their own room, so the
//! cut cascades upstream: the elements are handled in increasing order of their head φ, and
//! every flow goes from a higher head to a lower one, so each element is handled once, after
//! everything it sent water to. A cut moves water between elements only (antisymmetric volume
//! transfers, [`apply_cuts`]): Σ V W is unchanged, and the heat the water carried moves with
//! it, so Σ V e is unchanged too. A step in which no element overfills is not touched (its
//! arithmetic is unchanged).

use std::cmp::{Ordering, Reverse};
use std::collections::{BinaryHeap, HashMap};

use crate::material::Material;

/// The volume [m³] that migration may still bring into an element of volume `v` [m³] with
/// liquid content `theta_l` and ice content `theta_ice` [-] (migration changes θ_l and W alike,
/// not θ_i): V · max(0, min(max(θ_s, θ_l) − θ_l, φ − θ_l − θ_i)), i.e. up to θ_l = θ_s (an
/// element already above θ_s has no room) and up to a full pore space θ_l + θ_i = φ.
#[inline]
pub fn free_room(m: &Material, v: f64, theta_l: f64, theta_ice: f64) -> f64 {
    let pores = theta_l + theta_ice;
    v * (m.theta_s.max(theta_l) - theta_l)
        .min(m.porosity - pores)
        .max(0.0)
}

/// The fill time [s] of an element with free room `room` [m³] ([`free_room`]) and net water
/// inflow `inflow` [m³/s]: room / inflow for an inflow, ∞ for none (inflow ≤ 0, or NaN: an
/// element that takes no water cannot overfill). With t_fill the smallest fill time of the
/// elements that are not pore-full, a sub-step for which [`within_fill_time`] holds overfills
/// none of them.
#[inline(always)]
pub fn fill_time(room: f64, inflow: f64) -> f64 {
    if inflow > 0.0 {
        room / inflow
    } else {
        f64::INFINITY
    }
}

/// Whether a sub-step of `h` [s] is short enough to overfill no element whose [`fill_time`] is
/// at least `t_fill` [s]: h ≤ t_fill (1 − 4ε). The margin covers the roundings of the quotient
/// and of the product (fl(room/q) ≤ (room/q)(1 + ε), fl(h q) ≤ h q (1 + ε)), so then
/// fl(h q) < room, and the sub-step's excess h q − room (the step's test, with nothing handed
/// back) is not above 0 in floating point; false for a NaN `t_fill`.
#[inline]
pub fn within_fill_time(h: f64, t_fill: f64) -> bool {
    h <= t_fill * (1.0 - 4.0 * f64::EPSILON)
}

/// Applies the cuts of [`return_overfill`] to the water contents `w` (and the liquid contents
/// `theta_l` if given, which migration changes alike) of the elements with volumes `volume`
/// [m³]: W_from −= v/V_from, W_to += v/V_to per cut; with `heat` = Some((ρ_w c_w, T)) the heat
/// the cut water carried, ρ_w c_w T_to v ([`super::advected_heat`] at the sender's
/// temperature, upwind), moves the same way between the enthalpy densities `e` [J/m³].
pub fn apply_cuts(
    cuts: &[Cut],
    volume: &[f64],
    w: &mut [f64],
    mut theta_l: Option<&mut [f64]>,
    heat: Option<(f64, &[f64])>,
    e: &mut [f64],
) {
    for c in cuts {
        let (vf, vt) = (volume[c.from], volume[c.to]);
        w[c.from] -= c.volume_m3 / vf;
        w[c.to] += c.volume_m3 / vt;
        if let Some(th) = theta_l.as_deref_mut() {
            th[c.from] -= c.volume_m3 / vf;
            th[c.to] += c.volume_m3 / vt;
        }
        if let Some((cl, t)) = heat {
            let a = super::advected_heat(cl, t[c.to], c.volume_m3);
            e[c.from] -= a / vf;
            e[c.to] += a / vt;
        }
    }
}

/// One cut of [`return_overfill`]: `volume_m3` [m³] of water goes back from element `from`
/// (the overfilled receiver) to element `to` (the neighbour it came from).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cut {
    /// The receiver whose inflow is cut (sample index).
    pub from: usize,
    /// The neighbour the water came from and goes back to (sample index).
    pub to: usize,
    /// Volume handed back [m³] (> 0).
    pub volume_m3: f64,
}

/// An element ordered by its head (a min-heap through `Reverse`; `total_cmp` orders a NaN too).
struct ByHead(f64, usize);

impl PartialEq for ByHead {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == Ordering::Equal
    }
}
impl Eq for ByHead {}
impl PartialOrd for ByHead {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for ByHead {
    fn cmp(&self, o: &Self) -> Ordering {
        self.0.total_cmp(&o.0).then(self.1.cmp(&o.1))
    }
}

/// The cuts that keep every element within its room (module doc), on the CSR contact graph
/// (`row_ptr`, `col`) with the heads `phi` [m] the step's flows ran down:
/// - `inflow(i, k)`: the share of element i's excess that goes back through its CSR entry k
///   (to element `col[k]`, whose head must be above φ_i): the volume [m³] that entered i from
///   there over the step, or would have without the pore-full flag; ≤ 0 for none;
/// - `excess(i, back)`: the volume [m³] by which element i ends the step above its room after it
///   has been handed `back` [m³] by the cuts of its downstream neighbours (≤ 0: within it).
///
/// Returns the cuts in the order they were made (empty, without allocating, when no element
/// overfills). An overfilled element with no inflow share (no neighbour above its head) keeps
/// its excess.
pub fn return_overfill(
    row_ptr: &[u32],
    col: &[u32],
    phi: &[f64],
    inflow: impl Fn(usize, usize) -> f64,
    excess: impl Fn(usize, f64) -> f64,
) -> Vec<Cut> {
    let n = row_ptr.len() - 1;
    let over = (0..n).filter(|&i| excess(i, 0.0) > 0.0);
    return_overfill_from(row_ptr, col, phi, over, inflow, &excess)
}

/// [`return_overfill`] with the elements that overfill before any hand-back (`excess(i, 0) >
/// 0`) given by the caller as `over`, in increasing order (found in parallel, say): the same
/// cuts.
pub fn return_overfill_from(
    row_ptr: &[u32],
    col: &[u32],
    phi: &[f64],
    over: impl IntoIterator<Item = usize>,
    inflow: impl Fn(usize, usize) -> f64,
    excess: impl Fn(usize, f64) -> f64,
) -> Vec<Cut> {
    let mut cuts = Vec::new();
    let mut heap = BinaryHeap::new();
    for i in over {
        heap.push(Reverse(ByHead(phi[i], i)));
    }
    if heap.is_empty() {
        return cuts;
    }
    // the volume handed back so far to each element queued (absent: 0, not queued): a cascade
    // touches a few elements, so no per-element array is allocated and zeroed for it
    let mut back: HashMap<usize, f64> =
        heap.iter().map(|Reverse(ByHead(_, i))| (*i, 0.0)).collect();
    while let Some(Reverse(ByHead(_, i))) = heap.pop() {
        let x = excess(i, back[&i]);
        if !(x > 0.0) {
            continue;
        }
        let entries = row_ptr[i] as usize..row_ptr[i + 1] as usize;
        let total: f64 = entries.clone().map(|k| inflow(i, k).max(0.0)).sum();
        if !(total > 0.0) {
            continue;
        }
        for k in entries {
            let g = inflow(i, k);
            if !(g > 0.0) {
                continue;
            }
            let j = col[k] as usize;
            let v = x * (g / total);
            cuts.push(Cut {
                from: i,
                to: j,
                volume_m3: v,
            });
            // j sent water down to i, so φ_j > φ_i: it is handled after i
            *back.entry(j).or_insert_with(|| {
                heap.push(Reverse(ByHead(phi[j], j)));
                0.0
            }) += v;
        }
    }
    cuts
}

/// One cut of [`cut_plate_overfill`]: `volume_m3` [m³] of the water an open plate brought into
/// element `element` over the step goes back to the plate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlateCut {
    /// The plate ([`crate::boundary::Face::index`]).
    pub face: usize,
    /// The plate-fed element whose inflow is cut (sample index).
    pub element: usize,
    /// Volume handed back to the plate [m³] (> 0).
    pub volume_m3: f64,
}

/// The pore-full block at an open plate: each element touching an open plate (`open`) that the
/// step leaves above its room hands back to the plate what the plate brought it, up to its
/// excess: cut_i = min(excess(i), inflow(face, i)) [m³] for inflow > 0 and excess > 0
/// (`inflow(face, i)` the volume [m³] the plate brought into i over the step, `excess(i)` the
/// volume [m³] by which i ends the step above its room, as for [`return_overfill`]). Run before
/// [`return_overfill`], which then hands the rest of an excess upstream through the pairs. The
/// caller takes the cut water out of the element with the heat it carried (the plate's
/// temperature) and off the plate's booked inflow, so both balances stay closed. Returns the
/// cuts (empty, without allocating, when no plate-fed element overfills).
pub fn cut_plate_overfill(
    open: &[crate::boundary::OpenFace],
    inflow: impl Fn(usize, usize) -> f64,
    excess: impl Fn(usize) -> f64,
) -> Vec<PlateCut> {
    let mut cuts = Vec::new();
    for f in open {
        let b = f.face.index();
        for &i in &f.elements {
            let i = i as usize;
            let q = inflow(b, i);
            if !(q > 0.0) {
                continue;
            }
            let x = excess(i);
            if x > 0.0 {
                cuts.push(PlateCut {
                    face: b,
                    element: i,
                    volume_m3: x.min(q),
                });
            }
        }
    }
    cuts
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sub-step within the fill time leaves every element at most at its room, in floating
    /// point: at the boundary h = fl(room/q) itself (which can overfill by an ulp: at least one
    /// such case is met below) and just inside the margin, over room and inflow values across
    /// many magnitudes, room 0 and subnormal inflows included.
    #[test]
    fn a_sub_step_within_the_fill_time_overfills_nothing() {
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut over_at_boundary = 0;
        for k in 0..200_000 {
            let room = if k % 1000 == 0 {
                0.0
            } else {
                next() * 10f64.powi(-12 + (next() * 10.0) as i32)
            };
            let q = if k % 997 == 0 {
                f64::MIN_POSITIVE * next()
            } else {
                next() * 10f64.powi(-16 + (next() * 14.0) as i32)
            };
            let t = fill_time(room, q);
            if t > 0.0 && t.is_finite() && t * q - room > 0.0 {
                over_at_boundary += 1;
            }
            for h in [
                t,
                t * (1.0 - 4.0 * f64::EPSILON),
                t * (1.0 - 3.0 * f64::EPSILON),
            ] {
                if h > 0.0 && within_fill_time(h, t) {
                    assert!(
                        !(h * q + 0.0 - room > 0.0),
                        "h = {h:e} s, q = {q:e} m³/s, room = {room:e} m³ overfills"
                    );
                }
            }
        }
        assert!(over_at_boundary > 0, "the boundary itself never overfilled");
        assert!(!within_fill_time(1.0, f64::NAN));
        assert!(within_fill_time(1e300, fill_time(1.0, -1.0)));
        assert!(within_fill_time(1e300, fill_time(1.0, f64::NAN)));
    }

    /// The plate's share of an excess: an element over its room by 0.3 m³ with 0.5 m³ from the
    /// plate hands back 0.3 (the pairs then have nothing left to cut); one over by 0.8 with 0.5
    /// from the plate hands back 0.5 (the rest goes upstream through the pairs); one within its
    /// room, or draining into the plate, hands back nothing.
    #[test]
    fn the_plate_takes_back_what_it_brought_up_to_the_excess() {
        let open = [crate::boundary::OpenFace {
            face: crate::boundary::Face::Bottom,
            head_m: 0.0,
            elements: vec![0, 1, 2, 3],
            g: vec![1.0; 4],
        }];
        let inflow = [0.5, 0.5, 0.5, -0.5];
        let excess = [0.3, 0.8, -0.1, 0.4];
        let cuts = cut_plate_overfill(&open, |_, i| inflow[i], |i| excess[i]);
        assert_eq!(
            cuts,
            vec![
                PlateCut {
                    face: 0,
                    element: 0,
                    volume_m3: 0.3
                },
                PlateCut {
                    face: 0,
                    element: 1,
                    volume_m3: 0.5
                },
            ]
        );
        let none = cut_plate_overfill(&open, |_, i| inflow[i], |_| -1.0);
        assert!(none.is_empty() && none.capacity() == 0);
    }

    /// The same chain with element 1 over its room before any hand-back (net 2 − 1 = 1 m³, room
    /// 0.5): 2 hands 0.6 back to 1, which is queued already and is handled once, with both
    /// excesses (1 + 0.6 − 0.5 = 1.1 m³ back to 0).
    #[test]
    fn a_queued_element_handed_water_back_is_cut_once_with_both_excesses() {
        let row_ptr = [0u32, 1, 3, 4];
        let col = [1u32, 0, 2, 1];
        let phi = [3.0, 2.0, 1.0];
        // 2 m³ ran 0 → 1 and 1 m³ ran 1 → 2
        let q = [-2.0, 2.0, -1.0, 1.0];
        let net = [-2.0, 1.0, 1.0];
        let room = [f64::INFINITY, 0.5, 0.4];
        let excess = |i: usize, b: f64| net[i] + b - room[i];
        let cuts = return_overfill(&row_ptr, &col, &phi, |_, k| q[k], excess);
        let got: Vec<_> = cuts.iter().map(|c| (c.from, c.to)).collect();
        assert_eq!(got, vec![(2, 1), (1, 0)]);
        assert!((cuts[0].volume_m3 - 0.6).abs() < 1e-15);
        assert!((cuts[1].volume_m3 - 1.1).abs() < 1e-15);
    }

    /// A chain 0 – 1 – 2 with heads 3 > 2 > 1 m: water ran 0 → 1 → 2 (1 m³ each way). Element 2
    /// has room for 0.4 m³ of its net 1 m³, element 1 (net 0) for 0.5 m³: 2 hands 0.6 back to 1,
    /// which is then 0.1 over and hands 0.1 back to 0; the volumes sum to zero.
    #[test]
    fn overfill_cascades_upstream_and_conserves() {
        let row_ptr = [0u32, 1, 3, 4];
        let col = [1u32, 0, 2, 1];
        let phi = [3.0, 2.0, 1.0];
        // CSR entry k: (row, col): 0:(0,1) 1:(1,0) 2:(1,2) 3:(2,1); positive = into the row
        let q = [-1.0, 1.0, -1.0, 1.0];
        let net = [-1.0, 0.0, 1.0];
        let room = [f64::INFINITY, 0.5, 0.4];
        let cuts = return_overfill(
            &row_ptr,
            &col,
            &phi,
            |_, k| q[k],
            |i, b| net[i] + b - room[i],
        );
        assert_eq!(cuts.len(), 2);
        assert_eq!((cuts[0].from, cuts[0].to), (2, 1));
        assert!((cuts[0].volume_m3 - 0.6).abs() < 1e-15);
        assert_eq!((cuts[1].from, cuts[1].to), (1, 0));
        assert!((cuts[1].volume_m3 - 0.1).abs() < 1e-15);
        let mut v = net;
        for c in &cuts {
            v[c.from] -= c.volume_m3;
            v[c.to] += c.volume_m3;
        }
        assert!(v[2] <= room[2] + 1e-15 && v[1] <= room[1] + 1e-15);
        assert!((v.iter().sum::<f64>()).abs() < 1e-15);
        // nothing over its room: no cut, no allocation
        let none = return_overfill(&row_ptr, &col, &phi, |_, k| q[k], |_, _| -1.0);
        assert!(none.is_empty() && none.capacity() == 0);
    }
}
