"""How human-like the learned operators are: their statistics over the scripted population's (docs/design.md §5.3).

The learned operators stand in for people only if they track, push and
move roughly as the scripted users do. Each :data:`CALIBRATION_TARGETS`
entry is one statistic of a report's summary (``summary["operators"]``,
:func:`baselines.experiments.report.summarize`) and the range its ratio
learned / scripted must fall in, per updater, on the same protocol and
users. ``vf-report --operator both`` shows the table;
``scripts/eval_operators.py`` measures it on users never seen in training.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass
from typing import Any

from baselines.experiments.protocol import CR, TF

__all__ = ["CALIBRATION_TARGETS", "STIFFNESS_EDGES", "CalibrationTarget", "bin_by_stiffness", "calibration",
           "calibration_lines", "ratios_with_stiffness"]


@dataclass(frozen=True)
class CalibrationTarget:
    """One statistic and the range of its learned / scripted ratio.

    Attributes:
        task: the summary's task section ("target_following", "center_reaching").
        key: the statistic's key in an updater's entry (a number, or {"mean": ...}).
        label: what it is, for tables.
        low, high: the ratio's allowed range (inclusive).
    """

    task: str
    key: str
    label: str
    low: float
    high: float

    def value(self, summary: dict[str, Any], updater: str) -> float:
        """The statistic for ``updater`` in one operator kind's summary (NaN where absent)."""
        entry = summary.get(self.task, {}).get(updater, {}).get(self.key)
        if isinstance(entry, dict):
            entry = entry.get("mean")
        return float(entry) if isinstance(entry, (int, float)) and not isinstance(entry, bool) else math.nan


#: The targets: ‖e‖, DSJ(ẍ) in both forms and mean ‖F‖ in target following; the reach rate in center reaching.
CALIBRATION_TARGETS = (
    CalibrationTarget(TF, "error_cm", "tracking error ‖e‖", 0.5, 2.0),
    CalibrationTarget(TF, "dsj_x", "DSJ(ẍ), eq. 21 as printed", 1 / 3, 3.0),
    CalibrationTarget(TF, "dsj_x_jerk", "DSJ(ẍ), squared jerk", 1 / 3, 3.0),
    CalibrationTarget(TF, "force_N", "mean ‖F‖", 0.5, 2.0),
    CalibrationTarget(CR, "reach_rate", "reach rate (within 1 cm)", 0.5, 2.0),
)


def calibration(operators: dict[str, dict[str, Any]], learned: str = "ppo", reference: str = "scripted") -> list[dict]:
    """One row per target and updater: the two values, their ratio and whether it is within the target's range.

    ``operators``: a report summary's ``"operators"`` (one summary per operator kind). Updaters that only one
    kind ran are left out; a ratio that cannot be formed (a missing value, or zero for the scripted users
    alone) is NaN and not within; both zero is a ratio of 1.
    """
    if learned not in operators or reference not in operators:
        return []
    rows = []
    for target in CALIBRATION_TARGETS:
        ours, theirs = operators[learned].get(target.task, {}), operators[reference].get(target.task, {})
        for updater in (u for u in theirs if u in ours):
            a, b = target.value(operators[learned], updater), target.value(operators[reference], updater)
            if not (math.isfinite(a) and math.isfinite(b)) or (b == 0 and a != 0):
                ratio = math.nan
            else:
                ratio = 1.0 if a == b == 0 else a / b  # both zero (no reach either way): they agree
            rows.append({"task": target.task, "statistic": target.key, "label": target.label, "updater": updater,
                         learned: a, reference: b, "ratio": ratio, "low": target.low, "high": target.high,
                         "within": bool(math.isfinite(ratio) and target.low <= ratio <= target.high)})  # fmt: skip
    return rows


def calibration_lines(rows: list[dict], learned: str = "ppo", reference: str = "scripted") -> list[str]:
    """The calibration rows as a Markdown section (empty without rows)."""
    if not rows:
        return []
    lines = [f"## Are the learned operators human-like? ({learned} / {reference}, same users and updaters)", "",
             f"| statistic | updater | {learned} | {reference} | ratio | target | within |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        lines.append(f"| {r['label']} | {r['updater'].upper()} | {r[learned]:.3g} | {r[reference]:.3g} | "
                     f"{r['ratio']:.2f} | {r['low']:.2f}-{r['high']:.2f} | {'yes' if r['within'] else '**no**'} |")  # fmt: skip
    held = sum(r["within"] for r in rows)
    lines += ["", f"{held} of {len(rows)} ratios within their targets (docs/design.md §5.3).", ""]
    return lines


#: [N/m] Bins of the users' arm stiffness for :func:`bin_by_stiffness`: the experts' preset is 250 N/m,
#: the novices' 400 (:class:`baselines.profiles.OperatorProfile`).
STIFFNESS_EDGES = (300.0, 400.0)


def ratios_with_stiffness(rows: list[dict[str, Any]], seed: int, statistic: str = "force_N", n_users: int = 10,
                          learned: str = "ppo", reference: str = "scripted") -> list[dict[str, Any]]:  # fmt: skip
    """Per run, the ratio learned / scripted of ``statistic`` on the same user, hand and updater, with the arm's stiffness.

    ``rows``: one sweep's rows (``results.csv`` or the runner's dicts), the users from
    ``sample_population(seed, n_users)``. Returns ``{"seed", "user", "hand", "updater", "stiffness", "ratio"}``
    per pair of runs (pairs without a positive, finite value on both sides are left out). A policy that cannot
    tell a stiff arm from a compliant one pushes harder on the stiff one; this is how that was measured
    (docs/design.md §5.3).
    """
    from baselines.profiles import sample_population

    users = sample_population(seed, n=n_users)

    def ident(r: dict[str, Any]) -> tuple:
        return tuple(str(r[k]) for k in ("task", "updater", "user", "hand", "repetition"))

    scripted = {ident(r): r for r in rows if r.get("operator") == reference}
    out = []
    for r in rows:
        other = scripted.get(ident(r))
        if r.get("operator") != learned or other is None:
            continue
        try:
            value, base = float(r[statistic]), float(other[statistic])
        except (KeyError, TypeError, ValueError):
            continue
        if math.isfinite(value) and math.isfinite(base) and base > 0:
            user, hand = int(r["user"]), str(r["hand"])
            out.append({"seed": seed, "user": user, "hand": hand, "updater": str(r["updater"]),
                        "stiffness": users[user].profile(hand).stiffness, "ratio": value / base})  # fmt: skip
    return out


def bin_by_stiffness(pairs: list[dict[str, Any]], edges: tuple[float, ...] = STIFFNESS_EDGES) -> list[dict[str, Any]]:
    """:func:`ratios_with_stiffness` entries (of any seeds) binned: with a fixture or GC, and by stiffness.

    One entry per non-empty bin: ``{"fixture", "low", "high", "runs", "median", "max"}`` (``low`` 0 and
    ``high`` inf at the ends).
    """
    bounds = (0.0, *edges, math.inf)
    groups: dict[tuple[bool, int], list[float]] = {}
    for p in pairs:
        k = next(i for i in range(len(bounds) - 1) if bounds[i] <= p["stiffness"] < bounds[i + 1])
        groups.setdefault((p["updater"] != "gc", k), []).append(p["ratio"])
    return [{"fixture": fixture, "low": bounds[k], "high": bounds[k + 1], "runs": len(ratios),
             "median": statistics.median(ratios), "max": max(ratios)}
            for (fixture, k), ratios in sorted(groups.items(), key=lambda item: (not item[0][0], item[0][1]))]  # fmt: skip
