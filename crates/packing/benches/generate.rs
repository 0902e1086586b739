//! Generates the paper's packing (paper §4.4, [`PackingParams::paper`]) and prints its wall
//! time, CPU time and peak memory, and the rapier steps and particle-steps (Σ over the steps
//! of the particles simulated, a deterministic proxy of rapier's work) of the deposition and of
//! the rests.
//!
//! `cargo bench -p frostdem-packing --bench generate` (rapier's `parallel` feature is on by
//! default; `--no-default-features` for the serial build).
//! Environment: `FROSTDEM_SEED` (default 1), `FROSTDEM_PARAMS` (a TOML file of parameters
//! instead of the defaults), `FROSTDEM_PACKING_OUT` (where to write the packing; default
//! `target/default-packing.json` in the workspace).

use frostdem_packing::{GenPhase, PackingParams, generate};
use std::path::PathBuf;
use std::time::Instant;

fn peak_rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// User + system CPU time of this process [s] (from /proc/self/stat, clock ticks of 1/100 s).
fn cpu_time_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

/// Rapier steps and particle-steps of the deposition (index 0) and of everything after it
/// (index 1: the rests and the force measurement), summed from the progress reports: a report
/// comes every few steps, and the particles it counts as moving were simulated over the steps
/// since the one before (a report of none moving follows the force measurement, in which every
/// particle moves).
#[derive(Default)]
struct Work {
    steps: [u64; 2],
    particle_steps: [u64; 2],
    last_step: u64,
}

impl Work {
    fn add(&mut self, p: &frostdem_packing::GenProgress) {
        let k = usize::from(p.phase != GenPhase::Deposit);
        let d = p.step - self.last_step;
        let moving = if p.moving_particles > 0 {
            p.moving_particles
        } else {
            p.particles
        };
        self.steps[k] += d;
        self.particle_steps[k] += d * u64::from(moving);
        self.last_step = p.step;
    }
}

fn main() {
    let seed: u64 = std::env::var("FROSTDEM_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let params = match std::env::var_os("FROSTDEM_PARAMS") {
        Some(path) => {
            let path = PathBuf::from(path);
            let text = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            PackingParams::from_toml_str(&text, &path).unwrap_or_else(|e| panic!("{e}"))
        }
        None => PackingParams::paper(),
    };
    let out = std::env::var_os("FROSTDEM_PACKING_OUT")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/default-packing.json")
        });
    let progress_every_s: f64 = std::env::var("FROSTDEM_PROGRESS_EVERY_S")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5.0);
    let start = Instant::now();
    let mut last = -1.0f64;
    let mut last_phase = None;
    let mut work = Work::default();
    let result = generate(&params, seed, &mut |p| {
        work.add(p);
        if p.wall_time_s - last >= progress_every_s || last_phase != Some(p.phase) {
            last = p.wall_time_s;
            last_phase = Some(p.phase);
            eprintln!(
                "[{:7.1} s] {:?} stage {}/{} step {} t={:.3} s KE={:.3e} J moving {} / {}",
                p.wall_time_s,
                p.phase,
                p.stage,
                p.stages,
                p.step,
                p.sim_time_s,
                p.kinetic_energy_j,
                p.moving_particles,
                p.particles
            );
        }
    });
    let wall = start.elapsed().as_secs_f64();
    println!("steps_deposit = {}", work.steps[0]);
    println!("steps_rest = {}", work.steps[1]);
    println!("particle_steps_deposit = {}", work.particle_steps[0]);
    println!("particle_steps_rest = {}", work.particle_steps[1]);
    match result {
        Ok(packing) => {
            for (k, v) in &packing.summary {
                println!("{k} = {v}");
            }
            frostdem_format::write_packing(&out, &packing).unwrap_or_else(|e| panic!("{e}"));
            println!("written {}", out.display());
        }
        Err(e) => println!("generation failed: {e}"),
    }
    println!("wall_time_s = {wall:.2}");
    println!("cpu_time_s = {:.2}", cpu_time_s().unwrap_or(f64::NAN));
    println!(
        "peak_rss_mib = {:.1}",
        peak_rss_kib().unwrap_or(0) as f64 / 1024.0
    );
    println!(
        "threads = {}",
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    );
}
