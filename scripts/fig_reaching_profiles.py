"""Paper Fig. 3: LQT reaching profiles ṡ(t) for three velocity weights c2.

The EE waits at s_goal on a straight line while the LQT phase (the
center-reaching weights, c1 = 47.8, c3 = 0.01, R = 1e-5) starts at s = 0:
a large c2 damps the velocity error into a bell-shaped ṡ; a small c2 makes
the phase more reactive and ṡ reverses sign before settling (a corrective
movement).

    python scripts/fig_reaching_profiles.py --out reports/figures/fig3_reaching_profiles.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from vf_envs._io import atomic_write  # noqa: E402
from vf_envs.curves import Curve  # noqa: E402
from vf_envs.phase import make_updater, replay  # noqa: E402
from vf_envs.phase.scenarios import hold  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("reports/figures/fig3_reaching_profiles.png"))
    parser.add_argument("--c2", type=float, nargs=3, default=[2.0, 0.2, 0.02], help="three velocity weights")
    parser.add_argument("--goal", type=float, default=0.3, help="reaching distance s_goal [m]")
    parser.add_argument("--duration", type=float, default=2.0, help="simulated time [s]")
    args = parser.parse_args(argv)
    if not 0 < args.goal < 0.5 or args.duration <= 0 or min(args.c2) < 0:
        parser.error("need 0 < --goal < 0.5, --duration > 0 and --c2 >= 0")

    line = Curve.from_points([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]], spacing=0.005)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for k, c2 in enumerate(args.c2, start=1):
        upd = make_updater("lqt", preset="center_reaching", velocity_weight=c2)
        motion = hold(line.position(args.goal), args.duration, upd.dt)
        r = replay(upd, line, motion.x, motion.xdot, s0=0.0)
        ax.plot(motion.t, r.sdot, label=f"$\\dot s_{k}$, $c_2$ = {c2:g}")
        print(f"c2 = {c2:g}: peak ṡ {r.sdot.max():.3f} m/s, min ṡ {r.sdot.min():.4f} m/s, final s {r.s[-1]:.4f} m")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("ṡ [m/s]")
    ax.set_title(f"LQT reaching to s = {args.goal:g} m (paper Fig. 3)")
    ax.legend()
    fig.tight_layout()
    with atomic_write(args.out, "wb") as fh:
        fig.savefig(fh, format="png", dpi=130)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
