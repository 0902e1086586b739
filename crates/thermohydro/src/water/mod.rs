//! Water migration (MODEL §6): every equation of it lives here, and every time-integration
//! scheme and the ParaView output call it.
//!
//! Suction from the Fredlund–Xing curve inverted in closed form:
//! s(θ_l) = a (exp((θ_s/θ_l)^(1/m)) − e)^(1/n) [Pa] for θ_l < θ_s, 0 otherwise.
//! Total head φ_i = −s_i/(ρ_w g) + z_i [m]. Flux from j into i (positive = into i):
//!
//! Q_ij = C_ij (φ_j − φ_i) [m³/s],  C_ij = K_s ĥ_i ĥ_j G_ij [m²/s],  G_ij = h_ij/K [m],
//!
//! with the element half-conductances ĥ_i = a_i 10^(F θ_i,i/2) ([`half_conductance`]), so that
//! ĥ_i ĥ_j = a_i a_j I_ij with the impedance I_ij = 10^(F (θ_i,i + θ_i,j)/2) and the migration
//! activities a (1 in the unfrozen zone, 0 below T_s: [`activity`], [`migrates`]).
//!
//! Zones (frozen fringe, per particle): a pair exchanges nothing if either end is colder than
//! T_s. An element whose pore space is full (θ_l + θ_i ≥ φ, [`pore_full`]) takes no inflow (the
//! conductance of a pair whose flow would enter it is 0, [`inflow_blocked`]), and water that a
//! step would put into an element beyond its room goes back upstream
//! ([`pore_full::return_overfill`]). With `mechanics.segregation = "lens"` (adaptive scheme) a
//! full element of the frozen fringe that holds ice keeps its inflow and draws at its suction
//! less the ice pressure's share, [`lens_grows`] and [`lens_suction`] (MODEL §11). Balance: V_i dW_i/dt = Σ_j Q_ij; the fluxes are
//! antisymmetric, so Σ_i V_i W_i (and the water mass ρ_w Σ V W) is conserved to round-off.
//!
//! The pieces:
//! - this file: the element terms (suction, head, impedance, activity, half-conductance, the
//!   pore-full test);
//! - [`flux`]: the pair terms ([`pair_conductance`], [`pair_flux`], the flow's direction and
//!   the upwind heat it carries) and the passes over the network that the schemes call
//!   ([`Migration`]: zones, heads, conductances and rates of a step; [`migration_rows`]: the
//!   same row by row for the threaded Newton iterate);
//! - [`pore_full`]: the room left in an element and the hand-back of an overfilled element's
//!   inflow.
//!
//! - the open faces ([`plate_flows`]): the same Darcy law between a plate open to water and the
//!   elements touching it, Q_ib = K_s ĥ_i G_ib (φ_b − φ_i) with G_ib = h_ib/K from the plate
//!   contacts and φ_b the plate's total head; the schemes add it to the water rates after the
//!   pairs, as the plates' heat is added after conduction, and book its volume per face
//!   (`State::water_in_bottom_m3`, `water_in_top_m3`), so that the water balance
//!   Σ V W − Σ V W(0) − ∫ Q_b dt stays at round-off. Water that a step would put into a
//!   plate-fed element beyond its room goes back to the plate first ([`cut_plate_overfill`]).

pub mod flux;
pub mod pore_full;

pub use flux::{
    Conduction, Migration, PairParts, advected_heat, conductance_of_product, flows_into_first,
    inflow_blocked, migration_rows, pair_conductance, pair_flux, plate_flows, plate_upwind, upwind,
};
pub use pore_full::{
    Cut, PlateCut, apply_cuts, cut_plate_overfill, fill_time, free_room, return_overfill,
    return_overfill_from, within_fill_time,
};

use crate::material::Material;

/// Liquid content [-] below which the suction is evaluated at this floor instead: the
/// Fredlund–Xing inverse grows as exp((θ_s/θ)^(1/m)) and overflows to ∞ as θ → 0; the schemes
/// keep a migrating element's θ_l above 1e-4 (the scene refuses a smaller initial content
/// with water migration on), so the floor only guards iterates.
pub const SUCTION_THETA_FLOOR: f64 = 1e-6;

/// Suction s [Pa] and ds/dθ_l [Pa] at liquid content `theta` from the material's retention
/// curve inverted (`crate::retention`; Fredlund–Xing by default), the liquid content floored at
/// [`SUCTION_THETA_FLOOR`] (van Genuchten and Brooks–Corey floor it at their residual content,
/// [`crate::retention::SE_FLOOR`]).
#[inline]
pub fn suction(m: &Material, theta: f64) -> (f64, f64) {
    match m.retention {
        // (0, 0) at or above θ_s: the floor lies far below θ_s, so it cannot cross it
        Retention::FredlundXing { a, n, m: fx_m } => {
            fredlund_xing_suction(m.theta_s, a, n, fx_m, theta.max(SUCTION_THETA_FLOOR))
        }
        r => r.suction(m.theta_s, theta),
    }
}

use crate::retention::Retention;
pub use crate::retention::fredlund_xing_suction;

/// Total head φ [m] = −s/(ρ_w g) + z and dφ/dθ_l [m] (≥ 0).
#[inline]
pub fn head(m: &Material, theta: f64, z: f64) -> (f64, f64) {
    let (s, ds) = suction(m, theta);
    (-s / m.rho_w_g + z, -ds / m.rho_w_g)
}

/// Half-impedance of an element, 10^(F θ_ice/2), so that I_ij = half_i · half_j = 10^(F θ̄_ice).
#[inline]
pub fn half_impedance(m: &Material, theta_ice: f64) -> f64 {
    (0.5 * m.imp_f * theta_ice * std::f64::consts::LN_10).exp()
}

/// The ice share Q = θ_i/(θ_l + θ_i) [-] of an element's pore water (0 without water), on which
/// the impedance acts with `water.impedance_basis = "ice-fraction"`.
#[inline]
pub fn ice_fraction(theta_ice: f64, theta_l: f64) -> f64 {
    let total = theta_ice + theta_l.max(0.0);
    if total > 0.0 { theta_ice / total } else { 0.0 }
}

/// Log-derivatives of an element's half-impedance √I = 10^(F X/2) [-]: (∂ ln √I/∂θ_i at fixed
/// θ_l, ∂ ln √I/∂θ_l at fixed θ_i). On the ice content (X = θ_i): (F ln 10/2, 0). On the ice
/// share (X = Q = θ_i/θ_t, θ_t = θ_l + θ_i): (F ln 10/2 · θ_l/θ_t², −F ln 10/2 · θ_i/θ_t²).
#[inline]
pub fn half_impedance_slopes(m: &Material, theta_ice: f64, theta_l: f64) -> (f64, f64) {
    let c = 0.5 * m.imp_f * std::f64::consts::LN_10;
    if !m.imp_fraction {
        return (c, 0.0);
    }
    let total = theta_ice + theta_l.max(0.0);
    if total <= 0.0 {
        return (0.0, 0.0);
    }
    let t2 = total * total;
    (c * theta_l.max(0.0) / t2, -c * theta_ice / t2)
}

/// Migration activity of an element at temperature `t` [°C] (the frozen-fringe switch of MODEL
/// §6) and its derivative [1/K]: a = 1 (migrates) for T ≥ T_s and 0 below when `width` = 0 (the
/// sharp rule); with `width` δ > 0 [K] the C¹ smoothstep a = 3x² − 2x³,
/// x = clamp((T − T_s + δ/2)/δ, 0, 1), centred on T_s. A pair's water conductance carries the
/// product a_i a_j, so it vanishes as soon as either end is frozen.
#[inline]
pub fn activity(t: f64, t_seg: f64, width: f64) -> (f64, f64) {
    if width <= 0.0 {
        return (if t >= t_seg { 1.0 } else { 0.0 }, 0.0);
    }
    let x = (t - t_seg) / width + 0.5;
    if x <= 0.0 {
        (0.0, 0.0)
    } else if x >= 1.0 {
        (1.0, 0.0)
    } else {
        (x * x * (3.0 - 2.0 * x), 6.0 * x * (1.0 - x) / width)
    }
}

/// Whether an element at temperature `t` [°C] migrates under the sharp frozen-fringe rule of
/// the fixed-step schemes and the output: t ≥ T_s (the sharp [`activity`] is 1).
#[inline]
pub fn migrates(m: &Material, t: f64) -> bool {
    t >= m.t_seg
}

/// Half-conductance ĥ [-] of an element with migration activity `a` ∈ [0, 1], ice content
/// `theta_ice` [-] and liquid content `theta_l` [-]: ĥ = a · 10^(F θ_ice/2)
/// ([`half_impedance`]; on the ice share, `water.impedance_basis = "ice-fraction"`,
/// a · 10^(F Q/2) with Q = [`ice_fraction`]) for a > 0 and θ_ice > 0, a without ice, 0 for an
/// element that does not
/// migrate (a ≤ 0), so that a pair's conductance K_s ĥ_i ĥ_j G ([`pair_conductance`])
/// vanishes as soon as either end is frozen; with Mualem's conductivity
/// (`water.conductivity = "mualem"`) times √k_r(θ_l) ([`relative_conductivity`]), so that the
/// pair carries K_s √(k_r,i k_r,j): the geometric mean of its ends' conductivities, as the
/// impedance is the geometric mean of theirs.
#[inline]
pub fn half_conductance(m: &Material, a: f64, theta_ice: f64, theta_l: f64) -> f64 {
    let h = if a <= 0.0 {
        0.0
    } else if theta_ice > 0.0 {
        if m.imp_fraction {
            a * half_impedance(m, ice_fraction(theta_ice, theta_l))
        } else {
            a * half_impedance(m, theta_ice)
        }
    } else {
        a
    };
    match m.mualem_l {
        Some(_) if h > 0.0 => h * relative_conductivity(m, theta_l).0.sqrt(),
        _ => h,
    }
}

/// Largest effective saturation at which [`relative_conductivity`] evaluates the slope of
/// van Genuchten–Mualem (its d ln k_r/dS_e grows without bound at S_e → 1 for m < 1).
pub const MUALEM_SE_MAX_SLOPE: f64 = 1.0 - 1e-9;

/// Mualem's relative conductivity k_r(θ_l) [-] and d ln k_r/dθ_l [-] for the material's
/// retention curve, with S_e = (θ_l − θ_r)/(θ_s − θ_r) clamped to [SE_FLOOR, 1] and the
/// pore-connectivity exponent l (`water.mualem_l`):
/// van Genuchten k_r = S_e^l [1 − (1 − S_e^(1/m))^m]² (m = 1 − 1/n);
/// Brooks–Corey k_r = S_e^(l + 2 + 2/λ); (1, 0) without Mualem or for Fredlund–Xing (which the
/// scene refuses with Mualem: its Mualem integral has no closed form).
#[inline]
pub fn relative_conductivity(m: &Material, theta_l: f64) -> (f64, f64) {
    use crate::retention::SE_FLOOR;
    let Some(l) = m.mualem_l else {
        return (1.0, 0.0);
    };
    let (theta_r, span) = (m.retention.theta_r(), m.theta_s - m.retention.theta_r());
    let raw = (theta_l - theta_r) / span;
    let se = raw.clamp(SE_FLOOR, 1.0);
    let inside = raw > SE_FLOOR && raw < 1.0;
    match m.retention {
        Retention::VanGenuchten { n, .. } => {
            let mm = 1.0 - 1.0 / n;
            let a = se.powf(1.0 / mm);
            let b = 1.0 - a;
            let c = 1.0 - b.powf(mm);
            let kr = se.powf(l) * c * c;
            let d = if inside {
                let sd = se.min(MUALEM_SE_MAX_SLOPE);
                let (ad, bd) = (sd.powf(1.0 / mm), 1.0 - sd.powf(1.0 / mm));
                let cd = 1.0 - bd.powf(mm);
                (l / sd + 2.0 * bd.powf(mm - 1.0) * ad / (sd * cd)) / span
            } else {
                0.0
            };
            (kr, d)
        }
        Retention::BrooksCorey { lambda, .. } => {
            let e = l + 2.0 + 2.0 / lambda;
            (se.powf(e), if inside { e / (se * span) } else { 0.0 })
        }
        Retention::FredlundXing { .. } => (1.0, 0.0),
    }
}

/// Whether an element's pore space is full: θ_l + θ_i ≥ φ (liquid and ice contents [-],
/// porosity φ). A full element takes no inflow (MODEL §6), unless it grows an ice lens
/// ([`lens_grows`], MODEL §11).
#[inline]
pub fn pore_full(m: &Material, theta_l: f64, theta_ice: f64) -> bool {
    theta_l + theta_ice >= m.porosity
}

/// Whether an element grows segregated ice over the coming step (`mechanics.segregation =
/// "lens"`, MODEL §11), from its state at the start of the step (the flag is then frozen over
/// the step, as the pore-full flag): its pore space is full ([`pore_full`]), it holds ice
/// (θ_i > 0), it is in the migrating zone (T ≥ T_s, [`migrates`]) and its suction exceeds the
/// shift, s(θ_l) > (ρ_w/ρ_i) σ ([`Material::lens_shift_pa`]), so that it can draw water. Such an
/// element keeps taking inflow at the suction [`lens_suction`]; the water beyond its pore space
/// freezes there. Always false without the option. `t` [°C], contents [-].
#[inline]
pub fn lens_grows(m: &Material, theta_l: f64, theta_ice: f64, t: f64) -> bool {
    match m.lens_shift_pa {
        Some(shift) => {
            theta_ice > 0.0
                && pore_full(m, theta_l, theta_ice)
                && migrates(m, t)
                && suction(m, theta_l).0 > shift
        }
        None => false,
    }
}

/// The suction of an ice-lens element [Pa] and its slope [Pa] from the liquid's suction `s`
/// [Pa] and slope `ds` = ds/dθ_l [Pa] (from [`suction`]) and the shift (ρ_w/ρ_i) σ [Pa]: the
/// generalized Clausius–Clapeyron relation at the lens, where the ice carries the overburden σ,
/// lowers the suction by which the lens draws water,
///
/// s_lens = max(0, s − (ρ_w/ρ_i) σ),  ds_lens/dθ_l = ds/dθ_l where s > (ρ_w/ρ_i) σ, else 0.
///
/// Suction positive; the head of the element is φ = −s_lens/(ρ_w g) + z, so the shift is a
/// constant added to the head (σ (ρ_w/ρ_i)/(ρ_w g)) while s exceeds it: its intake falls as σ
/// rises and stops at the shut-off σ = (ρ_i/ρ_w)(s − s_supply) against a supply at suction
/// s_supply.
#[inline]
pub fn lens_suction(s: f64, ds: f64, shift: f64) -> (f64, f64) {
    if s > shift {
        (s - shift, ds)
    } else {
        (0.0, 0.0)
    }
}

/// Total head of an ice-lens element φ [m] = −s_lens/(ρ_w g) + z and dφ/dθ_l [m]: [`head`] with
/// the suction of [`lens_suction`] at the shift `shift` = (ρ_w/ρ_i) σ [Pa].
#[inline]
pub fn lens_head(m: &Material, theta: f64, z: f64, shift: f64) -> (f64, f64) {
    let (s, ds) = suction(m, theta);
    let (sl, dsl) = lens_suction(s, ds, shift);
    (-sl / m.rho_w_g + z, -dsl / m.rho_w_g)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{ConductivityKind, RetentionKind, Scene};

    /// The lens flag and suction: a pore-full element at T_s ≤ T holding ice grows a lens while
    /// its suction exceeds (ρ_w/ρ_i) σ; one that is not full, holds no ice, is colder than T_s,
    /// or whose suction the shift cancels does not; s_lens = s − shift (slope kept) above the
    /// shift, 0 (slope 0) below; no lens without the option.
    #[test]
    fn the_lens_draws_at_the_suction_less_the_ice_pressure() {
        let mut sc = Scene::paper(-7.0);
        let none = Material::from_scene(&sc);
        let mut mech = crate::scene::mechanics::MechanicsParams {
            overburden_kpa: 100.0,
            ..Default::default()
        };
        mech.segregation = crate::scene::mechanics::Segregation::Lens;
        sc.mechanics = Some(mech);
        let m = Material::from_scene(&sc);
        let shift = m.lens_shift_pa.unwrap();
        assert!((shift - 1.0e5 * m.rho_w / m.rho_i).abs() < 1e-9);
        let phi = m.porosity;
        let (th, ice) = (0.1, phi - 0.1);
        let s = suction(&m, th).0;
        assert!(
            s > shift,
            "the fringe's liquid holds a suction above 109 kPa: {s}"
        );
        assert!(lens_grows(&m, th, ice, -1.0));
        assert!(!lens_grows(&none, th, ice, -1.0));
        assert!(!lens_grows(&m, th, ice - 0.01, -1.0), "not full");
        assert!(!lens_grows(&m, phi, 0.0, -1.0), "no ice");
        assert!(!lens_grows(&m, th, ice, m.t_seg - 0.1), "below T_s");
        let wet = theta_at_suction(&m, 0.5 * shift);
        assert!(
            !lens_grows(&m, wet, phi - wet, -0.5),
            "shift above the suction"
        );
        assert_eq!(lens_suction(3.0e5, -7.0, 1.0e5), (2.0e5, -7.0));
        assert_eq!(lens_suction(0.9e5, -7.0, 1.0e5), (0.0, 0.0));
    }

    /// The liquid content at which the suction is `s` (bisection on the monotone curve).
    fn theta_at_suction(m: &Material, s: f64) -> f64 {
        let (mut lo, mut hi) = (1e-4, m.theta_s);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if suction(m, mid).0 > s {
                lo = mid
            } else {
                hi = mid
            }
        }
        0.5 * (lo + hi)
    }

    /// A material on `retention` with Mualem's conductivity (l = 0.5), θ_s 0.535, θ_r 0.05.
    fn mualem(retention: RetentionKind) -> Material {
        let mut s = Scene::paper(-7.0);
        s.water.retention = retention;
        s.water.conductivity = ConductivityKind::Mualem;
        s.water.theta_s = 0.535;
        s.water.theta_r = 0.05;
        s.water.vg_n = 1.48;
        s.water.bc_lambda = 0.4;
        Material::from_scene(&s)
    }

    /// Mualem's k_r against its closed forms written out (van Genuchten
    /// S_e^0.5 [1 − (1 − S_e^(1/m))^m]², Brooks–Corey S_e^(2.5 + 2/λ)), 1 at saturation, its
    /// log-slope against a central difference (1e-6), and 1 with a constant conductivity.
    #[test]
    fn mualem_conductivity_follows_its_closed_forms() {
        let m_vg = mualem(RetentionKind::VanGenuchten);
        let m_bc = mualem(RetentionKind::BrooksCorey);
        let mm = 1.0 - 1.0 / 1.48;
        for th in [0.06, 0.1, 0.2, 0.33, 0.5] {
            let se: f64 = (th - 0.05) / (0.535 - 0.05);
            let vg = se.sqrt() * (1.0 - (1.0 - se.powf(1.0 / mm)).powf(mm)).powi(2);
            let bc = se.powf(0.5 + 2.0 + 2.0 / 0.4);
            for (m, exact) in [(&m_vg, vg), (&m_bc, bc)] {
                let (kr, d) = relative_conductivity(m, th);
                assert!(
                    (kr / exact - 1.0).abs() < 1e-13,
                    "θ = {th}: {kr} vs {exact}"
                );
                let h = 1e-7;
                let fd = ((relative_conductivity(m, th + h).0).ln()
                    - (relative_conductivity(m, th - h).0).ln())
                    / (2.0 * h);
                assert!((d / fd - 1.0).abs() < 1e-6, "θ = {th}: {d} vs {fd}");
            }
        }
        assert_eq!(relative_conductivity(&m_vg, 0.535).0, 1.0);
        assert_eq!(relative_conductivity(&m_bc, 0.6).0, 1.0);
        let constant = Material::from_scene(&Scene::paper(-7.0));
        assert_eq!(relative_conductivity(&constant, 0.2), (1.0, 0.0));
        // the half-conductance carries √k_r
        let (kr, _) = relative_conductivity(&m_vg, 0.2);
        assert!((half_conductance(&m_vg, 1.0, 0.0, 0.2) - kr.sqrt()).abs() < 1e-16);
        assert_eq!(half_conductance(&constant, 1.0, 0.0, 0.2), 1.0);
    }

    /// The impedance on the ice share: ĥ = 10^(F Q/2) with Q = θ_i/(θ_l + θ_i) written out
    /// (Hansson et al.'s Ω = 7, F = −7), a pair's I = 10^(F (Q_i + Q_j)/2), unchanged on the ice
    /// content; its log-slopes against central differences (1e-7) on both bases.
    #[test]
    fn the_impedance_acts_on_the_ice_share_when_asked() {
        let mut s = Scene::paper(-7.0);
        s.water.impedance_f = -7.0;
        let content = Material::from_scene(&s);
        s.water.impedance_basis = crate::scene::ImpedanceBasis::IceFraction;
        let share = Material::from_scene(&s);
        for (ice, th) in [(0.05, 0.3), (0.2, 0.1), (0.3, 0.02), (0.01, 0.0)] {
            let q = ice / (ice + th);
            let exact = 10f64.powf(-7.0 * q / 2.0);
            let h = half_conductance(&share, 1.0, ice, th);
            assert!((h / exact - 1.0).abs() < 1e-14, "{h} vs {exact}");
            let hc = half_conductance(&content, 1.0, ice, th);
            assert!((hc / 10f64.powf(-7.0 * ice / 2.0) - 1.0).abs() < 1e-14);
            for m in [&share, &content] {
                let (si, sl) = half_impedance_slopes(m, ice, th);
                let d = 1e-6;
                let ln = |a: f64, b: f64| half_conductance(m, 1.0, a, b).ln();
                let fi = (ln(ice + d, th) - ln(ice - d, th)) / (2.0 * d);
                assert!((si - fi).abs() < 1e-7 * fi.abs().max(1.0), "{si} vs {fi}");
                if th > d {
                    let fl = (ln(ice, th + d) - ln(ice, th - d)) / (2.0 * d);
                    assert!((sl - fl).abs() < 1e-7 * fl.abs().max(1.0), "{sl} vs {fl}");
                }
            }
        }
        // a fully frozen element carries 10^(F/2) on the share, whatever its ice content
        assert!((half_conductance(&share, 1.0, 0.4, 0.0) / 10f64.powf(-3.5) - 1.0).abs() < 1e-14);
        assert_eq!(ice_fraction(0.0, 0.0), 0.0);
    }
}
