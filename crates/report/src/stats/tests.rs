use super::*;
use frostdem_format::{PackingFile, chain, cubic_lattice, scatter};
use std::f64::consts::PI;

/// Options that put every particle of a small test packing in the sample.
fn all_sample(p: &PackingFile) -> StatsOptions {
    StatsOptions {
        z_bottom_plate: 0.0,
        z_top_plate: Some(p.container.column_height),
        ..StatsOptions::default()
    }
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0)
}

#[test]
fn quantiles_of_a_known_set() {
    let v = [5.0, 1.0, 4.0, 2.0, 3.0, f64::NAN];
    let s = summarize(&v);
    assert_eq!(s.count, 5);
    assert_eq!((s.min, s.median, s.max, s.mean), (1.0, 3.0, 5.0, 3.0));
    // Type 7: h = 4 q; p05 = 1 + 0.2 (2 − 1), p95 = 4 + 0.8 (5 − 4).
    assert!(
        close(s.p05, 1.2, 1e-12) && close(s.p95, 4.8, 1e-12),
        "{s:?}"
    );
    // Sample variance of 1..5 is 2.5.
    assert!(close(s.std, 2.5f64.sqrt(), 1e-12));
    // Even count: the median is the midpoint.
    assert_eq!(quantile(&[1.0, 2.0, 3.0, 10.0], 0.5), 2.5);
    assert_eq!(quantile(&[7.0], 0.05), 7.0);
    assert!(summarize(&[]).median.is_nan());
}

#[test]
fn ks_identical_disjoint_and_by_hand() {
    let a = [0.3, 1.0, 1.0, 2.5, 7.0];
    let t = ks_two_sample(&a, &a).unwrap();
    assert_eq!(t.d, 0.0);
    assert_eq!(t.p_value, 1.0);
    let t = ks_two_sample(&[1.0, 2.0, 3.0], &[10.0, 11.0]).unwrap();
    assert_eq!(t.d, 1.0);
    // By hand: F_a and F_b of {1,2,3,4} and {3,4,5,6} differ by 1/2 at x = 2, 3 and 4.
    let t = ks_two_sample(&[1.0, 2.0, 3.0, 4.0], &[3.0, 4.0, 5.0, 6.0]).unwrap();
    assert_eq!(t.d, 0.5);
    // By hand, unequal sizes: a = {1, 2}, b = {1.5, 2.5, 3.5}: after 1: 1/2 − 0; after 1.5:
    // 1/2 − 1/3; after 2: 1 − 1/3 = 2/3 (the supremum).
    let t = ks_two_sample(&[2.0, 1.0], &[3.5, 1.5, 2.5]).unwrap();
    assert!(close(t.d, 2.0 / 3.0, 1e-15));
    assert!(ks_two_sample(&[], &[1.0]).is_none());
}

#[test]
fn kolmogorov_distribution_known_values() {
    // Critical values of the Kolmogorov distribution: P(K > 1.3581) = 0.05, P(K > 1.6276) = 0.01,
    // P(K > 1.2238) = 0.10; and P(K > 1) = 0.26999967, P(K > 0.5) = 0.96394524.
    assert!((kolmogorov_q(1.3581) - 0.05).abs() < 2e-4);
    assert!((kolmogorov_q(1.6276) - 0.01).abs() < 1e-4);
    assert!((kolmogorov_q(1.2238) - 0.10).abs() < 2e-4);
    assert!((kolmogorov_q(1.0) - 0.26999967).abs() < 1e-6);
    assert!((kolmogorov_q(0.5) - 0.96394524).abs() < 1e-6);
    // Both series agree where they switch.
    assert!((kolmogorov_q(1.18 - 1e-12) - kolmogorov_q(1.18)).abs() < 1e-9);
    assert_eq!(kolmogorov_q(0.0), 1.0);
    assert!(kolmogorov_q(5.0) < 1e-20);
}

#[test]
fn cap_volumes() {
    let r = 2.0;
    let full = 4.0 / 3.0 * PI * r * r * r;
    assert!(close(sphere_volume_below(0.0, r, 10.0), full, 1e-14));
    assert_eq!(sphere_volume_below(0.0, r, -2.0), 0.0);
    // The lower half.
    assert!(close(sphere_volume_below(0.0, r, 0.0), full / 2.0, 1e-14));
    // A cap of height h = 1 of a sphere of radius 2: π h² (3r − h)/3 = 5π/3.
    assert!(close(
        sphere_slab_volume(0.0, r, 1.0, 5.0),
        5.0 * PI / 3.0,
        1e-14
    ));
}

#[test]
fn cubic_lattice_solid_fraction_is_pi_over_6() {
    let p = cubic_lattice(4, 3, 5, 0.01);
    let s = packing_stats("sc", &p, &all_sample(&p)).unwrap();
    assert!(
        close(s.solid_fraction, PI / 6.0, 1e-12),
        "{}",
        s.solid_fraction
    );
    assert!(close(s.sample_solid_fraction, PI / 6.0, 1e-12));
    // Slabs one layer thick (2r) hold one layer each: π/6 too.
    let opt = StatsOptions {
        slab_thickness: Some(0.02),
        ..all_sample(&p)
    };
    let s = packing_stats("sc", &p, &opt).unwrap();
    assert_eq!(s.profile.len(), 5);
    for slab in &s.profile {
        assert!(close(slab.solid_fraction, PI / 6.0, 1e-12), "{slab:?}");
    }
}

#[test]
fn slab_profile_integrates_to_the_particle_volume() {
    let p = scatter(300);
    let total: f64 = p
        .particles
        .iter()
        .map(|q| 4.0 / 3.0 * PI * q.radius.powi(3))
        .sum();
    for thickness in [0.0007, 0.0031, 0.01, 0.2] {
        let opt = StatsOptions {
            slab_thickness: Some(thickness),
            ..all_sample(&p)
        };
        let s = packing_stats("scatter", &p, &opt).unwrap();
        let by_fraction: f64 = s
            .profile
            .iter()
            .map(|sl| sl.solid_fraction * s.cross_section * (sl.z_max - sl.z_min))
            .sum();
        assert!(
            close(by_fraction, total, 1e-12),
            "thickness {thickness}: {by_fraction} vs {total}"
        );
        assert!(close(s.particle_volume, total, 1e-12));
        assert!((s.profile.last().unwrap().z_max - s.column_height).abs() < 1e-15);
    }
}

#[test]
fn cubic_lattice_coordination() {
    let n = 5usize;
    let p = cubic_lattice(n, n, n, 0.01);
    let z = coordination_numbers(&p, None);
    // Interior particles (not on a face) touch six neighbours; corners three.
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let idx = i + n * (j + n * k);
                let faces = [i, j, k].iter().filter(|&&m| m == 0 || m == n - 1).count();
                assert_eq!(z[idx], 6 - faces as u32, "particle ({i},{j},{k})");
            }
        }
    }
    let s = packing_stats("sc", &p, &all_sample(&p)).unwrap();
    // 3 n² (n − 1) contacts: mean Z = 6 (n − 1) / n.
    assert_eq!(s.contact_count, 3 * n * n * (n - 1));
    assert!(close(
        s.coordination.mean,
        6.0 * (n - 1) as f64 / n as f64,
        1e-12
    ));
    assert_eq!(
        s.coordination.histogram,
        vec![
            0,
            0,
            0,
            8,
            12 * (n - 2),
            6 * (n - 2) * (n - 2),
            (n - 2).pow(3)
        ]
    );
    // One pass: only the 8 corners have fewer than 4 contacts.
    assert_eq!(s.coordination.under_coordinated_count, 8);
    // Iteratively, a free simple cubic lattice unravels from its corners: all are rattlers.
    assert_eq!(s.coordination.rattler_count, n * n * n);
    assert!(s.coordination.mean_without_rattlers.is_nan());
}

#[test]
fn rattlers_with_fixed_plates() {
    // Lattice held by fixed bottom and top layers: with the plates never rattlers, the edge
    // columns still unravel sideways, but not the plates.
    let n = 4usize;
    let p = cubic_lattice(n, n, n, 0.01);
    let opt = StatsOptions {
        z_bottom_plate: 0.015,
        z_top_plate: Some(0.065),
        ..StatsOptions::default()
    };
    let s = packing_stats("sc", &p, &opt).unwrap();
    assert_eq!(
        (s.bottom_plate_count, s.top_plate_count, s.sample_count),
        (16, 16, 32)
    );
    // Sample layers: every particle has 2 vertical contacts plus 2, 3 or 4 in-plane (corner, edge,
    // interior of a 4 × 4 layer): all ≥ 4, so there are no rattlers.
    assert_eq!(s.coordination.rattler_count, 0);
    assert!(close(
        s.coordination.mean,
        2.0 + (2.0 * 4.0 + 3.0 * 8.0 + 4.0 * 4.0) / 16.0,
        1e-12
    ));
    // Without rattlers the mean is the same (no contact removed).
    assert!(close(
        s.coordination.mean_without_rattlers,
        s.coordination.mean,
        1e-12
    ));
    // A hand-made star: particle 0 with 4 contacts to 1..4, 1 also touching 5; candidates all.
    let pairs = [(0, 1), (0, 2), (0, 3), (0, 4), (1, 5)];
    let r = rattlers(&[true; 6], &pairs, 4);
    assert_eq!(r, vec![true; 6]);
    let r = rattlers(&[true, false, false, false, false, true], &pairs, 4);
    assert_eq!(r, vec![false, false, false, false, false, true]);
}

#[test]
fn fabric_isotropic_lattice_and_anisotropic_chain() {
    let p = cubic_lattice(4, 4, 4, 0.01);
    let s = packing_stats("sc", &p, &all_sample(&p)).unwrap();
    let f = s.fabric.unwrap();
    for e in f.eigenvalues {
        assert!(close(e, 1.0 / 3.0, 1e-12), "{:?}", f.eigenvalues);
    }
    assert!(f.anisotropy.abs() < 1e-12 && f.deviatoric_anisotropy.abs() < 1e-12);
    let p = chain(10, 0.01);
    let s = packing_stats("chain", &p, &all_sample(&p)).unwrap();
    let f = s.fabric.unwrap();
    assert_eq!(f.contact_count, 9);
    assert!(
        close(f.eigenvalues[0], 1.0, 1e-12)
            && f.eigenvalues[1].abs() < 1e-12
            && f.eigenvalues[2].abs() < 1e-12
    );
    assert!(close(f.f_zz, 1.0, 1e-12));
    assert!(close(f.anisotropy, 7.5, 1e-12) && close(f.deviatoric_anisotropy, 7.5, 1e-12));
    assert!(close(f.major_direction[2], 1.0, 1e-12));
    // A chain has Z = 2 inside, 1 at the ends.
    assert!(close(s.coordination.mean, 18.0 / 10.0, 1e-12));
}

#[test]
fn eigenvalues_of_a_known_matrix() {
    // [[2,1,0],[1,2,0],[0,0,5]] has eigenvalues 5, 3, 1.
    let e = symmetric_eigenvalues(&[[2.0, 1.0, 0.0], [1.0, 2.0, 0.0], [0.0, 0.0, 5.0]]);
    assert!(
        close(e[0], 5.0, 1e-12) && close(e[1], 3.0, 1e-12) && close(e[2], 1.0, 1e-12),
        "{e:?}"
    );
    // Contacts in the x–y plane at ±45°: F = diag(1/2, 1/2, 0) in any rotated frame.
    let f = fabric([
        [1.0, 1.0, 0.0],
        [1.0, -1.0, 0.0],
        [-2.0, -2.0, 0.0],
        [3.0, -3.0, 0.0],
    ])
    .unwrap();
    assert!(
        close(f.eigenvalues[0], 0.5, 1e-12)
            && close(f.eigenvalues[1], 0.5, 1e-12)
            && f.eigenvalues[2].abs() < 1e-12
    );
    assert!(close(f.anisotropy, 3.75, 1e-12));
}

#[test]
fn plates_split_the_particles_by_centre_height() {
    let p = chain(10, 0.005); // centres at 5, 15, ..., 95 mm; column height 0.1 m.
    let s = packing_stats("chain", &p, &StatsOptions::default()).unwrap();
    // Bottom plate z < 0.01 m: the first; top plate z > 0.08 m: the last two.
    assert_eq!(
        (s.bottom_plate_count, s.top_plate_count, s.sample_count),
        (1, 2, 7)
    );
    assert!(close(s.z_top_plate, 0.08, 1e-12));
    assert_eq!(s.distribution("radius").unwrap().summary.count, 7);
    // Contacts with at least one sample particle: all but the one between the two top-plate
    // particles.
    assert_eq!(s.sample_contact_count, 8);
    let bad = StatsOptions {
        z_top_plate: Some(0.0),
        ..StatsOptions::default()
    };
    assert!(matches!(
        packing_stats("x", &p, &bad),
        Err(StatsError::PlatesOutOfOrder { .. })
    ));
}

#[test]
fn two_packings_compare_and_render() {
    let a_p = cubic_lattice(3, 3, 3, 0.01);
    let b_p = chain(5, 0.01);
    let mut a = packing_stats("lattice", &a_p, &all_sample(&a_p)).unwrap();
    let mut b = packing_stats("chain", &b_p, &all_sample(&b_p)).unwrap();
    a.add_distribution("contact_conductance", "W/K", vec![1.0, 2.0, 3.0]);
    b.add_distribution("contact_conductance", "W/K", vec![10.0, 20.0]);
    a.add_scalar("effective_conductivity", "W/(m K)", 0.5);
    b.add_scalar("effective_conductivity", "W/(m K)", 0.75);
    let c = compare(&a, &b);
    let k = c
        .scalars
        .iter()
        .find(|s| s.name == "effective_conductivity")
        .unwrap();
    assert_eq!(k.diff, 0.25);
    let n = c
        .scalars
        .iter()
        .find(|s| s.name == "particle_count")
        .unwrap();
    assert_eq!((n.a, n.b, n.diff), (27.0, 5.0, -22.0));
    let g = c
        .distributions
        .iter()
        .find(|d| d.name == "contact_conductance")
        .unwrap();
    assert_eq!(g.ks.unwrap().d, 1.0);
    // Same radii: D = 0.
    assert_eq!(
        c.distributions
            .iter()
            .find(|d| d.name == "radius")
            .unwrap()
            .ks
            .unwrap()
            .d,
        0.0
    );

    let text = render_text(&[a.clone(), b.clone()]);
    assert!(
        text.lines().next().unwrap().contains("lattice")
            && text.contains("chain")
            && text.contains("B − A")
    );
    assert!(
        text.contains("contact_conductance [W/K]")
            && text.contains("effective_conductivity [W/(m K)]")
    );
    let row = text.lines().find(|l| l.starts_with("total")).unwrap();
    let cells: Vec<&str> = row.split_whitespace().collect();
    assert_eq!(cells, vec!["total", "27", "5", "-22"]);
    let md = render_markdown(&[a.clone(), b.clone()]);
    let widths: Vec<usize> = md
        .lines()
        .map(|l| l.replace("\\|", "").matches('|').count())
        .collect();
    assert!(
        widths.iter().all(|&w| w == widths[0]),
        "ragged markdown table:\n{md}"
    );
    assert!(md.lines().nth(1).unwrap().starts_with("|:---|---:|"));
    // Three packings: no comparison columns.
    let t3 = render_text(&[a.clone(), b.clone(), a.clone()]);
    assert!(!t3.contains("KS D"));
    // JSON: summaries without raw values.
    let json = serde_json::to_value(&a).unwrap();
    assert_eq!(json["particle_count"], 27);
    assert!(json["distributions"][0].get("values").is_none());
    assert!(json["distributions"][0]["summary"]["median"].is_number());
}

#[test]
fn number_formatting() {
    assert_eq!(format_number(27.0), "27");
    assert_eq!(format_number(PI / 6.0), "0.5236");
    assert_eq!(format_number(1234.5678), "1235");
    assert_eq!(format_number(2.5e-5), "2.500e-5");
    assert_eq!(format_number(f64::NAN), "—");
}

#[test]
fn profile_chart_renders() {
    let p = cubic_lattice(3, 3, 3, 0.01);
    let s = packing_stats("sc", &p, &all_sample(&p)).unwrap();
    let c = profile_chart(&[s]);
    assert!(c.swap_axes && c.series.len() == 1);
    assert!(crate::plot::render_svg(&c).contains("solid fraction"));
}

/// Vertical network profile of a 2 × 2 × 6 simple cubic lattice in slabs of two layers: 8
/// particles per slab, mean coordination 3.5 in the end slabs (one layer with 3 contacts, one with
/// 4) and 4 in the middle, every contact counted once, mean forces per slab, and the caller's
/// per-contact means; a flat profile has no spread, a sloped one its exact spread.
#[test]
fn network_profile_of_a_lattice() {
    let r = 0.005;
    let mut p = cubic_lattice(2, 2, 6, r);
    // Force = height of the contact's midpoint [N].
    for k in 0..p.contacts.len() {
        let (i, j) = (p.contacts[k].i as usize, p.contacts[k].j as usize);
        p.contacts[k].normal_force =
            Some(0.5 * (p.particles[i].center[2] + p.particles[j].center[2]));
    }
    let slabs = network_profile(&p, 0.0, 0.06, 0.02, None);
    assert_eq!(slabs.len(), 3);
    assert!(slabs.iter().all(|s| s.particles == 8));
    let z: Vec<f64> = slabs.iter().map(|s| s.mean_coordination).collect();
    assert!(
        close(z[0], 3.5, 1e-12) && close(z[1], 4.0, 1e-12) && close(z[2], 3.5, 1e-12),
        "{z:?}"
    );
    assert_eq!(
        slabs.iter().map(|s| s.contacts).sum::<usize>(),
        p.contacts.len(),
        "every contact in one slab"
    );
    for s in &slabs {
        assert!(
            s.mean_normal_force > s.z_min && s.mean_normal_force <= s.z_max,
            "{s:?}"
        );
    }
    let ones = vec![1.0; p.contacts.len()];
    assert_eq!(contact_slab_means(&p, &slabs, &ones), vec![1.0; 3]);
    let (lo, hi) = profile_spread(&[1.0, 1.0, 1.0]);
    assert_eq!((lo, hi), (0.0, 0.0));
    let (lo, hi) = profile_spread(&[0.5, 1.0, 1.5, f64::NAN]);
    assert!(close(lo, -0.5, 1e-12) && close(hi, 0.5, 1e-12));
    // Through packing_stats, with the rendered sections.
    let opt = StatsOptions {
        network_slab_thickness: 0.02,
        ..all_sample(&p)
    };
    let mut st = packing_stats("lat", &p, &opt).unwrap();
    assert_eq!(st.network_profile, slabs);
    st.add_profile("contact_radius_mean", "m", vec![1.0, 2.0, 3.0]);
    let names: Vec<String> = st.network_profiles().into_iter().map(|x| x.0).collect();
    assert_eq!(
        names,
        [
            "normal_force_mean",
            "coordination_mean",
            "contact_radius_mean"
        ]
    );
    let text = render_text(&[st.clone()]);
    assert!(
        text.contains("profile: contact_radius_mean [m] (per slab)"),
        "{text}"
    );
    assert!(network_profile_chart(&[st], "coordination_mean").is_some());
    let bad = StatsOptions {
        network_slab_thickness: 0.0,
        ..all_sample(&p)
    };
    assert!(packing_stats("lat", &p, &bad).is_err());
}

/// Fuzz campaign finding (issue 11): a container 4.3e9 m high (`cylinder.z_max = 4294967296`
/// in the tiny fixture) made `frostdem stats` allocate 20 TB for the network profile and abort.
/// The profile's slab count is now bounded and the call fails with an error naming the range.
#[test]
fn an_absurd_height_range_is_an_error_not_an_allocation() {
    let mut p = chain(10, 1e-3);
    p.container.cylinder = Some(frostdem_format::Cylinder {
        axis: [1e-3, 1e-3],
        radius: 1e-3,
        z_min: 0.0,
        z_max: 4294967296.0,
    });
    let opt = StatsOptions {
        z_bottom_plate: 0.002,
        z_top_plate: Some(0.018),
        ..StatsOptions::default()
    };
    match packing_stats("p", &p, &opt) {
        Err(e @ StatsError::TooManySlabs { .. }) => {
            let m = e.to_string();
            assert!(m.contains("4.294967296e9") && m.contains("100000"), "{m}");
        }
        other => panic!("expected TooManySlabs, got {other:?}"),
    }
    // A 10⁵-slab range (1 km in the 1 cm network slabs) is still accepted.
    p.container.cylinder.as_mut().unwrap().z_max = 999.0;
    packing_stats("p", &p, &opt).unwrap();
}
