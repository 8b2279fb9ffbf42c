"""The report's Fig. 5 and Fig. 6 analogues, drawn from synthetic logs and inspected as matplotlib Figures.

Every panel: a letter (a), (b), ... in reading order, no duplicates; x and y
labels, with a unit in brackets on every quantitative axis; no legend over
the data; one colour per updater across both figures. Fig. 5: the force
direction drawn unwrapped (no jump above π between consecutive drawn samples)
and the near-EDS window shaded. Fig. 6: the time series not empty on a run
shorter than the paper's, the LQT drawn above GN and VM, the phase lag drawn
with the value the logs hold.
"""

import re

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_hex, to_rgb

from baselines.experiments import report
from baselines.experiments.runner import LOG_FIELDS, NEAR_EDS
from vf_envs.curves import library

DT = 0.001
UPDATER_NAMES = {"GN": "gn", "LQT": "lqt", "VM": "vm", "GC": "gc"}
#: The arc's equidistant point (CenterReachingTask(goal="equidistant").target on demonstrated_arc), to 0.1 mm.
GOAL = np.array([0.5002, 0.0037, 0.3005])
#: Fig. 6's synthetic phases trail the EE by these [m]; the EE trails the target by TARGET_LEAD.
LAGS = {"gn": 0.0, "lqt": 0.003, "vm": 0.001, "gc": np.nan}
TARGET_LEAD = 0.013
#: Fig. 5: the near-EDS window of the synthetic reach [s] and the masked gap in which the GN force turns.
REACH_S, GAP = 6.0, (1.0, 1.2)


def _write_log(runs_dir, run_id, **fields):
    n = len(fields["time"])
    log = {k: np.zeros((n, 3)) for k in LOG_FIELDS}
    log.update({k: np.full(n, np.nan) for k in ("s", "sdot", "sddot")})
    log.update(fields)
    for key in ("force", "hand_force", "mu", "mu_hat", "target"):
        log[key] = np.asarray(log[key], dtype=np.float32)
    np.savez(runs_dir / f"{run_id}.npz", **log)


def _smoothstep(u):
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3 - 2 * u)


def _reaching_log(updater):
    """The EE goes from the arc's middle to the goal and back in 6 s; F turns about z several times.

    GN's force fades below 1 N during ``GAP`` and turns by 200° meanwhile:
    unwrapping through the gap and masking afterwards would draw a 200° jump.
    """
    t = np.arange(int(REACH_S / DT)) * DT
    start = library.make_curve("demonstrated_arc").position(0.15)
    r = np.abs(np.cos(np.pi * t / REACH_S))
    x = GOAL + np.outer(r, start - GOAL)
    turns = 0.8 if updater == "gn" else 0.3
    theta = 2 * np.pi * turns * t
    amp = np.full_like(t, 5.0)
    if updater == "gn":
        fade = _smoothstep((t - GAP[0]) / 0.05) * (1 - _smoothstep((t - GAP[1] + 0.05) / 0.05))
        amp = 5.0 - 4.8 * fade
        theta = theta + np.deg2rad(200) * _smoothstep((t - GAP[0] - 0.06) / 0.08)
    force = np.column_stack([amp * np.cos(theta), amp * np.sin(theta), np.full_like(t, 0.5)])
    return {"time": t, "x": x, "x_true": x, "force": force, "hand_force": force, "target": np.tile(GOAL, (len(t), 1)),
            "s": np.full_like(t, 0.15)}  # fmt: skip


def _following_log(updater, seconds=2.0):
    """The EE on the curve at 7.7 cm/s, the target TARGET_LEAD ahead, the phase LAGS[updater] behind the EE."""
    curve = library.make_curve("demonstrated_monitor_path")
    rng = np.random.default_rng(len(updater))
    t = np.arange(int(seconds / DT)) * DT
    s_ee = 0.3 + 0.077 * t
    x = curve.position(s_ee)
    noise = {"gn": 8.0, "vm": 3.0, "lqt": 0.0, "gc": 0.0}[updater]
    fields = {"time": t, "x": x, "x_true": x, "target": curve.position(s_ee + TARGET_LEAD), "mu": x, "mu_hat": x,
              "force": rng.normal(0.0, 0.5, (len(t), 3))}  # fmt: skip
    if updater != "gc":
        fields["s"] = s_ee - LAGS[updater]
        fields["sdot"] = 0.077 + noise * 1e-3 * rng.standard_normal(len(t))
        fields["sddot"] = 0.1 * np.sin(2 * np.pi * t) + noise * rng.standard_normal(len(t))
    return fields


@pytest.fixture(scope="module")
def figure5(tmp_path_factory):
    runs_dir = tmp_path_factory.mktemp("fig5") / "runs"
    runs_dir.mkdir()
    rows = []
    for upd in ("gn", "lqt"):
        run_id = f"center_reaching-{upd}-synthetic"
        _write_log(runs_dir, run_id, **_reaching_log(upd))
        rows.append({"run_id": run_id, "task": "center_reaching", "updater": upd, "user": 0, "time_within_5mm_s": 0.1,
                     "time_within_10mm_s": 0.2, "time_within_20mm_s": 0.4})  # fmt: skip
    rates = {}
    for upd in ("gn", "lqt"):
        mod, ang, near, _ = report._pooled_rates([r for r in rows if r["updater"] == upd], runs_dir)
        rates[upd] = (mod, ang, near)
    return _drawn(report._figure5(rows, runs_dir, rates, "demonstrated_arc"))


@pytest.fixture(scope="module")
def figure6(tmp_path_factory):
    runs_dir = tmp_path_factory.mktemp("fig6") / "runs"
    runs_dir.mkdir()
    rows = []
    for upd in ("gn", "lqt", "vm", "gc"):
        _write_log(runs_dir, f"target_following-{upd}-r0", **_following_log(upd))
        for rep in range(2):  # only the first run's log is read; the boxes use the rows
            rows.append({"run_id": f"target_following-{upd}-r{rep}", "task": "target_following", "updater": upd,
                         "user": rep, "force_N": 1.0 + 0.1 * rep, "holding_force_N": 0.7 + 0.05 * rep,
                         "error_cm": 1.2 + 0.1 * rep,
                         "phase_lag_mm": None if upd == "gc" else 1000 * LAGS[upd] + 0.1 * rep})  # fmt: skip
    return _drawn(report._figure6(rows, runs_dir, "demonstrated_monitor_path"))


def _drawn(fig):
    FigureCanvasAgg(fig)
    fig.canvas.draw()  # runs the constrained layout: positions and legend extents are final
    return fig


def _panels(fig):
    """The axes in reading order (rows top to bottom, left to right)."""
    def key(ax):
        pos = ax.get_position()
        return (-round(pos.y1, 2), pos.x0)

    return sorted(fig.axes, key=key)


def _axis_with_ylabel(fig, start):
    found = [ax for ax in fig.axes if ax.get_ylabel().startswith(start)]
    assert len(found) == 1, [ax.get_ylabel() for ax in fig.axes]
    return found[0]


def _updater_lines(ax):
    return {line.get_label(): line for line in ax.get_lines() if line.get_label() in UPDATER_NAMES}


@pytest.mark.parametrize("name", ["figure5", "figure6"])
def test_panels_are_lettered_in_reading_order_without_duplicates(name, request):
    fig = request.getfixturevalue(name)
    titles = [ax.get_title(loc="left") for ax in _panels(fig)]
    letters = [re.match(r"\(([a-z])\) ", t).group(1) if re.match(r"\(([a-z])\) ", t) else None for t in titles]
    assert letters == [chr(ord("a") + k) for k in range(len(titles))], titles
    assert len(titles) == (6 if name == "figure5" else 8)


@pytest.mark.parametrize("name", ["figure5", "figure6"])
def test_every_axis_is_labelled_and_every_quantitative_one_has_a_unit(name, request):
    unit = re.compile(r"\[[^\]]+\]")
    for ax in request.getfixturevalue(name).axes:
        title = ax.get_title(loc="left")
        assert unit.search(ax.get_ylabel()), (title, ax.get_ylabel())
        assert ax.get_xlabel().strip(), title
        ticks = [lab.get_text().split() for lab in ax.get_xticklabels()]
        categorical = bool(ticks) and all(t and t[0] in UPDATER_NAMES for t in ticks)
        if not categorical:  # an axis of updater names needs none
            assert unit.search(ax.get_xlabel()), (title, ax.get_xlabel())


@pytest.mark.parametrize("name", ["figure5", "figure6"])
def test_no_legend_covers_the_data(name, request):
    fig = request.getfixturevalue(name)
    renderer = fig.canvas.get_renderer()
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    assert legends, "the figure needs a legend of the updaters"
    for legend in legends:
        box = legend.get_window_extent(renderer)
        for ax in fig.axes:
            if legend in fig.legends:  # a figure legend lies outside every panel
                assert not box.overlaps(ax.get_window_extent(renderer)), ax.get_title(loc="left")
            for line in ax.get_lines():
                xy = np.column_stack(line.get_data()).astype(float)
                xy = ax.transData.transform(xy[np.isfinite(xy).all(axis=1)])
                covered = (xy[:, 0] > box.x0) & (xy[:, 0] < box.x1) & (xy[:, 1] > box.y0) & (xy[:, 1] < box.y1)
                assert not covered.any(), (ax.get_title(loc="left"), line.get_label())


def test_updaters_have_one_colour_across_both_figures(figure5, figure6):
    seen = {}
    for fig in (figure5, figure6):
        for ax in fig.axes:
            for label, line in _updater_lines(ax).items():
                seen.setdefault(label, set()).add(to_hex(line.get_color()))
            names = [lab.get_text().split()[0] for lab in ax.get_xticklabels()]
            boxes = [p for p in ax.patches if p.__class__.__name__ == "PathPatch"]
            if boxes and all(n in UPDATER_NAMES for n in names):
                for patch, n in zip(boxes, names):
                    seen.setdefault(n, set()).add(to_hex(to_rgb(patch.get_facecolor())))
        for legend in fig.legends:
            for handle, text in zip(legend.legend_handles, legend.get_texts()):
                if text.get_text() in UPDATER_NAMES:
                    seen.setdefault(text.get_text(), set()).add(to_hex(handle.get_color()))
    assert set(seen) == set(UPDATER_NAMES)
    for label, colours in seen.items():
        assert colours == {to_hex(report._COLOURS[UPDATER_NAMES[label]])}, (label, colours)


def test_fig5_force_direction_is_unwrapped_without_jumps_above_pi(figure5):
    ax = _axis_with_ylabel(figure5, "∠F")
    lines = _updater_lines(ax)
    assert set(lines) == {"GN", "LQT"}
    for label, line in lines.items():
        y = np.asarray(line.get_ydata(), dtype=float)
        y = y[np.isfinite(y)]
        assert y.size > 1000, label
        assert np.abs(np.diff(y)).max() <= np.pi + 1e-9, label
    # GN's force turns 4.8 times: drawn wrapped it would stay within 2π.
    gn = np.asarray(lines["GN"].get_ydata(), dtype=float)
    assert np.nanmax(gn) - np.nanmin(gn) > 6 * np.pi
    assert np.isnan(gn).any()  # the gap below 1 N is not drawn


def test_fig5_shades_the_near_eds_window_of_each_updater(figure5):
    goal_distance = np.linalg.norm(_reaching_log("gn")["x"] - GOAL, axis=1)
    t = np.arange(len(goal_distance)) * DT
    inside = t[goal_distance < NEAR_EDS]
    for start in ("|F|", "∠F"):
        ax = _axis_with_ylabel(figure5, start)
        spans = [p for p in ax.patches if p.get_zorder() == 0]
        assert {to_hex(p.get_facecolor()[:3]) for p in spans} == {to_hex(report._COLOURS[u]) for u in ("gn", "lqt")}
        for span in spans:  # both synthetic reaches are the same: one window, the run's middle
            x0, x1 = span.get_x(), span.get_x() + span.get_width()
            assert x0 == pytest.approx(inside[0], abs=2 * DT) and x1 == pytest.approx(inside[-1], abs=2 * DT)


def test_fig6_time_series_are_drawn_on_a_run_shorter_than_the_papers(figure6):
    for start in ("ṡ", "s̈", "s*(x) - s"):
        ax = [a for a in figure6.axes if a.get_ylabel().startswith(start) and a.get_xlabel().startswith("t")]
        assert len(ax) == 1, start
        lines = _updater_lines(ax[0])
        assert set(lines) == {"GN", "LQT", "VM"}, start  # GC has no phase
        for label, line in lines.items():
            assert np.isfinite(np.asarray(line.get_ydata(), dtype=float)).sum() > 10, (start, label)


def test_fig6_draws_the_lqt_above_the_noisy_updaters(figure6):
    for start in ("ṡ", "s̈"):
        lines = _updater_lines(_axis_with_ylabel(figure6, start))
        others = [lines[k] for k in ("GN", "VM")]
        assert all(lines["LQT"].get_zorder() > o.get_zorder() for o in others), start
        assert all(lines["LQT"].get_linewidth() > o.get_linewidth() for o in others), start
        assert all((o.get_alpha() or 1.0) < 1.0 for o in others), start


def test_fig6_phase_lag_is_the_logs_in_millimetres(figure6):
    ax = next(a for a in figure6.axes if a.get_ylabel() == "s*(x) - s [mm]" and a.get_xlabel() == "t [s]")
    for label, line in _updater_lines(ax).items():
        assert np.median(line.get_ydata()) == pytest.approx(1000 * LAGS[UPDATER_NAMES[label]], abs=0.05), label
    # How far the EE trails the target, for every updater (GC included), in the panel's title.
    assert f"GC {1000 * TARGET_LEAD:.0f}" in ax.get_title(loc="left") and "mm" in ax.get_title(loc="left")
    boxes = next(a for a in figure6.axes if a.get_ylabel() == "s*(x) - s [mm]" and a is not ax)
    assert [lab.get_text() for lab in boxes.get_xticklabels()] == ["GN", "LQT", "VM"]


def test_unwrapped_direction_masks_small_forces_and_bounds_every_step():
    t = np.linspace(0, 1, 2001)
    theta = 6 * np.pi * t
    amp = np.where((t > 0.4) & (t < 0.5), 0.1, 3.0)
    angle = report._unwrapped_direction(np.column_stack([amp * np.cos(theta), amp * np.sin(theta), 0 * t]))
    assert np.isnan(angle[(t > 0.4) & (t < 0.5)]).all() and angle[0] == 0.0
    assert np.abs(np.diff(angle[np.isfinite(angle)])).max() <= np.pi
    assert angle[-1] == pytest.approx(6 * np.pi, abs=1e-6)  # the 0.1 s gap turns 0.6π < π: followed


def test_a_safety_stop_is_counted_in_the_legend_and_marked_where_the_run_ended(tmp_path):
    runs_dir = tmp_path / "runs"
    runs_dir.mkdir()
    rows, rates = [], {}
    for upd in ("gn", "lqt"):
        log = _reaching_log(upd)
        if upd == "gn":  # stopped after 2 s
            log = {k: v[: int(2.0 / DT)] for k, v in log.items()}
        _write_log(runs_dir, f"cr-{upd}", **log)
        rows.append({"run_id": f"cr-{upd}", "task": "center_reaching", "updater": upd, "user": 0,
                     "time_within_5mm_s": 0.1, "time_within_10mm_s": 0.2, "time_within_20mm_s": 0.4,
                     "safety_stop": "joint_velocity" if upd == "gn" else "",
                     "failure": "safety stop: ..." if upd == "gn" else "physics diverged (non-finite state)"})  # fmt: skip
        mod, ang, near, _ = report._pooled_rates([rows[-1]], runs_dir)
        rates[upd] = (mod, ang, near)
    fig = _drawn(report._figure5(rows, runs_dir, rates, "demonstrated_arc"))
    labels = [t.get_text() for legend in fig.legends for t in legend.get_texts()]
    assert "GN (1 of 1 runs: safety stop)" in labels and "LQT" in labels
    assert any(label.startswith("safety stop") for label in labels)
    assert any(label.startswith("another failure") for label in labels)
    path = _panels(fig)[0]
    marks = [line for line in path.get_lines() if line.get_marker() == "X"]
    assert len(marks) == 1 and to_hex(marks[0].get_color()) == to_hex(report._COLOURS["gn"])
    squares = [line for line in path.get_lines() if line.get_marker() == "s"]  # the LQT's run ended otherwise
    assert len(squares) == 1 and to_hex(squares[0].get_color()) == to_hex(report._COLOURS["lqt"])
    end = _reaching_log("gn")["x"][int(2.0 / DT) - 1]
    np.testing.assert_allclose(np.r_[marks[0].get_xdata(), marks[0].get_ydata()], end[:2], atol=1e-9)
