//! The fuzz campaign, kept as a rerunnable tool (docs/stability.md gives the
//! command and the counts of the last run):
//!
//! ```sh
//! cargo build --release -p frostdem-cli --bin frostdem --example fuzz_campaign
//! nice -n 19 target/release/examples/fuzz_campaign --scenes 100000 --packings 100000 --freeze 1000 --seed 1
//! ```
//!
//! Four parts, on the tiny fixtures (`fixtures/scenes/accuracy-tiny*.toml`, `sweep-tiny.toml`,
//! `neumann-chain.toml`, `fixtures/tiny-column.json`), with the mutators of
//! `tests/support/mutate.rs` (shared with `tests/mutation.rs`):
//!
//! 1. **Scenes through `check`.** Every mutant goes in-process through what `frostdem check`
//!    calls (`Scene::from_file_with_overrides`, the packing file it names, `read_packing`,
//!    `Scene::validate_on_packing`, `Simulation::new`), each call under `catch_unwind`; every
//!    `--binary-every`-th mutant also through the real binary (`frostdem check`), whose exit code
//!    must be 0 or 2 and agree with the in-process verdict.
//! 2. **Packings through `stats`.** The same with `PackingFile::from_json_slice` and the calls of
//!    `frostdem stats` (`frostdem_report::stats::packing_stats`, `structure`, `contact_radii`,
//!    `Network::build`, `conductivity_profile`), and `frostdem stats` for every
//!    `--binary-every`-th mutant; a stats table printed with NaN or inf and exit 0 is counted.
//! 3. **Accepted scenes through a short `freeze`** (the real binary, `--timeout-s` each, default
//!    20 s): the run is shortened with `--set` to 5 steps of the scene's `dt_s` (adaptive: 20 min)
//!    unless shorter already; exit 0 must leave only finite numbers in every CSV of the output
//!    directory and no `null` in summary.json; every 10th run also draws its plots.
//! 4. **In-range scenes through a whole `freeze`** (`--scaled N`, default 0; `scaled.rs`): the
//!    tiny accuracy scene over 60 min in each scheme in turn with one to four numeric keys
//!    scaled by 10^±3; an accepted one must end by itself within `--scaled-timeout-s`
//!    (default 60 s) with exit 0 and finite outputs or exit 2.
//!
//! An in-process input that takes longer than the timeout stops the campaign with the input
//! saved (it cannot be cancelled). Every input is a pure function of (seed, part, index), so
//! `--only scene:K` (or `packing:K`, `freeze:K`) regenerates one. Failing inputs are saved under
//! `--out` (default `target/fuzz-campaign`), the counts printed as a Markdown table.
//! Exit code: 0 if no panic, hang, NaN with exit 0 or verdict mismatch was found, else 1.

#[path = "../../../../tests/support/mutate.rs"]
mod mutate;
mod scaled;

use frostdem_format::PackingFile;
use frostdem_testkit::repo;
use frostdem_thermohydro::network::{Network, NetworkParams, conductivity_profile, contact_radii};
use frostdem_thermohydro::{PackingSource, Scene, SceneError, Scheme, Simulation};
use mutate::{Rng, mutate, mutate_json, numbers, set_field, toml_keys};
use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Command-line options.
struct Opts {
    scenes: usize,
    packings: usize,
    freeze: usize,
    seed: u64,
    out: PathBuf,
    binary_every: usize,
    timeout_s: u64,
    bin: PathBuf,
    only: Option<(String, usize)>,
    scaled: usize,
    scaled_timeout_s: u64,
}

fn usage() -> ! {
    eprintln!(
        "usage: fuzz_campaign [--scenes N] [--packings N] [--freeze N] [--seed S] [--out DIR] \
         [--binary-every K] [--timeout-s S] [--bin PATH] [--only scene:K|packing:K|freeze:K] \
         [--scaled N] [--scaled-timeout-s S]"
    );
    std::process::exit(2)
}

fn parse_opts() -> Opts {
    let exe = std::env::current_exe().expect("current exe");
    // target/release/examples/fuzz_campaign → target/release/frostdem
    let default_bin = exe
        .parent()
        .and_then(Path::parent)
        .map(|d| d.join("frostdem"))
        .unwrap_or_else(|| PathBuf::from("frostdem"));
    let mut o = Opts {
        scenes: 1000,
        packings: 1000,
        freeze: 20,
        seed: 1,
        out: repo().join("target/fuzz-campaign"),
        binary_every: 10,
        timeout_s: 20,
        bin: default_bin,
        only: None,
        scaled: 0,
        scaled_timeout_s: 60,
    };
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut i = 0;
    while i < args.len() {
        let v = args.get(i + 1).cloned().unwrap_or_else(|| usage());
        let n = || v.parse::<u64>().unwrap_or_else(|_| usage());
        match args[i].as_str() {
            "--scenes" => o.scenes = n() as usize,
            "--packings" => o.packings = n() as usize,
            "--freeze" => o.freeze = n() as usize,
            "--seed" => o.seed = n(),
            "--binary-every" => o.binary_every = (n() as usize).max(1),
            "--timeout-s" => o.timeout_s = n(),
            "--out" => o.out = PathBuf::from(&v),
            "--bin" => o.bin = PathBuf::from(&v),
            "--scaled" => o.scaled = n() as usize,
            "--scaled-timeout-s" => o.scaled_timeout_s = n(),
            "--only" => {
                let (part, k) = v.split_once(':').unwrap_or_else(|| usage());
                o.only = Some((part.to_string(), k.parse().unwrap_or_else(|_| usage())));
            }
            _ => usage(),
        }
        i += 2;
    }
    o
}

/// The generator of input `k` of `part`: independent of every other input (splitmix64 of the
/// seed, the part and the index).
fn rng_for(seed: u64, part: u64, k: usize) -> Rng {
    let mut z = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(part << 56)
        .wrapping_add(k as u64);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    Rng((z ^ (z >> 31)) | 1)
}

/// A base scene: its text (packing path pointing into the work directory) and keys.
struct BaseScene {
    text: String,
    nums: Vec<(usize, usize)>,
}

/// The work directory: packings copied in, mutants written there.
fn setup(work: &Path) -> (Vec<BaseScene>, Vec<(String, String)>) {
    std::fs::create_dir_all(work).unwrap();
    let fx = repo().join("fixtures");
    std::fs::copy(fx.join("tiny-column.json"), work.join("p.json")).unwrap();
    std::fs::copy(fx.join("scenes/chain-160.json"), work.join("chain.json")).unwrap();
    let mut bases = Vec::new();
    for (name, from, to) in [
        ("accuracy-tiny", "../tiny-column.json", "p.json"),
        ("accuracy-tiny-bdf2", "../tiny-column.json", "p.json"),
        ("accuracy-tiny-equilibrium", "../tiny-column.json", "p.json"),
        ("sweep-tiny", "../tiny-column.json", "p.json"),
        ("neumann-chain", "chain-160.json", "chain.json"),
    ] {
        let text = std::fs::read_to_string(fx.join(format!("scenes/{name}.toml")))
            .unwrap()
            .replace(from, to);
        let nums = numbers(text.as_bytes());
        bases.push(BaseScene { text, nums });
    }
    // Every key a scene may have: those of the documented default scene and of the bases.
    let mut keys = toml_keys(&Scene::paper(-7.0).to_documented_toml());
    for b in &bases {
        for k in toml_keys(&b.text) {
            if !keys.contains(&k) {
                keys.push(k);
            }
        }
    }
    (bases, keys)
}

/// Mutant `k` of the scenes: a base, then byte-level edits, field edits, or both.
fn scene_mutant(seed: u64, k: usize, bases: &[BaseScene], keys: &[(String, String)]) -> Vec<u8> {
    let mut rng = rng_for(seed, 1, k);
    let b = &bases[rng.below(bases.len())];
    match rng.below(3) {
        0 => mutate(&mut rng, b.text.as_bytes(), &b.nums),
        1 => {
            let mut t = b.text.clone();
            for _ in 0..1 + rng.below(3) {
                t = set_field(&mut rng, &t, keys);
            }
            t.into_bytes()
        }
        _ => {
            let t = set_field(&mut rng, &b.text, keys);
            let nums = numbers(t.as_bytes());
            mutate(&mut rng, t.as_bytes(), &nums)
        }
    }
}

/// Mutant `k` of the packings: byte-level edits or JSON edits of the tiny packing.
fn packing_mutant(
    seed: u64,
    k: usize,
    orig: &[u8],
    nums: &[(usize, usize)],
    json: &serde_json::Value,
) -> Vec<u8> {
    let mut rng = rng_for(seed, 2, k);
    if rng.below(2) == 0 {
        mutate(&mut rng, orig, nums)
    } else {
        mutate_json(&mut rng, json)
    }
}

/// The last panic's message and place (the hook stores it; nothing is printed).
static LAST_PANIC: Mutex<String> = Mutex::new(String::new());

fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|_| LAST_PANIC.lock().unwrap().clone())
}

/// Counts of one part.
#[derive(Default)]
struct Tally {
    inputs: usize,
    accepted: usize,
    rejected: BTreeMap<String, usize>,
    panics: Vec<String>,
    binary_runs: usize,
    binary_exit: BTreeMap<String, usize>,
    mismatches: Vec<String>,
    nan_exit0: Vec<String>,
}

impl Tally {
    fn reject(&mut self, kind: String) {
        *self.rejected.entry(kind).or_default() += 1;
    }

    /// Counts one in-process verdict on input `name` (a panic is saved under `out`): `None`
    /// for a panic, else whether the input was accepted.
    fn verdict<T>(
        &mut self,
        verdict: &Result<Result<T, String>, String>,
        out: &Path,
        name: &str,
        bytes: &[u8],
    ) -> Option<bool> {
        self.inputs += 1;
        match verdict {
            Err(msg) => {
                self.panics.push(format!("{name}: {msg}"));
                save(out, "panics", name, bytes, msg);
                None
            }
            Ok(Err(kind)) => {
                self.reject(kind.clone());
                Some(false)
            }
            Ok(Ok(_)) => {
                self.accepted += 1;
                Some(true)
            }
        }
    }

    /// Counts one run of the binary on input `name`: an exit other than 0 or 2 (or a timeout)
    /// is a panic, an exit that disagrees with the in-process verdict `accepted` (`verdict`
    /// describes it) a mismatch, both saved under `out`. Whether the run was neither.
    fn binary(
        &mut self,
        r: &Ran,
        (accepted, verdict): (Option<bool>, String),
        out: &Path,
        name: &str,
        bytes: &[u8],
    ) -> bool {
        self.binary_runs += 1;
        *self.binary_exit.entry(exit_name(r)).or_default() += 1;
        if !matches!(r.code, Some(0 | 2)) || r.timed_out {
            self.panics
                .push(format!("{name}: binary {}: {}", exit_name(r), r.stderr));
            save(out, "panics", name, bytes, &r.stderr);
            false
        } else if accepted.is_some() && accepted != Some(r.code == Some(0)) {
            let note = format!(
                "in-process {verdict} vs binary {}: {}",
                exit_name(r),
                r.stderr
            );
            self.mismatches.push(format!("{name}: {note}"));
            save(out, "mismatches", name, bytes, &note);
            false
        } else {
            true
        }
    }
}

/// A field name without indices (`particles[12].radius` → `particles[].radius`).
fn generic(field: &str) -> String {
    let mut out = String::new();
    let mut skip = false;
    for c in field.chars() {
        match c {
            '[' => {
                skip = true;
                out.push('[');
            }
            ']' => {
                skip = false;
                out.push(']');
            }
            _ if skip => {}
            _ => out.push(c),
        }
    }
    out
}

/// A rejection kind with its field cut to the table: ``scene field `time.dt_s` `` →
/// ``scene field `time.*` ``.
fn group(kind: &str) -> String {
    match kind.split_once('`') {
        Some((head, rest)) => {
            let field = rest.split('`').next().unwrap_or("");
            let cut = field
                .find(['.', '['])
                .map_or(field.to_string(), |k| format!("{}.*", &field[..k]));
            format!("{head}`{cut}`")
        }
        None => kind.to_string(),
    }
}

fn scene_error_kind(e: &SceneError) -> String {
    match e {
        SceneError::Io { .. } => "scene: I/O".into(),
        SceneError::Syntax { .. } => "scene: not valid TOML".into(),
        SceneError::Field { message, .. } if message.starts_with("unknown field") => {
            "scene: unknown key".into()
        }
        SceneError::Field { field, .. } => format!("scene field `{}`", generic(field)),
    }
}

fn format_error_kind(e: &frostdem_format::FormatError) -> String {
    use frostdem_format::FormatError as F;
    match e {
        F::Io { .. } => "I/O".into(),
        F::Syntax { .. } => "not valid JSON".into(),
        F::Field { message, .. } if message.starts_with("unknown field") => "unknown key".into(),
        F::Field { field, .. } => format!("field `{}`", generic(field)),
    }
}

/// The variant name of a `Debug` rendering (`NoConvergence { .. }` → `NoConvergence`).
fn variant(debug: &str) -> String {
    debug
        .split(|c: char| !c.is_alphanumeric() && c != '_')
        .next()
        .unwrap_or("")
        .to_string()
}

/// The in-process verdict of `frostdem check` on `path`: Ok(scene) or the kind of rejection.
fn check_in_process(path: &Path, cached: &BTreeMap<PathBuf, PackingFile>) -> Result<Scene, String> {
    let scene = Scene::from_file_with_overrides(path, &[]).map_err(|e| scene_error_kind(&e))?;
    let PackingSource::Path(p) = &scene.packing else {
        // `check` validates generator parameters only; the bases all name a file.
        return Err("packing.generate (not run)".into());
    };
    let packing = match cached.get(p) {
        Some(pk) => pk,
        None => {
            return Err(match frostdem_format::read_packing(p) {
                Err(e) => format!("packing.path: {}", format_error_kind(&e)),
                Ok(_) => "packing.path: another packing (not run)".into(),
            });
        }
    };
    scene
        .validate_on_packing(path, packing)
        .map_err(|e| format!("on the packing: {}", scene_error_kind(&e)))?;
    Simulation::new(&scene, packing)
        .map_err(|e| format!("Simulation::new: {}", variant(&format!("{e:?}"))))?;
    Ok(scene)
}

/// The in-process verdict of `frostdem stats` on `bytes`.
fn stats_in_process(bytes: &[u8]) -> Result<(), String> {
    let packing = PackingFile::from_json_slice(bytes, Path::new("m.json"))
        .map_err(|e| format_error_kind(&e))?;
    let height = packing.container.column_height;
    // The faces of `paper_faces` for a column below 0.09 m (the fixture's 0.03 m).
    let (bottom, top) = if height >= 0.09 {
        (0.01, height - 0.02)
    } else {
        (height / 18.0, height - height / 9.0)
    };
    let opt = frostdem_report::stats::StatsOptions {
        z_bottom_plate: bottom,
        top_plate_gap: height - top,
        ..Default::default()
    };
    let stats = frostdem_report::stats::packing_stats("m.json", &packing, &opt)
        .map_err(|e| format!("stats: {}", variant(&format!("{e:?}"))))?;
    let _ = frostdem_report::stats::structure(&packing, bottom, top, stats.sample_solid_fraction);
    let params = NetworkParams {
        bottom_below_m: Some(bottom),
        top_above_m: Some(top),
        ..NetworkParams::default()
    };
    let _ = contact_radii(&packing, &params);
    // `stats` prints a network failure and goes on (exit 0).
    if let Ok(net) = Network::build(&packing, &params) {
        let _ = conductivity_profile(
            &net,
            &net.h,
            &params.cg,
            &[bottom, 0.5 * (bottom + top), top],
        );
    }
    Ok(())
}

/// A finished process: exit code (None: killed by a signal or the timeout), stdout, stderr.
struct Ran {
    code: Option<i32>,
    timed_out: bool,
    stdout: String,
    stderr: String,
    wall_s: f64,
}

/// The binary started in `dir` with `args` (no HOME, the packing cache inside `dir`, no
/// stdin, stderr piped, stdout to `stdout`).
fn spawn(bin: &Path, dir: &Path, args: &[&str], stdout: Stdio) -> std::process::Child {
    Command::new(bin)
        .args(args)
        .current_dir(dir)
        .env_remove("HOME")
        .env("XDG_CACHE_HOME", dir.join("cache"))
        .stdin(Stdio::null())
        .stdout(stdout)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{}: {e}", bin.display()))
}

fn run_binary(bin: &Path, dir: &Path, args: &[&str], timeout: Duration) -> Ran {
    let started = Instant::now();
    let mut child = spawn(bin, dir, args, Stdio::piped());
    // Drain the pipes on threads so that a talkative child cannot block.
    let mut so = child.stdout.take().unwrap();
    let mut se = child.stderr.take().unwrap();
    let t_out = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = std::io::Read::read_to_end(&mut so, &mut s);
        s
    });
    let t_err = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = std::io::Read::read_to_end(&mut se, &mut s);
        s
    });
    let mut timed_out = false;
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if started.elapsed() > timeout {
            timed_out = true;
            let _ = child.kill();
            break child.wait().unwrap();
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    Ran {
        code: status.code(),
        timed_out,
        stdout: String::from_utf8_lossy(&t_out.join().unwrap()).into_owned(),
        stderr: String::from_utf8_lossy(&t_err.join().unwrap()).into_owned(),
        wall_s: started.elapsed().as_secs_f64(),
    }
}

/// The kind of a binary's error line: its text after `error: ` with numbers blanked, cut.
fn stderr_kind(stderr: &str) -> String {
    let line = stderr
        .lines()
        .rev()
        .find(|l| l.starts_with("error:"))
        .unwrap_or("(no error line)");
    let mut s: String = line
        .trim_start_matches("error: ")
        .chars()
        .map(|c| if c.is_ascii_digit() { '#' } else { c })
        .collect();
    // drop the file name in front
    if let Some(i) = s.find(": ") {
        s = s[i + 2..].to_string();
    }
    s.chars().take(90).collect()
}

fn exit_name(r: &Ran) -> String {
    if r.timed_out {
        "timeout".into()
    } else {
        match r.code {
            Some(c) => format!("exit {c}"),
            None => "killed by a signal".into(),
        }
    }
}

/// True if a text holds a non-finite number token (NaN, inf) as a CSV field or table cell.
fn has_non_finite(text: &str) -> bool {
    text.split(|c: char| c == ',' || c.is_whitespace() || c == '|')
        .any(|t| {
            let t = t.trim_matches(|c: char| c == '"' || c == '(' || c == ')');
            let l = t.to_ascii_lowercase();
            matches!(
                l.as_str(),
                "nan" | "inf" | "-inf" | "+inf" | "infinity" | "-infinity" | "-nan"
            )
        })
}

/// Non-finite values a finished run left in its output directory (`heat`: the run has an
/// energy equation, so its energy residuals must be numbers; without it they are empty/null).
fn run_output_non_finite(dir: &Path, heat: bool) -> Option<String> {
    let entries = std::fs::read_dir(dir).ok()?;
    for e in entries.flatten() {
        let p = e.path();
        let name = p.file_name()?.to_string_lossy().into_owned();
        if name.ends_with(".csv") {
            let text = std::fs::read_to_string(&p).unwrap_or_default();
            for (i, line) in text.lines().enumerate().skip(1) {
                if has_non_finite(line) {
                    return Some(format!("{name} line {}: {line}", i + 1));
                }
            }
        } else if name == "summary.json" {
            // Optional values are null by design (no explicit limit in an implicit run, ...);
            // the balances and results of every run must be numbers.
            let text = std::fs::read_to_string(&p).unwrap_or_default();
            let v: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
            let keys: &[&str] = if heat {
                &[
                    "energy_residual_rel",
                    "energy_residual_j",
                    "water_residual_rel",
                    "boundary_heat_j",
                ]
            } else {
                &["water_residual_rel"]
            };
            for &key in keys {
                if !v
                    .get(key)
                    .and_then(serde_json::Value::as_f64)
                    .is_some_and(f64::is_finite)
                {
                    return Some(format!("summary.json: `{key}` is {:?}", v.get(key)));
                }
            }
        }
    }
    None
}

/// The watchdog's view of the in-process input being run: its start (ms since the campaign
/// start, 0 = none) and a copy of it.
struct Watch {
    since_ms: AtomicU64,
    input: Mutex<(String, Vec<u8>)>,
}

fn save(out: &Path, sub: &str, name: &str, bytes: &[u8], note: &str) {
    let d = out.join(sub);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join(name), bytes).unwrap();
    std::fs::write(d.join(format!("{name}.txt")), note).unwrap();
}

fn main() {
    let o = parse_opts();
    if !o.bin.is_file() {
        eprintln!(
            "{}: no frostdem binary; build it: cargo build --release -p frostdem-cli --bin frostdem --example fuzz_campaign",
            o.bin.display()
        );
        std::process::exit(2);
    }
    let _ = std::fs::remove_dir_all(&o.out);
    let work = o.out.join("work");
    let (bases, keys) = setup(&work);
    let pack_orig = std::fs::read(work.join("p.json")).unwrap();
    let pack_nums = numbers(&pack_orig);
    let pack_json: serde_json::Value = serde_json::from_slice(&pack_orig).unwrap();
    let mut cached = BTreeMap::new();
    for name in ["p.json", "chain.json"] {
        let p = work.join(name);
        cached.insert(p.clone(), frostdem_format::read_packing(&p).unwrap());
    }
    let timeout = Duration::from_secs(o.timeout_s);

    if let Some((part, k)) = &o.only {
        let (bytes, name) = match part.as_str() {
            "scene" | "freeze" => (scene_mutant(o.seed, *k, &bases, &keys), "s.toml"),
            "packing" => (
                packing_mutant(o.seed, *k, &pack_orig, &pack_nums, &pack_json),
                "m.json",
            ),
            _ => usage(),
        };
        let path = work.join(name);
        std::fs::write(&path, &bytes).unwrap();
        println!("{}", path.display());
        return;
    }

    std::panic::set_hook(Box::new(|info| {
        *LAST_PANIC.lock().unwrap() = info.to_string();
    }));
    let started = Instant::now();
    let watch = Arc::new(Watch {
        since_ms: AtomicU64::new(0),
        input: Mutex::new((String::new(), Vec::new())),
    });
    {
        let watch = watch.clone();
        let out = o.out.clone();
        std::thread::spawn(move || {
            loop {
                std::thread::sleep(Duration::from_millis(500));
                let since = watch.since_ms.load(Ordering::SeqCst);
                let now = started.elapsed().as_millis() as u64;
                if since > 0 && now - since > timeout.as_millis() as u64 {
                    let (name, bytes) = watch.input.lock().unwrap().clone();
                    save(
                        &out,
                        "hangs",
                        &name,
                        &bytes,
                        "in-process input over the timeout",
                    );
                    eprintln!(
                        "HANG: in-process input {name} ran over {} s; saved in {}/hangs; campaign stopped",
                        timeout.as_secs(),
                        out.display()
                    );
                    std::process::exit(3);
                }
            }
        });
    }
    // An abort (a failed allocation cannot be caught) leaves the input's name here, for --only.
    let current = o.out.join("current-input.txt");
    let begin = |name: String, bytes: &[u8]| {
        let _ = std::fs::write(&current, &name);
        *watch.input.lock().unwrap() = (name, bytes.to_vec());
        watch.since_ms.store(
            started.elapsed().as_millis().max(1) as u64,
            Ordering::SeqCst,
        );
    };
    let end = || watch.since_ms.store(0, Ordering::SeqCst);

    // 1. Scenes through check; accepted ones queued for freeze.
    let mut sc = Tally::default();
    let mut fr = Tally::default();
    let mut freeze_hangs = Vec::new();
    let mut freeze_wall = 0.0f64;
    let scene_path = work.join("s.toml");
    // Spread the freeze runs over the campaign: about one accepted scene in `stride`.
    let stride = (o.scenes / 8 / o.freeze.max(1)).max(1);
    let mut accepted_seen = 0usize;
    let mut k = 0usize;
    while k < o.scenes || (fr.inputs < o.freeze && k < o.scenes.max(1) * 4) {
        let bytes = scene_mutant(o.seed, k, &bases, &keys);
        std::fs::write(&scene_path, &bytes).unwrap();
        let name = format!("scene-{k}.toml");
        begin(name.clone(), &bytes);
        let verdict = guarded(|| check_in_process(&scene_path, &cached));
        end();
        let accepted = sc.verdict(&verdict, &o.out, &name, &bytes);
        if k.is_multiple_of(o.binary_every) {
            let r = run_binary(&o.bin, &work, &["check", "s.toml"], timeout);
            sc.binary(
                &r,
                (accepted, format!("{verdict:?}")),
                &o.out,
                &name,
                &bytes,
            );
        }
        if let Ok(Ok(scene)) = &verdict {
            accepted_seen += 1;
            if fr.inputs < o.freeze && (accepted_seen.is_multiple_of(stride) || k >= o.scenes) {
                let (d, w) = freeze_one(&o, &work, k, scene, &bytes, &mut fr, &mut freeze_hangs);
                freeze_wall = freeze_wall.max(w);
                let _ = d;
            }
        }
        k += 1;
        if k.is_multiple_of(10_000) {
            eprintln!(
                "scenes: {k} ({:.0} s), {} accepted, {} panics, {} freeze runs",
                started.elapsed().as_secs_f64(),
                sc.accepted,
                sc.panics.len(),
                fr.inputs
            );
        }
    }
    let scenes_s = started.elapsed().as_secs_f64();

    // 2. Packings through stats.
    let mut pk = Tally::default();
    let pack_path = work.join("m.json");
    for k in 0..o.packings {
        let bytes = packing_mutant(o.seed, k, &pack_orig, &pack_nums, &pack_json);
        let name = format!("packing-{k}.json");
        begin(name.clone(), &bytes);
        let verdict = guarded(|| stats_in_process(&bytes));
        end();
        let accepted = pk.verdict(&verdict, &o.out, &name, &bytes);
        if k.is_multiple_of(o.binary_every) {
            std::fs::write(&pack_path, &bytes).unwrap();
            let r = run_binary(&o.bin, &work, &["stats", "m.json"], timeout);
            let verdict = format!("{verdict:?}");
            if pk.binary(&r, (accepted, verdict), &o.out, &name, &bytes)
                && r.code == Some(0)
                && has_non_finite(&r.stdout)
            {
                pk.nan_exit0.push(name.clone());
                save(&o.out, "nan", &name, &bytes, &r.stdout);
            }
        }
        if (k + 1).is_multiple_of(10_000) {
            eprintln!(
                "packings: {} ({:.0} s), {} accepted, {} panics",
                k + 1,
                started.elapsed().as_secs_f64() - scenes_s,
                pk.accepted,
                pk.panics.len()
            );
        }
    }
    // 4. In-range scaled scenes through the binary.
    let scaled_bound = Duration::from_secs(o.scaled_timeout_s);
    let scaled = scaled::run(
        &o.bin,
        &work,
        &o.out,
        &cached,
        o.scaled,
        o.seed,
        scaled_bound,
    );
    let total_s = started.elapsed().as_secs_f64();

    // The report.
    let mut failed = false;
    println!(
        "## Fuzz campaign: seed {}, {} s ({} s scenes and freeze, {} s packings)\n",
        o.seed,
        total_s.round(),
        scenes_s.round(),
        (total_s - scenes_s).round()
    );
    for (title, t) in [
        ("scenes through `check`", &sc),
        ("packings through `stats`", &pk),
    ] {
        println!("### {title}\n");
        println!("| | count |\n|---|---|");
        println!("| inputs (in-process) | {} |", t.inputs);
        println!("| accepted | {} |", t.accepted);
        println!("| rejected | {} |", t.rejected.values().sum::<usize>());
        println!("| panics | {} |", t.panics.len());
        println!("| hangs (> {} s) | 0 |", o.timeout_s);
        println!("| through the binary | {} |", t.binary_runs);
        for (e, n) in &t.binary_exit {
            println!("| binary: {e} | {n} |");
        }
        println!("| binary verdict ≠ in-process | {} |", t.mismatches.len());
        if title.starts_with("packings") {
            println!(
                "| binary: NaN or inf printed with exit 0 | {} |",
                t.nan_exit0.len()
            );
        }
        println!(
            "\nRejected, by kind and table (in-process; every field in {}/rejections-{}.md):\n",
            o.out.display(),
            if title.starts_with("scenes") {
                "scenes"
            } else {
                "packings"
            }
        );
        println!("| kind | count |\n|---|---|");
        let mut groups: BTreeMap<String, usize> = BTreeMap::new();
        for (kind, n) in &t.rejected {
            *groups.entry(group(kind)).or_default() += n;
        }
        let mut kinds: Vec<_> = groups.iter().collect();
        kinds.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
        for (kind, n) in kinds {
            println!("| {kind} | {n} |");
        }
        println!();
        let mut kinds: Vec<_> = t.rejected.iter().collect();
        kinds.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
        let mut full = String::from("| kind | count |\n|---|---|\n");
        for (kind, n) in kinds {
            full.push_str(&format!("| {kind} | {n} |\n"));
        }
        let name = if title.starts_with("scenes") {
            "scenes"
        } else {
            "packings"
        };
        std::fs::write(o.out.join(format!("rejections-{name}.md")), full).unwrap();
        for p in t
            .panics
            .iter()
            .chain(&t.mismatches)
            .chain(&t.nan_exit0)
            .take(20)
        {
            println!("FAILURE: {p}");
        }
        failed |= !t.panics.is_empty() || !t.mismatches.is_empty() || !t.nan_exit0.is_empty();
    }
    println!("### accepted scenes through a short `freeze` (the binary)\n");
    println!("| | count |\n|---|---|");
    println!("| runs | {} |", fr.inputs);
    for (e, n) in &fr.binary_exit {
        println!("| {e} | {n} |");
    }
    println!("| panics (exit 101 or a signal) | {} |", fr.panics.len());
    println!("| hangs (> {} s) | {} |", o.timeout_s, freeze_hangs.len());
    println!("| NaN or inf with exit 0 | {} |", fr.nan_exit0.len());
    println!("| longest run [s] | {freeze_wall:.2} |");
    println!("\nFailed runs (exit 2), by error:\n");
    println!("| error | count |\n|---|---|");
    let mut kinds: Vec<_> = fr.rejected.iter().collect();
    kinds.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
    for (kind, n) in kinds {
        println!("| {kind} | {n} |");
    }
    println!();
    for p in fr
        .panics
        .iter()
        .chain(&freeze_hangs)
        .chain(&fr.nan_exit0)
        .take(20)
    {
        println!("FAILURE: {p}");
    }
    failed |= !fr.panics.is_empty() || !freeze_hangs.is_empty() || !fr.nan_exit0.is_empty();
    if o.scaled > 0 {
        failed |= scaled::report(&scaled, scaled_bound);
    }
    if fr.inputs < o.freeze {
        println!(
            "FAILURE: only {} of {} freeze runs (too few accepted scenes)",
            fr.inputs, o.freeze
        );
        failed = true;
    }
    let _ = std::fs::remove_dir_all(&work);
    std::process::exit(if failed { 1 } else { 0 });
}

/// Runs accepted scene mutant `k` through a short `frostdem freeze`; returns (exit, wall s).
fn freeze_one(
    o: &Opts,
    work: &Path,
    k: usize,
    scene: &Scene,
    bytes: &[u8],
    fr: &mut Tally,
    hangs: &mut Vec<String>,
) -> (Option<i32>, f64) {
    let name = format!("freeze-{k}.toml");
    std::fs::write(work.join("f.toml"), bytes).unwrap();
    let duration = scene.time.duration_s();
    let cap = if scene.time.scheme == Scheme::Adaptive {
        1200.0
    } else {
        5.0 * scene.time.dt_s
    };
    let mut args: Vec<String> = ["freeze", "--scene", "f.toml", "--out", "run"]
        .map(String::from)
        .to_vec();
    if !fr.inputs.is_multiple_of(10) {
        args.push("--no-plots".into());
    }
    if cap < duration {
        args.push("--set".into());
        if scene.time.duration_min.is_some() {
            args.push(format!("time.duration_min={:e}", cap / 60.0));
        } else {
            args.push(format!("time.duration_h={:e}", cap / 3600.0));
        }
    }
    let _ = std::fs::remove_dir_all(work.join("run"));
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let r = run_binary(&o.bin, work, &argv, Duration::from_secs(o.timeout_s));
    fr.inputs += 1;
    *fr.binary_exit.entry(exit_name(&r)).or_default() += 1;
    let note = format!("args {args:?}\nexit {}\n{}", exit_name(&r), r.stderr);
    if r.timed_out {
        hangs.push(format!("{name}: over {} s", o.timeout_s));
        save(&o.out, "hangs", &name, bytes, &note);
    } else {
        match r.code {
            Some(0) => {
                fr.accepted += 1;
                if let Some(bad) = run_output_non_finite(&work.join("run"), scene.processes.heat) {
                    fr.nan_exit0.push(format!("{name}: {bad}"));
                    save(&o.out, "nan", &name, bytes, &format!("{note}\n{bad}"));
                }
            }
            Some(2) => {
                let kind = stderr_kind(&r.stderr);
                if !fr.rejected.contains_key(&kind) {
                    save(&o.out, "freeze-errors", &name, bytes, &note);
                }
                fr.reject(kind);
            }
            _ => {
                fr.panics
                    .push(format!("{name}: {}: {}", exit_name(&r), r.stderr));
                save(&o.out, "panics", &name, bytes, &note);
            }
        }
    }
    (r.code, r.wall_s)
}
