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
from dataclasses import dataclass
from typing import Any

__all__ = ["CALIBRATION_TARGETS", "CalibrationTarget", "calibration", "calibration_lines"]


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


#: The issue's targets: ‖e‖, DSJ(ẍ) in both forms and mean ‖F‖ in target following; the reach rate in center reaching.
CALIBRATION_TARGETS = (
    CalibrationTarget("target_following", "error_cm", "tracking error ‖e‖", 0.5, 2.0),
    CalibrationTarget("target_following", "dsj_x", "DSJ(ẍ), eq. 21 as printed", 1 / 3, 3.0),
    CalibrationTarget("target_following", "dsj_x_jerk", "DSJ(ẍ), squared jerk", 1 / 3, 3.0),
    CalibrationTarget("target_following", "force_N", "mean ‖F‖", 0.5, 2.0),
    CalibrationTarget("center_reaching", "reach_rate", "reach rate (within 1 cm)", 0.5, 2.0),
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
