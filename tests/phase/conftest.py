import numpy as np
import pytest

from vf_envs.curves import Curve, library

ORIGIN = (0.0, 0.0, 0.0)  # the analytic checks place the circle about the origin


@pytest.fixture(scope="session")
def line() -> Curve:
    """Straight 0.5 m line along x."""
    return Curve.from_points([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]], spacing=0.005)


@pytest.fixture(scope="session")
def circle() -> Curve:
    """Circle r = 0.1 m about the origin in the xy plane, seam at -π/2."""
    return library.circle(radius=0.1, center=ORIGIN)


@pytest.fixture(scope="session")
def monitor() -> Curve:
    return library.monitor_path()


def circle_s(angle: float, radius: float = 0.1) -> float:
    """Arc length of the point at ``angle`` on the library circle (start -π/2, CCW)."""
    return radius * ((angle + np.pi / 2) % (2 * np.pi))
