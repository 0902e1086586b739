//! The side heat exchange beyond the paper (`[container.side]`): the steady fin with lateral
//! loss against its cosh closed form on a chain, the energy balance at round-off with the side
//! heat booked in every scheme, and the wall area shared on the tiny cylinder packing.
use frostdem_format::{PackingFile, chain};
use frostdem_testkit::*;
use frostdem_thermohydro::scene::*;
use frostdem_thermohydro::{RunResult, Simulation};

/// A heat-only chain of `nn` spheres of radius `r` from `t0` [°C], its bottom particle a plate at
/// `t_b` [°C], its side exchanging with an ambient `ambient` through `h` [W/(m²·K)].
fn fin_scene(
    nn: usize,
    r: f64,
    t0: f64,
    t_b: f64,
    h: f64,
    ambient: PlateTemperature,
) -> (PackingFile, Scene) {
    let packing = chain(nn, r);
    let mut scene = heat_scene();
    scene.initial.temperature_c = t0;
    scene.plates.bottom = Some(plate(2.0 * r, t_b));
    scene.container.side = Some(Side {
        heat_transfer_w_per_m2_k: Some(h),
        ambient_c: ambient,
    });
    scene.output.snapshot_min = vec![];
    (packing, scene)
}

/// The side heat flow of each record [W] (the diagnostics column a side exchange adds).
fn side_flows(res: &RunResult) -> Vec<f64> {
    res.diagnostics
        .iter()
        .map(|r| {
            r.side_heat_flow_w
                .expect("a side exchange records its heat flow")
        })
        .collect()
}

/// The steady 1-D fin with lateral loss: a chain of N = 60 elements (d = 3 mm) above a plate at
/// T_b = +4 °C (the plate particle's centre is x = 0), each element losing g (T_i − T_a) to an
/// ambient at T_a = −6 °C through its share of the side wall, the tip insulated. The continuum
/// fin θ(x) = (T_b − T_a) cosh(m(L − x))/cosh(mL) with m² = g/(h_c d²) (g per element and h_c
/// the bond conductance: hP/(kA) of the chain's k = h_c d/A, P = g/(h d)) and L = (N + ½) d (the
/// tip face half a spacing beyond the last centre, where the finite-volume cell ends); mL = 2.
/// Every element is within 1 % of T_b − T_a of it (measured: 0.002 %, the O((md)²) of the
/// discrete cosh), at steady state the side passes the plate's heat (the plate flow equals
/// −(side flow) to 1e-9) and the plate flow is the continuum fin's conduction at the first
/// bond's midpoint x = d/2, k A m θ_b sinh(m(L − d/2))/cosh(mL) (all the cells' loss beyond it),
/// within 1 % (measured 6e-4 %; at x = 0, k A m θ_b tanh(mL), it is 1.7 % off: the plate's
/// half cell has no side wall).
#[test]
fn steady_fin_with_lateral_loss_follows_the_cosh_profile() {
    let (nn, r) = (61, 1.5e-3);
    let d = 2.0 * r;
    let n = nn - 1;
    let (t_b, t_a) = (4.0, -6.0);
    let length = (n as f64 + 0.5) * d;
    let ml = 2.0;
    // the probe gives h_c and the wall share per unit coefficient: g = h A_i
    let (packing, probe_scene) = fin_scene(nn, r, t_a, t_b, 1.0, t_a.into());
    let probe = Simulation::new(&probe_scene, &packing).unwrap();
    let hc = probe.model.net.h[0];
    let a1 = probe.model.plates.side.as_ref().unwrap().g[0];
    // the chain's box walls: P = 8r, H = N d, each of the N elements an equal share
    assert!(
        (a1 / (8.0 * r * n as f64 * d / n as f64) - 1.0).abs() < 1e-12,
        "A_i = {a1}"
    );
    assert!((probe.model.net.hb_bottom[0] / hc - 1.0).abs() < 1e-12);
    let g = hc * (ml / length * d).powi(2);
    let h = g / a1;
    let (packing, mut scene) = fin_scene(nn, r, t_a, t_b, h, t_a.into());
    scene.time.scheme = Scheme::Implicit;
    let tau = probe.model.net.volume[0] * probe.model.mat.c_heat_only / hc;
    // slowest decay: the loss alone, 1/(τ hc/g); 40 of those
    let t_end = 40.0 * tau * hc / g;
    let (sim, res) = run_to_steady(&mut scene, &packing, t_end);
    let m = ml / length;
    let exact = |x: f64| t_a + (t_b - t_a) * (m * (length - x)).cosh() / ml.cosh();
    let mut worst = 0.0f64;
    for i in 0..n {
        let x = sim.model.net.center[i][2] - r;
        worst = worst.max((sim.state.t[i] - exact(x)).abs() / (t_b - t_a));
    }
    eprintln!("fin: worst error {:.4} % of T_b − T_a", 100.0 * worst);
    assert!(worst < 0.01, "{:.4} % of T_b − T_a", 100.0 * worst);
    let qb = *res.bottom_heat_flow_w.last().unwrap();
    let qs = *side_flows(&res).last().unwrap();
    assert!(
        (qb + qs).abs() < 1e-9 * qb.abs(),
        "plate {qb} W, side {qs} W"
    );
    // k A m θ_b sinh(m(L − d/2))/cosh(mL) with k A = h_c d
    let q_fin = hc * d * m * (t_b - t_a) * (m * (length - 0.5 * d)).sinh() / ml.cosh();
    eprintln!(
        "fin: plate flow {qb} W, closed form {q_fin} W ({:.4} %)",
        100.0 * (qb / q_fin - 1.0)
    );
    assert!(
        (qb / q_fin - 1.0).abs() < 0.01,
        "plate flow {qb} vs {q_fin}"
    );
    assert!(
        res.energy_residual_rel < 1e-10,
        "{}",
        res.energy_residual_rel
    );
}

/// The side heat in the energy balance: the fin chain from +4 °C under an ambient that falls
/// from +4 °C to −10 °C over 60 min and is held (a table), 120 min, in each scheme: the
/// residual H − H0 − (plate + side heat) stays at round-off, the side heat is most of the
/// boundary heat, and the diagnostics record the ambient.
#[test]
fn side_heat_is_booked_in_every_scheme() {
    let (nn, r) = (41, 1.5e-3);
    let ambient = PlateTemperature::Table(vec![[0.0, 4.0], [60.0, -10.0]]);
    let (packing, mut scene) = fin_scene(nn, r, 4.0, 4.0, 50.0, ambient);
    scene.time.duration_h = Some(2.0);
    scene.output.interval_min = 10.0;
    let steps = [30.0, 2.0, 30.0, 10.0];
    for (scheme, dt) in ["implicit", "explicit", "bdf2", "adaptive"]
        .into_iter()
        .zip(steps)
    {
        let (sim, res) = run_scheme(&mut scene, &packing, scheme, dt);
        assert_balances(&res, 1e-10, 1e-12, scheme);
        let side = sim.state.heat_in_side_j;
        let plate = sim.state.heat_in_bottom_j;
        eprintln!(
            "{scheme}: side {side:.4} J, plate {plate:.4} J, residual {:e}",
            res.energy_residual_rel
        );
        assert!(side < 0.0 && side.abs() > plate.abs(), "{scheme}: {side} J");
        assert!(
            (res.boundary_heat_j - (side + plate)).abs() <= 1e-12 * side.abs(),
            "{scheme}"
        );
        for row in &res.diagnostics {
            let exact = 4.0 - 14.0 * (row.time_min / 60.0).min(1.0);
            let got = row.ambient_c.expect("the ambient is recorded");
            assert!(
                (got - exact).abs() < 1e-9,
                "{scheme} t = {} min",
                row.time_min
            );
        }
    }
}

/// The wall share on a cylinder (the tiny column, R = 7.5 mm): the conductances sum to
/// h · 2πR H, only elements within two radii of the wall take a share, and a scene without a
/// coefficient (or without the table) has no side exchange; the coupled tiny scene (phase
/// change and migration, adaptive, 30 min) with a side at +20 °C keeps both balances.
#[test]
fn cylinder_wall_share_and_a_coupled_run() {
    let packing = tiny_column();
    let cyl = packing.container.cylinder.clone().expect("a cylinder");
    let mut scene = tiny_scene();
    scene.output.snapshot_min = vec![];
    scene.output.sensor_heights_m = vec![0.01];
    let no_side = |s: &Scene| {
        let sim = Simulation::new(s, &packing).unwrap();
        sim.model.plates.side.is_none()
    };
    assert!(no_side(&scene));
    scene.container.side = Some(Side {
        heat_transfer_w_per_m2_k: None,
        ambient_c: 20.0.into(),
    });
    assert!(no_side(&scene));
    let h = 10.0;
    scene
        .container
        .side
        .as_mut()
        .unwrap()
        .heat_transfer_w_per_m2_k = Some(h);
    let sim = Simulation::new(&scene, &packing).unwrap();
    let net = &sim.model.net;
    let g = &sim.model.plates.side.as_ref().unwrap().g;
    let total: f64 = g.iter().sum();
    let area = 2.0 * std::f64::consts::PI * cyl.radius * (net.z_top - net.z_bottom);
    assert!(
        (total / (h * area) - 1.0).abs() < 1e-12,
        "{total} vs {}",
        h * area
    );
    let mut wall = 0;
    for (i, (c, gi)) in net.center.iter().zip(g).enumerate() {
        let dist = cyl.radius - (c[0] - cyl.axis[0]).hypot(c[1] - cyl.axis[1]);
        assert_eq!(*gi > 0.0, dist <= 2.0 * net.radius[i], "element {i}");
        wall += usize::from(*gi > 0.0);
    }
    eprintln!("tiny column: {wall} of {} elements at the wall", net.n);
    assert!(wall > 0 && wall < net.n);
    scene.time.scheme = Scheme::Adaptive;
    scene.time.duration_h = Some(0.5);
    scene.output.interval_min = 5.0;
    let mut sim = Simulation::new(&scene, &packing).unwrap();
    let res = run(&mut sim);
    assert_balances(&res, 1e-9, 1e-12, "coupled adaptive");
    assert!(
        sim.state.heat_in_side_j > 0.0,
        "the warm room heats the sample"
    );
}

/// `[container.side]` reads, renders into the documented TOML and reads back equal; without
/// the table the documented TOML has no `[container]` at all (a scene without a side exchange
/// renders as before).
#[test]
fn the_side_table_round_trips_through_the_documented_toml() {
    let path = std::path::Path::new("s.toml");
    let text = "[packing]\npath = \"p.json\"\n\n[container.side]\nheat_transfer_w_per_m2_k = 8.5\n\
                ambient_c = { cycle = { low_c = -5.0, high_c = 20.0, period_min = 600.0, count = 2 } }\n";
    let scene = Scene::from_toml_str(text, path).unwrap();
    let side = scene.container.side.as_ref().unwrap();
    assert_eq!(side.heat_transfer_w_per_m2_k, Some(8.5));
    let doc = scene.to_documented_toml();
    assert!(doc.contains("[container.side]"), "{doc}");
    assert_eq!(Scene::from_toml_str(&doc, path).unwrap(), scene);
    let plain = Scene::from_toml_str("[packing]\npath = \"p.json\"\n", path).unwrap();
    assert!(plain.container.side.is_none());
    assert!(!plain.to_documented_toml().contains("container"));
}
