"""Fit the measurement model to a real Panda's recordings, and draw the fit beside the model's own statistics.

The recordings: the Panda Co-Manipulation Dataset (AutoLabModena, MIT licence;
github.com/AutoLabModena/Panda-Co-Manipulation-Dataset, its
``Panda_CoManipulation_Data`` folder: ``symbol_data.mat`` files). Per window of
0.2 s: the position noise above 55 Hz per axis against that axis's RMS speed;
the floor at rest and the sampling jitter (vf_envs.sim.noise_fit). The model
is simulated on a guided target-following run without a fixture (the robot
moved by a scripted user's hand, as the dataset's robot by a person's), with
and without its jitter, and its windows measured the same way.

    python scripts/fit_sensor_noise.py --data PATH/Panda_CoManipulation_Data --out docs/img
    python scripts/fit_sensor_noise.py --synthetic --seconds 5 --out /tmp/noise     # no dataset: a check of the fit
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from vf_envs import VFError
from vf_envs._io import atomic_write
from vf_envs.metrics import moving_average
from vf_envs.sim.noise_fit import fit, load_recordings, window_stats
from vf_envs.sim.sensors import SensorNoise

#: Speed bins of the figure and the table [m/s] (per axis, RMS over a window).
BINS = (0.0, 0.005, 0.01, 0.02, 0.04, 0.08, 0.2)


def _synthetic(seconds: float, seed: int = 0) -> list[np.ndarray]:
    """Three hand-drawn figures sampled with a 0.22 ms jitter and 2 µm of noise: what the fit must recover."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(3):
        t = np.arange(0.0, seconds, 0.001)
        jittered = t + rng.uniform(-0.5, 0.5, len(t)) * math.sqrt(12.0) * 2.2e-4
        phase = 0.6 * jittered + 0.4 * np.sin(0.5 * jittered + k)
        path = np.c_[0.1 * np.cos(phase), 0.06 * np.sin(2 * phase), np.zeros_like(phase)]
        out.append(path + rng.normal(0.0, 2e-6, path.shape))
    return out


def _simulated(noise: SensorNoise, seconds: float, users: int) -> list[np.ndarray]:
    """The recorded x of guided runs without a fixture (GC), under ``noise``."""
    import gymnasium as gym

    import vf_envs  # noqa: F401
    from baselines.profiles import sample_population
    from baselines.scripted import make_scripted_operator

    out = []
    for user in sample_population(0)[:users]:
        profile = user.profile("dominant")
        env = gym.make("vf_envs/TargetFollowing-v1", updater="gc", operator_profile=profile.arm, record=True,
                       sensor_noise=noise)  # fmt: skip
        operator = make_scripted_operator("target_following", profile)
        obs, _ = env.reset(seed=user.user_id)
        for _ in range(round(seconds / 0.02)):
            obs, _, terminated, _, _ = env.step(operator.predict(obs, deterministic=True)[0])
            if terminated:
                break
        out.append(env.unwrapped.recording()["x"])
    return out


def _roughness(recordings: list[np.ndarray], dt: float = 0.001) -> list[float]:
    """Mean ‖ẍ‖² per sample after eq. 21's w = 20 moving average [m²/s⁴]: what DSJ(ẍ) sums, per recording."""
    return [float(np.mean(np.sum((np.diff(moving_average(x, 20), n=2, axis=0) / dt**2) ** 2, axis=1)))
            for x in recordings]  # fmt: skip


def _binned(stats) -> tuple[list[float], list[float]]:
    """(median speed [cm/s], median noise [µm]) per speed bin, every axis pooled; NaN for an empty bin."""
    speed, noise = stats.speed.ravel(), stats.noise.ravel()
    out = ([], [])
    for a, b in zip(BINS[:-1], BINS[1:]):
        inside = (speed >= a) & (speed < b)
        out[0].append(float(np.median(speed[inside]) * 100) if inside.any() else math.nan)
        out[1].append(float(np.median(noise[inside]) * 1e6) if inside.any() else math.nan)
    return out


def _figure(path: Path, data, result, models: dict[str, list[float]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 4.6), layout="constrained")
    ax = fig.subplots()
    for axis, marker in zip(range(3), "o^s"):
        ax.plot(100 * data.speed[:, axis], 1e6 * data.noise[:, axis], marker, ms=3, alpha=0.35,
                label=f"recordings, {'xyz'[axis]} axis (0.2 s windows)")  # fmt: skip
    v = np.linspace(0.0, BINS[-1], 200)
    floor = float(np.mean(result.floor))
    ax.plot(100 * v, 1e6 * np.sqrt(floor**2 + (result.jitter * v) ** 2), "k-", lw=2,
            label=f"fit: {1e6 * floor:.1f} µm at rest, jitter {1e3 * result.jitter:.2f} ms")  # fmt: skip
    for (name, (speeds, values)), style in zip(models.items(), ("C3--", "C2-.")):
        ax.plot(speeds, values, style, marker="D", lw=1.5, label=f"the model, {name} (medians of speed bins)")
    ax.set_xlabel("RMS speed of the axis over the window [cm/s]")
    ax.set_ylabel("position noise above 55 Hz, RMS [µm]")
    ax.set_title("A real Panda's position noise against the measurement model", loc="left", fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=110)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", type=Path, default=None, help="the dataset's Panda_CoManipulation_Data folder")
    parser.add_argument("--synthetic", action="store_true", help="fit synthetic recordings instead (no dataset)")
    parser.add_argument("--seconds", type=float, default=40.0, help="length of each simulated (and synthetic) run [s]")
    parser.add_argument("--users", type=int, default=3, help="simulated users")
    parser.add_argument("--out", type=Path, default=Path("docs/img"), help="directory of sensor_noise.png/.json")
    args = parser.parse_args(argv)
    try:
        if (args.data is None) == (not args.synthetic):
            raise VFError("give --data PATH or --synthetic")
        if not 2.0 <= args.seconds <= 600.0 or not 1 <= args.users <= 10:
            raise VFError("--seconds must be in 2-600 and --users in 1-10")
        recordings = _synthetic(args.seconds) if args.synthetic else load_recordings(args.data)
        result = fit(recordings)
        data = window_stats(recordings)
        simulated = {name: _simulated(noise, args.seconds, args.users)
                     for name, noise in (("encoders only", SensorNoise.encoders()),
                                         ("with the fitted jitter", SensorNoise(timing_jitter=result.jitter)),
                                         ("exact", SensorNoise.off()))}  # fmt: skip
        models = {name: _binned(window_stats(runs)) for name, runs in simulated.items() if name != "exact"}
    except VFError as exc:
        print(f"fit_sensor_noise: error: {exc}", file=sys.stderr)
        return 2
    print(f"{len(recordings)} recordings, {result.n_windows} windows, {result.n_moving} moving samples")
    print(f"floor at rest: {', '.join(f'{1e6 * f:.2f}' for f in result.floor)} µm (x, y, z)")
    slopes = ", ".join(f"{1e3 * s:.3f}" for s in result.jitter_from_slope)
    print(f"sampling jitter: {1e3 * result.jitter:.3f} ms (time shifts); slope {slopes} ms; "
          f"x-y shift correlation {result.shift_correlation:.2f}")  # fmt: skip
    print("| RMS speed [cm/s] | recordings [µm] | " + " | ".join(f"model, {n} [µm]" for n in models) + " |")
    print("|---|---|" + "---|" * len(models))
    measured = _binned(data)
    for k, (a, b) in enumerate(zip(BINS[:-1], BINS[1:])):
        cells = " | ".join(f"{v[1][k]:.2f} (at {v[0][k]:.2g})" for v in models.values())
        print(f"| {100 * a:g}-{100 * b:g} | {measured[1][k]:.2f} (at {measured[0][k]:.2g}) | {cells} |")
    rough = {"recordings": _roughness(recordings), **{f"model, {n}": _roughness(r) for n, r in simulated.items()}}
    print("mean ‖ẍ‖² per sample after eq. 21's moving average [m²/s⁴], per recording or run: "
          + "; ".join(f"{n} {', '.join(f'{v:.3g}' for v in vals)}" for n, vals in rough.items()))
    args.out.mkdir(parents=True, exist_ok=True)
    _figure(args.out / "sensor_noise.png", data, result, models)
    summary = {"floor_m": result.floor.tolist(), "jitter_s": result.jitter,
               "jitter_from_slope_s": result.jitter_from_slope.tolist(), "shift_correlation": result.shift_correlation,
               "bins_m_s": list(BINS), "recordings": measured, "models": models, "roughness_m2_s4": rough}  # fmt: skip
    with atomic_write(args.out / "sensor_noise.json") as fh:
        json.dump(summary, fh, indent=1, allow_nan=True)
    print(f"wrote {args.out / 'sensor_noise.png'} and sensor_noise.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
