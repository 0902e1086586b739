//! Verification: closed-form solutions, comparison of runs and the records of an accuracy study.
//!
//! - here: erf/erfc and λ of the Neumann (Stefan) problem;
//! - [`compare`]: interpolation onto record times, RMS/max norms, Richardson extrapolation and
//!   the observed order p = ln(e₁/e₂)/ln(h₁/h₂);
//! - [`neumann`]: the Neumann case a scene may represent and a run's front against it;
//! - [`faces`]: a semi-infinite solid behind a convective face or a ramped face temperature;
//! - [`study`]: one [`RunRow`] per run of an accuracy study and the orders between them.
//!
//! `frostdem accuracy` (crates/cli) runs the study and writes its files; the numerics are here.

pub mod compare;
pub mod faces;
pub mod neumann;
pub mod study;

pub use compare::{Errors, SAME_HEIGHT_M, compare, interp, order, richardson, rms_max};
pub use neumann::{ClosedFormError, NeumannCase, neumann_error};
pub use study::{Role, RunRow, apply_tolerance, fill_orders, reference_dt, row_of};

/// The error function erf x = 2/√π ∫₀ˣ e^{−t²} dt, from `libm` (a port of FreeBSD's msun:
/// rational approximations, relative error ≈ 1 ulp over the whole line; the earlier Taylor
/// series here was 4e-12 off at x = 4).
pub fn erf(x: f64) -> f64 {
    libm::erf(x)
}

/// The complementary error function erfc x = 1 − erf x, from `libm`, computed directly (no
/// cancellation: erfc 10 ≈ 2.09e-45, where 1 − erf x is 0 beyond x ≈ 6).
pub fn erfc(x: f64) -> f64 {
    libm::erfc(x)
}

/// λ of the two-phase Neumann (Stefan) problem on a semi-infinite column, by bisection on
/// (1e-6, 3): the root of
/// e^{−λ²}/erf λ − ν (T_i − T_f)/(T_f − T_c) e^{−λ²ν²}/erfc(λν) = λ √π L_v/(C_s (T_f − T_c)),
/// ν = √(α_s/α_l), α = k/C. The front is X(t) = 2λ √(α_s t).
/// Arguments: frozen and unfrozen volumetric heat capacities `cs`, `cl` [J/(m³·K)], conductivity
/// `k` [W/(m·K)] (one for both phases), volumetric latent heat `lv` [J/m³], cold-face, freezing
/// and initial temperatures `tc` < `tf` ≤ `ti` [°C].
pub fn neumann_lambda(cs: f64, cl: f64, k: f64, lv: f64, tc: f64, tf: f64, ti: f64) -> f64 {
    neumann_lambda_two_k(cs, cl, k, k, lv, tc, tf, ti)
}

/// λ of the two-phase Neumann (Stefan) problem with different frozen and unfrozen
/// conductivities `ks`, `kl` [W/(m·K)] (other arguments as [`neumann_lambda`]), by bisection on
/// (1e-6, 3): the root of
/// e^{−λ²}/erf λ − (k_l/k_s) ν (T_i − T_f)/(T_f − T_c) e^{−λ²ν²}/erfc(λν) = λ √π L_v/(C_s (T_f − T_c)),
/// ν = √(α_s/α_l), α_s = k_s/C_s, α_l = k_l/C_l (the Stefan condition
/// k_s ∂T_s/∂x − k_l ∂T_l/∂x = L_v dX/dt with the erf/erfc similarity profiles). The front is
/// X(t) = 2λ √(α_s t) from the cold face.
#[allow(clippy::too_many_arguments)]
pub fn neumann_lambda_two_k(
    cs: f64,
    cl: f64,
    ks: f64,
    kl: f64,
    lv: f64,
    tc: f64,
    tf: f64,
    ti: f64,
) -> f64 {
    let nu = ((ks / cs) / (kl / cl)).sqrt();
    let f = |l: f64| {
        (-l * l).exp() / erf(l)
            - (kl / ks) * nu * (ti - tf) / (tf - tc) * (-l * l * nu * nu).exp() / erfc(l * nu)
            - l * std::f64::consts::PI.sqrt() * lv / (cs * (tf - tc))
    };
    let (mut a, mut b) = (1e-6, 3.0);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if f(m) > 0.0 { a = m } else { b = m }
    }
    0.5 * (a + b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neumann_lambda_solves_its_equation_and_one_phase_limit() {
        // Without superheat (T_i = T_f) it reduces to λ e^{λ²} erf λ = St/sqrt(π), St = C (T_f − T_c)/L.
        let (c, k, lv) = (2.0e6, 1.3, 9.0e7);
        let l = neumann_lambda(c, c, k, lv, -10.0, 0.0, 0.0);
        let st = c * 10.0 / lv;
        assert!(
            (l * (l * l).exp() * erf(l) - st / std::f64::consts::PI.sqrt()).abs() < 1e-10,
            "λ = {l}"
        );
        // Superheat slows the front.
        assert!(neumann_lambda(c, c, k, lv, -10.0, 0.0, 5.0) < l);
        assert!((erf(0.5) - 0.520_499_877_813_046_5).abs() < 1e-15);
        // tails: erf 4 and erfc 5, 10 to 1e-14 relative (tabulated values; CPython math.erfc
        // agrees to 2e-16)
        assert!((erf(4.0) - 0.999_999_984_582_742_1).abs() < 1e-15);
        assert!((erfc(5.0) / 1.537_459_794_428_034_8e-12 - 1.0).abs() < 1e-14);
        assert!((erfc(10.0) / 2.088_487_583_762_545e-45 - 1.0).abs() < 1e-14);
        assert_eq!(erf(-2.0), -erf(2.0));
        // Equal conductivities: the two-conductivity root is the one-conductivity one; a larger
        // frozen conductivity moves the front faster in units of its own diffusion length only
        // through ν, so check the Stefan condition directly instead.
        let l5 = neumann_lambda(c, 0.9 * c, k, lv, -10.0, 0.0, 5.0);
        assert_eq!(
            l5,
            neumann_lambda_two_k(c, 0.9 * c, k, k, lv, -10.0, 0.0, 5.0)
        );
        let (cs, cl, ks, kl, tc, tf, ti) = (1.9e6, 2.4e6, 2.2, 1.3, -10.0, 0.0, 4.0);
        let l2 = neumann_lambda_two_k(cs, cl, ks, kl, lv, tc, tf, ti);
        let (als, all) = (ks / cs, kl / cl);
        let t = 3600.0;
        let x = 2.0 * l2 * (als * t).sqrt();
        let pi = std::f64::consts::PI;
        let gs = (tf - tc) * (-l2 * l2).exp() / (erf(l2) * (pi * als * t).sqrt());
        let nu = (als / all).sqrt();
        let gl = (ti - tf) * (-l2 * l2 * nu * nu).exp() / (erfc(l2 * nu) * (pi * all * t).sqrt());
        let dxdt = x / (2.0 * t);
        let stefan = ks * gs - kl * gl - lv * dxdt;
        assert!(stefan.abs() < 1e-6 * lv * dxdt, "Stefan residual {stefan}");
    }
}
