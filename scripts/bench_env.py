"""Real-time factor of every environment id x updater, beside raw mj_step.

Both are measured in the same run, on one core, on the same compiled model
(raw: mj_step alone with the arm held by its bias torques; env: the full
loop of physics, F/T, phase updater, admittance, controller and hand at
1 kHz). "overhead" is (env time per tick - raw) / raw: the cost of the
controller, the updater and the hand relative to the physics.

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
from vf_envs._io import atomic_write  # noqa: E402
from vf_envs.envs.benchmark import raw_real_time_factor, real_time_factor  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("reports/bench_env.json"))
    parser.add_argument("--steps", type=int, default=250, help="agent steps per measurement (20 ms each)")
    parser.add_argument("--repeats", type=int, default=3, help="repetitions (medians are reported)")
    parser.add_argument("--updaters", default="gn,lqt,vm,gc")
    parser.add_argument("--cpu", type=int, default=0, help="pin to this core (-1: no pinning)")
    args = parser.parse_args(argv)
    if args.steps < 10 or args.repeats < 1:
        parser.error("--steps must be >= 10 and --repeats >= 1")
    if args.cpu >= 0 and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.cpu})
    rows = []
    for env_id in vf_envs.ENV_IDS:
        for updater in args.updaters.split(","):
            env = gym.make(env_id, updater=updater.strip()).unwrapped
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
    print("\ntargets: env >= 20x with GN; overhead (controller + updater) <= 2.0 x physics")
    with atomic_write(args.out) as fh:
        json.dump({"steps": args.steps, "repeats": args.repeats, "rows": rows}, fh, indent=2)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
