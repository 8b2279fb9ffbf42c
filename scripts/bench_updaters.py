"""Per-update cost of every phase updater (median and p99 µs, after warm-up).

Each updater replays a hand following a target along the curve (1 cm
offset, velocity noise) at its own period, on one core, one thread. The
LQT runs at T_W in {25, 50, 100} with both solvers. Prints a Markdown table
and writes JSON so that runs can be compared; exits with status 1 if a
target (:data:`TARGETS`) is missed on either curve.

    python scripts/bench_updaters.py --out reports/bench_updaters.json
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core: set before numpy is imported

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from vf_envs._io import atomic_write  # noqa: E402
from vf_envs.curves import library  # noqa: E402
from vf_envs.phase import available_updaters, get_updater_class, make_updater  # noqa: E402
from vf_envs.phase.comparison import default_updater_options, time_updates  # noqa: E402
from vf_envs.phase.scenarios import Motion, delayed_follow  # noqa: E402

CURVES = {"arc": ("center_reaching", 0.05), "monitor_path": ("target_following", 0.07)}
#: (configuration, statistic, bound [µs]): an update's cost must stay at or below the bound on both curves.
TARGETS = (("lqt T_W=50 riccati", "median_us", 40.0), ("lqt T_W=50 riccati", "p99_us", 200.0), ("gn", "median_us", 20.0))
#: The Riccati solver must be at least this much faster than the batch solve (eq. 16) at T_W = 100 (median).
BATCH_RATIO = 3.0


def configurations():
    for name in (n for n in available_updaters() if get_updater_class(n).guides):
        if name != "lqt":
            yield name, name, {}
    for horizon in (25, 50, 100):
        for solver in ("riccati", "batch"):
            yield f"lqt T_W={horizon} {solver}", "lqt", {"horizon": horizon, "solver": solver}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("reports/bench_updaters.json"))
    parser.add_argument("--max-updates", type=int, default=4000, help="timed updates per configuration")
    parser.add_argument("--cpu", type=int, default=0, help="pin to this core (-1: no pinning)")
    args = parser.parse_args(argv)
    if args.max_updates < 10:
        parser.error("--max-updates must be >= 10")
    if args.cpu >= 0 and hasattr(os, "sched_setaffinity"):
        try:
            os.sched_setaffinity(0, {args.cpu})
        except OSError as exc:
            parser.error(f"--cpu {args.cpu}: {exc.strerror} (cores {sorted(os.sched_getaffinity(0))}; -1: no pinning)")

    rows = []
    for curve_name, (task, speed) in CURVES.items():
        curve = library.make_curve(curve_name)
        for label, name, extra in configurations():
            upd = make_updater(name, **(default_updater_options(name, task) | extra))
            m = delayed_follow(curve, speed, upd.dt, wobble=0.01, noise=0.005, seed=1)
            m = Motion(*(a[: args.max_updates] for a in m))
            us = time_updates(upd, curve, m, curve.closest(m.x[0]).s)
            rows.append(
                {
                    "curve": curve_name,
                    "updater": label,
                    "n": int(us.size),
                    "median_us": float(np.median(us)),
                    "p95_us": float(np.percentile(us, 95)),
                    "p99_us": float(np.percentile(us, 99)),
                }
            )
            r = rows[-1]
            print(f"{curve_name:13s} {label:22s} median {r['median_us']:8.1f} µs  p99 {r['p99_us']:8.1f} µs", file=sys.stderr)

    print("| curve | updater | updates | median [µs] | p95 [µs] | p99 [µs] |\n|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['curve']} | {r['updater']} | {r['n']} | {r['median_us']:.1f} | {r['p95_us']:.1f} | {r['p99_us']:.1f} |")
    missed = []
    for curve_name in CURVES:
        by = {r["updater"]: r for r in rows if r["curve"] == curve_name}
        ratio = by["lqt T_W=100 batch"]["median_us"] / by["lqt T_W=100 riccati"]["median_us"]
        print(f"\n{curve_name}: batch / riccati at T_W=100 = {ratio:.1f}x (median)")
        if ratio < BATCH_RATIO:
            missed.append(f"{curve_name}: batch / riccati at T_W=100 = {ratio:.1f}x < {BATCH_RATIO}x")
        for label, stat, bound in TARGETS:
            if by[label][stat] > bound:
                missed.append(f"{curve_name}: {label} {stat} {by[label][stat]:.1f} µs > {bound:g} µs")
    print("\ntargets: " + "; ".join(f"{label} {stat} <= {bound:g} µs" for label, stat, bound in TARGETS)
          + f"; riccati >= {BATCH_RATIO:g}x faster than batch at T_W=100")
    meta = {"python": platform.python_version(), "machine": platform.machine(), "cpu_pinned": args.cpu}
    with atomic_write(args.out) as fh:
        json.dump({"meta": meta, "rows": rows}, fh, indent=2)
    print(f"wrote {args.out}")
    for miss in missed:
        print(f"MISSED {miss}", file=sys.stderr)
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
