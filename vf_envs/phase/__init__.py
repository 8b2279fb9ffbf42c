"""Phase updaters: where the reference point μ(s) sits on the curve.

Built in (see :func:`available_updaters`):

========== =========================================== ==========
name       method                                      paper
========== =========================================== ==========
gn         one Gauss-Newton step per tick              eq. 7
lqt        minimum-jerk LQT solved as MPC               eqs. 12-16
vm         virtual mechanism                            eq. 20
analytic   rate of the nearest point, capped            eq. 10
exact      global nearest-point oracle every tick       eq. 5
gc         none: gravity compensation, no fixture       Sec. IV-C
========== =========================================== ==========

>>> from vf_envs.phase import make_updater
>>> upd = make_updater("lqt", dt=0.01)
>>> state = upd.reset(curve, s0=0.0)          # doctest: +SKIP
>>> state = upd.update(x, xdot)               # doctest: +SKIP
"""

from vf_envs.phase.base import Diagnostics, PhaseState, PhaseUpdater, UpdaterConfig
from vf_envs.phase.registry import (
    available_updaters,
    builtin_updaters,
    get_updater_class,
    make_updater,
    register_updater,
)

# Importing the built-in updaters registers them.
from vf_envs.phase.analytic import AnalyticRateConfig, AnalyticRateUpdater  # noqa: E402  isort: skip
from vf_envs.phase.exact import ExactConfig, ExactUpdater  # noqa: E402  isort: skip
from vf_envs.phase.gauss_newton import GaussNewtonConfig, GaussNewtonUpdater  # noqa: E402  isort: skip
from vf_envs.phase.lqt import PRESETS, LQTConfig, LQTDiagnostics, LQTUpdater  # noqa: E402  isort: skip
from vf_envs.phase.null import GravityCompensation  # noqa: E402  isort: skip
from vf_envs.phase.virtual_mechanism import VirtualMechanismConfig, VirtualMechanismUpdater  # noqa: E402  isort: skip
from vf_envs.phase.replay import ReplayResult, replay  # noqa: E402  isort: skip

__all__ = [
    "PRESETS",
    "AnalyticRateConfig",
    "AnalyticRateUpdater",
    "Diagnostics",
    "ExactConfig",
    "ExactUpdater",
    "GaussNewtonConfig",
    "GravityCompensation",
    "GaussNewtonUpdater",
    "LQTConfig",
    "LQTDiagnostics",
    "LQTUpdater",
    "PhaseState",
    "PhaseUpdater",
    "ReplayResult",
    "UpdaterConfig",
    "VirtualMechanismConfig",
    "VirtualMechanismUpdater",
    "available_updaters",
    "builtin_updaters",
    "get_updater_class",
    "make_updater",
    "register_updater",
    "replay",
]
