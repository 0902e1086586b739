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

/// Writes the snapshots as VTK XML PolyData plus a `run.pvd` collection: per snapshot
/// `snapshots/step_NNNN.vtp` (particles, see [`write_vtp`]) and `snapshots/network_NNNN.vtp`
/// (the contact network, see [`write_network_vtp`]), both binary (appended raw); `run.pvd` lists
/// them per time step as parts 0 (particles) and 1 (network).
pub fn write_vtk(dir: &Path, result: &RunResult, sim: &Simulation) -> Result<(), SolverError> {
    let sdir = dir.join("snapshots");
    std::fs::create_dir_all(&sdir).map_err(io_err(&sdir))?;
    let mut entries = Vec::new();
    for (k, snap) in result.snapshots.iter().enumerate() {
        let name = format!("step_{k:04}.vtp");
        let p = sdir.join(&name);
        write_atomic_with(&p, |w| write_vtp(w, snap, sim)).map_err(io_err(&p))?;
        entries.push((snap.time_s, 0, format!("snapshots/{name}")));
        let name = format!("network_{k:04}.vtp");
        let p = sdir.join(&name);
        write_atomic_with(&p, |w| write_network_vtp(w, snap, sim)).map_err(io_err(&p))?;
        entries.push((snap.time_s, 1, format!("snapshots/{name}")));
    }
    let p = dir.join("run.pvd");
    write_atomic_with(&p, |w| {
        writeln!(w, "<?xml version=\"1.0\"?>")?;
        writeln!(
            w,
            "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">"
        )?;
        writeln!(w, "  <Collection>")?;
        for (t, part, f) in &entries {
            writeln!(
                w,
                "    <DataSet timestep=\"{t}\" group=\"\" part=\"{part}\" file=\"{f}\"/>"
            )?;
        }
        writeln!(w, "  </Collection>")?;
        writeln!(w, "</VTKFile>")
    })
    .map_err(io_err(&p))
}

/// One data array of a binary VTK PolyData file.
pub enum VtkArray {
    /// Float64 values, `components` per tuple.
    F64 {
        /// Number of components per tuple (1 scalars, 3 vectors).
        components: usize,
        /// The values, tuple after tuple.
        values: Vec<f64>,
    },
    /// Int64 scalars.
    I64(Vec<i64>),
    /// Int8 scalars.
    I8(Vec<i8>),
}

impl VtkArray {
    /// A Float64 scalar array.
    pub fn scalars(values: Vec<f64>) -> VtkArray {
        VtkArray::F64 {
            components: 1,
            values,
        }
    }

    fn type_name(&self) -> &'static str {
        match self {
            VtkArray::F64 { .. } => "Float64",
            VtkArray::I64(_) => "Int64",
            VtkArray::I8(_) => "Int8",
        }
    }

    fn components(&self) -> usize {
        match self {
            VtkArray::F64 { components, .. } => *components,
            _ => 1,
        }
    }

    fn bytes(&self) -> Vec<u8> {
        match self {
            VtkArray::F64 { values, .. } => values.iter().flat_map(|v| v.to_le_bytes()).collect(),
            VtkArray::I64(v) => v.iter().flat_map(|v| v.to_le_bytes()).collect(),
            VtkArray::I8(v) => v.iter().map(|v| *v as u8).collect(),
        }
    }
}

/// The XML headers and binary blocks of an appended-data VTK file being assembled.
#[derive(Default)]
struct Appended {
    header: String,
    blocks: Vec<Vec<u8>>,
    offset: usize,
}

impl Appended {
    /// Declares `a` (with the extra XML attributes `attrs`) at the current offset of the
    /// appended block and queues its bytes (each block is preceded by its size as UInt64).
    fn array(&mut self, attrs: &str, a: &VtkArray) {
        self.header.push_str(&format!(
            "<DataArray type=\"{}\"{attrs} NumberOfComponents=\"{}\" format=\"appended\" offset=\"{}\"/>\n",
            a.type_name(),
            a.components(),
            self.offset
        ));
        let b = a.bytes();
        self.offset += 8 + b.len();
        self.blocks.push(b);
    }
}

/// The cells of a PolyData piece.
pub enum VtkCells {
    /// One vertex cell per point.
    Verts,
    /// Line cells between pairs of points.
    Lines(Vec<[i64; 2]>),
}

/// Writes a VTK XML PolyData file (`.vtp`, version 1.0, little endian) with every array in one
/// appended raw binary block (each array prefixed by its byte count as UInt64): `points` [m],
/// the `cells`, `point_data` and `cell_data` (name, array), and the time as field data
/// `TimeValue` [s] if given. ParaView and VTK's `vtkXMLPolyDataReader` read it.
pub fn write_vtp_binary(
    w: &mut dyn Write,
    time_s: Option<f64>,
    points: &[[f64; 3]],
    cells: &VtkCells,
    point_data: &[(&str, VtkArray)],
    cell_data: &[(&str, VtkArray)],
) -> std::io::Result<()> {
    let np = points.len();
    let (conn, offs, n_verts, n_lines): (Vec<i64>, Vec<i64>, usize, usize) = match cells {
        VtkCells::Verts => ((0..np as i64).collect(), (1..=np as i64).collect(), np, 0),
        VtkCells::Lines(l) => (
            l.iter().flat_map(|c| [c[0], c[1]]).collect(),
            (1..=l.len() as i64).map(|k| 2 * k).collect(),
            0,
            l.len(),
        ),
    };
    let mut app = Appended::default();
    if let Some(t) = time_s {
        app.header.push_str("<FieldData>\n");
        app.array(
            " Name=\"TimeValue\" NumberOfTuples=\"1\"",
            &VtkArray::scalars(vec![t]),
        );
        app.header.push_str("</FieldData>\n");
    }
    app.header.push_str(&format!(
        "<Piece NumberOfPoints=\"{np}\" NumberOfVerts=\"{n_verts}\" NumberOfLines=\"{n_lines}\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n<Points>\n"
    ));
    app.array(
        "",
        &VtkArray::F64 {
            components: 3,
            values: points.iter().flat_map(|p| *p).collect(),
        },
    );
    app.header.push_str("</Points>\n");
    let tag = if n_lines > 0 || matches!(cells, VtkCells::Lines(_)) {
        "Lines"
    } else {
        "Verts"
    };
    app.header.push_str(&format!("<{tag}>\n"));
    app.array(" Name=\"connectivity\"", &VtkArray::I64(conn));
    app.array(" Name=\"offsets\"", &VtkArray::I64(offs));
    app.header.push_str(&format!("</{tag}>\n"));
    for (section, data) in [("PointData", point_data), ("CellData", cell_data)] {
        app.header.push_str(&format!("<{section}>\n"));
        for (name, a) in data {
            app.array(&format!(" Name=\"{name}\""), a);
        }
        app.header.push_str(&format!("</{section}>\n"));
    }
    app.header.push_str("</Piece>\n");
    writeln!(w, "<?xml version=\"1.0\"?>")?;
    writeln!(
        w,
        "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
    )?;
    writeln!(w, "<PolyData>")?;
    w.write_all(app.header.as_bytes())?;
    writeln!(w, "</PolyData>")?;
    write!(w, "<AppendedData encoding=\"raw\">\n_")?;
    for b in &app.blocks {
        w.write_all(&(b.len() as u64).to_le_bytes())?;
        w.write_all(b)?;
    }
    writeln!(w, "\n</AppendedData>")?;
    writeln!(w, "</VTKFile>")
}

/// The particle snapshot as binary PolyData (one vertex per packing particle, plates included):
/// point arrays `id` (Int64, the particle's index in the packing), `plate` (Int8: 0 sample,
/// 1 bottom, 2 top), `radius_m`, `temperature_c` (plates at their temperature), and with a water
/// state `theta_l`, `theta_i`, `water_content_pct` (0 on plates).
fn write_vtp(w: &mut dyn Write, snap: &Snapshot, sim: &Simulation) -> std::io::Result<()> {
    let net = &sim.model.net;
    let roles = &net.role;
    let np = roles.len();
    let pv = &sim.model.plates;
    let geo = &sim.particle_geometry;
    let field = |k: usize, f: &dyn Fn(usize) -> f64, plate: &dyn Fn(Role) -> f64| -> f64 {
        match roles[k] {
            Role::Sample(i) => f(i as usize),
            r => plate(r),
        }
    };
    let points: Vec<[f64; 3]> = (0..np)
        .map(|k| match roles[k] {
            Role::Sample(i) => net.center[i as usize],
            _ => geo[k].0,
        })
        .collect();
    let per = |f: &dyn Fn(usize) -> f64| VtkArray::scalars((0..np).map(f).collect());
    let zero = |_r: Role| 0.0;
    let mut data = vec![
        ("id", VtkArray::I64((0..np as i64).collect())),
        (
            "plate",
            VtkArray::I8(
                roles
                    .iter()
                    .map(|r| match r {
                        Role::Sample(_) => 0,
                        Role::Bottom => 1,
                        Role::Top => 2,
                    })
                    .collect(),
            ),
        ),
        (
            "radius_m",
            per(&|k| match roles[k] {
                Role::Sample(i) => net.radius[i as usize],
                _ => geo[k].1,
            }),
        ),
        (
            "temperature_c",
            per(&|k| {
                field(k, &|i| snap.temperature_c[i], &|r| match r {
                    Role::Bottom => pv.bottom_c.unwrap_or(f64::NAN),
                    _ => pv.top_c.unwrap_or(f64::NAN),
                })
            }),
        ),
    ];
    if !snap.theta_l.is_empty() {
        let m = &sim.model.mat;
        data.push(("theta_l", per(&|k| field(k, &|i| snap.theta_l[i], &zero))));
        data.push(("theta_i", per(&|k| field(k, &|i| snap.theta_i[i], &zero))));
        data.push((
            "water_content_pct",
            per(&|k| {
                field(
                    k,
                    &|i| 100.0 * (m.rho_w * snap.theta_l[i] + m.rho_i * snap.theta_i[i]) / m.rho_d,
                    &zero,
                )
            }),
        ));
    }
    write_vtp_binary(w, Some(snap.time_s), &points, &VtkCells::Verts, &data, &[])
}

/// The contact network at a snapshot as binary PolyData: the sample elements' centres as points
/// (point array `id`, Int64: the particle's index in the packing) and one line per internal
/// pair of the network (plate contacts are not lines), with cell arrays
/// `conductance_w_per_k` (h_ij as used), `contact_radius_m` (a_ij = h_ij/(f k_s)),
/// `heat_flux_w` = h_ij (T_i − T_j) (positive from the line's first point to its second), and
/// with a water state `water_flux_m3_s` = K_s I_ij G_ij (φ_i − φ_j) (MODEL §6, positive from
/// the first point to the second; 0 where either end is colder than T_s; the pore-full cut of
/// the integrator is not applied).
fn write_network_vtp(w: &mut dyn Write, snap: &Snapshot, sim: &Simulation) -> std::io::Result<()> {
    let net = &sim.model.net;
    let m = &sim.model.mat;
    let np = net.pair_i.len();
    let lines: Vec<[i64; 2]> = (0..np)
        .map(|p| [net.pair_i[p] as i64, net.pair_j[p] as i64])
        .collect();
    let t = &snap.temperature_c;
    let heat: Vec<f64> = (0..np)
        .map(|p| net.h[p] * (t[net.pair_i[p] as usize] - t[net.pair_j[p] as usize]))
        .collect();
    let scale = net.factor * net.solid_conductivity;
    let mut cell = vec![
        ("conductance_w_per_k", VtkArray::scalars(net.h.clone())),
        (
            "contact_radius_m",
            VtkArray::scalars(net.h.iter().map(|h| h / scale).collect()),
        ),
        ("heat_flux_w", VtkArray::scalars(heat)),
    ];
    if !snap.theta_l.is_empty() {
        let q: Vec<f64> = (0..np)
            .map(|p| {
                let (i, j) = (net.pair_i[p] as usize, net.pair_j[p] as usize);
                if t[i] < m.t_seg || t[j] < m.t_seg {
                    return 0.0;
                }
                let (hi, _) = crate::water::head(m, snap.theta_l[i], net.height(i));
                let (hj, _) = crate::water::head(m, snap.theta_l[j], net.height(j));
                let imp = crate::water::half_impedance(m, snap.theta_i[i])
                    * crate::water::half_impedance(m, snap.theta_i[j]);
                m.k_sat * imp * net.g[p] * (hi - hj)
            })
            .collect();
        cell.push(("water_flux_m3_s", VtkArray::scalars(q)));
    }
    let ids = VtkArray::I64(net.particle.iter().map(|&k| k as i64).collect());
    write_vtp_binary(
        w,
        Some(snap.time_s),
        &net.center,
        &VtkCells::Lines(lines),
        &[("id", ids)],
        &cell,
    )
}

/// Writes a packing for ParaView into `dir` (created if needed), atomically:
/// `packing.vtp`, one vertex per particle with point arrays `id` (Int64), `plate` (Int8:
/// 0 sample, 1 bottom, 2 top, by the plate heights of `params`) and `radius_m`; and
/// `network.vtp`, one line per contact of the file between the two centres, with cell arrays
/// `overlap_m`, `normal_force_n` (NaN where the file has none), `contact_radius_m` (the
/// network's rule, [`crate::network::contact_radius`]) and `conductance_w_per_k`
/// (f k_s a_ij with the calibration factor f of the network built with `params`; NaN if the
/// network cannot be built).
pub fn write_packing_vtk(
    dir: &Path,
    packing: &frostdem_format::PackingFile,
    params: &crate::network::NetworkParams,
) -> Result<(), SolverError> {
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let pts: Vec<[f64; 3]> = packing.particles.iter().map(|p| p.center).collect();
    let n = pts.len();
    let plate: Vec<i8> = packing
        .particles
        .iter()
        .map(|p| {
            let z = p.center[2];
            if params.bottom_below_m.is_some_and(|b| z < b) {
                1
            } else if params.top_above_m.is_some_and(|t| z > t) {
                2
            } else {
                0
            }
        })
        .collect();
    let p = dir.join("packing.vtp");
    write_atomic_with(&p, |w| {
        write_vtp_binary(
            w,
            None,
            &pts,
            &VtkCells::Verts,
            &[
                ("id", VtkArray::I64((0..n as i64).collect())),
                ("plate", VtkArray::I8(plate)),
                (
                    "radius_m",
                    VtkArray::scalars(packing.particles.iter().map(|p| p.radius).collect()),
                ),
            ],
            &[],
        )
    })
    .map_err(io_err(&p))?;
    let factor = crate::network::Network::build(packing, params)
        .map(|net| net.factor * net.solid_conductivity)
        .unwrap_or(f64::NAN);
    let radius = crate::network::contact_radii(packing, params);
    let lines: Vec<[i64; 2]> = packing
        .contacts
        .iter()
        .map(|c| [c.i as i64, c.j as i64])
        .collect();
    let p = dir.join("network.vtp");
    write_atomic_with(&p, |w| {
        write_vtp_binary(
            w,
            None,
            &pts,
            &VtkCells::Lines(lines),
            &[("id", VtkArray::I64((0..n as i64).collect()))],
            &[
                (
                    "overlap_m",
                    VtkArray::scalars(packing.contacts.iter().map(|c| c.overlap).collect()),
                ),
                (
                    "normal_force_n",
                    VtkArray::scalars(
                        packing
                            .contacts
                            .iter()
                            .map(|c| c.normal_force.unwrap_or(f64::NAN))
                            .collect(),
                    ),
                ),
                ("contact_radius_m", VtkArray::scalars(radius.clone())),
                (
                    "conductance_w_per_k",
                    VtkArray::scalars(radius.iter().map(|a| a * factor).collect()),
                ),
            ],
        )
    })
    .map_err(io_err(&p))
}
