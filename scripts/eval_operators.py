"""How human-like are the shipped PPO operators? Their statistics over the scripted users', on users never trained on.

For each seed, runs ``vf-report --operator both`` (the same protocol,
users and updaters for the scripted and the learned operators; a seed's
users are ``sample_population(seed)``, which training never draws from,
``baselines.ppo.HumanLoop``) and prints the ratios learned / scripted of
``baselines.experiments.calibration.CALIBRATION_TARGETS``: tracking error,
DSJ(ẍ) in both forms and mean ‖F‖ in target following, the reach rate in
center reaching, with their target ranges. Re-running resumes the sweeps.

    python scripts/eval_operators.py                      # quick protocol, seed 0
    python scripts/eval_operators.py --seeds 0,1,2 --record
    python scripts/eval_operators.py --policy target_following=runs/tf --record   # a policy of your own

``--record`` writes the ratios into the ``config.json`` of each policy
evaluated (``calibration``): the shipped ones, or those given with
``--policy``. That key does not enter the policy's digest
(``baselines.ppo.policy_digest``), so the recorded runs stay valid.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

from baselines.experiments import cli
from baselines.experiments.calibration import CALIBRATION_TARGETS, bin_by_stiffness, ratios_with_stiffness
from baselines.ppo import SHIPPED_POLICIES, policy_digest, shipped_policy_dir
from vf_envs import VFError
from vf_envs._io import atomic_write, json_safe
from vf_envs.envs.tasks import make_task


def _seeds(text: str) -> list[int]:
    try:
        seeds = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"seeds are comma-separated integers, got {text!r}") from None
    if not seeds or min(seeds) < 0:
        raise argparse.ArgumentTypeError(f"give one or more seeds >= 0, got {text!r}")
    return seeds


def _bin(low: float, high: float) -> str:
    return f"< {high:.0f}" if low <= 0 else (f">= {low:.0f}" if math.isinf(high) else f"{low:.0f}-{high:.0f}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=_seeds, default=[0], help="report seeds, comma-separated (default 0)")
    parser.add_argument("--protocol", default="quick", choices=("quick", "paper"))
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    parser.add_argument("--out", type=Path, default=Path("reports/eval_operators"))
    parser.add_argument("--tasks", default=",".join(SHIPPED_POLICIES),
                        help=f"comma-separated tasks to evaluate (default {','.join(SHIPPED_POLICIES)})")
    parser.add_argument("--users", type=int, default=None, help="only the first N users per task (a smaller check)")
    parser.add_argument("--duration", type=float, default=None, help="override every run's duration [s]")
    cli.add_policy_argument(parser)
    parser.add_argument("--record", action="store_true",
                        help="write the measured ratios into each evaluated policy's config.json (calibration): the "
                        "shipped ones, or those of --policy")  # fmt: skip
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    if args.workers is not None and args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    try:
        policies = cli.parse_policies(args.policies, "both")
    except VFError as exc:
        parser.error(str(exc))
    tasks = tuple(dict.fromkeys(t.strip() for t in args.tasks.split(",") if t.strip()))
    if not tasks or set(tasks) - set(SHIPPED_POLICIES):
        parser.error(f"--tasks: choose from {', '.join(SHIPPED_POLICIES)}, got {args.tasks!r}")
    unknown = sorted(set(policies) - set(tasks))
    if unknown:
        parser.error(f"--policy: the evaluation runs {', '.join(tasks)}, not {', '.join(unknown)}")
    per_seed: dict[int, list[dict]] = {}
    sweep_rows: dict[int, list[dict]] = {}
    evaluated: dict[str, dict] = {}  # {task: {"directory", "digest"}} of the policies the sweeps ran
    for seed in args.seeds:
        out = args.out / f"seed_{seed}"
        report_args = ["--operator", "both", "--protocol", args.protocol, "--seed", str(seed), "--out", str(out),
                       "--no-figures"] + (["--workers", str(args.workers)] if args.workers is not None else []) + (
                       ["--no-progress"] if args.no_progress else []) + [
                       f"--policy={task}={directory}" for task, directory in policies.items()] + [
                       "--tasks", ",".join(tasks)] + (["--users", str(args.users)] if args.users is not None else []) + (
                       ["--duration", str(args.duration)] if args.duration is not None else [])  # fmt: skip
        status = cli.main(report_args)
        if status != 0:
            print(f"eval_operators: vf-report {' '.join(report_args)} failed (status {status})", file=sys.stderr)
            return status
        summary = json.loads((out / "summary.json").read_text())
        per_seed[seed] = summary.get("calibration", [])
        for task, used in summary.get("policies", {}).items():
            if evaluated.setdefault(task, used) != used:  # a policy changed between two seeds' sweeps
                print(f"eval_operators: the {task} policy changed during the evaluation (digest "
                      f"{evaluated[task]['digest'][:12]}, then {used['digest'][:12]}); run it again", file=sys.stderr)
                return 1
        with open(out / "results.csv", newline="", encoding="utf-8") as fh:  # this sweep's rows only
            sweep_rows[seed] = [r for r in csv.DictReader(fh) if make_task(r["task"]).moving_target]
    print(f"\nLearned / scripted, protocol {args.protocol}, seeds {','.join(map(str, args.seeds))}:")
    print(f"{'statistic':28s} {'updater':7s} " + " ".join(f"{'seed ' + str(s):>8s}" for s in args.seeds)
          + f" {'target':>11s}  within")  # fmt: skip
    table = []
    rows: dict[tuple[str, str, str], dict] = {}  # every (task, statistic, updater) of any seed, in first-seen order
    for seed in args.seeds:
        for r in per_seed[seed]:
            rows.setdefault((r["task"], r["statistic"], r["updater"]), r)
    for key, row in rows.items():
        ratios = []
        for seed in args.seeds:
            match = [r for r in per_seed[seed] if (r["task"], r["statistic"], r["updater"]) == key]
            ratios.append(match[0]["ratio"] if match and match[0]["ratio"] is not None else math.nan)
        within = sum(row["low"] <= r <= row["high"] for r in ratios if math.isfinite(r))
        table.append({"task": row["task"], "statistic": row["statistic"], "label": row["label"],
                      "updater": row["updater"], "ratios": ratios, "low": row["low"], "high": row["high"],
                      "within": within, "seeds": len(ratios)})  # fmt: skip
        print(f"{row['label']:28s} {row['updater'].upper():7s} " + " ".join(f"{r:8.2f}" for r in ratios)
              + f" {row['low']:5.2f}-{row['high']:<5.2f}  {within}/{len(ratios)}")  # fmt: skip
    held = sum(t["within"] for t in table)
    total = sum(t["seeds"] for t in table)
    print(f"{held} of {total} ratios within their targets")
    pairs = [p for seed in args.seeds for p in ratios_with_stiffness(sweep_rows[seed], seed)]
    by_stiffness = bin_by_stiffness(pairs)
    if by_stiffness:
        print("\nMean ‖F‖, learned / scripted per run, by the user's arm stiffness (target following):")
        for fixture in (True, False):
            line = "  ".join(f"{_bin(e['low'], e['high'])} N/m: median {e['median']:.2f}, max {e['max']:.2f} "
                             f"({e['runs']} runs)" for e in by_stiffness if e["fixture"] is fixture)  # fmt: skip
            if line:
                print(f"  {'with a fixture' if fixture else 'GC (none)':15s} {line}")
    result = {"protocol": args.protocol, "seeds": args.seeds, "policies": evaluated,
              "targets": [t.__dict__ for t in CALIBRATION_TARGETS], "force_by_stiffness": by_stiffness,
              "force_ratios": pairs,
              "table": table, "command": "python scripts/eval_operators.py " + " ".join(argv or sys.argv[1:])}  # fmt: skip
    args.out.mkdir(parents=True, exist_ok=True)
    with atomic_write(args.out / "calibration.json") as fh:
        json.dump(json_safe(result), fh, indent=1, allow_nan=False)
    print(f"wrote {args.out / 'calibration.json'}")
    if args.record:
        for task in tasks:
            directory = Path(policies[task]) if task in policies else shipped_policy_dir(task)
            if policy_digest(directory) != evaluated[task]["digest"]:
                print(f"eval_operators: {directory} changed after it was evaluated; its calibration is not recorded",
                      file=sys.stderr)  # fmt: skip
                return 1
            path = directory / "config.json"
            meta = json.loads(path.read_text())
            meta["calibration"] = {**{k: result[k] for k in ("protocol", "seeds", "command")},
                                   "policy_digest": evaluated[task]["digest"],
                                   "table": [t for t in table if t["task"] == task]}  # fmt: skip
            with atomic_write(path) as fh:
                json.dump(json_safe(meta), fh, indent=2, allow_nan=False)
            print(f"recorded the calibration in {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
