"""MuJoCo's C functions for compiled code: the loop of physics ticks without a return to Python per tick.

numba calls each function by its symbol name (``numba.types.ExternalFunction``)
in the MuJoCo library that the ``mujoco`` bindings load (``libmujoco`` in the
package directory, made visible to numba's linker with
``llvmlite.binding.load_library_permanently``), so the same ``mjModel`` and
``mjData`` are shared. The pointers (``mjModel*``, ``mjData*``, array data)
are passed as ``size_t`` addresses (``model._address``, ``data._address``,
``array.ctypes.data``). Signatures from ``mujoco/include/mujoco/mujoco.h``
(MuJoCo >= 3.10: ``mj_solveM(m, d, x, y, n)``).

Calls by name, not by a ``ctypes`` function's address, keep the compiled
code free of this process's addresses, so the functions that call these are
cached on disk like the others (``cache=True``): the tick loop compiles once
per installation, not in every process (BENCHMARKS.md, "First run").
"""

from __future__ import annotations

import glob
import os

import llvmlite.binding as llvm
import mujoco
from numba import types

__all__ = ["LIBRARY", "mj_jacBodyCom", "mj_jacSite", "mj_solveM", "mj_step1", "mj_step2"]


def _library() -> str:
    folder = os.path.dirname(mujoco.__file__)
    found = sorted(glob.glob(os.path.join(folder, "libmujoco.so*")) + glob.glob(os.path.join(folder, "libmujoco*.dylib"))
                   + glob.glob(os.path.join(folder, "mujoco.dll")))  # fmt: skip
    if not found:
        raise ImportError(f"no MuJoCo shared library next to the bindings in {folder}")
    return found[0]


#: The MuJoCo shared library whose symbols the compiled code calls.
LIBRARY = _library()
llvm.load_library_permanently(LIBRARY)

_PTR = types.uintp

#: void mj_step1(const mjModel* m, mjData* d)
mj_step1 = types.ExternalFunction("mj_step1", types.void(_PTR, _PTR))
#: void mj_step2(const mjModel* m, mjData* d)
mj_step2 = types.ExternalFunction("mj_step2", types.void(_PTR, _PTR))
#: void mj_jacSite(const mjModel* m, const mjData* d, mjtNum* jacp, mjtNum* jacr, int site)
mj_jacSite = types.ExternalFunction("mj_jacSite", types.void(_PTR, _PTR, _PTR, _PTR, types.intc))
#: void mj_jacBodyCom(const mjModel* m, const mjData* d, mjtNum* jacp, mjtNum* jacr, int body)
mj_jacBodyCom = types.ExternalFunction("mj_jacBodyCom", types.void(_PTR, _PTR, _PTR, _PTR, types.intc))
#: void mj_solveM(const mjModel* m, mjData* d, mjtNum* x, const mjtNum* y, int n)
mj_solveM = types.ExternalFunction("mj_solveM", types.void(_PTR, _PTR, _PTR, _PTR, types.intc))
