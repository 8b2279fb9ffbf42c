"""Paper Fig. 2: the nearest-point cost along s, and a map of the EDS margin.

Left: an ellipse, the osculating circle at the tip of its major axis, and
three points p1, p2, p3 on the normal there, at 40 %, 80 % and 100 % of the
osculating radius. Middle: the cost |p_i - μ(s)|² of eq. 5 along s -- it
flattens and loses its local convexity once p reaches the osculating centre
(p3). Right: the EDS margin h(s*, x) = |μ'|² - (x - μ(s*))ᵀμ''(s*) (eqs.
6b, 8) at the global nearest point s*(x), over the plane. At a global
minimum h >= 0; it falls towards 0 as x nears the evolute (the locus of the
osculating centres, dashed), where GN's contraction factor 1 - h tends to 1
and eq. 10's rate to infinity. Points where the nearest point is ambiguous
(the medial axis, where s* jumps; and the seam at the bottom, where s = 0
and s = L meet) are marked.

    python scripts/fig_eds_cost.py --out reports/figures/fig2_eds_cost.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from vf_envs._io import atomic_write  # noqa: E402
from vf_envs.curves import library  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("reports/figures/fig2_eds_cost.png"))
    parser.add_argument("--resolution", type=int, default=121, help="grid points along x of the margin map (odd keeps x = 0)")
    args = parser.parse_args(argv)
    if args.resolution < 10:
        parser.error("--resolution must be >= 10")

    curve = library.ellipse(a=0.2, b=0.1, center=(0.0, 0.0, 0.0))  # about the origin: the plot reads in its own frame
    s_all = np.linspace(0.0, curve.length, 600)
    mu = curve.position(s_all)
    s_i = curve.closest([0.2, 0.0, 0.0]).s  # tip of the major axis
    p_i, n_i, r_i = curve.position(s_i), curve.normal(s_i), float(curve.radius(s_i))
    centre = curve.osculating_center(s_i)
    fractions = (0.4, 0.8, 1.0)

    fig, (ax_c, ax_f, ax_h) = plt.subplots(1, 3, figsize=(15, 4.5))
    ax_c.plot(mu[:, 0], mu[:, 1], "k", label="μ(s)")
    th = np.linspace(0, 2 * np.pi, 200)
    ax_c.plot(centre[0] + r_i * np.cos(th), centre[1] + r_i * np.sin(th), "--", color="gray", label="osculating circle γ")
    window = np.abs(s_all - s_i) < 0.15
    for k, frac in enumerate(fractions, start=1):
        p = p_i + frac * r_i * n_i
        ax_c.plot(*p[:2], "o", label=f"p{k}: {frac:.0%} of r")
        cost = np.sum((mu - p) ** 2, axis=1)
        ax_f.plot(s_all[window] - s_i, 1e4 * cost[window], label=f"$c_{{p_{k}}}$")
    ax_c.set_aspect("equal")
    ax_c.set_title("curve, osculating circle at μ(s_i)")
    ax_c.legend(fontsize=8)
    ax_f.set_xlabel("s - s_i [m]")
    ax_f.set_ylabel("|p - μ(s)|² [cm²]")
    ax_f.set_title("cost of eq. 5 along s")
    ax_f.legend()

    xs = np.linspace(-0.3, 0.3, args.resolution)
    ys = np.linspace(-0.2, 0.2, 2 * max(5, args.resolution // 3) + 1)  # odd: y = 0 is on the grid
    margin = np.empty((ys.size, xs.size))
    ambiguous = []
    for i, y in enumerate(ys):
        for j, x in enumerate(xs):
            hit = curve.closest([x, y, 0.0])
            margin[i, j] = curve.eds_margin(hit.s, [x, y, 0.0])
            if hit.ambiguous:
                ambiguous.append((x, y))
    im = ax_h.pcolormesh(xs, ys, margin, cmap="viridis", vmin=0.0, shading="auto")
    ax_h.contour(xs, ys, margin, levels=[0.25, 0.5], colors="w", linewidths=0.5)
    ax_h.plot(mu[:, 0], mu[:, 1], "k", lw=1.5)
    evolute = curve.osculating_center(s_all)
    ax_h.plot(evolute[:, 0], evolute[:, 1], "--", color="w", lw=1, label="evolute")
    if ambiguous:
        amb = np.array(ambiguous)
        ax_h.plot(amb[:, 0], amb[:, 1], ".", color="orange", ms=3, label="ambiguous s*")
    ax_h.legend(fontsize=8, loc="upper right")
    ax_h.set_xlim(xs[0], xs[-1])
    ax_h.set_ylim(ys[0], ys[-1])
    ax_h.set_aspect("equal")
    ax_h.set_title("EDS margin h(s*(x), x); contours 0.25, 0.5")
    fig.colorbar(im, ax=ax_h, shrink=0.8)
    fig.tight_layout()
    with atomic_write(args.out, "wb") as fh:
        fig.savefig(fh, format="png", dpi=120)
    print(f"osculating radius at the tip {r_i * 100:.2f} cm; min margin on the grid {margin.min():.3f}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
