"""Kinesthetic teaching in simulation: how the paper obtains every fixture curve (Sec. II-A).

The Panda runs gravity compensation only (``updater="gc"``: no fixture, no
admittance) while an operator leads its handle along a shape, and the EE is
recorded at the physics rate (1 kHz). Two operators:

* :func:`record_demonstration` -- a scripted user of the simulated
  population (:mod:`baselines.profiles`, :class:`~baselines.scripted.TeachingOperator`)
  leads the handle after a point that moves along an exact library shape
  as a person demonstrates it (:class:`vf_envs.envs.tasks.TeachingTask`:
  smooth start and stop, uneven speed, a pause), with the user's tremor,
  signal-dependent noise, visuo-motor delay and drift; the recording
  therefore deviates from the shape as a real demonstration does.
* :func:`record_interactive` -- a person, through the MuJoCo viewer's mouse
  perturbation (needs a display).

:func:`teach` adds the spatial sampling (eq. 1) and the fit. ``vf-demo`` is
the command line; ``vf-demo --ship`` regenerates the demonstrated curves
shipped in ``vf_envs/curves/data`` with the settings in :data:`SHIPPED`.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from baselines._common import OneLineParser
from baselines.profiles import sample_population
from baselines.scripted import TeachingOperator
from vf_envs import VFError, VFWarning
from vf_envs.curves import Curve, Demonstration, library, load_demonstration
from vf_envs.envs.tasks import TeachingTask
from vf_envs.envs.vf_env import VirtualFixtureEnv

__all__ = ["SHIPPED", "ShippedDemonstration", "main", "record_demonstration", "record_interactive", "teach"]


@dataclass(frozen=True)
class ShippedDemonstration:
    """Settings of one shipped demonstrated curve (``vf-demo --ship``).

    Attributes:
        name: the curve's name in :data:`vf_envs.curves.library.DEMONSTRATED`.
        shape: the exact library shape demonstrated.
        user, population_seed, seed, mean_speed, pause: as in
            :func:`record_demonstration`.
        spacing: Δ [m].
        fit: options of :meth:`Curve.from_demonstration` (default: GCV).
    """

    name: str
    shape: str
    user: int = 0
    population_seed: int = 0
    seed: int = 0
    mean_speed: float = 0.03
    pause: float = 1.0
    spacing: float = 0.005
    fit: tuple[tuple[str, Any], ...] = ()


#: [m] how far from the shape's end a demonstration may end (after the rest at the end): beyond it the
#: simulated hand fell behind its target (too fast a mean_speed) and demonstrated part of the shape only.
COVERAGE_TOLERANCE = 0.03

#: The demonstrated curves of :data:`vf_envs.curves.library.DEMONSTRATED`.
#: The user's hand leaves a smooth millimetre wobble at centimetre scale in
#: the recording, which GCV rightly keeps as signal (κ from 0.8 to 54 1/m on
#: the 10 cm arc). The shipped fixtures are the curves the user meant: the
#: arc in the paper's global Bernstein basis at its smallest size (6), the
#: path in quintic B-splines with ~2 cm knots (200 functions), which keep its
#: 3-4 cm turns; docs/design.md §2 has the measurements.
SHIPPED = (
    # strict=False: the shipped files keep their documented |μ'| errors (docs/design.md §2: the path's 5.2 % in its
    # last millimetres), and they were fitted before the end handling and the acceptance check of §2 existed.
    ShippedDemonstration("demonstrated_arc", "arc", fit=(("basis", "bernstein"), ("n_basis", 6), ("strict", False))),
    ShippedDemonstration("demonstrated_monitor_path", "monitor_path",
                         fit=(("basis", "bspline"), ("n_basis", 200), ("strict", False))),
)


def record_demonstration(
    shape: str | Curve = "arc",
    *,
    user: int = 0,
    population_seed: int = 0,
    hand: str = "dominant",
    seed: int = 0,
    mean_speed: float = 0.03,
    pause: float = 1.0,
    ripple: float = 0.03,
    settle: float = 0.0,
    progress: bool = False,
) -> Demonstration:
    """A scripted user leads the gravity-compensated Panda along ``shape``; the EE path at 1 kHz.

    Args:
        shape: the curve to demonstrate (a :class:`Curve` or a curve name).
        user: index of the user in ``sample_population(population_seed)``.
        population_seed: seed of the simulated population.
        hand: "dominant", "non_dominant", "left" or "right".
        seed: seed of the run (sensor noise, tremor, the user's own noise).
        mean_speed: average speed of the demonstration while moving [m/s].
        pause: a stop after a third of the way [s].
        ripple: speed ripple of the time law (:class:`TeachingTask`).
        settle: seconds recorded after the point reached the end (0: the
            recording stops as it arrives; a longer one records the robot
            overshooting the end and coming back, a hook at the curve's end).
        progress: show a progress bar.

    Raises:
        VFError: bad arguments, or the simulation fails (the failure named).
    """
    curve = library.resolve_curve(shape)
    users = sample_population(population_seed)
    if isinstance(user, bool) or not isinstance(user, int) or not 0 <= user < len(users):
        raise VFError(f"user must be an index in 0..{len(users) - 1}, got {user!r}")
    profile = users[user].profile(hand)
    task = TeachingTask(mean_speed=mean_speed, pause=pause, ripple=ripple, settle=settle)
    env = VirtualFixtureEnv(task, updater="gc", curve=curve, operator_profile=profile.arm, record=True)
    operator = TeachingOperator.for_env(env, profile, seed=seed)
    obs, _ = env.reset(seed=seed)
    n_steps = math.ceil(task.total_time(curve) / env.agent_dt)
    steps = range(n_steps)
    if progress:
        from tqdm import tqdm

        steps = tqdm(steps, desc="teaching", unit="step")
    for _ in steps:
        obs, _, terminated, _, info = env.step(operator.predict(obs)[0])
        if terminated:
            raise VFError(f"the demonstration failed after {info['time']:.2f} s: {info['failure']}")
    rec = env.recording()
    covered = float(np.linalg.norm(rec["x"][-1] - curve.position(curve.length)))
    if covered > COVERAGE_TOLERANCE:  # the hand fell behind the target: a demonstration of part of the shape
        raise VFError(f"the demonstration ends {100 * covered:.1f} cm from the end of the shape (more than "
                      f"{100 * COVERAGE_TOLERANCE:g} cm): the simulated hand could not keep up at mean_speed="
                      f"{mean_speed} m/s; demonstrate it slower")  # fmt: skip
    name = shape if isinstance(shape, str) else (curve.source or "curve")
    source = (f"vf-demo shape={name} user={user} population_seed={population_seed} hand={hand} seed={seed} "
              f"mean_speed={mean_speed} pause={pause}")  # fmt: skip
    return Demonstration(rec["x"], rec["time"], source)


def record_interactive(shape: str | Curve = "arc", duration: float = 60.0) -> Demonstration:
    """A person leads the handle in the MuJoCo viewer (Ctrl + right-drag on the handle); EE path at 1 kHz.

    The robot runs gravity compensation only and starts at the beginning of
    ``shape``, which the scene draws as its guide line; follow it as you
    would on the real robot. The session ends after ``duration`` seconds or
    when the viewer is closed. Needs a display (``mujoco.viewer``).
    """
    import mujoco

    from vf_envs.sim.robot import PandaSim

    curve = library.resolve_curve(shape)
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise VFError(f"duration must be a finite number of seconds > 0, got {duration!r}")
    try:
        import mujoco.viewer
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise VFError(f"the MuJoCo viewer is not available ({exc})") from exc
    # Without a display GLFW ends the process from C (MuJoCo 4.1), so check before launching.
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise VFError("the interactive demonstration needs a display (DISPLAY or WAYLAND_DISPLAY is not set)")
    if os.environ.get("MUJOCO_GL", "glfw") not in ("glfw", ""):
        raise VFError(f"the interactive demonstration needs MUJOCO_GL=glfw (a window), not {os.environ['MUJOCO_GL']!r}")
    sim = PandaSim(curve)
    sim.reset(sim.configuration_at(curve.position(0.0))[0])
    points, times = [], []
    m, d = sim.model, sim.data
    try:
        viewer = mujoco.viewer.launch_passive(m, d)
    except Exception as exc:  # no GL context
        raise VFError(f"the interactive demonstration could not open the viewer: {exc}") from exc
    with viewer:
        start = time.perf_counter()
        while viewer.is_running() and d.time < duration:
            mujoco.mj_step1(m, d)
            d.ctrl[:] = np.clip(sim.robot_bias(), -sim.torque_limits, sim.torque_limits)
            mujoco.mj_step2(m, d)
            points.append(sim.ee_position())
            times.append(d.time)
            viewer.sync()
            lag = d.time - (time.perf_counter() - start)
            if lag > 0:
                time.sleep(lag)
    if len(points) < 2:
        raise VFError("the viewer was closed before anything was recorded")
    return Demonstration(np.asarray(points), np.asarray(times), f"vf-demo --interactive shape={shape}")


def teach(shape: str | Curve = "arc", spacing: float = 0.005, **options: Any) -> tuple[Demonstration, Curve]:
    """:func:`record_demonstration`, then spatial sampling and the fit: (demonstration, curve)."""
    demo = record_demonstration(shape, **options)
    return demo, Curve.from_demonstration(demo, spacing)


# ---------------------------------------------------------------- command line
def _parser() -> OneLineParser:
    p = OneLineParser(
        prog="vf-demo",
        description="Kinesthetic teaching in simulation: a simulated user (or you, in the viewer) leads the "
        "gravity-compensated Panda along a shape; writes the demonstration (1 kHz EE path) and the fitted curve.",
    )
    p.add_argument("--shape", default="arc", help=f"curve to demonstrate: {', '.join(library.CURVES)} (default arc)")
    p.add_argument("--out", type=Path, default=Path("demos"), help="output directory (default demos/)")
    p.add_argument("--name", default=None, help="file stem (default: the shape)")
    p.add_argument("--format", default="npz", choices=("npz", "csv"), help="demonstration file format (default npz)")
    p.add_argument("--user", type=int, default=0, help="user of the simulated population (default 0)")
    p.add_argument("--population-seed", type=int, default=0, help="seed of the population (default 0)")
    p.add_argument("--hand", default="dominant", choices=("dominant", "non_dominant", "left", "right"))
    p.add_argument("--seed", type=int, default=0, help="seed of the run (default 0)")
    p.add_argument("--speed", type=float, default=0.03, help="mean speed while moving [m/s] (default 0.03)")
    p.add_argument("--pause", type=float, default=1.0, help="a pause after a third of the way [s] (default 1)")
    p.add_argument("--spacing", type=float, default=0.005, help="spatial-sampling spacing Δ [m] (default 0.005)")
    p.add_argument("--interactive", action="store_true", help="demonstrate yourself in the MuJoCo viewer")
    p.add_argument("--duration", type=float, default=60.0, help="length of an interactive session [s]")
    p.add_argument("--ship", action="store_true",
                   help="regenerate the demonstrated curves shipped in vf_envs/curves/data (other options ignored)")  # fmt: skip
    p.add_argument("--recording", type=Path, default=None,
                   help="fit a recording of your own robot instead (CSV, .npy/.npz, MATLAB .mat, ROS 2 bag; see "
                   "docs/guides/demonstration.md): writes its curve and a plot of the fit, no simulation")  # fmt: skip
    p.add_argument("--field", default=None, help="with --recording: the entry or struct field holding the positions "
                   "or poses (e.g. pos, O_T_EE, symbol_data.pos)")  # fmt: skip
    p.add_argument("--index", type=int, default=None, help="with --recording: which recording of a .mat struct array "
                   "(0-based)")  # fmt: skip
    p.add_argument("--no-strict", action="store_true", help="keep a fit whose |μ'| or length is out of tolerance, with "
                   "a warning, instead of refusing it")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def plot_fit(demo: Demonstration, curve: Curve, path: Path) -> None:
    """The recording and its fitted curve (the two axes that move most), and |μ'(s)| along the curve, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from vf_envs._io import atomic_write

    axes = np.argsort(np.ptp(demo.points, axis=0))[::-1][:2]
    s = np.linspace(0.0, curve.length, 4001)
    mu = curve.position(s)
    speed = np.linalg.norm(curve.d1(s), axis=1)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.5), width_ratios=(1, 1.2))
    ax.plot(demo.points[:, axes[0]], demo.points[:, axes[1]], ".", color="0.65", ms=1.5, label="recording")
    ax.plot(mu[:, axes[0]], mu[:, axes[1]], "-", color="C3", lw=1.2, label="μ(s)")
    ax.plot(*mu[0, axes], "o", color="C2", label="s = 0")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"{'xyz'[axes[0]]} [m]")
    ax.set_ylabel(f"{'xyz'[axes[1]]} [m]")
    ax.legend(loc="best", fontsize=8)
    bx.plot(s, speed - 1.0, color="C0")
    bx.axhline(0.0, color="0.5", lw=0.8)
    bx.set_xlabel("s [m]")
    bx.set_ylabel("|μ'(s)| - 1")
    report = curve.fit_report
    fig.suptitle(f"{Path(demo.source).name}: L = {curve.length:.4f} m, {report.basis} N = {report.final_n_basis}, "
                 f"residual max {1e3 * report.residual_max:.2f} mm", fontsize=10)  # fmt: skip
    fig.tight_layout()
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=110)
    plt.close(fig)


def _fit(demo: Demonstration, args: argparse.Namespace) -> Curve:
    """The demonstration's curve under ``--spacing`` and ``--no-strict``; a kept fit's warning on stderr."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", VFWarning)
        try:
            curve = Curve.from_demonstration(demo, args.spacing, strict=not args.no_strict)
        except VFError as exc:  # the library's keyword, as this command spells it
            raise VFError(str(exc).replace("strict=False", "--no-strict")) from None
    for w in caught:
        print(f"vf-demo: warning: {w.message}", file=sys.stderr)
    return curve


def _fit_recording(args: argparse.Namespace, stem: str) -> int:
    """``--recording``: load a robot's own recording, fit it, write the curve and the plot."""
    demo = load_demonstration(args.recording, field=args.field, index=args.index)
    curve = _fit(demo, args)
    curve_path = args.out / f"{stem}_curve.npz"
    plot_path = args.out / f"{stem}_fit.png"
    curve.save(curve_path)
    plot_fit(demo, curve, plot_path)
    print(f"recording: {len(demo)} points from {demo.source}" + (f" ({demo.layout})" if demo.layout else ""))
    print(f"curve: {_summary(curve)} -> {curve_path}")
    print(f"plot of the fit -> {plot_path}")
    print(f"use it: gym.make('vf_envs/TargetFollowing-v1', curve={str(curve_path)!r})")
    return 0


def _summary(curve: Curve) -> str:
    return f"L = {curve.length:.4f} m; {curve.fit_report}"


def _ship(progress: bool) -> int:
    from importlib import resources

    data_dir = Path(str(resources.files("vf_envs.curves.data")))
    for item in SHIPPED:
        demo = record_demonstration(item.shape, user=item.user, population_seed=item.population_seed, seed=item.seed,
                                    mean_speed=item.mean_speed, pause=item.pause, progress=progress)  # fmt: skip
        curve = Curve.from_demonstration(demo, item.spacing, **dict(item.fit))
        curve.save(data_dir / f"{item.name}.npz")
        print(f"{item.name}: {_summary(curve)} -> {data_dir / (item.name + '.npz')}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``vf-demo`` console script."""
    args = _parser().parse_args(argv)
    try:
        if args.ship:
            return _ship(not args.no_progress)
        stem = args.name or Path(str(args.recording if args.recording is not None else args.shape)).stem
        if stem in ("", ".", "..") or Path(stem).name != stem or "/" in stem or "\\" in stem:
            raise VFError(f"--name must be a file stem inside --out (no directory), got {stem!r}")
        if args.recording is None and (args.field is not None or args.index is not None):
            raise VFError("--field and --index apply to --recording")
        if args.recording is not None:
            if args.interactive:
                raise VFError("--recording fits a file; --interactive records a new demonstration: pass one of them")
            return _fit_recording(args, stem)
        if args.interactive:
            demo = record_interactive(args.shape, args.duration)
        else:
            demo = record_demonstration(args.shape, user=args.user, population_seed=args.population_seed,
                                        hand=args.hand, seed=args.seed, mean_speed=args.speed, pause=args.pause,
                                        progress=not args.no_progress)  # fmt: skip
        curve = _fit(demo, args)
        demo_path = args.out / f"{stem}_demonstration.{args.format}"
        curve_path = args.out / f"{stem}_curve.npz"
        demo.save(demo_path)
        curve.save(curve_path)
    except (VFError, OSError) as exc:
        print(f"vf-demo: {exc}", file=sys.stderr)
        return 2
    print(f"demonstration: {len(demo)} points over {demo.times[-1] - demo.times[0]:.1f} s -> {demo_path}")
    print(f"curve: {_summary(curve)} -> {curve_path}")
    print(f"use it: gym.make('vf_envs/CenterReaching-v1', curve={str(curve_path)!r})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
