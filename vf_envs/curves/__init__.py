"""Curves for virtual fixtures: spatial sampling, basis fits and geometry.

>>> from vf_envs.curves import Curve
>>> curve = Curve.from_points(points, spacing=0.005)   # doctest: +SKIP
>>> curve.length, curve.position(0.1), curve.closest([0.5, 0.0, 0.3]).s   # doctest: +SKIP
"""

from vf_envs.curves.bases import BezierSegments, bernstein_design, fit_bernstein, fit_bspline
from vf_envs.curves.curve import BASES, ClosestPoint, Curve
from vf_envs.curves.sampling import SpatialSamples, spatial_sampling

__all__ = [
    "BASES",
    "BezierSegments",
    "ClosestPoint",
    "Curve",
    "SpatialSamples",
    "bernstein_design",
    "fit_bernstein",
    "fit_bspline",
    "spatial_sampling",
]
