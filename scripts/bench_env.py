"""Real-time factor of every environment id x updater, beside raw mj_step, and where a tick's time goes.

Both are measured in the same run, interleaved, on one core, on the same
compiled model (raw: mj_step alone, called from Python, the arm held by its
bias torques; env: the full loop of physics, measurement, F/T, phase updater,
admittance, controller and hand at 1 kHz). "overhead" is (env time per tick -
raw) / raw: the cost of everything but the physics relative to the physics.
The profile table splits one tick: the bare physics from compiled code
(mj_step1 + mj_step2), the EE Jacobians, and what each updater's env tick adds.
Exits with status 1 if an overhead target (:data:`OVERHEAD_TARGETS`) is missed.

    python scripts/bench_env.py --out reports/bench_env.json
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import vf_envs  # noqa: E402, F401  (registers the ids)
from baselines.profiles import sample_population  # noqa: E402
from baselines.scripted import make_scripted_operator  # noqa: E402
from vf_envs._io import atomic_write  # noqa: E402
from vf_envs.envs.benchmark import physics_tick_cost, raw_real_time_factor, real_time_factor  # noqa: E402
from vf_envs.phase import available_updaters  # noqa: E402

#: The largest overhead (env time per tick - raw) / raw allowed, per updater (others: not checked).
OVERHEAD_TARGETS = {"gn": 1.0, "vm": 1.0, "gc": 1.0, "lqt": 1.5}


def _profile(env_id: str, args: argparse.Namespace) -> dict[str, float]:
    """Median µs per tick: bare physics, + Jacobians, and each updater's whole env tick."""
    ticks = round(args.steps * 0.02 / 0.001)
    out: dict[str, list[float]] = {}
    envs = {u: gym.make(env_id, updater=u).unwrapped for u in ("gc", "gn", "vm", "lqt")}
    for env in envs.values():
        real_time_factor(env, 20)
    for _ in range(args.repeats):
        base = envs["gc"]
        base.reset(seed=0)
        out.setdefault("physics: mj_step1 + mj_step2 (compiled loop)", []).append(physics_tick_cost(base, ticks, False))
        out.setdefault("+ EE Jacobians (mj_jacSite, mj_solveM)", []).append(physics_tick_cost(base, ticks, True))
        out.setdefault("raw mj_step called from Python", []).append(1.0 / raw_real_time_factor(base, ticks) * 0.001)
        for u, env in envs.items():
            out.setdefault(f"env tick, {u}", []).append(0.001 / real_time_factor(env, args.steps))
        # The LQT's cost follows its Gauss-Newton iterations, so also with a scripted user instead of the push.
        operator = make_scripted_operator("target_following", sample_population(0)[0].dominant, seed=1)
        out.setdefault("env tick, lqt, scripted user 0", []).append(
            0.001 / real_time_factor(envs["lqt"], args.steps, operator=operator))
    for env in envs.values():
        env.close()
    return {name: 1e6 * float(np.median(v)) for name, v in out.items()}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("reports/bench_env.json"))
    parser.add_argument("--steps", type=int, default=250, help="agent steps per measurement (20 ms each)")
    parser.add_argument("--repeats", type=int, default=3, help="repetitions (medians are reported)")
    parser.add_argument("--updaters", default="gn,lqt,vm,gc", help="comma-separated names (default gn,lqt,vm,gc)")
    parser.add_argument("--cpu", type=int, default=0, help="pin to this core (-1: no pinning)")
    args = parser.parse_args(argv)
    if args.steps < 10 or args.repeats < 1:
        parser.error("--steps must be >= 10 and --repeats >= 1")
    updaters = [u.strip() for u in args.updaters.split(",") if u.strip()]
    unknown = sorted(set(updaters) - set(available_updaters()))
    if not updaters or unknown:
        parser.error(f"--updaters: {'unknown ' + ', '.join(unknown) if unknown else 'none given'}; "
                     f"available: {', '.join(available_updaters())}")  # fmt: skip
    if args.cpu >= 0 and hasattr(os, "sched_setaffinity"):
        try:
            os.sched_setaffinity(0, {args.cpu})
        except OSError as exc:
            parser.error(f"--cpu {args.cpu}: {exc.strerror} (cores {sorted(os.sched_getaffinity(0))}; -1: no pinning)")
    rows = []
    for env_id in vf_envs.ENV_IDS:
        for updater in updaters:
            env = gym.make(env_id, updater=updater).unwrapped
            real_time_factor(env, 20)  # warm-up (compilation, caches)
            env_rtf, raw_rtf = [], []
            for _ in range(args.repeats):  # interleaved, so machine noise hits both alike
                env_rtf.append(real_time_factor(env, args.steps))
                raw_rtf.append(raw_real_time_factor(env, round(args.steps * env.agent_dt / env.physics_dt)))
            e, r = float(np.median(env_rtf)), float(np.median(raw_rtf))
            rows.append({"id": env_id, "updater": updater, "env_rtf": e, "raw_rtf": r, "overhead": r / e - 1.0})
            print(f"{env_id:28s} {updater:4s} env {e:6.1f}x  raw {r:6.1f}x  overhead {r / e - 1:.2f}", file=sys.stderr)
            env.close()
    print("| id | updater | env real-time factor | raw mj_step factor | overhead / physics |\n|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['id']} | {r['updater']} | {r['env_rtf']:.1f}x | {r['raw_rtf']:.1f}x | {r['overhead']:.2f} |")
    print("\ntargets: overhead <= " + ", ".join(f"{u.upper()} {t:g}" for u, t in OVERHEAD_TARGETS.items()) + " x physics")
    missed = [f"{r['id']} {r['updater']}: overhead {r['overhead']:.2f} > {OVERHEAD_TARGETS[r['updater']]:g}"
              for r in rows if r["updater"] in OVERHEAD_TARGETS and r["overhead"] > OVERHEAD_TARGETS[r["updater"]]]
    profile = _profile(vf_envs.ENV_IDS[1], args)
    print("\n| part of one tick (target following) | µs per tick, median |\n|---|---|")
    for name, us in profile.items():
        print(f"| {name} | {us:.2f} |")
    with atomic_write(args.out) as fh:
        json.dump({"steps": args.steps, "repeats": args.repeats, "rows": rows, "profile_us": profile}, fh, indent=2)
    print(f"wrote {args.out}")
    for miss in missed:
        print(f"MISSED {miss}", file=sys.stderr)
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
