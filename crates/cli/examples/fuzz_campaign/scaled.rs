//! Part 4 of the campaign, `--scaled N`: in-range scenes through a full `frostdem freeze`.
//!
//! Scene k is the tiny accuracy scene (`fixtures/scenes/accuracy-tiny.toml`, 60 min) in scheme
//! k mod 3 (adaptive, implicit, explicit) with one to four of its numeric physics and solver
//! keys (every numeric key but `output.*`, `packing.*` and the duration) multiplied by
//! 10^u, u uniform in [−3, 3]. A scene that the in-process check accepts runs through the real
//! binary with `-v` (a progress line per 4-minute record on stderr): it must never go
//! `--scaled-timeout-s` (default 60 s) without a progress line (a stall: the run is killed and
//! counted as a failure), and ends with exit 0 (only finite numbers in its outputs) or exit 2
//! (one error line). A run still printing progress is let go on to twice the bound (then
//! killed and counted as slow: progressing, but not done).

use super::{Ran, check_in_process, exit_name, rng_for, run_output_non_finite, stderr_kind};
use frostdem_format::PackingFile;
use frostdem_thermohydro::Scene;
use std::collections::BTreeMap;
use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::sync::mpsc;
use std::time::Duration;
use std::time::Instant;

/// The schemes the scenes cycle through.
const SCHEMES: [&str; 3] = ["adaptive", "implicit", "explicit"];

/// Counts of part 4, per scheme.
#[derive(Default)]
pub struct Scaled {
    /// Per scheme: (scenes, accepted by check, exit 0, exit 2, NaN with exit 0, crashes,
    /// stalled (no progress line within the bound), slow (progressing at twice the bound)).
    pub counts: BTreeMap<&'static str, [usize; 8]>,
    /// Longest gap between two progress lines of each scheme [s].
    pub longest_gap_s: BTreeMap<&'static str, f64>,
    /// Longest run of each scheme [s].
    pub longest_s: BTreeMap<&'static str, f64>,
    /// Exit-2 errors by kind.
    pub errors: BTreeMap<String, usize>,
    /// The failures (crash, NaN with exit 0, over the bound): scene, arguments, stderr.
    pub failures: Vec<String>,
}

/// The base scene: the tiny accuracy scene, every key written out, the packing in `work`.
fn base_text(work: &Path) -> String {
    let fx = frostdem_testkit::repo().join("fixtures/scenes/accuracy-tiny.toml");
    let scene = Scene::from_file(&fx).expect("the tiny accuracy scene");
    let text = scene.to_documented_toml();
    text.lines()
        .map(|l| {
            if l.trim_start().starts_with("path = ") {
                format!("path = {:?}", work.join("p.json").display().to_string())
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The numeric `key = value` lines of the base (line index, dotted key, value) that part 4
/// scales.
fn numeric_keys(text: &str) -> Vec<(usize, String, f64)> {
    let mut section = String::new();
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let l = line.trim();
        if let Some(h) = l.strip_prefix('[').and_then(|h| h.strip_suffix(']')) {
            section = h.to_string();
            continue;
        }
        let Some((k, rest)) = l.split_once('=') else {
            continue;
        };
        let v = rest.split('#').next().unwrap_or("").trim();
        let Ok(x) = v.parse::<f64>() else { continue };
        let key = format!("{section}.{}", k.trim());
        let skip = section.starts_with("output")
            || section.starts_with("packing")
            || key.starts_with("time.duration");
        if !skip && x != 0.0 {
            out.push((i, key, x));
        }
    }
    out
}

/// Runs part 4: `n` scenes, seed `seed`; failing inputs saved under `out/scaled`.
pub fn run(
    bin: &Path,
    work: &Path,
    out: &Path,
    cached: &BTreeMap<PathBuf, PackingFile>,
    n: usize,
    seed: u64,
    bound: Duration,
) -> Scaled {
    let base = base_text(work);
    let keys = numeric_keys(&base);
    let lines: Vec<&str> = base.lines().collect();
    let path = work.join("scaled.toml");
    let mut t = Scaled::default();
    for k in 0..n {
        let mut rng = rng_for(seed, 4, k);
        let scheme = SCHEMES[k % 3];
        let mut text: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
        let mut changed = Vec::new();
        for _ in 0..1 + rng.below(4) {
            let (i, key, x) = &keys[rng.below(keys.len())];
            let u = (rng.below(6001) as f64 - 3000.0) / 1000.0;
            let v = x * 10f64.powf(u);
            let name = key.rsplit('.').next().unwrap();
            text[*i] = format!("{name} = {v:e}");
            changed.push(format!("{key}={v:e}"));
        }
        let body = text.join("\n");
        std::fs::write(&path, &body).unwrap();
        let c = t.counts.entry(scheme).or_default();
        c[0] += 1;
        if check_in_process(&path, cached).is_err() {
            continue;
        }
        c[1] += 1;
        let args = [
            "freeze",
            "--scene",
            "scaled.toml",
            "--out",
            "run4",
            "--no-plots",
            "-v",
            "--set",
            &format!("time.scheme=\"{scheme}\""),
            "--set",
            "time.duration_min=60",
        ];
        let _ = std::fs::remove_dir_all(work.join("run4"));
        let before = t.failures.len();
        let (r, stalled, gap) = run_watched(bin, work, &args, bound);
        let longest = t.longest_s.entry(scheme).or_default();
        *longest = longest.max(r.wall_s);
        let g = t.longest_gap_s.entry(scheme).or_default();
        *g = g.max(gap);
        let note = format!(
            "scaled-{k} {scheme} {changed:?}: exit {}: {}",
            exit_name(&r),
            r.stderr.trim().lines().last().unwrap_or("")
        );
        let c = t.counts.get_mut(scheme).unwrap();
        if stalled {
            c[6] += 1;
            t.failures.push(format!(
                "no progress line for {} s: {note}",
                bound.as_secs()
            ));
        } else if r.timed_out {
            c[7] += 1;
        } else {
            match r.code {
                Some(0) => {
                    c[2] += 1;
                    if let Some(bad) = run_output_non_finite(&work.join("run4"), true) {
                        c[4] += 1;
                        t.failures.push(format!("NaN with exit 0 ({bad}): {note}"));
                    }
                }
                Some(2) => {
                    c[3] += 1;
                    *t.errors.entry(stderr_kind(&r.stderr)).or_default() += 1;
                }
                _ => {
                    c[5] += 1;
                    t.failures.push(format!("crash: {note}"));
                }
            }
        }
        if t.failures.len() > before {
            let dir = out.join("scaled");
            let _ = std::fs::create_dir_all(&dir);
            let _ = std::fs::write(dir.join(format!("scaled-{k}.toml")), &body);
        }
        if (k + 1) % 100 == 0 {
            eprintln!("scaled: {} scenes, {} failures", k + 1, t.failures.len());
        }
    }
    t
}

/// Runs the binary in `dir`, reading its stderr line by line: kills it when no line came for
/// `stall` (returns stalled = true) or after 2 × `stall` in all (`timed_out`); returns the
/// run, whether it stalled, and the longest gap between lines [s].
fn run_watched(bin: &Path, dir: &Path, args: &[&str], stall: Duration) -> (Ran, bool, f64) {
    let started = Instant::now();
    let mut child = super::spawn(bin, dir, args, Stdio::null());
    let err = child.stderr.take().unwrap();
    let (tx, rx) = mpsc::channel::<String>();
    let reader = std::thread::spawn(move || {
        for line in std::io::BufReader::new(err).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let (mut text, mut last, mut gap) = (String::new(), Instant::now(), 0.0f64);
    let (mut stalled, mut timed_out) = (false, false);
    let status = loop {
        while let Ok(line) = rx.try_recv() {
            gap = gap.max(last.elapsed().as_secs_f64());
            last = Instant::now();
            text.push_str(&line);
            text.push('\n');
        }
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if last.elapsed() > stall || started.elapsed() > 2 * stall {
            stalled = last.elapsed() > stall;
            timed_out = true;
            let _ = child.kill();
            break child.wait().unwrap();
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let _ = reader.join();
    while let Ok(line) = rx.try_recv() {
        text.push_str(&line);
        text.push('\n');
    }
    if stalled {
        gap = gap.max(last.elapsed().as_secs_f64());
    }
    let r = Ran {
        code: status.code(),
        timed_out,
        stdout: String::new(),
        stderr: text,
        wall_s: started.elapsed().as_secs_f64(),
    };
    (r, stalled, gap)
}

/// Prints part 4's table; returns whether it found a failure.
pub fn report(t: &Scaled, bound: Duration) -> bool {
    println!("### in-range scenes (one to four numeric keys × 10^±3) through `freeze`, 60 min\n");
    println!(
        "| scheme | scenes | accepted | exit 0 | exit 2 | NaN with exit 0 | crashes | no progress line for {} s | still progressing at {} s | longest run [s] | longest gap between progress lines [s] |",
        bound.as_secs(),
        2 * bound.as_secs()
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for (s, c) in &t.counts {
        println!(
            "| {s} | {} | {} | {} | {} | {} | {} | {} | {} | {:.1} | {:.1} |",
            c[0],
            c[1],
            c[2],
            c[3],
            c[4],
            c[5],
            c[6],
            c[7],
            t.longest_s.get(s).copied().unwrap_or(0.0),
            t.longest_gap_s.get(s).copied().unwrap_or(0.0)
        );
    }
    println!("\nExit 2, by error:\n\n| error | count |\n|---|---|");
    let mut kinds: Vec<_> = t.errors.iter().collect();
    kinds.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
    for (kind, n) in kinds {
        println!("| {kind} | {n} |");
    }
    println!();
    for f in t.failures.iter().take(20) {
        println!("FAILURE: {f}");
    }
    !t.failures.is_empty()
}
