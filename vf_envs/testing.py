"""The phase-updater checker, :mod:`vf_envs.phase.checker`, under the name it was first published with.

``import vf_envs.testing`` and ``from vf_envs.testing import check_updater``
keep working: this module is :mod:`vf_envs.phase.checker` itself (one module
object, so that its functions, its docstring and anything patched in it are
the checker's).
"""

import sys

from vf_envs.phase import checker

sys.modules[__name__] = checker
