"""Where PPO training's time goes: env steps, the policy's forward pass, PPO updates, per vec-env layout.

Each variant trains a fresh operator for ``--steps`` env steps (summed over
its envs) with ``baselines.ppo.train`` and reads the timing it stores in
``config.json``: the rollouts (env steps and evaluations), the policy's
forward passes inside them, and the PPO updates. The variants run one after
the other in this process's session, so their ratios are comparable; the
absolute numbers depend on the machine's load.

    python scripts/bench_training.py --task target_following --steps 40000
    python scripts/bench_training.py --variants subproc:2,dummy:1 --config my.json
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from baselines.ppo import PPO_DEFAULTS, train
from vf_envs._io import atomic_write


def _variants(text: str) -> list[tuple[str, int]]:
    out = []
    for item in text.split(","):
        kind, _, n = item.strip().partition(":")
        if kind not in ("subproc", "dummy") or not n.isdigit() or int(n) < 1:
            raise argparse.ArgumentTypeError(f"a variant is subproc:N or dummy:N with N >= 1, got {item!r}")
        out.append((kind, int(n)))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="target_following")
    parser.add_argument("--updater", default="lqt", help="an updater, or a comma-separated list (env i runs the (i mod k)-th)")
    parser.add_argument("--steps", type=int, default=40_000, help="env steps per variant (default 40000)")
    parser.add_argument("--variants", type=_variants, default=_variants("dummy:1,subproc:2,dummy:2,subproc:4"),
                        help="comma-separated vec-env layouts, subproc:N or dummy:N (default dummy:1,subproc:2,"
                        "dummy:2,subproc:4)")  # fmt: skip
    parser.add_argument("--config", type=Path, default=None, help="JSON of PPO options (the PPO keys of vf-train "
                        "--config; the motor costs do not change the time)")  # fmt: skip
    parser.add_argument("--out", type=Path, default=Path("reports/bench_training.json"))
    args = parser.parse_args(argv)
    if args.steps < 1000:
        parser.error("--steps must be >= 1000 (a few rollouts)")
    config = json.loads(args.config.read_text()) if args.config else {}
    config = {"eval_freq": 10**9, **config}  # no evaluations: they would count as env time
    rows = []
    print(f"{'layout':12s} {'wall s':>7s} {'steps/s':>8s} {'env steps/s':>12s} {'forward steps/s':>16s} "
          f"{'update steps/s':>15s} {'env %':>6s} {'fwd %':>6s} {'upd %':>6s}")  # fmt: skip
    for kind, n in args.variants:
        n_steps = config.get("n_steps", PPO_DEFAULTS["n_steps"])
        cfg = {**config, "batch_size": min(config.get("batch_size", PPO_DEFAULTS["batch_size"]), n_steps * n)}
        with tempfile.TemporaryDirectory() as tmp:
            out = train(args.task, args.updater, args.steps, 0, Path(tmp) / "run", n_envs=n, config=cfg,
                        progress_bar=False, vec_env=kind)  # fmt: skip
            meta = json.loads((out / "config.json").read_text())
        t = meta["timing"]
        env_s = t["rollout_s"] - t["policy_forward_s"]
        total = env_s + t["policy_forward_s"] + t["update_s"]
        row = {"layout": f"{kind}:{n}", "wall_s": meta["wall_s"], "steps_per_s": meta["env_steps_per_s"], **t,
               "env_fraction": env_s / total, "forward_fraction": t["policy_forward_s"] / total,
               "update_fraction": t["update_s"] / total}  # fmt: skip
        rows.append(row)
        print(f"{row['layout']:12s} {row['wall_s']:7.1f} {row['steps_per_s']:8.0f} {t['rollout_env_steps_per_s']:12.0f} "
              f"{t['policy_forward_steps_per_s']:16.0f} {t['update_steps_per_s']:15.0f} "
              f"{100 * row['env_fraction']:6.1f} {100 * row['forward_fraction']:6.1f} "
              f"{100 * row['update_fraction']:6.1f}")  # fmt: skip
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(args.out) as fh:
        json.dump({"task": args.task, "updater": args.updater, "steps": args.steps, "config": config, "rows": rows},
                  fh, indent=1)  # fmt: skip
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
