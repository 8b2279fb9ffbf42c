"""The virtual mechanism (eqs. 18-20) on a line, against its closed form."""

import numpy as np
import pytest

from vf_envs.phase import make_updater


@pytest.mark.parametrize(("k", "b"), [(200.0, 15.0), (50.0, (30.0, 5.0, 5.0))])
def test_one_step_is_eq_20_on_a_line(line, k, b):
    """On μ(s) = (s, 0, 0): ṡ = (k_x (x_x - s) + b_x ẋ_x) / b_x, s by one Euler step, s̈ by a backward difference.

    The off-line components of x and ẋ do no work along the line and must not move the phase.
    """
    upd = make_updater("vm", stiffness=k, damping=b)
    upd.reset(line, 0.2)
    kx, bx = k, (b if np.isscalar(b) else b[0])
    x, xd = np.array([0.21, 0.03, -0.02]), np.array([0.05, 0.4, 0.3])
    st = upd.update(x, xd)
    sdot = (kx * (x[0] - 0.2) + bx * xd[0]) / bx
    assert st.sdot == pytest.approx(sdot, rel=1e-9)
    assert st.s == pytest.approx(0.2 + sdot * upd.dt, rel=1e-12)
    assert st.sddot == pytest.approx(sdot / upd.dt, rel=1e-9)
    assert upd.diagnostics.residual == pytest.approx(0.0, abs=1e-9)  # μ'ᵀF = 0 (eq. 19) after the step
