//! Tests of the packing generator on tiny columns (run in release: `cargo test -p frostdem-packing --release`).

use frostdem_format::{Cylinder, PackingFile, Particle, read_packing, write_packing};
use frostdem_packing::{Cache, CacheOutcome, PackingParams, cut_cylinder, find_contacts, generate};
use std::path::Path;
use std::sync::OnceLock;

/// A 15 mm × 30 mm column (≈ 200 particles in the cylinder).
fn tiny_params() -> PackingParams {
    PackingParams::scaled_column(0.015, 0.03, 240)
}

fn tiny() -> &'static PackingFile {
    static P: OnceLock<PackingFile> = OnceLock::new();
    P.get_or_init(|| generate(&tiny_params(), 7, &mut |_| {}).expect("tiny packing generates"))
}

#[test]
fn radii_within_bounds_and_uniform() {
    let p = tiny();
    let params = tiny_params();
    let (lo, hi) = params.radius_range();
    let mut r: Vec<f64> = p.particles.iter().map(|q| q.radius).collect();
    assert!(r.len() > 100);
    assert!(
        r.iter().all(|&x| x >= lo && x <= hi),
        "radius out of [{lo}, {hi}]"
    );
    // Kolmogorov–Smirnov against uniform [lo, hi] (α = 0.01).
    r.sort_by(|a, b| a.total_cmp(b));
    let n = r.len() as f64;
    let d = r
        .iter()
        .enumerate()
        .map(|(k, &x)| {
            let f = (x - lo) / (hi - lo);
            (f - k as f64 / n).abs().max(((k + 1) as f64 / n - f).abs())
        })
        .fold(0.0, f64::max);
    assert!(
        d < 1.63 / n.sqrt(),
        "KS statistic {d} too large for n = {n}"
    );
    // Moments: mean r, variance (hi − lo)²/12.
    let mean = r.iter().sum::<f64>() / n;
    let var = r.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n;
    assert!(
        (mean - params.radius_m).abs() < 0.05 * params.radius_m,
        "mean radius {mean}"
    );
    let var_u = (hi - lo) * (hi - lo) / 12.0;
    assert!(
        (var / var_u - 1.0).abs() < 0.3,
        "radius variance {var} vs {var_u}"
    );
}

#[test]
fn cut_keeps_exactly_the_centres_inside() {
    // Random points in and around a cylinder: the parry3d test agrees with the f64 geometry
    // (up to f32 rounding, 1e-6 m).
    let cyl = Cylinder {
        axis: [0.0375, 0.0375],
        radius: 0.0375,
        z_min: 0.0,
        z_max: 0.18,
    };
    let mut s = 12345u64;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let pts: Vec<Particle> = (0..20_000)
        .map(|_| Particle {
            center: [
                0.08 * next() - 0.0025,
                0.08 * next() - 0.0025,
                0.2 * next() - 0.01,
            ],
            radius: 0.001,
        })
        .collect();
    let kept = cut_cylinder(&pts, &cyl);
    let mut is_kept = vec![false; pts.len()];
    for &k in &kept {
        is_kept[k] = true;
    }
    let eps = 1e-6;
    for (k, q) in pts.iter().enumerate() {
        let rho =
            ((q.center[0] - cyl.axis[0]).powi(2) + (q.center[1] - cyl.axis[1]).powi(2)).sqrt();
        let z = q.center[2];
        let inside = rho < cyl.radius - eps && z > cyl.z_min + eps && z < cyl.z_max - eps;
        let outside = rho > cyl.radius + eps || z < cyl.z_min - eps || z > cyl.z_max + eps;
        if inside {
            assert!(
                is_kept[k],
                "centre {:?} inside the cylinder was removed",
                q.center
            );
        }
        if outside {
            assert!(
                !is_kept[k],
                "centre {:?} outside the cylinder was kept",
                q.center
            );
        }
    }
    // And in the generated packing every kept centre is inside the recorded cylinder.
    let p = tiny();
    let c = p.container.cylinder.as_ref().expect("cylinder recorded");
    for q in &p.particles {
        let rho = ((q.center[0] - c.axis[0]).powi(2) + (q.center[1] - c.axis[1]).powi(2)).sqrt();
        assert!(rho <= c.radius + eps && q.center[2] >= c.z_min && q.center[2] <= c.z_max);
    }
}

#[test]
fn column_height_and_plate_layers() {
    let p = tiny();
    let params = tiny_params();
    let h = p.container.column_height;
    assert!(
        (h - params.target_height_m).abs() <= params.height_tolerance_m,
        "column height {h}"
    );
    let top = p
        .particles
        .iter()
        .map(|q| q.center[2] + q.radius)
        .fold(0.0, f64::max);
    assert!(top <= h + 1e-12);
    // The paper's plates (0–0.01 m and 0.16–0.18 m of 0.18 m), scaled to this column.
    let scale = params.target_height_m / 0.18;
    let bottom = p
        .particles
        .iter()
        .filter(|q| q.center[2] < 0.01 * scale)
        .count();
    let upper = p
        .particles
        .iter()
        .filter(|q| q.center[2] > 0.16 * scale)
        .count();
    assert!(
        bottom > 5 && upper > 5,
        "plate layers: {bottom} bottom, {upper} top particles"
    );
    assert!(p.summary["kinetic_energy_j"] <= p.summary["kinetic_energy_bound_j"]);
}

#[test]
fn contacts_match_brute_force_and_are_symmetric() {
    let p = tiny();
    let tol = tiny_params().contact_gap_tolerance_m;
    let n = p.particles.len();
    let mut brute = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            let (a, b) = (&p.particles[i], &p.particles[j]);
            let d = ((b.center[0] - a.center[0]).powi(2)
                + (b.center[1] - a.center[1]).powi(2)
                + (b.center[2] - a.center[2]).powi(2))
            .sqrt();
            if a.radius + b.radius - d >= -tol {
                brute.push((i as u32, j as u32));
            }
        }
    }
    let found: Vec<(u32, u32)> = p.contacts.iter().map(|c| (c.i, c.j)).collect();
    assert_eq!(found, brute, "contacts differ from the brute-force search");
    assert!(!found.is_empty());
    for c in &p.contacts {
        assert!(c.i < c.j);
        assert!(c.overlap >= -tol);
        let f = c.normal_force.expect("normal force recorded");
        assert!(f >= 0.0 && f.is_finite());
    }
    // find_contacts on the same particles gives the same list.
    let again = find_contacts(&p.particles, tol);
    assert_eq!(again.len(), p.contacts.len());
    // Coordination numbers are plausible for a settled pile.
    assert!(
        p.coordination().iter().all(|&z| z > 0),
        "every particle has a contact (rattlers removed)"
    );
    let z = p.summary["mean_coordination"];
    assert!(z > 3.0 && z < 10.0, "mean coordination {z}");
}

#[test]
fn weight_balances_floor_reaction() {
    let s = &tiny().summary;
    let (w, f) = (s["weight_n"], s["floor_reaction_n"]);
    assert!(w > 0.0);
    assert!(
        (f - w).abs() / w <= 0.02,
        "weight {w} N, floor reaction {f} N"
    );
    assert!((s["force_balance_rel_error"] - (f - w).abs() / w).abs() < 1e-12);
}

#[test]
fn file_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.json");
    write_packing(&path, tiny()).unwrap();
    let back = read_packing(&path).unwrap();
    assert!(&back == tiny(), "read-back packing differs");
}

fn param_error_field(text: &str) -> String {
    let err =
        PackingParams::from_toml_str(text, Path::new("scene.toml")).expect_err("must be refused");
    let msg = err.to_string();
    assert!(msg.contains("scene.toml"), "message names the file: {msg}");
    err.field().expect("error names a field").to_string()
}

#[test]
fn params_validation_names_the_field() {
    assert_eq!(param_error_field("radius_mm = 1.5"), "radius_mm");
    assert_eq!(param_error_field("radius_m = -0.0015"), "radius_m");
    assert_eq!(param_error_field("inhomogeneity = 1.0"), "inhomogeneity");
    assert_eq!(param_error_field("inhomogeneity = -0.1"), "inhomogeneity");
    assert_eq!(param_error_field("friction = nan"), "friction");
    assert_eq!(param_error_field("dt_s = \"fast\""), "dt_s");
    assert_eq!(
        param_error_field("box_size_m = [0.075, 0.0, 0.25]"),
        "box_size_m[1]"
    );
    // Defaults and a partial table are fine; integers are accepted for floats.
    let p = PackingParams::from_toml_str(
        "radius_m = 0.0015\ntarget_height_m = 0.18\nstages = 5\nfriction = 0",
        Path::new("x.toml"),
    )
    .unwrap();
    assert_eq!(
        p,
        PackingParams {
            friction: 0.0,
            ..PackingParams::default()
        }
    );
    PackingParams::default().validate().unwrap();
}

#[test]
fn cache_hit_miss_and_corruption() {
    let dir = tempfile::tempdir().unwrap();
    let cache = Cache::new(dir.path());
    let params = tiny_params();
    let mut steps = 0u64;
    let (a, path, outcome) = cache
        .get_or_generate(&params, 7, &mut |p| steps = p.step)
        .unwrap();
    assert_eq!(outcome, CacheOutcome::Miss);
    assert!(steps > 0);
    assert!(path.starts_with(dir.path()));
    let mut ran = false;
    let (b, path2, outcome) = cache
        .get_or_generate(&params, 7, &mut |_| ran = true)
        .unwrap();
    assert_eq!(outcome, CacheOutcome::Hit);
    assert!(!ran, "a hit must not run rapier");
    assert!(
        a == b && path == path2,
        "hit differs from the generated packing"
    );
    // Truncate the cached file: detected and regenerated.
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let (c, _, outcome) = cache.get_or_generate(&params, 7, &mut |_| {}).unwrap();
    assert!(
        matches!(outcome, CacheOutcome::Regenerated { .. }),
        "{outcome:?}"
    );
    assert!(
        std::fs::read(&path).unwrap() == bytes,
        "regenerated file is identical"
    );
    // A file of other parameters under this key is refused too.
    let mut other = c.clone();
    other.generator.seed = 8;
    write_packing(&path, &other).unwrap();
    let (_, _, outcome) = cache.get_or_generate(&params, 7, &mut |_| {}).unwrap();
    match outcome {
        CacheOutcome::Regenerated { reason } => assert!(reason.contains("seed"), "{reason}"),
        o => panic!("expected regeneration, got {o:?}"),
    }
    // Another seed is another key.
    assert_ne!(cache.path_for(&params, 7), cache.path_for(&params, 8));
    assert!(Cache::default_dir().is_some());
}

#[test]
fn same_seed_same_bytes_other_seed_other_packing() {
    let params = tiny_params();
    let a = generate(&params, 7, &mut |_| {}).unwrap().to_json_bytes();
    assert!(a == tiny().to_json_bytes(), "same seed, same bytes");
    let b = generate(&params, 8, &mut |_| {}).unwrap().to_json_bytes();
    assert!(a != b, "another seed gives another packing");
}

#[test]
fn too_few_particles_is_an_error_naming_particle_count() {
    let params = PackingParams::scaled_column(0.015, 0.03, 60);
    let err =
        generate(&params, 1, &mut |_| {}).expect_err("60 particles cannot make a 30 mm column");
    assert_eq!(err.field(), Some("particle_count"), "{err}");
}

#[test]
fn cache_verifies_content_replaces_a_directory_and_cleans_temporaries() {
    let dir = tempfile::tempdir().unwrap();
    let cache = Cache::new(dir.path());
    let params = tiny_params();
    let (a, path, outcome) = cache.get_or_generate(&params, 7, &mut |_| {}).unwrap();
    assert_eq!(outcome, CacheOutcome::Miss);
    let regenerated = |what: &str| {
        let (b, _, outcome) = cache.get_or_generate(&params, 7, &mut |_| {}).unwrap();
        match outcome {
            CacheOutcome::Regenerated { reason } => {
                assert!(reason.contains(what), "{reason}");
            }
            o => panic!("expected a regeneration, got {o:?}"),
        }
        assert!(b == a, "the regenerated packing is the original");
    };
    // Still valid packings, but not what was generated: a contact deleted, forces × 50, a
    // particle deleted (with its contacts).
    let mut edited = a.clone();
    edited.contacts.pop();
    write_packing(&path, &edited).unwrap();
    regenerated("content hash");
    let mut edited = a.clone();
    for c in &mut edited.contacts {
        c.normal_force = c.normal_force.map(|f| f * 50.0);
    }
    write_packing(&path, &edited).unwrap();
    regenerated("content hash");
    let mut edited = a.clone();
    let last = edited.particles.len() as u32 - 1;
    edited.particles.pop();
    edited.contacts.retain(|c| c.j != last);
    write_packing(&path, &edited).unwrap();
    regenerated("content hash");
    // A directory in the entry's place: removed and regenerated (was an error, exit 2).
    std::fs::remove_file(&path).unwrap();
    std::fs::create_dir(&path).unwrap();
    std::fs::write(path.join("stray"), "x").unwrap();
    regenerated("directory");
    assert!(path.is_file());
    // A temporary file of a killed writer (its PID no longer runs) is removed on the next use.
    let name = path.file_name().unwrap().to_string_lossy().into_owned();
    let stale = dir.path().join(format!(".{name}.999999999.12345.tmp"));
    std::fs::write(&stale, "half a packing").unwrap();
    let (_, _, outcome) = cache.get_or_generate(&params, 7, &mut |_| {}).unwrap();
    assert_eq!(outcome, CacheOutcome::Hit);
    assert!(!stale.exists(), "stale temporary file removed");
}
