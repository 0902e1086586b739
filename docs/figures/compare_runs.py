#!/usr/bin/env python3
"""Errors of finished runs against a reference run of the same scene (docs/accuracy.md §8).

    python3 docs/figures/compare_runs.py REF_DIR RUN_DIR [RUN_DIR ...]

Each DIR is a `frostdem freeze` output directory. Per run, one Markdown row:
- sensors RMS / max [K]: over every sensor column of `sensors.csv` and every record time the
  two runs share (both runs must record at the same times: the same scene's output interval);
- water RMS / max [%-pt] over the fine slices of the final `water_profile.csv` (the smallest
  `slice_m`), and the RMS over the coarse (largest `slice_m`) slices;
- the maximum of the coarse profile and its height (Table 4's number);
- the integrator steps (explicit: its sub-steps), retries, Newton iterations and linear
  iterations (CG, or FGMRES for the adaptive scheme) from `summary.json` where it has them.
Standard library only. Exit 2 naming the file if a file is missing or the runs do not match.
"""
import csv
import json
import math
import os
import sys


def rows(path):
    """The data rows of a run's CSV (its `#` header lines skipped) as dicts of floats."""
    try:
        with open(path, newline="") as f:
            lines = [l for l in f if not l.startswith("#")]
    except OSError as e:
        sys.exit(f"{path}: {e.strerror}")
    out = []
    for r in csv.DictReader(lines):
        out.append({k: float(v) for k, v in r.items()})
    return out


def sensors(d):
    """{time_min: {column: T}} of a run's sensors.csv."""
    return {r["time_min"]: {k: v for k, v in r.items() if k != "time_min"} for r in rows(os.path.join(d, "sensors.csv"))}


def profile(d):
    """(fine, coarse): lists of (height_m, water_content_pct) of the final water profile."""
    rs = rows(os.path.join(d, "water_profile.csv"))
    widths = sorted({r["slice_m"] for r in rs})
    pick = lambda w: [(r["height_m"], r["water_content_pct"]) for r in rs if r["slice_m"] == w]
    return pick(widths[0]), pick(widths[-1])


def rms_max(diffs):
    """(RMS, max |d|) of a list of differences."""
    if not diffs:
        sys.exit("no values in common to compare")
    return math.sqrt(sum(d * d for d in diffs) / len(diffs)), max(abs(d) for d in diffs)


def summary(d):
    """The run's summary.json as a dict ({} if it has none)."""
    try:
        with open(os.path.join(d, "summary.json")) as f:
            return json.load(f)
    except OSError:
        return {}


def find(obj, key):
    """The first value of `key` anywhere in a nested dict (None if absent)."""
    if isinstance(obj, dict):
        if key in obj:
            return obj[key]
        for v in obj.values():
            r = find(v, key)
            if r is not None:
                return r
    return None


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    ref_dir, runs = argv[1], argv[2:]
    ref_s = sensors(ref_dir)
    ref_fine, ref_coarse = profile(ref_dir)
    rows_ = rows(os.path.join(ref_dir, "water_profile.csv"))
    fine_mm, coarse_mm = (1e3 * f(r["slice_m"] for r in rows_) for f in (min, max))
    print(f"| run | integrator steps (retries) | Newton | linear its | sensors RMS / max [K] "
          f"| water {fine_mm:g} mm RMS / max [%-pt] | water {coarse_mm:g} mm RMS [%-pt] | max water [%] |")
    print("|---|---|---|---|---|---|---|---|")
    for d in [ref_dir] + runs:
        s, (fine, coarse) = sensors(d), profile(d)
        times = sorted(set(s) & set(ref_s))
        if len(times) < len(ref_s):
            sys.exit(f"{d}/sensors.csv: records at {len(times)} of the reference's {len(ref_s)} times")
        ds = [s[t][c] - ref_s[t][c] for t in times for c in ref_s[t]]
        if [h for h, _ in fine] != [h for h, _ in ref_fine]:
            sys.exit(f"{d}/water_profile.csv: other slices than the reference's")
        sr, sm = rms_max(ds)
        wr, wm = rms_max([a[1] - b[1] for a, b in zip(fine, ref_fine)])
        cr, _ = rms_max([a[1] - b[1] for a, b in zip(coarse, ref_coarse)])
        h, w = max(coarse, key=lambda p: p[1])
        sm_ = summary(d)
        retries, sub, newton, lin = (
            find(sm_, k) for k in ("retries", "substeps", "newton_iterations", "cg_iterations"))
        name = os.path.basename(os.path.normpath(d)) + (" (reference)" if d == ref_dir else "")
        dash = lambda v: "–" if v is None else f"{v:,}"
        print(f"| {name} | {dash(sub)} ({dash(retries)}) | {dash(newton)} | {dash(lin)} | {sr:.2g} / {sm:.2g} | "
              f"{wr:.3g} / {wm:.2g} | {cr:.3g} | {w:.3f} at {h:.3f} m |")


if __name__ == "__main__":
    main(sys.argv)
