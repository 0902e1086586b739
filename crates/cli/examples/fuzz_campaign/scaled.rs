//! Part 4 of the campaign, `--scaled N`: in-range scenes through a full `frostdem freeze`.
//!
//! Scene k is the tiny accuracy scene (`fixtures/scenes/accuracy-tiny.toml`, 60 min) in scheme
//! k mod 3 (adaptive, implicit, explicit) with one to four of its numeric physics and solver
//! keys (every numeric key but `output.*`, `packing.*` and the duration) multiplied by
//! 10^u, u uniform in [−3, 3]. A scene that the in-process check accepts runs through the real
//! binary with `--scaled-timeout-s` (default 60 s): it must end by itself within that bound,
//! with exit 0 (only finite numbers in its outputs) or exit 2 (one error line).

use super::{
    Ran, check_in_process, exit_name, rng_for, run_binary, run_output_non_finite, stderr_kind,
};
use frostdem_format::PackingFile;
use frostdem_thermohydro::Scene;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The schemes the scenes cycle through.
const SCHEMES: [&str; 3] = ["adaptive", "implicit", "explicit"];

/// Counts of part 4, per scheme.
#[derive(Default)]
pub struct Scaled {
    /// Per scheme: (scenes, accepted by check, exit 0, exit 2, NaN with exit 0, crashes,
    /// over the bound).
    pub counts: BTreeMap<&'static str, [usize; 7]>,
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
            "--set",
            &format!("time.scheme=\"{scheme}\""),
            "--set",
            "time.duration_min=60",
        ];
        let _ = std::fs::remove_dir_all(work.join("run4"));
        let before = t.failures.len();
        let r: Ran = run_binary(bin, work, &args, bound);
        let longest = t.longest_s.entry(scheme).or_default();
        *longest = longest.max(r.wall_s);
        let note = format!(
            "scaled-{k} {scheme} {changed:?}: exit {}: {}",
            exit_name(&r),
            r.stderr.trim()
        );
        let c = t.counts.get_mut(scheme).unwrap();
        if r.timed_out {
            c[6] += 1;
            t.failures
                .push(format!("over {} s: {note}", bound.as_secs()));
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

/// Prints part 4's table; returns whether it found a failure.
pub fn report(t: &Scaled, bound: Duration) -> bool {
    println!("### in-range scenes (one to four numeric keys × 10^±3) through `freeze`, 60 min\n");
    println!(
        "| scheme | scenes | accepted | exit 0 | exit 2 | NaN with exit 0 | crashes | over {} s | longest [s] |",
        bound.as_secs()
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for (s, c) in &t.counts {
        println!(
            "| {s} | {} | {} | {} | {} | {} | {} | {} | {:.1} |",
            c[0],
            c[1],
            c[2],
            c[3],
            c[4],
            c[5],
            c[6],
            t.longest_s.get(s).copied().unwrap_or(0.0)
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
