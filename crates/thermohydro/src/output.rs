//! Writers for a run's outputs (MODEL §8). Every file is written atomically
//! (`frostdem_format::write_atomic*`: temporary file + rename).
//!
//! Files in the output directory:
//! - `sensors.csv`: `time_min` + one column per sensor height (°C, slab means);
//! - `front.csv`: `time_min,front_height_m` (empty value = no front);
//! - `water_profile.csv`: `slice_m,height_m,water_content_pct` (final total mass water content,
//!   coarse 1 cm and fine 2 mm slices);
//! - `temperature_profile.csv`: `height_m,temperature_c` (end, fine slices);
//! - `diagnostics.csv`: balances, extremes and counters per record;
//! - `summary.json`; `scene.toml` (the resolved scene, documented);
//! - `snapshots/step_NNNN.vtp` (VTK XML PolyData, one vertex per particle incl. plates) and
//!   `run.pvd` (collection, timestep = physical time in seconds).
//!
//! The directory is written all or nothing ([`write_run`]: a hidden staging directory beside
//! it, renamed into place at the end), so a reader that finds it finds every file of one run.

use crate::error::SolverError;
use crate::network::Role;
use crate::scene::{PackingSource, Scene};
use crate::simulation::{RunResult, Simulation, Snapshot};
use frostdem_format::{write_atomic, write_atomic_with};
use std::io::Write;
use std::path::{Path, PathBuf};

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> SolverError + '_ {
    move |source| SolverError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x}")
    } else {
        String::new()
    }
}

/// The files and directories a run writes into its output directory (anything else there
/// makes [`check_out_dir`] refuse the directory).
pub const OUTPUT_NAMES: [&str; 9] = [
    "sensors.csv",
    "front.csv",
    "water_profile.csv",
    "temperature_profile.csv",
    "diagnostics.csv",
    "summary.json",
    "scene.toml",
    "run.pvd",
    "snapshots",
];

fn out_err(dir: &Path, message: String) -> SolverError {
    SolverError::Io {
        path: dir.to_path_buf(),
        source: std::io::Error::other(message),
    }
}

/// `dir`'s file name and its parent (`.` for a bare name).
fn split_dir(dir: &Path) -> Result<(PathBuf, String), SolverError> {
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| {
            out_err(
                dir,
                "names no directory (use a path ending in a name)".into(),
            )
        })?;
    let parent = dir
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    Ok((parent, name))
}

/// Checks, before a run, that `dir` can become its output directory: it does not exist, or it
/// is a directory holding only a previous run's outputs ([`OUTPUT_NAMES`] and hidden
/// temporary files), and a directory can be created beside it (probed by creating and removing
/// one). Nothing is left behind.
pub fn check_out_dir(dir: &Path) -> Result<(), SolverError> {
    let (parent, name) = split_dir(dir)?;
    match std::fs::symlink_metadata(dir) {
        Ok(m) if !m.is_dir() => {
            return Err(out_err(dir, "exists and is not a directory".into()));
        }
        Ok(_) => {
            for entry in std::fs::read_dir(dir).map_err(io_err(dir))? {
                let entry = entry.map_err(io_err(dir))?;
                let n = entry.file_name().to_string_lossy().into_owned();
                if !n.starts_with('.') && !OUTPUT_NAMES.contains(&n.as_str()) {
                    return Err(out_err(
                        dir,
                        format!(
                            "exists and holds `{n}`, which is not a FrostDEM output; a run replaces its output directory whole, so choose another one or empty it"
                        ),
                    ));
                }
            }
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(io_err(dir)(e)),
    }
    // The nearest existing ancestor must accept a new directory.
    let mut base = parent.as_path();
    while !base.exists() {
        match base.parent().filter(|p| !p.as_os_str().is_empty()) {
            Some(p) => base = p,
            None => {
                base = Path::new(".");
                break;
            }
        }
    }
    let probe = base.join(format!(".{name}.frostdem-probe-{}", std::process::id()));
    std::fs::create_dir(&probe).map_err(|e| {
        out_err(
            dir,
            format!("cannot be created: {e} (in {})", base.display()),
        )
    })?;
    let _ = std::fs::remove_dir(&probe);
    Ok(())
}

/// Removes the staging directories (`.NAME.frostdem-tmp-PID`, `.NAME.frostdem-old-PID`) that a
/// killed writer of `dir` left beside it (those whose process no longer runs).
fn clean_stale_staging(parent: &Path, name: &str) {
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    let me = std::process::id().to_string();
    for entry in entries.flatten() {
        let n = entry.file_name().to_string_lossy().into_owned();
        let Some(rest) = n.strip_prefix(&format!(".{name}.frostdem-")) else {
            continue;
        };
        let pid = rest
            .strip_prefix("tmp-")
            .or_else(|| rest.strip_prefix("old-"))
            .or_else(|| rest.strip_prefix("probe-"));
        if let Some(pid) = pid
            && pid.bytes().all(|b| b.is_ascii_digit())
            && pid != me
            && !Path::new("/proc").join(pid).exists()
        {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}

/// Writes every output of a run into `dir`, all or nothing: the files go into a hidden staging
/// directory beside it (`.NAME.frostdem-tmp-PID`), which replaces `dir` by a rename once
/// everything is written. A kill or a full disk before that leaves `dir` as it was (or absent)
/// and a staging directory that the next run removes; an earlier run's files in `dir` (e.g.
/// more snapshots) do not survive. `dir` must pass [`check_out_dir`]. The saved `scene.toml`
/// names the packing by its absolute path, so it re-runs from any directory.
pub fn write_run(
    dir: &Path,
    scene: &Scene,
    result: &RunResult,
    sim: &Simulation,
) -> Result<(), SolverError> {
    check_out_dir(dir)?;
    let (parent, name) = split_dir(dir)?;
    std::fs::create_dir_all(&parent).map_err(io_err(&parent))?;
    clean_stale_staging(&parent, &name);
    let pid = std::process::id();
    let staging = parent.join(format!(".{name}.frostdem-tmp-{pid}"));
    if staging.exists() {
        std::fs::remove_dir_all(&staging).map_err(io_err(&staging))?;
    }
    std::fs::create_dir(&staging).map_err(io_err(&staging))?;
    let mut saved = scene.clone();
    if let PackingSource::Path(p) = &mut saved.packing
        && p.is_relative()
        && let Ok(abs) = std::path::absolute(&*p)
    {
        *p = abs;
    }
    if let Err(e) = write_files(&staging, &saved, result, sim) {
        let _ = std::fs::remove_dir_all(&staging);
        return Err(e);
    }
    let commit = || -> std::io::Result<()> {
        if dir.exists() {
            let old = parent.join(format!(".{name}.frostdem-old-{pid}"));
            if old.exists() {
                std::fs::remove_dir_all(&old)?;
            }
            std::fs::rename(dir, &old)?;
            std::fs::rename(&staging, dir)?;
            std::fs::remove_dir_all(&old)
        } else {
            std::fs::rename(&staging, dir)
        }
    };
    commit().map_err(|e| {
        let _ = std::fs::remove_dir_all(&staging);
        io_err(dir)(e)
    })
}

/// Writes the output files into the (staging) directory `dir`.
fn write_files(
    dir: &Path,
    scene: &Scene,
    result: &RunResult,
    sim: &Simulation,
) -> Result<(), SolverError> {
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let p = dir.join("sensors.csv");
    write_atomic_with(&p, |w| {
        write!(w, "time_min")?;
        for h in &result.sensor_heights_m {
            write!(w, ",T_{h}m_c")?;
        }
        writeln!(w)?;
        for (k, t) in result.times_s.iter().enumerate() {
            write!(w, "{}", t / 60.0)?;
            for s in &result.sensor_temps_c {
                write!(w, ",{}", num(s[k]))?;
            }
            writeln!(w)?;
        }
        Ok(())
    })
    .map_err(io_err(&p))?;
    let p = dir.join("front.csv");
    write_atomic_with(&p, |w| {
        writeln!(w, "time_min,front_height_m")?;
        for (t, f) in result.times_s.iter().zip(&result.front_height_m) {
            writeln!(w, "{},{}", t / 60.0, num(*f))?;
        }
        Ok(())
    })
    .map_err(io_err(&p))?;
    let p = dir.join("water_profile.csv");
    write_atomic_with(&p, |w| {
        writeln!(w, "slice_m,height_m,water_content_pct")?;
        for (dz, prof) in [
            (scene.output.slice_m, &result.water_profile),
            (scene.output.fine_slice_m, &result.water_profile_fine),
        ] {
            for (h, v) in prof.heights_m.iter().zip(&prof.values) {
                writeln!(w, "{dz},{h},{}", num(*v))?;
            }
        }
        Ok(())
    })
    .map_err(io_err(&p))?;
    let p = dir.join("temperature_profile.csv");
    write_atomic_with(&p, |w| {
        writeln!(w, "height_m,temperature_c")?;
        for (h, v) in result
            .temperature_profile
            .heights_m
            .iter()
            .zip(&result.temperature_profile.values)
        {
            writeln!(w, "{h},{}", num(*v))?;
        }
        Ok(())
    })
    .map_err(io_err(&p))?;
    let p = dir.join("diagnostics.csv");
    write_atomic_with(&p, |w| {
        let mut cw = csv::Writer::from_writer(w);
        for row in &result.diagnostics {
            cw.serialize(row).map_err(std::io::Error::other)?;
        }
        cw.flush()
    })
    .map_err(io_err(&p))?;
    let p = dir.join("summary.json");
    let summary = serde_json::json!({
        "scheme": result.scheme,
        "dt_s": result.dt_s,
        "duration_s": result.duration_s,
        "elements": result.elements,
        "max_water_content_pct": result.max_water_content_pct,
        "max_water_height_m": result.max_water_height_m,
        "front_height_end_m": result.front_height_m.last().copied().unwrap_or(f64::NAN),
        "energy_residual_rel": result.energy_residual_rel,
        "energy_residual_j": result.energy_residual_j,
        "water_residual_rel": result.water_residual_rel,
        "boundary_heat_j": result.boundary_heat_j,
        "pore_full_end": result.pore_full_end,
        "wall_time_s": result.wall_time_s,
        "stats": result.stats,
        "k_eff_w_per_m_k": result.k_eff,
        "k_eff_hertz_w_per_m_k": result.k_eff_hertz,
        "conductance_factor": result.conductance_factor,
        "conductances": sim.model.net.conductance_summary(),
        "virtual_test": sim.model.net.k_eff_test,
    });
    let mut bytes = serde_json::to_vec_pretty(&summary).expect("summary serialises");
    bytes.push(b'\n');
    write_atomic(&p, &bytes).map_err(io_err(&p))?;
    let p = dir.join("scene.toml");
    write_atomic(&p, scene.to_documented_toml().as_bytes()).map_err(io_err(&p))?;
    write_vtk(dir, result, sim)
}

/// Writes the snapshots as VTK XML PolyData plus a `run.pvd` collection.
pub fn write_vtk(dir: &Path, result: &RunResult, sim: &Simulation) -> Result<(), SolverError> {
    let sdir = dir.join("snapshots");
    std::fs::create_dir_all(&sdir).map_err(io_err(&sdir))?;
    let mut entries = Vec::new();
    for (k, snap) in result.snapshots.iter().enumerate() {
        let name = format!("step_{k:04}.vtp");
        let p = sdir.join(&name);
        write_atomic_with(&p, |w| write_vtp(w, snap, sim)).map_err(io_err(&p))?;
        entries.push((snap.time_s, format!("snapshots/{name}")));
    }
    let p = dir.join("run.pvd");
    write_atomic_with(&p, |w| {
        writeln!(w, "<?xml version=\"1.0\"?>")?;
        writeln!(
            w,
            "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">"
        )?;
        writeln!(w, "  <Collection>")?;
        for (t, f) in &entries {
            writeln!(
                w,
                "    <DataSet timestep=\"{t}\" group=\"\" part=\"0\" file=\"{f}\"/>"
            )?;
        }
        writeln!(w, "  </Collection>")?;
        writeln!(w, "</VTKFile>")
    })
    .map_err(io_err(&p))
}

fn write_vtp(w: &mut dyn Write, snap: &Snapshot, sim: &Simulation) -> std::io::Result<()> {
    let net = &sim.model.net;
    let roles = &net.role;
    let np = roles.len();
    let pv = &sim.model.plates;
    let geo = &sim.particle_geometry;
    writeln!(w, "<?xml version=\"1.0\"?>")?;
    writeln!(
        w,
        "<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">"
    )?;
    writeln!(w, "<PolyData>")?;
    writeln!(
        w,
        "<FieldData><DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">{}</DataArray></FieldData>",
        snap.time_s
    )?;
    writeln!(
        w,
        "<Piece NumberOfPoints=\"{np}\" NumberOfVerts=\"{np}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
    )?;
    let field = |k: usize, f: &dyn Fn(usize) -> f64, plate: &dyn Fn(Role) -> f64| -> f64 {
        match roles[k] {
            Role::Sample(i) => f(i as usize),
            r => plate(r),
        }
    };
    writeln!(
        w,
        "<Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">"
    )?;
    for k in 0..np {
        let c = match roles[k] {
            Role::Sample(i) => net.center[i as usize],
            _ => geo[k].0,
        };
        writeln!(w, "{} {} {}", c[0], c[1], c[2])?;
    }
    writeln!(w, "</DataArray></Points>")?;
    writeln!(
        w,
        "<Verts><DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">"
    )?;
    for k in 0..np {
        write!(w, "{k} ")?;
    }
    writeln!(
        w,
        "\n</DataArray><DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">"
    )?;
    for k in 0..np {
        write!(w, "{} ", k + 1)?;
    }
    writeln!(w, "\n</DataArray></Verts>")?;
    writeln!(w, "<PointData Scalars=\"temperature_c\">")?;
    let mut arr = |name: &str, f: &dyn Fn(usize) -> f64| -> std::io::Result<()> {
        writeln!(
            w,
            "<DataArray type=\"Float64\" Name=\"{name}\" format=\"ascii\">"
        )?;
        for k in 0..np {
            write!(w, "{} ", f(k))?;
        }
        writeln!(w, "\n</DataArray>")
    };
    let zero = |_r: Role| 0.0;
    arr("temperature_c", &|k| {
        field(k, &|i| snap.temperature_c[i], &|r| match r {
            Role::Bottom => pv.bottom_c.unwrap_or(f64::NAN),
            _ => pv.top_c.unwrap_or(f64::NAN),
        })
    })?;
    arr("radius_m", &|k| match roles[k] {
        Role::Sample(i) => net.radius[i as usize],
        _ => geo[k].1,
    })?;
    arr("plate", &|k| match roles[k] {
        Role::Sample(_) => 0.0,
        Role::Bottom => 1.0,
        Role::Top => 2.0,
    })?;
    if !snap.theta_l.is_empty() {
        let m = &sim.model.mat;
        arr("theta_l", &|k| field(k, &|i| snap.theta_l[i], &zero))?;
        arr("theta_i", &|k| field(k, &|i| snap.theta_i[i], &zero))?;
        arr("water_content_pct", &|k| {
            field(
                k,
                &|i| 100.0 * (m.rho_w * snap.theta_l[i] + m.rho_i * snap.theta_i[i]) / m.rho_d,
                &zero,
            )
        })?;
    }
    writeln!(w, "</PointData>")?;
    writeln!(w, "</Piece>")?;
    writeln!(w, "</PolyData>")?;
    writeln!(w, "</VTKFile>")
}
