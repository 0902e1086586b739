#!/usr/bin/env python3
"""Packing and 40 h freeze cost against the particle count (docs/benchmarks.md, "Scaling").

    python3 docs/figures/scaling.py [docs/figures/scaling.csv] [--png FILE] [--at N]...

Reads the measurements (one row per `fixtures/scenes/scale-*.toml` size: deposited particles,
`frostdem pack` wall and CPU time and peak RSS, the 40 h `frostdem freeze` wall and CPU time and
peak RSS), fits a power law y = c N^s to every column by least squares on (ln N, ln y), prints
the slope s and the fitted value at each `--at N` (default 3e6 and 1e7), and with --png draws
the measured points and the fits on log-log axes (needs matplotlib). The sizes measured are the
CSV's rows; everything printed at another N is an extrapolation. Exit 2 naming the file if it is
missing or malformed.
"""
import csv
import math
import sys

COLUMNS = [
    ("pack_wall_s", "pack, wall [s]"),
    ("pack_cpu_s", "pack, CPU [s]"),
    ("pack_rss_mib", "pack, peak RSS [MiB]"),
    ("freeze_wall_s", "freeze 40 h, wall [s]"),
    ("freeze_cpu_s", "freeze 40 h, CPU [s]"),
    ("freeze_rss_mib", "freeze 40 h, peak RSS [MiB]"),
]


def fail(msg):
    print(f"scaling.py: {msg}", file=sys.stderr)
    sys.exit(2)


def fit(xs, ys):
    """(slope, intercept) of the least-squares line through (ln x, ln y)."""
    lx, ly = [math.log(x) for x in xs], [math.log(y) for y in ys]
    mx, my = sum(lx) / len(lx), sum(ly) / len(ly)
    sxx = sum((a - mx) ** 2 for a in lx)
    s = sum((a - mx) * (b - my) for a, b in zip(lx, ly)) / sxx
    return s, my - s * mx


def main():
    args, png, at = sys.argv[1:], None, []
    path = "docs/figures/scaling.csv"
    while args:
        a = args.pop(0)
        if a == "--png":
            png = args.pop(0)
        elif a == "--at":
            at.append(float(args.pop(0)))
        else:
            path = a
    at = at or [3e6, 1e7]
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(l for l in f if not l.startswith("#")))
        n = [float(r["deposited"]) for r in rows]
        data = {c: [float(r[c]) for r in rows] for c, _ in COLUMNS}
    except (OSError, KeyError, ValueError) as e:
        fail(f"{path}: {e}")
    if len(rows) < 2:
        fail(f"{path}: needs at least two rows, has {len(rows)}")
    fits = {}
    print(f"power-law fits y = c N^s over N = {', '.join(f'{x:g}' for x in n)} ({path}):")
    for c, label in COLUMNS:
        s, b = fit(n, data[c])
        fits[c] = (s, b)
        pred = ", ".join(f"{math.exp(b) * x ** s:.4g} at {x:g}" for x in at)
        print(f"  {label:28s} slope {s:.3f}; {pred}")
    if png:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, (ax_t, ax_m) = plt.subplots(1, 2, figsize=(11, 4.5))
        grid = [min(n), max(n)]
        for ax, cols in ((ax_t, COLUMNS[:2] + COLUMNS[3:5]), (ax_m, [COLUMNS[2], COLUMNS[5]])):
            for c, label in cols:
                s, b = fits[c]
                (line,) = ax.plot(n, data[c], "o", label=f"{label}: slope {s:.2f}")
                ax.plot(grid, [math.exp(b) * x**s for x in grid], "--", color=line.get_color())
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("deposited particles N")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
        ax_t.set_ylabel("time [s]")
        ax_m.set_ylabel("peak RSS [MiB]")
        ax_t.set_title("measured (points), power-law fit (dashed)")
        ax_m.set_title("memory")
        fig.tight_layout()
        fig.savefig(png, dpi=110)
        print(f"wrote {png}")


if __name__ == "__main__":
    main()
