//! Fuzz campaign finding (issue 11): a NaN water content reaching the coupled phase-change
//! closure panicked in `f64::clamp` ("min > max, or either was NaN"), so an adaptive run of a
//! scene with `soil.gravity = 0` ended with exit 101. The closure now returns NaN for a NaN
//! state (the integrators' finite-state checks and Newton turn it into an error).
use frostdem_thermohydro::Scene;
use frostdem_thermohydro::model::Material;
use frostdem_thermohydro::phase_change::equilibrate_coupled;

#[test]
fn a_nan_water_content_gives_a_nan_closure_not_a_panic() {
    let m = Material::from_scene(&Scene::paper(-7.0));
    for (w, old) in [(f64::NAN, 0.2), (0.2, f64::NAN), (f64::NAN, f64::NAN)] {
        let c = equilibrate_coupled(&m, 0.0, -1e6, w, old, 1.0, 0.0, 0.1);
        assert!(
            c.theta_l.is_nan() && c.t.is_nan(),
            "w = {w}, θ_old = {old}: {c:?}"
        );
    }
    // A finite state still closes: θ_l in (0, W], T finite.
    let c = equilibrate_coupled(&m, 0.0, -1e6, 0.2, 0.2, 1.0, 0.0, 0.1);
    assert!(
        c.t.is_finite() && c.theta_l > 0.0 && c.theta_l <= 0.2,
        "{c:?}"
    );
}
