//! Times a coupled freezing run per scheme and step.
//!
//! cargo bench -p frostdem-thermohydro --bench freeze -- [--packing FILE] [--hours H]
//!     [--cold C] [--runs explicit:2,implicit:60,implicit:300,bdf2:300] [--threads N]
//!     [--cg-tol X] [--newton-tol X] [--lattice NX,NY,NZ] [--reference scheme:dt]
//!     [--scene FILE] [--plates BOTTOM,TOP] [--jacobi]
//!
//! `--scene` takes every setting from a scene file (its `[packing] path`), then applies the
//! other options (the duration only if `--hours` is given). `--plates` sets the plate heights [m].
//!
//! With `--reference`, that run is done first and every run also prints its error against it:
//! the largest sensor-temperature difference over all records [K], the largest difference of
//! the final 1 cm water profile [% points] and the difference of the final front height [m].
//!
//! Without `--packing` it uses a synthetic simple cubic lattice `cubic_lattice(30, 30, 40, 1.5 mm)`
//! (36,000 particles, 0.09 × 0.09 × 0.12 m) with plates z < 0.01 m (+1 °C) and
//! z > 0.11 m (cold end); with a packing file it uses the paper's plates (0.01 / 0.16 m).
//! Prints one line per run: wall time, steps, sub-steps, Newton/CG iterations, front height at
//! the end, maximum water content and the balance residuals.

use frostdem_thermohydro::Simulation;
use frostdem_thermohydro::scene::*;
use std::path::PathBuf;

fn main() {
    let mut args = std::env::args().skip(1);
    let mut packing_path: Option<PathBuf> = None;
    let mut hours = 40.0;
    let mut cold = -7.0;
    let mut runs = "explicit:2,implicit:60,implicit:300".to_string();
    let mut threads = 0usize;
    let mut cg_tol: Option<f64> = None;
    let mut newton_tol: Option<f64> = None;
    let mut lattice = (30usize, 30usize, 40usize);
    let mut reference: Option<String> = None;
    let mut scene_file: Option<PathBuf> = None;
    let mut plates: Option<(f64, f64)> = None;
    let mut hours_given = false;
    let mut jacobi = false;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--packing" => packing_path = args.next().map(PathBuf::from),
            "--hours" => {
                hours = args.next().and_then(|v| v.parse().ok()).expect("--hours H");
                hours_given = true;
            }
            "--scene" => scene_file = args.next().map(PathBuf::from),
            "--plates" => {
                let v: Vec<f64> = args
                    .next()
                    .expect("--plates B,T")
                    .split(',')
                    .map(|x| x.parse().expect("number"))
                    .collect();
                plates = Some((v[0], v[1]));
            }
            "--cold" => cold = args.next().and_then(|v| v.parse().ok()).expect("--cold C"),
            "--runs" => runs = args.next().expect("--runs list"),
            "--threads" => {
                threads = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .expect("--threads N")
            }
            "--cg-tol" => cg_tol = args.next().and_then(|v| v.parse().ok()),
            "--newton-tol" => newton_tol = args.next().and_then(|v| v.parse().ok()),
            "--lattice" => {
                let v: Vec<usize> = args
                    .next()
                    .expect("--lattice NX,NY,NZ")
                    .split(',')
                    .map(|x| x.parse().expect("integer"))
                    .collect();
                lattice = (v[0], v[1], v[2]);
            }
            "--reference" => reference = args.next(),
            "--jacobi" => jacobi = true,
            "--bench" => {}
            other => panic!("unknown argument {other}"),
        }
    }
    if threads > 0 {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build_global()
            .ok();
    }
    let mut scene = Scene::paper(cold);
    if let Some(f) = &scene_file {
        scene = Scene::from_file(f).expect("scene");
        if let PackingSource::Path(p) = &scene.packing {
            packing_path = Some(p.clone());
        }
        if !hours_given {
            hours = scene.time.duration_s() / 3600.0;
        }
    }
    if let Some((b, t)) = plates {
        scene.plates.bottom = Some(Plate::fixed(b, 1.0));
        scene.plates.top = Some(Plate::fixed(t, cold));
    }
    let t0 = std::time::Instant::now();
    let packing = match &packing_path {
        Some(p) => {
            scene.packing = PackingSource::Path(p.clone());
            frostdem_format::read_packing(p).expect("packing")
        }
        None => {
            let (nx, ny, nz) = lattice;
            scene.packing = PackingSource::Path(
                format!("synthetic:cubic_lattice({nx},{ny},{nz},0.0015)").into(),
            );
            let top = nz as f64 * 0.003 - 0.01;
            scene.plates.top = Some(Plate::fixed(top, cold));
            scene.output.sensor_heights_m = [0.09, 0.07, 0.05, 0.03, 0.01]
                .into_iter()
                .filter(|h| *h < top - 0.01)
                .collect();
            frostdem_format::cubic_lattice(nx, ny, nz, 0.0015)
        }
    };
    let t_read = t0.elapsed().as_secs_f64();
    scene.time.duration_h = Some(hours);
    scene.time.duration_min = None;
    scene.output.snapshot_min = vec![];
    if let Some(t) = cg_tol {
        scene.time.cg_tol = t;
    }
    if jacobi {
        scene.time.preconditioner = PreconditionerKind::Jacobi;
    }
    if let Some(t) = newton_tol {
        scene.time.newton_tol = t;
    }
    println!(
        "packing: {} particles ({}), read/built in {t_read:.2} s; {hours} h at {cold} °C",
        packing.particles.len(),
        packing_path
            .as_ref()
            .map_or("synthetic lattice".into(), |p| p.display().to_string())
    );
    let mut specs: Vec<(bool, String)> = runs.split(',').map(|x| (false, x.to_string())).collect();
    if let Some(r) = &reference {
        specs.insert(0, (true, r.clone()));
    }
    let mut refres: Option<frostdem_thermohydro::RunResult> = None;
    for (is_ref, spec) in specs {
        let (scheme, dt) = spec
            .split_once(':')
            .expect("scheme:dt (explicit|implicit|bdf2)");
        scene.time.scheme = match scheme {
            "explicit" => Scheme::Explicit,
            "implicit" => Scheme::Implicit,
            "bdf2" => Scheme::Implicit,
            s => panic!("unknown scheme {s}"),
        };
        scene.time.implicit_method = if scheme == "bdf2" {
            ImplicitMethod::Bdf2
        } else {
            ImplicitMethod::BackwardEuler
        };
        scene.time.dt_s = dt.parse().expect("dt");
        let t1 = std::time::Instant::now();
        let mut sim = Simulation::new(&scene, &packing).expect("simulation");
        let t_build = t1.elapsed().as_secs_f64();
        let res = sim.run(&mut |_| {}).expect("run");
        let err = refres.as_ref().map(|r| {
            let mut dt_max = 0.0f64;
            for (a, b) in r.sensor_temps_c.iter().zip(&res.sensor_temps_c) {
                for (x, y) in a.iter().zip(b) {
                    if x.is_finite() && y.is_finite() {
                        dt_max = dt_max.max((x - y).abs());
                    }
                }
            }
            let dw = r
                .water_profile
                .values
                .iter()
                .zip(&res.water_profile.values)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            let df = (r.front_height_m.last().unwrap() - res.front_height_m.last().unwrap()).abs();
            format!(" | vs reference: sensors {dt_max:.2e} K, water {dw:.2e} %, front {df:.2e} m")
        });
        println!(
            "{scheme:>8} dt={dt:>5} s: wall {:>7.2} s (network {t_build:.2} s) | elements {} k_eff_hertz {:.4e} factor {:.4e} | steps {} substeps {} retries {} newton {} (water {}) cg {} (water {}) | front {:.4} m, max w {:.2} % at {:.3} m | energy res {:.1e}, water res {:.1e} | min limits heat {:.3} s water {:.3} s",
            res.wall_time_s,
            res.elements,
            res.k_eff_hertz,
            res.conductance_factor,
            res.stats.steps,
            res.stats.substeps,
            res.stats.retries,
            res.stats.newton_iterations,
            res.stats.newton_water,
            res.stats.cg_iterations,
            res.stats.cg_water,
            res.front_height_m.last().copied().unwrap_or(f64::NAN),
            res.max_water_content_pct,
            res.max_water_height_m,
            res.energy_residual_rel,
            res.water_residual_rel,
            res.stats.min_heat_limit_s,
            res.stats.min_water_limit_s,
        );
        if let Some(e) = err {
            println!("{:>8} dt={dt:>5} s:{e}", scheme);
        }
        if is_ref {
            println!("(reference run)");
            refres = Some(res);
        }
    }
}
