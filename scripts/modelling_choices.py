"""Measurements behind the modelling choices of docs/design.md §7, as markdown tables.

``stability``: the EE pressed to rest at r = ratio·R from the centre of a 15 cm
arc (exact force, no hand impedance), kicked along the arc for 0.1 s; the EE
speed 1 s and 2 s after the kick, for each admittance form and updater. The
relative form's tangential dynamics are M(1 - R/r)ẍ + B(1 - R/r)ẋ = F for a
phase that projects exactly (eq. 10 on a circle), so a kick inside the arc
(r < R) does not die out.

``random-hand``: :class:`baselines.random_hand.RandomHandOperator` (a smooth
random hand, no bursts) on each task, updater and admittance form: physics
failures in ``--episodes`` episodes of the task's length (or ``--duration``
seconds), and the median time to a failure.

``filter``: the paper's scripted users with the relative form, with and without
the ṡ, s̈ low-pass (``reference_cutoff``) and the measurement noise: mean ‖F‖,
DSJ(ẍ) (target following) or the near-EDS p95 of d∠F/dt (center reaching),
and physics failures per updater (``--users`` and ``--duration`` shorten the
run: the first N of the users, episodes of that many seconds).

``limits``: the documented Panda limits that are not reflexes under torque
control (joint acceleration and jerk, the commanded torque rate), each alone
at 1, 2 and 4 times its value, on the paper's users of ``--seed``: in how many
runs the robot crosses it, and when first (the monitor as a measuring device).

``effort``: target following under eq. 17, what the hand's force is made of:
mean ‖F‖, its tangential part |F_τ| and the holding part ‖F‖ - |F_τ|, the
admittance's damping b·|v_τ| at the EE's speed along the curve (what eq. 17
demands to move along it), and the phase's lag behind the EE times k (what
its spring adds); GC with the simulated joint friction and with the friction
Gaz et al. identified on a Panda (RA-L 2019, the sigmoid's saturation A/2 as
Coulomb friction: 0.27, 0.44, 0.32, 0.64, 0.42, 0.15, 0.28 N m).

    python scripts/modelling_choices.py stability
    python scripts/modelling_choices.py random-hand
    python scripts/modelling_choices.py filter --task center_reaching
    python scripts/modelling_choices.py limits
    python scripts/modelling_choices.py effort
"""

from __future__ import annotations

import argparse
import math
import sys

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import vf_envs  # noqa: F401
from baselines.experiments.runner import run_metrics
from baselines.profiles import sample_population
from baselines.random_hand import RandomHandOperator
from baselines.scripted import make_scripted_operator
from vf_envs.curves import Curve
from vf_envs.envs.tasks import make_task
from vf_envs.registration import TASK_ENV_IDS
from vf_envs.sim.safety import SafetyLimits

#: Coulomb friction of a Panda's joints [N m]: half the saturation A of the sigmoid friction model identified by
#: Gaz, Cognetti, Oliva, Robuffo Giordano, De Luca, RA-L 2019 (A = 0.546, 0.872, 0.641, 1.279, 0.839, 0.303, 0.565).
IDENTIFIED_FRICTION = (0.273, 0.436, 0.320, 0.640, 0.420, 0.152, 0.282)

ARC_RADIUS = 0.15
ARC_CENTRE = np.array([0.55, 0.0, 0.25])
MAX_FORCE = 40.0


def _nanmean(values: list[float]) -> float:
    """np.nanmean, without its empty-slice warning: NaN if every value is NaN."""
    finite = [v for v in values if not np.isnan(v)]
    return float(np.mean(finite)) if finite else math.nan


def _arc() -> Curve:
    t = np.linspace(np.deg2rad(30), np.deg2rad(150), 2000)
    pts = ARC_CENTRE + ARC_RADIUS * np.c_[np.zeros_like(t), np.cos(t), np.sin(t)]
    return Curve.from_points(pts, 0.005, tolerance=1e-6)


def kick_speeds(curve: Curve, updater: str, admittance_form: str, ratio: float) -> tuple[float, float, str]:
    """EE speed [m/s] 1 s and 2 s after a 1 N, 0.1 s kick along the arc, the EE held at r = ratio·R."""
    env = gym.make(TASK_ENV_IDS["target_following"], updater=updater, curve=curve, action_mode="force",
                   sensor_noise=False, admittance_form=admittance_form, max_force=MAX_FORCE, max_episode_steps=10**9)  # fmt: skip
    env.reset(seed=0)
    u = env.unwrapped
    normal_force = u.admittance_config.stiffness[0] * ARC_RADIUS * (1.0 - ratio)  # K (R - r), towards the centre
    steps_per_s = round(1.0 / u.agent_dt)
    speeds = []
    for i in range(3 * steps_per_s):
        inward = ARC_CENTRE - u.sim.ee_position()
        inward[0] = 0.0
        inward /= np.linalg.norm(inward)
        kick = np.array([0.0, -inward[2], inward[1]]) if steps_per_s <= i < steps_per_s + 5 else 0.0
        _, _, terminated, _, info = env.step((normal_force * inward + kick) / MAX_FORCE)
        if terminated:
            return np.nan, np.nan, info.get("failure", "terminated")
        speeds.append(float(np.linalg.norm(u.sim.ee_velocity())))
    env.close()
    return speeds[2 * steps_per_s - 1], speeds[-1], ""


def stability(args: argparse.Namespace) -> None:
    curve = _arc()
    ratios = [float(r) for r in args.ratios.split(",")]
    cases = [(f, u, r) for f in ("relative", "static") for u in ("gn", "lqt", "vm") for r in ratios]
    print("| form | updater | r/R | EE speed 1 s after the kick [m/s] | 2 s after [m/s] |")
    print("|---|---|---|---|---|")
    for form, updater, ratio in tqdm(cases, disable=args.no_progress, leave=False):
        v1, v2, failure = kick_speeds(curve, updater, form, ratio)
        cells = failure or f"{v1:.3f} | {v2:.3f}"
        tqdm.write(f"| {form} | {updater} | {ratio:g} | {cells} |")


def random_hand(args: argparse.Namespace) -> None:
    length = "the task's length" if args.duration is None else f"{args.duration:g} s"
    print(f"random hand (persistence 0.95, step 0.15, no bursts), {args.episodes} episodes of {length} per row, "
          "seeds from 0")  # fmt: skip
    print("| task | form | updater | physics failures | median time to failure [s] | failure kinds |")
    print("|---|---|---|---|---|---|")
    cases = [(t, f, u) for t in sorted(TASK_ENV_IDS) for f in ("relative", "static") for u in make_task(t).updaters]
    for task, form, updater in tqdm(cases, disable=args.no_progress, leave=False):
        env = gym.make(TASK_ENV_IDS[task], updater=updater, admittance_form=form)
        times, kinds = [], set()
        for episode in range(args.episodes):
            obs, _ = env.reset(seed=episode)
            hand = RandomHandOperator(env.action_space, episode)
            steps = env.spec.max_episode_steps
            if args.duration is not None:
                steps = min(steps, max(1, round(args.duration / env.unwrapped.agent_dt)))
            for k in range(steps):
                obs, _, terminated, truncated, info = env.step(hand.predict(obs)[0])
                if terminated:
                    times.append((k + 1) * env.unwrapped.agent_dt)
                    kinds.add(info["failure"].split(" (")[0])
                if terminated or truncated:
                    break
        env.close()
        median = f"{np.median(times):.2f}" if times else "-"
        tqdm.write(f"| {task} | {form} | {updater} | {len(times)} of {args.episodes} | {median} | "
                   f"{'; '.join(sorted(kinds)) or '-'} |")  # fmt: skip


def filter_effect(args: argparse.Namespace) -> None:
    task = args.task
    users = sample_population(args.seed)
    if task == "target_following":
        ids, updaters, duration = [0, 1, 2, 3], ("gn", "lqt", "vm"), 50.0
    else:
        novices = [u.user_id for u in users if u.expertise == "novice"][:2]
        ids, updaters, duration = novices + [u.user_id for u in users if u.expertise == "expert"][:1], ("gn", "lqt"), 60.0
    ids = ids[: args.users]
    duration = duration if args.duration is None else args.duration
    variants = [(noise, cutoff) for noise in (True, False) for cutoff in (None, 20.0)]
    print(f"{task}, users {ids}, {duration:g} s each, relative form")
    third = "DSJ(ẍ) eq. 21" if task == "target_following" else "near-EDS d∠F/dt p95 [rad/s]"
    print(f"| noise | ṡ, s̈ low-pass | updater | mean ‖F‖ [N] | {third} | physics failures |")
    print("|---|---|---|---|---|---|")
    cases = [(n, c, upd) for n, c in variants for upd in updaters]
    for noise, cutoff, upd in tqdm(cases, disable=args.no_progress, leave=False):
        forces, dsj, failures = [], [], 0
        for uid in ids:
            profile = users[uid].dominant
            env = gym.make(TASK_ENV_IDS[task], updater=upd, operator_profile=profile.arm, record=True,
                           sensor_noise=noise, admittance_form="relative", reference_cutoff=cutoff,
                           max_episode_steps=10**9)  # fmt: skip
            operator = make_scripted_operator(task, profile, seed=args.seed * 1000 + uid + 1)
            obs, _ = env.reset(seed=args.seed * 1000 + uid)
            for _ in range(max(1, round(duration / env.unwrapped.agent_dt))):
                obs, _, terminated, _, info = env.step(operator.predict(obs)[0])
                if terminated:
                    failures += 1
                    break
            base = env.unwrapped
            m = run_metrics(task, base.recording(), base.curve, base.physics_dt, goal=base.target)
            forces.append(m["force_N"])
            dsj.append(m["dsj_x"] if task == "target_following" else m["force_rate_angle_near_eds_p95"])
            env.close()
        filt = "none" if cutoff is None else f"{cutoff:g} Hz"
        tqdm.write(f"| {'on' if noise else 'off'} | {filt} | {upd} | {np.mean(forces):.2f} | {_nanmean(dsj):.3g} | "
                   f"{failures} of {len(ids)} |")  # fmt: skip


def _paper_users(task: str, seed: int, n: int | None) -> list:
    users = sample_population(seed)
    if task == "target_following":
        chosen = list(users[:4])
    else:
        chosen = [u for u in users if u.expertise == "novice"][:2] + [u for u in users if u.expertise == "expert"][:1]
    return chosen[:n]


def _episode(task, updater, user, seed, duration, **env_kwargs):
    """One scripted run: (the env after it, the last info, the seconds simulated)."""
    profile = user.dominant
    env = gym.make(TASK_ENV_IDS[task], updater=updater, operator_profile=profile.arm, max_episode_steps=10**9,
                   **env_kwargs)  # fmt: skip
    operator = make_scripted_operator(task, profile, seed=seed * 1000 + user.user_id + 1)
    obs, info = env.reset(seed=seed * 1000 + user.user_id)
    for _ in range(max(1, round(duration / env.unwrapped.agent_dt))):
        obs, _, terminated, _, info = env.step(operator.predict(obs)[0])
        if terminated:
            break
    return env, info, env.unwrapped.sim.time


def limits(args: argparse.Namespace) -> None:
    documented = SafetyLimits.documented()
    nothing = {"joint_position_min": None, "joint_position_max": None, "joint_velocity": None,
               "translational_velocity": None, "rotational_velocity": None, "joint_collision": None,
               "cartesian_collision": None}  # fmt: skip
    print(f"seed {args.seed}'s users of the paper protocol, each limit alone (eq. 17, the default model)")
    print("| task | updater | limit | x1: runs crossing it, first at [s] | x2 | x4 |")
    print("|---|---|---|---|---|---|")
    cases = [(t, u, lim) for t in sorted(TASK_ENV_IDS) for u in make_task(t).updaters
             for lim in ("joint_acceleration", "joint_jerk", "torque_rate")]  # fmt: skip
    for task, updater, limit in tqdm(cases, disable=args.no_progress, leave=False):
        users = _paper_users(task, args.seed, args.users)
        duration = make_task(task).duration if args.duration is None else args.duration
        cells = []
        for factor in (1.0, 2.0, 4.0):
            value = np.asarray(getattr(documented, limit)) * factor
            times = []
            for user in users:
                env, info, _ = _episode(task, updater, user, args.seed, duration,
                                        safety=SafetyLimits(**nothing, **{limit: value}))  # fmt: skip
                if "safety_stop" in info:
                    times.append(info["safety_stop"]["time"])
                env.close()
            first = f", {min(times):.2f}" if times else ""
            cells.append(f"{len(times)} of {len(users)}{first}")
        tqdm.write(f"| {task} | {updater} | {limit} | " + " | ".join(cells) + " |")


def effort(args: argparse.Namespace) -> None:
    task = "target_following"
    users = _paper_users(task, args.seed, args.users)
    duration = make_task(task).duration if args.duration is None else args.duration
    print(f"target following, eq. 17, seed {args.seed}'s users {[u.user_id for u in users]}, {duration:g} s each; "
          "means over the runs' samples at 100 Hz")  # fmt: skip
    print(r"| updater | friction | ‖F‖ [N] | \|F_τ\| [N] | ‖F‖ - \|F_τ\| [N] | b·\|v_τ\| [N] | k·lag [N] | runs stopped |")
    print("|---|---|---|---|---|---|---|---|")
    cases = [(u, "simulated") for u in ("gn", "lqt", "vm", "gc")] + [(u, "identified") for u in ("gc", "gn")]
    for updater, friction in tqdm(cases, disable=args.no_progress, leave=False):
        rows, stopped = [], 0
        for user in users:
            profile = user.dominant
            env = gym.make(TASK_ENV_IDS[task], updater=updater, operator_profile=profile.arm, record=True,
                           max_episode_steps=10**9)  # fmt: skip
            base = env.unwrapped
            if friction == "identified":
                base.sim.model.dof_frictionloss[:7] = IDENTIFIED_FRICTION
            operator = make_scripted_operator(task, profile, seed=args.seed * 1000 + user.user_id + 1)
            obs, _ = env.reset(seed=args.seed * 1000 + user.user_id)
            for _ in range(max(1, round(duration / base.agent_dt))):
                obs, _, terminated, _, info = env.step(operator.predict(obs)[0])
                if terminated:
                    stopped += 1
                    break
            rec = base.recording()
            idx = np.arange(0, len(rec["time"]), 10)
            curve, damping, stiffness = base.curve, base.admittance_config.damping[0], base.admittance_config.stiffness[0]
            s_near = curve.nearest_s(rec["x_true"][idx])
            tangent = curve.d1(s_near)
            force = rec["force"][idx]
            f_t = np.abs(np.sum(force * tangent, axis=1))
            v_t = np.abs(np.sum(np.gradient(rec["x_true"], base.physics_dt, axis=0)[idx] * tangent, axis=1))
            lag = np.abs(s_near - rec["s"][idx]) if base.updater.guides else np.full(len(idx), np.nan)
            norm = np.linalg.norm(force, axis=1)
            rows.append((norm.mean(), f_t.mean(), (norm - f_t).mean(), damping * v_t.mean(), stiffness * _nanmean(list(lag))))
            env.close()
        m = np.mean(np.array(rows, dtype=float), axis=0)
        lag_txt = "-" if np.isnan(m[4]) else f"{m[4]:.2f}"
        damping_txt = f"{m[3]:.2f}" if updater != "gc" else "-"
        tqdm.write(f"| {updater} | {friction} | {m[0]:.2f} | {m[1]:.2f} | {m[2]:.2f} | {damping_txt} | {lag_txt} | "
                   f"{stopped} of {len(users)} |")  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    sub = parser.add_subparsers(dest="what", required=True)
    p = sub.add_parser("stability", help="kick response inside and outside a bend, both forms")
    p.add_argument("--ratios", default="0.5,0.8,0.95,1.1,1.3", help="r/R values, comma-separated")
    p = sub.add_parser("random-hand", help="physics failures under a smooth random hand, every updater and form")
    p.add_argument("--episodes", type=int, default=6, help="episodes per task, form and updater (default 6)")
    p.add_argument("--duration", type=float, default=None,
                   help="simulated seconds of each episode, at most the task's length (default: the task's length)")  # fmt: skip
    p = sub.add_parser("filter", help="the ṡ, s̈ low-pass of the relative form, with and without noise")
    p.add_argument("--task", choices=sorted(TASK_ENV_IDS), default="target_following")
    p.add_argument("--seed", type=int, default=0, help="population and operator seed (default 0)")
    p.add_argument("--users", type=int, default=None,
                   help="only the first N of the users (default: all, 4 in target following, 3 in center reaching)")  # fmt: skip
    p.add_argument("--duration", type=float, default=None,
                   help="simulated seconds of each episode (default 50 in target following, 60 in center reaching)")  # fmt: skip
    for name, help_text in (("limits", "how far the runs go past the limits that are not reflexes"),
                            ("effort", "what the hand's force is made of in target following, and GC's friction")):
        p = sub.add_parser(name, help=help_text)
        p.add_argument("--seed", type=int, default=0, help="population and operator seed (default 0)")
        p.add_argument("--users", type=int, default=None, help="only the first N of the paper protocol's users")
        p.add_argument("--duration", type=float, default=None, help="simulated seconds of each run (default: the task's)")
    args = parser.parse_args(argv)
    error = sub.choices[args.what].error  # "usage: ... <subcommand> ...; error: ...", exit status 2
    if getattr(args, "episodes", 1) < 1:
        error(f"--episodes must be >= 1, got {args.episodes}")
    if getattr(args, "users", None) is not None and args.users < 1:
        error(f"--users must be >= 1, got {args.users}")
    if getattr(args, "duration", None) is not None and not 0 < args.duration < math.inf:
        error(f"--duration must be > 0 and finite, got {args.duration:g}")
    try:
        {"stability": stability, "random-hand": random_hand, "filter": filter_effect, "limits": limits,
         "effort": effort}[args.what](args)  # fmt: skip
    except ValueError as exc:
        print(f"modelling_choices: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
