"""Module boundaries: no module of the package reads another object's private attribute.

A component hands what others need through public methods and records (the tick loop's, docs/design.md §1), so
an attribute ``obj._name`` is read only on ``self`` or ``cls``. The exceptions are named here with their reasons.
"""

import ast
from pathlib import Path

import vf_envs

PACKAGE = Path(vf_envs.__file__).resolve().parent

#: (attribute, why it may be read on another object).
ALLOWED = {
    "_address": "MuJoCo's bindings give an MjModel's and an MjData's C pointer only as `_address`; the compiled "
    "loop passes it to MuJoCo's C functions (vf_envs.sim.mjc)",
}


def private_reads(source: str) -> list[tuple[int, str]]:
    """(line, expression) of every ``obj._name`` in ``source`` with ``obj`` not ``self``/``cls``, outside ALLOWED."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Attribute) or not node.attr.startswith("_") or node.attr.startswith("__"):
            continue
        if isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"):
            continue
        if node.attr not in ALLOWED:
            found.append((node.lineno, ast.unparse(node)))
    return sorted(found)


def test_no_module_reads_a_private_attribute_of_another_object():
    found = [f"{path.relative_to(PACKAGE)}:{line}: {expr}" for path in sorted(PACKAGE.rglob("*.py"))
             for line, expr in private_reads(path.read_text(encoding="utf-8"))]  # fmt: skip
    assert not found, "private attributes read across a boundary:\n" + "\n".join(found)


def test_the_check_sees_a_private_read():
    source = "def f(sim):\n    return sim._jac_com, self._ok, cls._ok, sim.model._address, sim.__class__\n"
    assert private_reads(source) == [(2, "sim._jac_com")]
