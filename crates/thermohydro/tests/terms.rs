//! Per-term tests (Oceananigans-style): each physics function against a finite difference of
//! itself, its closed form or its defining relation, independent of any run.
use frostdem_thermohydro::integrators::bdf2_coefficients;
use frostdem_thermohydro::model::{Curve, Material};
use frostdem_thermohydro::phase_change::{equilibrate, equilibrate_state, relaxation_factor};
use frostdem_thermohydro::scene::Scene;
use frostdem_thermohydro::water::{head, suction};

fn material() -> Material {
    Material::from_scene(&Scene::paper(-7.0))
}

/// Relative difference |a − b| / max(|b|, floor).
fn rel(a: f64, b: f64, floor: f64) -> f64 {
    (a - b).abs() / b.abs().max(floor)
}

/// ds/dθ_l of the inverted Fredlund–Xing suction equals a central difference of s, and s
/// inverts the forward curve θ = θ_s / ln(e + (s/a)^n)^m; s = 0 at and above saturation.
#[test]
fn suction_and_its_derivative_match_finite_differences_and_the_forward_curve() {
    let m = material();
    for theta in [0.02, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5] {
        let (s, ds) = suction(&m, theta);
        let h = 1e-6 * theta;
        let fd = (suction(&m, theta + h).0 - suction(&m, theta - h).0) / (2.0 * h);
        assert!(rel(ds, fd, 1e-30) < 1e-6, "θ = {theta}: ds {ds} vs fd {fd}");
        assert!(s > 0.0 && ds < 0.0, "θ = {theta}: suction falls as θ rises");
        let frostdem_thermohydro::retention::Retention::FredlundXing { a, n, m: fx_m } =
            m.retention
        else {
            panic!("the paper's curve is Fredlund–Xing")
        };
        let back = m.theta_s / (std::f64::consts::E + (s / a).powf(n)).ln().powf(fx_m);
        assert!(
            rel(back, theta, 1e-30) < 1e-12,
            "θ = {theta}: forward curve gives {back}"
        );
        // head: φ = −s/(ρ_w g) + z, dφ/dθ = −ds/(ρ_w g) ≥ 0
        let (phi, dphi) = head(&m, theta, 0.25);
        assert!(rel(phi, -s / m.rho_w_g + 0.25, 1e-30) < 1e-15);
        assert!(dphi > 0.0 && rel(dphi, -ds / m.rho_w_g, 1e-30) < 1e-15);
    }
    assert_eq!(suction(&m, m.theta_s), (0.0, 0.0));
    assert_eq!(suction(&m, m.theta_s + 0.01), (0.0, 0.0));
}

/// The three freezing curves: u = min(θ_u(T), W) with du/dT equal to a central difference away
/// from the kinks, u = W from the onset up, and the fitted Anderson–Tice origin puts the onset
/// of θ0 at T_f (θ_u(T_f) = θ0).
#[test]
fn unfrozen_curves_their_slopes_and_onsets() {
    let m = material();
    let w = m.theta0;
    let linear = Curve::Linear {
        liquidus: -0.6,
        solidus: -1.6,
    };
    for curve in [m.curve, linear] {
        let onset = curve.onset(w);
        assert_eq!(
            curve.unfrozen(onset + 1e-3, w),
            (w, 0.0),
            "{curve:?}: liquid above onset"
        );
        for t in [onset - 0.05, onset - 0.3, onset - 0.9, -5.0] {
            let (u, du) = curve.unfrozen(t, w);
            let fd = (curve.unfrozen(t + 1e-6, w).0 - curve.unfrozen(t - 1e-6, w).0) / 2e-6;
            assert!(
                rel(du, fd, 1e-12) < 1e-5,
                "{curve:?} at {t}: du {du} vs fd {fd}"
            );
            assert!(
                (0.0..w).contains(&u),
                "{curve:?} at {t}: u = {u} below W = {w}"
            );
        }
        // continuity at the onset: just below it the curve holds W (to the slope × step)
        let (u, du) = curve.unfrozen(onset - 1e-9, w);
        assert!(
            (w - u).abs() <= du.abs() * 2e-9 + 1e-15,
            "{curve:?}: jump at the onset"
        );
    }
    match m.curve {
        Curve::AndersonTice { alpha, beta, t0 } => {
            let tf = Scene::paper(-7.0).phase_change.freezing_temperature_c;
            assert!(
                (m.curve.onset(w) - tf).abs() < 1e-12,
                "fitted origin: onset(θ0) = T_f"
            );
            let u = alpha * (t0 - (-3.0f64)).powf(beta);
            assert!(rel(m.curve.unfrozen(-3.0, w).0, u, 1e-30) < 1e-14);
        }
        other => panic!("the default curve is Anderson–Tice, got {other:?}"),
    }
    let step = Curve::Step { tf: -0.6 };
    assert_eq!(step.onset(w), -0.6);
    assert_eq!(step.unfrozen(-0.5, w), (w, 0.0));
    assert_eq!(step.unfrozen(-0.7, w), (0.0, 0.0));
}

/// The closure's answer lies in its bracket [f θ_old, W], satisfies the relaxation relation
/// θ' = u(T') + (θ_old − u(T')) f and the energy relation T' = (e + ρ_w L_f (W − θ'))/C_v(θ'),
/// and its dT'/de' matches a central difference in e.
#[test]
fn equilibrate_stays_in_its_bracket_and_solves_both_relations() {
    let m = material();
    let w = m.theta0;
    let c_of = |th: f64| m.c_dry + m.c_ice_eq * w + (m.c_liq - m.c_ice_eq) * th;
    for f in [
        0.0,
        relaxation_factor(m.k_ph, 60.0),
        relaxation_factor(m.k_ph, 2.0),
    ] {
        for target_t in [-0.3, -1.0, -3.0, -8.0] {
            for theta_old in [w, 0.5 * w, 0.1 * w] {
                // the enthalpy of the element at target_t with its water all at the curve
                let u = m.curve.unfrozen(target_t, w).0;
                let e = c_of(u) * target_t - m.latent * (w - u);
                let c = equilibrate(&m, e, w, theta_old, f, theta_old);
                let what = format!("f {f}, T {target_t}, θ_old {theta_old}: {c:?}");
                assert!(
                    c.theta_l >= f * theta_old - 1e-15 && c.theta_l <= w + 1e-15,
                    "{what}"
                );
                let t = (e + m.latent * (w - c.theta_l)) / c_of(c.theta_l);
                assert!((t - c.t).abs() < 1e-10, "energy relation, {what}");
                let u = m.curve.unfrozen(c.t, w).0;
                assert!(
                    (c.theta_l - (u + (theta_old - u) * f)).abs() < 1e-12,
                    "relaxation, {what}"
                );
                let de = 1e-3 * e.abs().max(1e3);
                let t_of = |e: f64| equilibrate(&m, e, w, theta_old, f, theta_old).t;
                let fd = (t_of(e + de) - t_of(e - de)) / (2.0 * de);
                assert!(
                    rel(c.dt_de, fd, 1e-30) < 1e-3,
                    "dT/de {} vs fd {fd}, {what}",
                    c.dt_de
                );
            }
        }
    }
}

/// The closure without its slope (the explicit sub-step's) gives `equilibrate`'s θ_l', T' and
/// iterations bit for bit on each of its paths: all liquid (T above the curve's onset), on the
/// curve (freezing and thawing), on the curve from an all-liquid start, and dry (W = 0).
#[test]
fn equilibrate_state_is_equilibrate_without_its_slope() {
    let m = material();
    let w0 = m.theta0;
    let mut paths = [0; 3];
    for w in [w0, 0.0] {
        for f in [0.0, relaxation_factor(m.k_ph, 60.0)] {
            for t in [5.0, 0.5, -0.3, -1.0, -8.0] {
                for theta_old in [w, 0.5 * w] {
                    let u = m.curve.unfrozen(t, w).0.min(w);
                    let c_v = m.c_dry + m.c_ice_eq * w + (m.c_liq - m.c_ice_eq) * u;
                    let e = c_v * t - m.latent * (w - u);
                    let full = equilibrate(&m, e, w, theta_old, f, theta_old);
                    let state = equilibrate_state(&m, e, w, theta_old, f, theta_old);
                    let what = format!("W {w}, f {f}, T {t}, θ_old {theta_old}");
                    assert_eq!(
                        state.theta_l.to_bits(),
                        full.theta_l.to_bits(),
                        "θ_l, {what}"
                    );
                    assert_eq!(state.t.to_bits(), full.t.to_bits(), "T, {what}");
                    assert_eq!(state.iterations, full.iterations, "iterations, {what}");
                    paths[if w == 0.0 {
                        0
                    } else {
                        (full.iterations > 0) as usize + 1
                    }] += 1;
                }
            }
        }
    }
    assert!(
        paths.iter().all(|&k| k > 0),
        "every path visited: {paths:?}"
    );
}

/// Variable-step BDF2 y^{n+1} = a1 y^n − a2 y^{n−1} + h b y'(t^{n+1}) is exact for quadratics at
/// every step ratio ω = h/h_prev (second order), a1 − a2 = 1 (conservation), and ω = 1 gives the
/// constant-step coefficients (4/3, 1/3, 2/3).
#[test]
fn bdf2_coefficients_are_exact_for_quadratics() {
    let (a1, a2, b) = bdf2_coefficients(10.0, 10.0);
    assert!((a1 - 4.0 / 3.0).abs() < 1e-15 && (a2 - 1.0 / 3.0).abs() < 1e-15);
    assert!((b - 2.0 / 3.0).abs() < 1e-15);
    let y = |t: f64| 0.7 - 1.3 * t + 0.45 * t * t;
    let dy = |t: f64| -1.3 + 0.9 * t;
    for (h, h_prev) in [(1.0, 1.0), (2.0, 1.0), (0.5, 1.0), (2.4, 1.0), (3.0, 7.0)] {
        let (a1, a2, b) = bdf2_coefficients(h, h_prev);
        assert!((a1 - a2 - 1.0).abs() < 1e-15, "a1 − a2 = 1 at {h}/{h_prev}");
        let pred = a1 * y(0.0) - a2 * y(-h_prev) + h * b * dy(h);
        assert!(
            (pred - y(h)).abs() < 1e-13,
            "ω = {}: {pred} vs {}",
            h / h_prev,
            y(h)
        );
    }
}
