"""Experiment protocols: which runs make up a sweep.

A run is (task, updater, user, hand, repetition, seed). ``paper`` mirrors
the paper's Sec. IV: center reaching with 3 users (two of them novices) x
GN, LQT, ~60 s each; target following with 10 users x 8 runs (each of GN,
LQT, VM, GC with each hand), 50 s each. ``quick`` is a subset that runs in
a few minutes on two cores: center reaching with 2 users (a novice and an
expert) x GN, LQT, 30 s; target following with 4 users x GN, LQT, VM, GC,
dominant hand, 50 s.

Any registered task can join a sweep (``tasks=``, ``vf-report --tasks``):
the updaters are the task's own (:attr:`vf_envs.envs.Task.updaters`), a task
with a fixed goal gets the reaching users and hands, a task with a moving
target the following ones, and the run length is the task's duration unless
the protocol sets one.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, replace
from pathlib import Path

from vf_envs import VFError
from vf_envs.control.admittance import ADMITTANCE_FORMS
from vf_envs.envs.tasks import GOALS, CenterReachingTask, TargetFollowingTask, make_task
from vf_envs.registration import ENV_VERSION
from vf_envs.sim.safety import SAFETY_CHOICES

__all__ = ["CURVE_SETS", "HELD_OUT_SEEDS", "PAPER_TASKS", "PROTOCOLS", "SETTINGS", "Protocol", "RunSpec", "learned_policy",
           "parse_updaters", "task_updaters"]

#: ``--curves`` choices: the tasks' demonstrated default curves, the exact shapes they demonstrate, or the
#: library's closed circle for every task (its centre the EDS of every point; target following laps it at the
#: target speed of the task's default curve).
CURVE_SETS = ("demonstrated", "exact", "circle")

#: The modelling choices a sweep can vary, each with its allowed values (the default first).
SETTINGS: dict[str, tuple[str, ...]] = {
    "admittance_form": ADMITTANCE_FORMS,
    "safety": SAFETY_CHOICES,
    "curves": CURVE_SETS,
    "lqt_x_prediction": ("task", "constant_velocity", "hold"),
    "sensor_noise": ("on", "encoders", "off"),
    "reaching_goal": GOALS,
    "lqt_dt": ("0.01", "0.005", "0.002", "0.001"),
    "lqt_weights": ("paper", "x0.25", "x0.5", "x2", "x4"),
}


def task_has_goal(task: str) -> bool:
    """Whether the registered ``task`` has a choice of goal (a ``goal`` field, as center reaching's).

    ``reaching_goal`` sets it, and concerns no other task's runs.
    """
    return "goal" in {f.name for f in fields(make_task(task))}


def _guides(updater: str) -> bool:
    """Whether ``updater`` guides the robot (a fixture); the admittance form means nothing to one that does not."""
    from vf_envs.phase.registry import get_updater_class

    return bool(get_updater_class(updater).guides)


#: Settings that only concern some updaters or tasks (left out of the other runs' ids).
_APPLIES = {"admittance_form": lambda spec: _guides(spec.updater),
            "lqt_x_prediction": lambda spec: spec.updater == "lqt",
            "reaching_goal": lambda spec: task_has_goal(spec.task),
            "lqt_dt": lambda spec: spec.updater == "lqt",
            "lqt_weights": lambda spec: spec.updater == "lqt"}  # fmt: skip

#: Shortest and longest run length a protocol accepts [s] (10 agent steps; an hour).
MIN_DURATION, MAX_DURATION = 0.2, 3600.0

#: The paper's two tasks (Sec. IV-B, IV-C), the default of every protocol.
PAPER_TASKS = CR, TF = (CenterReachingTask.name, TargetFollowingTask.name)

#: Population seeds held out: no default was chosen on them, and nothing but the verdicts of the README and
#: docs/design.md §7 runs them (``vf-atlas --seeds 1000,...,1019``; BENCHMARKS.md, "Held-out seeds"). The
#: defaults were set first, from the paper's text, physics and cited measurements (docs/design.md §7).
HELD_OUT_SEEDS = tuple(range(1000, 1020))


_HEX = re.compile(r"[0-9a-f]{64}")


def learned_policy(task: str, directory: str | os.PathLike[str] | None = None) -> dict[str, str]:
    """{"policy": directory, "policy_digest": digest} of the policy a learned run of ``task`` acts with.

    ``directory`` None: the task's shipped policy (``"policy": ""``); else a directory written by
    ``vf-train`` for that task, kept as an absolute path (the sweep's workers open it there). A
    VFError names a task with no shipped policy, a directory that holds none, or one trained for
    another task.
    """
    from baselines.ppo.files import SHIPPED_POLICIES, _read_meta, policy_digest, shipped_policy_dir

    if directory is None:
        if task not in SHIPPED_POLICIES:
            raise VFError(f"no policy is shipped for {task} (shipped: {', '.join(SHIPPED_POLICIES)}); give the "
                          f"directory vf-train wrote (vf-report --policy {task}=DIR)")  # fmt: skip
        return {"policy": "", "policy_digest": policy_digest(shipped_policy_dir(task))}
    path = Path(directory).expanduser().resolve()
    if not path.is_dir():
        raise VFError(f"policy for {task}: {str(directory)!r} is not a directory (vf-train --out writes one)")
    digest = policy_digest(path)
    trained_for = _read_meta(path)["task"]
    if trained_for != task:
        raise VFError(f"policy for {task}: {str(directory)!r} was trained for {trained_for}")
    return {"policy": str(path), "policy_digest": digest}


def parse_updaters(text: str, option: str = "--updaters") -> tuple[str, ...]:
    """``"gn,lqt"`` -> ("gn", "lqt"), each a registered updater; else a VFError naming the unknown ones."""
    from vf_envs.phase import available_updaters

    known = available_updaters()
    updaters = tuple(u.strip() for u in text.split(",") if u.strip())
    unknown = sorted(set(updaters) - set(known))
    if unknown or not updaters:
        raise VFError(f"{option}: unknown {', '.join(unknown) or '(empty)'}; choose from {', '.join(known)}")
    return updaters


def task_updaters(task: str, updaters: Sequence[str] | None = None) -> tuple[str, ...]:
    """The updaters a sweep compares on ``task``.

    ``updaters`` None: the task's own (the paper: GN and LQT in center
    reaching, all four in following). A list: the task's own that it names,
    in the task's order, then every updater of one's own that it names (one
    registered outside :mod:`vf_envs`, e.g. by ``vf-report --import``): those
    run on every task.
    """
    own = tuple(make_task(task).updaters)
    if updaters is None:
        return own
    from vf_envs.phase import builtin_updaters

    builtin = builtin_updaters()
    yours = [u for u in updaters if u not in own and u not in builtin]
    return tuple(u for u in own if u in updaters) + tuple(dict.fromkeys(yours))


@dataclass(frozen=True, order=True)
class RunSpec:
    """One simulated run.

    Attributes:
        task: a registered task's name ("center_reaching", "target_following", ...).
        updater: phase updater name, or "gc".
        user: user index in the population.
        hand: "dominant" or "non_dominant".
        repetition: 0-based repetition index.
        seed: seed of this run (env noise and operator noise).
        duration: simulated duration [s].
        operator: "scripted" (or "ppo", learned operators).
        admittance_form: "static" (eq. 17 as printed; the
            default) or "relative" (M(μ̂̈ - μ̈) + B(μ̂̇ - μ̇) + K(μ̂ - μ) = F,
            μ̇ and μ̈ of eq. 4).
        safety: "panda" (the run ends in a safety stop where the robot
            crosses one of the Panda's limits, vf_envs.sim.safety; the
            default) or "off".
        curves: "demonstrated" (the tasks' default curves, recorded by
            kinesthetic teaching) or "exact" (the analytic shapes they
            demonstrate).
        lqt_x_prediction: the LQT's ``x_prediction``: "task" (the task's
            preset), "hold" or "constant_velocity".
        sensor_noise: "on" (the measurement model, vf_envs.sim.sensors),
            "encoders" (the model without its sampling jitter) or
            "off" (exact measurements).
        reaching_goal: center reaching's goal, "equidistant" (the point whose
            distances to the arc vary least; the default) or "osculating"
            (the osculating centre of the chosen point, the paper's words).
        lqt_dt: the LQT's Δt [s] as a string ("0.01", the default, ... "0.001");
            the window keeps its span T_W·Δt (0.5 s: T_W = 50 at 10 ms, 500 at
            1 ms; docs/design.md §3), and the solve runs every Δt.
        lqt_weights: "paper" (the task's Q of Sec. IV-B/C) or "x<k>" (c1, c2,
            c3 multiplied by k, which is R divided by k).
        policy: learned runs: the directory of the policy ("": the task's
            shipped one, ``baselines/policies/<task>/``).
        policy_digest: learned runs: the policy's
            :func:`~baselines.ppo.policy_digest`, which the run id carries
            (its first 12 digits), so that a re-trained or re-shipped policy
            runs anew instead of reusing the old runs; :func:`learned_policy`
            gives both.
    """

    task: str
    updater: str
    user: int
    hand: str
    repetition: int
    seed: int
    duration: float
    operator: str = "scripted"
    admittance_form: str = SETTINGS["admittance_form"][0]
    safety: str = SETTINGS["safety"][0]
    curves: str = "demonstrated"
    lqt_x_prediction: str = "task"
    sensor_noise: str = "on"
    reaching_goal: str = "equidistant"
    lqt_dt: str = "0.01"
    lqt_weights: str = "paper"
    policy: str = ""
    policy_digest: str = ""

    def __post_init__(self) -> None:
        for name, allowed in SETTINGS.items():
            if getattr(self, name) not in allowed:
                raise VFError(f"{name} must be one of {', '.join(allowed)}, got {getattr(self, name)!r}")
        for name in ("policy", "policy_digest"):
            value = getattr(self, name)
            if not isinstance(value, str):
                raise VFError(f"{name} must be a string, got {value!r}")
            if value and self.operator != "ppo":
                raise VFError(f"{name} is for learned (operator='ppo') runs, got {value!r} for a {self.operator} run")
        if self.policy_digest and not _HEX.fullmatch(self.policy_digest):
            raise VFError(f"policy_digest must be a SHA-256 in hex (baselines.ppo.policy_digest), got {self.policy_digest!r}")

    def canonical(self) -> RunSpec:
        """The same run with the settings that do not concern it at their defaults (as its id already has them)."""
        unused = {name: SETTINGS[name][0] for name, applies in _APPLIES.items() if not applies(self)}
        return replace(self, **unused) if any(getattr(self, k) != v for k, v in unused.items()) else self

    @property
    def run_id(self) -> str:
        """File-name-safe unique name: the env version, then the settings that differ from the defaults.

        The version (``-v1``, :data:`vf_envs.registration.ENV_VERSION`) keeps a sweep from reusing the runs
        of an earlier version of the envs, whose defaults differ.
        """
        relevant = [name for name in SETTINGS if name not in _APPLIES or _APPLIES[name](self)]
        suffix = "".join(f"-{getattr(self, name)}" for name in relevant if getattr(self, name) != SETTINGS[name][0])
        if self.policy_digest:
            suffix += f"-pol{self.policy_digest[:12]}"
        return (f"{self.task}-{self.updater}-{self.operator}-u{self.user:02d}-{self.hand}"
                f"-r{self.repetition}-s{self.seed}-{self.duration:g}s-v{ENV_VERSION}{suffix}")  # fmt: skip


@dataclass(frozen=True)
class Protocol:
    """A sweep definition (see the module docstring)."""

    name: str
    n_users: int
    reaching_novices: int
    reaching_experts: int
    following_users: tuple[int, ...]
    reaching_duration: float | None
    following_duration: float | None
    following_hands: tuple[str, ...]
    repetitions: int = 1
    tasks: tuple[str, ...] = PAPER_TASKS

    def plan(self, task: str, population: tuple) -> tuple[tuple[int, ...], float, tuple[str, ...]]:
        """(users, run length [s], hands) of ``task``: reaching users for a fixed goal, following ones otherwise.

        The run length is the protocol's for that kind of task, or the task's own duration where it sets none.
        """
        t = make_task(task)
        if t.moving_target:
            return self.following_users, self.following_duration or t.duration, self.following_hands
        return self.reaching_users(population), self.reaching_duration or t.duration, ("dominant",)

    def reaching_users(self, population: tuple) -> tuple[int, ...]:
        """The first novices and experts of ``population`` (the paper: 2 novices, 1 expert)."""
        novices = [u.user_id for u in population if u.expertise == "novice"][: self.reaching_novices]
        experts = [u.user_id for u in population if u.expertise == "expert"][: self.reaching_experts]
        return tuple(sorted(novices + experts))

    def runs(self, population: tuple, seed: int, updaters: tuple[str, ...] | None = None,
             operator: str = "scripted", policies: Mapping[str, str] | None = None,
             **settings: str) -> list[RunSpec]:  # fmt: skip
        """Every run of the protocol; run seeds derive from ``seed`` and the run's place.

        ``settings``: the modelling choices of :data:`SETTINGS` (defaults for those not given).
        ``policies``: learned runs, {task: directory of a policy trained by ``vf-train``} where
        it is not the task's shipped one (:func:`learned_policy`).
        """
        unknown = sorted(set(settings) - set(SETTINGS))
        if unknown:
            raise VFError(f"unknown setting(s) {', '.join(unknown)}; valid: {', '.join(SETTINGS)}")
        if self.repetitions > 9 or self.n_users > 100:
            raise VFError("run seeds are unique for at most 9 repetitions and 100 users")
        policies = dict(policies or {})
        stray = sorted(set(policies) - set(self.tasks))
        if stray:
            raise VFError(f"a policy is given for {', '.join(stray)}, which the sweep does not run "
                          f"(its tasks: {', '.join(self.tasks)})")  # fmt: skip
        specs = []
        for index, task in enumerate(self.tasks):
            users, duration, hands = self.plan(task, population)
            learned = learned_policy(task, policies.get(task)) if operator == "ppo" else {}
            for updater in task_updaters(task, updaters):
                for user in users:
                    for h, hand in enumerate(hands):
                        for rep in range(self.repetitions):
                            run_seed = seed * 100_000 + user * 1_000 + h * 100 + rep * 10 + index
                            specs.append(RunSpec(task, updater, user, hand, rep, run_seed, duration, operator,
                                                 **settings, **learned).canonical())  # fmt: skip
        return specs

    def override(self, max_users: int | None = None, duration: float | None = None,
                 tasks: tuple[str, ...] | None = None) -> Protocol:  # fmt: skip
        """A variant: the first ``max_users`` users of each task, runs of ``duration``, other registered ``tasks``."""
        out = self
        if tasks is not None:
            if not tasks:
                raise VFError("tasks must name at least one registered task")
            for task in tasks:
                make_task(task)  # raises for an unknown name, listing the registered ones
            out = replace(out, tasks=tuple(tasks))
        if max_users is not None:
            if isinstance(max_users, bool) or not isinstance(max_users, int) or not 1 <= max_users <= out.n_users:
                raise VFError(f"the number of users must be an integer in 1..{out.n_users} (the population), "
                              f"got {max_users!r}")  # fmt: skip
            novices = min(out.reaching_novices, max_users)
            out = replace(out, reaching_novices=novices, reaching_experts=min(out.reaching_experts, max_users - novices),
                          following_users=out.following_users[:max_users])  # fmt: skip
        if duration is not None:
            if (isinstance(duration, bool) or not isinstance(duration, (int, float)) or not math.isfinite(duration)
                    or not MIN_DURATION <= duration <= MAX_DURATION):
                raise VFError(f"duration must be a number of seconds in [{MIN_DURATION:g}, {MAX_DURATION:g}] (at least "
                              f"10 agent steps, for the metrics), got {duration!r}")  # fmt: skip
            out = replace(out, reaching_duration=duration, following_duration=duration)
        return out


PROTOCOLS = {
    "paper": Protocol("paper", n_users=10, reaching_novices=2, reaching_experts=1, following_users=tuple(range(10)),
                      reaching_duration=None, following_duration=None,
                      following_hands=("dominant", "non_dominant")),  # fmt: skip
    "quick": Protocol("quick", n_users=10, reaching_novices=1, reaching_experts=1, following_users=(0, 1, 2, 3),
                      reaching_duration=30.0, following_duration=None, following_hands=("dominant",)),  # fmt: skip
}
