"""The curve library ``vf_envs.curves.library``: documented lengths, curvature ranges, shapes."""

from __future__ import annotations

import re

import numpy as np
import pytest

from vf_envs.curves import Curve, library
from vf_envs.errors import VFError

# name: (length [m], κ_min [1/m], κ_max [1/m]) at the default arguments, from the module docstring.
DOCUMENTED = {
    "arc": (0.310, 10.0, 10.0),
    "monitor_path": (3.500, 0.0, 31.0),
    "circle": (0.628, 10.0, 10.0),
    "ellipse": (0.969, 2.5, 20.0),
    "figure_eight": (1.219, 0.0, 24.0),
    "helix": (0.945, 19.8, 19.8),
    "corner_path": (0.595, 0.0, 350.0),
}

#: Relative slack on the documented curvature bounds (the table quotes 2-3 digits;
#: "~350" for the fit-rounded corners).
KAPPA_SLACK = {"corner_path": 0.10}
DEFAULT_KAPPA_SLACK = 0.05


@pytest.fixture(scope="module")
def curves():
    return {name: make() for name, make in library.CURVES.items()}


def _interior(curve, n=5001, margin=0.05):
    return np.linspace(margin * curve.length, (1.0 - margin) * curve.length, n)


def _docstring_table():
    rows = {}
    for line in library.__doc__.splitlines():
        m = re.match(r"^(\w+)\s+([\d.]+) m\s+(\S+)(?: - ~?([\d.]+))?", line)
        if m and m.group(1) in library.CURVES:
            lo = float(m.group(3))
            hi = float(m.group(4)) if m.group(4) else lo
            rows[m.group(1)] = (float(m.group(2)), lo, hi)
    return rows


def test_docstring_table_lists_every_library_curve_with_these_values():
    assert _docstring_table() == DOCUMENTED
    assert set(library.CURVES) == set(DOCUMENTED)


@pytest.mark.parametrize("name", sorted(DOCUMENTED))
def test_length_matches_documentation(curves, name):
    assert curves[name].length == pytest.approx(DOCUMENTED[name][0], abs=1e-3)


@pytest.mark.parametrize("name", sorted(DOCUMENTED))
def test_interior_curvature_lies_in_documented_range(curves, name):
    _, lo, hi = DOCUMENTED[name]
    slack = KAPPA_SLACK.get(name, DEFAULT_KAPPA_SLACK)
    kappa = curves[name].curvature(_interior(curves[name]))
    assert kappa.min() >= lo * (1.0 - slack)
    assert kappa.max() <= hi * (1.0 + slack)


@pytest.mark.parametrize("name", sorted(DOCUMENTED))
def test_interior_curvature_spans_documented_range(curves, name):
    """The documented extremes are actually reached (a range 0 - 31 means inflections and 31 1/m peaks)."""
    _, lo, hi = DOCUMENTED[name]
    slack = KAPPA_SLACK.get(name, DEFAULT_KAPPA_SLACK)
    kappa = curves[name].curvature(_interior(curves[name]))
    assert kappa.max() >= hi * (1.0 - slack)
    assert kappa.min() <= (lo * (1.0 + slack) if lo > 0 else slack * hi)


@pytest.mark.parametrize("name", sorted(DOCUMENTED))
def test_make_curve_builds_the_same_curve(curves, name):
    built = library.make_curve(name)
    s = np.linspace(0.0, built.length, 257)
    np.testing.assert_array_equal(built.position(s), curves[name].position(s))


# -------------------------------------------------------------- monitor path


def test_monitor_path_lies_on_the_plane_x_055(curves):
    path = curves["monitor_path"]
    np.testing.assert_allclose(path.samples[:, 0], 0.55, rtol=0, atol=1e-12)
    np.testing.assert_allclose(path.position(np.linspace(0.0, path.length, 7001))[:, 0], 0.55, rtol=0, atol=1e-12)


def test_monitor_path_fits_in_its_06_by_04_plane(curves):
    path = curves["monitor_path"]
    centre = np.array([0.55, 0.0, 0.40])
    for pts in (path.samples, path.position(np.linspace(0.0, path.length, 7001))):
        y, z = pts[:, 1] - centre[1], pts[:, 2] - centre[2]
        assert np.ptp(y) <= 0.6 + 1e-9
        assert np.ptp(z) <= 0.4
        assert np.abs(y).max() <= 0.3 + 1e-9
        assert np.abs(z).max() <= 0.2


def test_monitor_path_does_not_come_close_to_itself(curves):
    """Points more than 0.15 m apart in arc length are at least 5 cm apart in space (measured 6.4 cm)."""
    path = curves["monitor_path"]
    s = np.linspace(0.0, path.length, 3501)
    pts = path.position(s)
    sub = np.arange(0, s.size, 5)
    dist = np.linalg.norm(pts[sub, None, :] - pts[None, :, :], axis=-1)
    far_along = np.abs(s[sub, None] - s[None, :]) > 0.15
    assert dist[far_along].min() >= 0.05


def test_monitor_path_fit_is_a_quintic_bspline_within_01_mm(curves):
    """1 cm knots (the 2Δ floor) for the fit, halved by the arc-length re-parametrisation (|μ'| within 0.1 %)."""
    path = curves["monitor_path"]
    assert (path.basis, path.degree) == ("bspline", 5)
    assert path.fit_report.scores[-1][:2] == ("bspline", 355)  # the finest knots the tolerance rule tried
    np.testing.assert_allclose(np.diff(path.segments.breaks), path.length / 700, rtol=1e-9)
    assert path.fit_residual <= 1e-4
    assert path.fit_report.speed_error <= 1e-3


def test_monitor_path_turns_both_ways(curves):
    """The signed in-plane curvature changes sign (bumps), i.e. the path is not convex."""
    path = curves["monitor_path"]
    _, d1, d2 = path.evaluate(_interior(path))
    signed = np.cross(d1, d2)[:, 0]  # plane normal is x
    assert signed.max() > 20.0 and signed.min() < -20.0


# ----------------------------------------------------------------------- arc


def test_arc_osculating_centre_is_its_centre_everywhere(curves):
    arc = curves["arc"]
    s = np.linspace(0.0, arc.length, 2001)
    dist = np.linalg.norm(arc.osculating_center(s) - [0.5, 0.0, 0.3], axis=-1)
    assert dist.max() <= 1e-3  # measured 2.7e-5


def test_arc_bulges_along_plus_x_of_its_centre(curves):
    arc = curves["arc"]
    pts = arc.position(np.linspace(0.0, arc.length, 501))
    np.testing.assert_allclose(np.linalg.norm(pts - [0.5, 0.0, 0.3], axis=-1), 0.1, atol=1e-5)
    assert (pts[:, 0] >= 0.5 - 1e-3).all()
    np.testing.assert_allclose(pts[:, 2], 0.3, atol=1e-15)


def test_arc_centre_is_an_ambiguous_closest_point(curves):
    assert curves["arc"].closest([0.5, 0.0, 0.3]).ambiguous


# --------------------------------------------------------------- other shapes


@pytest.mark.parametrize("name", ["circle", "ellipse", "figure_eight", "corner_path"])
def test_planar_shapes_lie_in_the_xy_plane_at_the_workspace_height(curves, name):
    pts = curves[name].position(np.linspace(0.0, curves[name].length, 501))
    np.testing.assert_allclose(pts[:, 2], library.WORKSPACE_CENTER[2], rtol=0, atol=1e-12)


def test_plane_and_center_arguments_move_the_shape():
    c = library.circle(radius=0.05, center=(0.1, 0.2, 0.3), plane="yz")
    pts = c.position(np.linspace(0.0, c.length, 301))
    np.testing.assert_allclose(pts[:, 0], 0.1, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(pts[:, 1:] - [0.2, 0.3], axis=-1), 0.05, atol=1e-5)


def test_corner_path_passes_near_its_corners(curves):
    """The fit rounds the corners but stays within a few mm of the staircase."""
    path = curves["corner_path"]
    pts = path.position(np.linspace(0.0, path.length, 6001))
    first = np.asarray(library.WORKSPACE_CENTER) - [0.15, 0.15, 0.0]  # centred: 3 steps of 10 cm
    for corner in ([0.1, 0.0, 0.0], [0.1, 0.1, 0.0], [0.2, 0.1, 0.0], [0.2, 0.2, 0.0]):
        assert np.linalg.norm(pts - (first + corner), axis=-1).min() < 3e-3
    np.testing.assert_allclose(pts[0], first, atol=3e-3)


# -------------------------------------------------------------------- errors


def test_make_curve_unknown_name_lists_the_names():
    with pytest.raises(VFError) as info:
        library.make_curve("nope")
    message = str(info.value)
    assert "'nope'" in message
    for name in library.CURVES:
        assert name in message


@pytest.mark.parametrize(
    "name, kwargs, match",
    [
        ("circle", dict(radius=-1), "radius must be > 0"),
        ("circle", dict(plane="xw"), "plane must be one of"),
        ("arc", dict(angle=7.0), "angle must be < 2π"),
        ("ellipse", dict(a=0.0), "a must be > 0"),
        ("helix", dict(pitch=np.nan), "pitch must be finite"),
        ("corner_path", dict(n_steps=0), "n_steps must be >= 1"),
        ("monitor_path", dict(length=1.0), "shorter than the plain meander"),
        ("monitor_path", dict(length=50.0), "does not fit"),
        ("figure_eight", dict(center=(0.0, 0.0)), r"center must have shape \(3,\)"),
    ],
)
def test_bad_library_arguments_raise(name, kwargs, match):
    with pytest.raises(VFError, match=match):
        library.make_curve(name, **kwargs)


def test_library_curves_are_curves(curves):
    assert all(isinstance(c, Curve) for c in curves.values())
