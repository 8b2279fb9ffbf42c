"""vf_envs: virtual-fixture guidance with pluggable phase updaters.

Implements Braglia, Calinon and Biagiotti, "A Minimum-Jerk Approach to Handle
Singularities in Virtual Fixtures", IEEE RA-L 9(11), 2024: curves fitted to
demonstrations (:mod:`vf_envs.curves`) and the phase updaters that place the
reference point μ(s) on them (:mod:`vf_envs.phase`).
"""

from vf_envs.errors import VFError

__version__ = "0.1.0"

__all__ = ["VFError", "__version__"]
