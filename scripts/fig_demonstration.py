"""From a demonstration to a fixture curve, in one figure.

Panels: (a) the recorded path, its spatial samples (eq. 1) and the fitted
curve, in the plane of the demonstration; (b) the curvature κ(s) of the fit
(and of the truth, for a synthetic demonstration); (c) the EDS margin
h(s, c) = |μ'|² - (x - μ)ᵀμ'' (eqs. 6b, 8) along s for x = c, the
center-reaching goal (the equidistant point, vf_envs.curves.geometry): h <= 0
marks the points of the curve for which c is at or beyond the centre of
curvature. Panel (a) also marks the osculating centre of the chosen point.

    python scripts/fig_demonstration.py --synthetic half_ellipse --noise 0.3   # analytic truth overlaid
    python scripts/fig_demonstration.py --shape arc                            # kinesthetic teaching in simulation
    python scripts/fig_demonstration.py --demo my_log.csv --spacing 0.005      # your own recording
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from vf_envs import VFError  # noqa: E402
from vf_envs.curves import Curve, load_demonstration  # noqa: E402
from vf_envs.curves.geometry import equidistant_point  # noqa: E402
from vf_envs.curves.synthetic import SHAPES, noisy_demonstration  # noqa: E402


def _plane(points: np.ndarray) -> np.ndarray:
    """The two principal directions of the demonstration (3, 2)."""
    _, _, vt = np.linalg.svd(points - points.mean(axis=0), full_matrices=False)
    return vt[:2].T


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--demo", type=Path, help="a demonstration file (CSV, .npy, .npz, ROS 2 bag)")
    source.add_argument("--shape", help="record a kinesthetic demonstration of this library shape in simulation")
    source.add_argument("--synthetic", choices=sorted(SHAPES), help="a synthetic demonstration with analytic truth")
    parser.add_argument("--noise", type=float, default=0.3, help="noise of --synthetic [mm] (default 0.3)")
    parser.add_argument("--seed", type=int, default=0, help="seed of --synthetic and --shape (default 0)")
    parser.add_argument("--spacing", type=float, default=0.005, help="SS spacing Δ [m] (default 0.005)")
    parser.add_argument("--goal-fraction", type=float, default=0.5, help="chosen point, as a fraction of L")
    parser.add_argument("--out", type=Path, default=Path("reports/fig_demonstration.png"), help="output PNG")
    args = parser.parse_args(argv)
    if not 0.0 <= args.goal_fraction <= 1.0:
        parser.error(f"--goal-fraction must be within 0-1, got {args.goal_fraction:g}")
    truth = None
    try:
        if args.demo is not None:
            demo = load_demonstration(args.demo)
        elif args.shape is not None:
            from baselines.demonstration import record_demonstration

            demo = record_demonstration(args.shape, seed=args.seed)
        else:
            truth = SHAPES[args.synthetic or "half_ellipse"]
            demo = noisy_demonstration(truth, args.noise * 1e-3, np.random.default_rng(args.seed))
        curve = Curve.from_demonstration(demo, args.spacing)
    except VFError as exc:
        print(f"fig_demonstration: {exc}", file=sys.stderr)
        return 2

    axes2 = _plane(demo.points)
    origin = demo.points.mean(axis=0)
    s = np.linspace(0.0, curve.length, 2000)
    mu = curve.position(s)
    goal_s = args.goal_fraction * curve.length
    osculating = curve.osculating_center(goal_s)
    try:
        goal = equidistant_point(curve).point
    except VFError:  # a straight curve: no goal
        goal = np.full(3, np.nan)
    proj = lambda p: (np.asarray(p) - origin) @ axes2  # noqa: E731

    fig, ax = plt.subplots(1, 3, figsize=(16, 4.8), gridspec_kw={"width_ratios": [1.2, 1, 1]})
    raw = proj(demo.points)
    ax[0].plot(*raw.T, color="0.7", lw=0.6, label=f"recording ({len(demo)} points)")
    ax[0].plot(*proj(curve.samples).T, "o", ms=2.5, color="tab:orange", label=f"SS samples (Δ = {args.spacing * 1e3:g} mm)")
    ax[0].plot(*proj(mu).T, color="tab:blue", lw=1.4, label="fitted curve μ(s)")
    if np.isfinite(osculating).all():
        ax[0].plot(*proj(osculating), "x", color="tab:gray", ms=8, label="osculating centre of the chosen point")
        ax[0].plot(*proj(curve.position(goal_s)), ".", color="tab:gray", ms=8)
    if np.isfinite(goal).all():
        ax[0].plot(*proj(goal), "+", color="tab:red", ms=10, label="equidistant point (center-reaching goal)")
    ax[0].set_aspect("equal")
    ax[0].set_xlabel("first principal axis [m]")
    ax[0].set_ylabel("second principal axis [m]")
    ax[0].set_title("(a) demonstration, samples and fit", loc="left")
    ax[0].legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)

    ax[1].plot(s, curve.curvature(s), color="tab:blue", label="fit")
    if truth is not None:
        t = truth.project(mu)
        ax[1].plot(s, truth.curvature(t), "--", color="k", lw=1, label="truth")
    ax[1].set_xlabel("s [m]")
    ax[1].set_ylabel("curvature κ [1/m]")
    ax[1].set_title("(b) curvature along the curve", loc="left")
    ax[1].legend(fontsize=8)

    if np.isfinite(goal).all():
        h = curve.eds_margin(s, goal)
        ax[2].plot(s, h, color="tab:purple")
        ax[2].fill_between(s, h, 0.0, where=h <= 0.0, color="tab:red", alpha=0.3, label="h <= 0: EDS side")
        ax[2].axhline(0.0, color="k", lw=0.6)
        ax[2].legend(fontsize=8)
    ax[2].set_xlabel("s [m]")
    ax[2].set_ylabel("EDS margin h(s, c) [-]")
    ax[2].set_title("(c) EDS margin at the goal c", loc="left")
    rep = curve.fit_report
    fig.suptitle(f"{demo.source}: L = {curve.length:.3f} m, {rep.basis} N = {rep.n_basis} by {rep.criterion}, "
                 f"noise {rep.noise * 1e3:.2f} mm, |μ'| within {rep.speed_error * 100:.2f} % of 1", fontsize=9)  # fmt: skip
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
