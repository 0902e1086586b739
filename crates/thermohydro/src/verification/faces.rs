//! Closed forms of heat conduction in a semi-infinite solid x ≥ 0 (the face at x = 0, initially
//! T0 everywhere; Carslaw & Jaeger, *Conduction of Heat in Solids*, 2nd ed., §2.5 and §2.7) for
//! the plate boundaries that go beyond the paper: a face exchanging heat with a medium through a
//! heat-transfer coefficient, and a face whose temperature follows a ramp. α = k/C [m²/s].

use super::erfc;

/// Face exchanging heat with a medium at `tb` [°C] through a coefficient h (C&J §2.7 (1)):
/// (T − T0)/(T_b − T0) = erfc η − exp(H x + H² α t) erfc(η + H √(α t)), η = x/(2√(α t)),
/// `h_over_k` = H = h/k [1/m]; depth `x` [m], time `t` [s] > 0. The product is evaluated as
/// e^{−η²} erfcx(η + H √(α t)) (the same number: (η + H√(αt))² − η² = H x + H² α t), which
/// stays finite where the exponential alone overflows (a large H, a nearly ideal face).
pub fn convective_face(x: f64, t: f64, alpha: f64, h_over_k: f64, t0: f64, tb: f64) -> f64 {
    let s = (alpha * t).sqrt();
    let eta = x / (2.0 * s);
    let frac = erfc(eta) - (-eta * eta).exp() * erfcx(eta + h_over_k * s);
    t0 + (tb - t0) * frac
}

/// The scaled complementary error function erfcx z = e^{z²} erfc z for z ≥ 0: as written below
/// z = 25, beyond it the asymptotic series (1 − 1/(2z²) + 3/(4z⁴))/(z √π) (relative error
/// below 15/(8 z⁶) < 1e-8).
fn erfcx(z: f64) -> f64 {
    if z < 25.0 {
        (z * z).exp() * erfc(z)
    } else {
        let w = 1.0 / (z * z);
        (1.0 - 0.5 * w + 0.75 * w * w) / (z * std::f64::consts::PI.sqrt())
    }
}

/// i²erfc z = ¼ [(1 + 2z²) erfc z − (2/√π) z e^{−z²}], the second repeated integral of erfc.
pub fn i2erfc(z: f64) -> f64 {
    0.25 * ((1.0 + 2.0 * z * z) * erfc(z) - 2.0 / std::f64::consts::PI.sqrt() * z * (-z * z).exp())
}

/// Face held at T0 + a min(t, t1) (a ramp at `rate` a [K/s] from t = 0, held from `t1` [s] on;
/// `t1` = ∞: no hold), by superposition of C&J §2.5 (5), T − T0 = 4 a t i²erfc(x/(2√(α t))):
/// T − T0 = 4a [t i²erfc(x/(2√(α t))) − (t − t1) i²erfc(x/(2√(α (t − t1))))], the second term
/// for t > t1 only.
pub fn ramped_face(x: f64, t: f64, alpha: f64, rate: f64, t1: f64, t0: f64) -> f64 {
    let term = |tt: f64| {
        if tt <= 0.0 {
            0.0
        } else {
            tt * i2erfc(x / (2.0 * (alpha * tt).sqrt()))
        }
    };
    t0 + 4.0 * rate * (term(t) - term(t - t1))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// At the face the ramp is the surface temperature itself (4 i²erfc 0 = 1); the convective
    /// face approaches T_b as h grows (its asymptote) and stays at T0 as h → 0.
    #[test]
    fn the_forms_meet_their_face_conditions() {
        assert!((4.0 * i2erfc(0.0) - 1.0).abs() < 1e-15);
        let t = ramped_face(0.0, 100.0, 1e-6, 0.01, f64::INFINITY, 2.0);
        assert!((t - 3.0).abs() < 1e-12, "{t}");
        let t = ramped_face(0.0, 300.0, 1e-6, 0.01, 100.0, 2.0);
        assert!((t - 3.0).abs() < 1e-12, "held after t1: {t}");
        // a large H √(α t) = β: the face approaches T_b as 1 − e^{β²} erfc β ≈ 1 − (1 − 1/(2β²))/(β √π)
        let (alpha, t) = (5e-7_f64, 3600.0_f64);
        let beta = 20.0;
        let hk = beta / (alpha * t).sqrt();
        let frac = (convective_face(0.0, t, alpha, hk, 4.0, -10.0) - 4.0) / -14.0;
        let asym = 1.0 - (1.0 - 0.5 / (beta * beta)) / (beta * std::f64::consts::PI.sqrt());
        assert!((frac - asym).abs() < 1e-4, "{frac} vs {asym}");
        let t = convective_face(0.0, 3600.0, 5e-7, 1e5, 4.0, -10.0);
        assert!((t + 10.0).abs() < 0.01, "{t}");
        // erfcx meets its asymptotic series at z = 25
        assert!((erfcx(25.0 - 1e-12) / erfcx(25.0) - 1.0).abs() < 1e-8);
        let t = convective_face(0.0, 3600.0, 5e-7, 1e-9, 4.0, -10.0);
        assert!((t - 4.0).abs() < 1e-3, "h → 0: insulated: {t}");
    }
}
