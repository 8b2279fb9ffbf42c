"""How far does the LQT phase trail a moving EE? A table over Δt, T_W and the x prediction.

A point moves along the exact monitor path at ``--speed`` (exactly on the
curve, velocity tangent) and is replayed through the LQT at 1 kHz; the lag is
the mean of (true s - LQT s) over the middle half of the run
(``vf_envs.phase.scenarios.tracking_lag``). "hold" keeps x fixed over the
window (Algorithm 1 as printed), "constant_velocity" predicts x + kΔt·ẋ.

    python scripts/lqt_lag.py                 # the table of BENCHMARKS.md
    python scripts/lqt_lag.py --speed 0.08 --dts 0.01 --horizons 50
"""

from __future__ import annotations

import argparse
import sys

from vf_envs.curves import library
from vf_envs.phase import make_updater
from vf_envs.phase.lqt import X_PREDICTIONS
from vf_envs.phase.scenarios import tracking_lag


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--speed", type=float, default=0.07, help="speed of the point [m/s] (default 0.07)")
    parser.add_argument("--dts", default="0.01,0.005,0.002,0.001", help="LQT periods Δt [s], comma-separated")
    parser.add_argument("--horizons", default="25,50,100", help="window lengths T_W, comma-separated")
    args = parser.parse_args(argv)
    if not 0 < args.speed < float("inf"):
        parser.error(f"--speed must be > 0, got {args.speed:g}")
    try:
        dts = [float(v) for v in args.dts.split(",") if v]
        horizons = [int(v) for v in args.horizons.split(",") if v]
        updaters = {(dt, horizon, xp): make_updater("lqt", preset="target_following", dt=dt, horizon=horizon, x_prediction=xp)
                    for dt in dts for horizon in horizons for xp in X_PREDICTIONS}  # fmt: skip
    except ValueError as exc:  # also a VFError: a bad Δt or T_W, before the table is begun
        print(f"lqt_lag: {exc}", file=sys.stderr)
        return 2
    curve = library.monitor_path()
    head = " | ".join(f"T_W = {t} {xp}" for t in horizons for xp in X_PREDICTIONS)
    print(f"| Δt [ms] | {head} |")
    print("|---" * (1 + len(horizons) * len(X_PREDICTIONS)) + "|")
    for dt in dts:
        cells = []
        for horizon in horizons:
            for xp in X_PREDICTIONS:
                lag = tracking_lag(updaters[dt, horizon, xp], curve, args.speed, sample_dt=min(dt, 0.001))
                cells.append(f"{lag * 1e3:+.2f} mm")
        print(f"| {dt * 1e3:g} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
