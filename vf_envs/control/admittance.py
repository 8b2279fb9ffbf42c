"""Cartesian admittance of the virtual fixture (paper eq. 17).

    M μ̂̈ + B μ̂̇ + K (μ̂ - μ(s)) = F                          (eq. 17, "static")

M, B, K diagonal; defaults m = 1.5 kg, b = 15 N s/m, k = 200 N/m (Sec.
IV-A; the paper's "N m" for k is a typo): ω_n = √(k/m) ≈ 11.5 rad/s,
ζ = b / (2√(km)) ≈ 0.43, static deflection F/k (5 cm for 10 N).

Eq. 17 as printed (``"static"``) is the default: the paper writes it so,
and chooses m and b "to achieve good tracking and low manipulator inertia",
which the static form gives along the curve too. The ``"relative"`` form
puts the dynamics on the deviation from the moving reference,
M(μ̂̈ - μ̈) + B(μ̂̇ - μ̇) + K(μ̂ - μ) = F, with μ̇, μ̈ from eq. 4 (one reading
of Sec. II-C, "given the generation of the reference trajectories outlined
in (4)"). Along the curve it resists nothing, and inside a bend, fed by a
phase that follows the EE, it is not passive: under GN a real Panda would
stop within seconds of the first reach in center reaching (docs/design.md
§7.2). Both are discretised exactly
(zero-order hold of F and of the reference over one step, matrix exponential
per axis), so the update is stable at any step and reproduces the continuous
step response.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sl

from vf_envs._numba_cache import kernel
from vf_envs._validation import choice, nonnegative_weights, positive_float
from vf_envs.errors import VFError

__all__ = [
    "ADMITTANCE_FORMS",
    "DEFAULT_ADMITTANCE_FORM",
    "Admittance",
    "AdmittanceConfig",
    "admittance_step",
    "check_admittance_form",
    "renamed_keyword",
]

#: Forms of the admittance, the default first: eq. 17 as printed, or relative to the moving reference.
ADMITTANCE_FORMS = ("static", "relative")
#: The default form (the one place it is set; the envs' ``-v0`` used "relative").
DEFAULT_ADMITTANCE_FORM = ADMITTANCE_FORMS[0]


def check_admittance_form(value: Any, name: str = "admittance_form") -> str:
    """Validate an admittance form name ("moving", its former name, maps to "relative" with a warning)."""
    if value == "moving":
        warnings.warn(f"{name}='moving' is now called 'relative'", DeprecationWarning, stacklevel=3)
        return "relative"
    return choice(name, value, ADMITTANCE_FORMS)


def renamed_keyword(new: str, old: str, new_value: Any, old_value: Any, default: Any, stacklevel: int = 3) -> Any:
    """The value of keyword ``new``, given as ``new_value`` or, under its former name ``old``, as ``old_value``.

    ``old_value`` None: not given, ``new_value`` stands. Given: it stands, with a DeprecationWarning that also
    names the ``new_value`` it overrides where that is not ``default`` (a registered env's own keyword, e.g.
    ``-v0``'s ``admittance_form="relative"``, which a user of the former name means to override).
    """
    if old_value is None:
        return new_value
    overrides = f" (it overrides {new}={new_value!r})" if new_value != default and new_value != old_value else ""
    warnings.warn(f"{old}= is now called {new}=; {old}= will be removed{overrides}", DeprecationWarning,
                  stacklevel=stacklevel)  # fmt: skip
    return old_value


@dataclass(frozen=True, init=False)
class AdmittanceConfig:
    """Parameters of eq. 17 (per-axis diagonals, scalars broadcast).

    Attributes:
        mass: m [kg], > 0.
        damping: b [N s/m], >= 0.
        stiffness: k [N/m], >= 0 (0: free admittance without a fixture).
        admittance_form: "static" (eq. 17 as printed, the default) or
            "relative" (M(μ̂̈ - μ̈) + B(μ̂̇ - μ̇) + K(μ̂ - μ) = F). Its
            former name ``reference`` and "moving", the former name of
            "relative", are accepted with a DeprecationWarning.
    """

    mass: float | tuple[float, float, float]
    damping: float | tuple[float, float, float]
    stiffness: float | tuple[float, float, float]
    admittance_form: str

    def __init__(
        self,
        mass: float | tuple[float, float, float] = 1.5,
        damping: float | tuple[float, float, float] = 15.0,
        stiffness: float | tuple[float, float, float] = 200.0,
        admittance_form: str = DEFAULT_ADMITTANCE_FORM,
        *,
        reference: str | None = None,
    ) -> None:
        form = renamed_keyword("admittance_form", "reference", admittance_form, reference, DEFAULT_ADMITTANCE_FORM)
        mass = nonnegative_weights("mass", mass)
        if (mass <= 0).any():
            raise VFError(f"mass must be > 0 on every axis, got {mass.tolist()}")
        object.__setattr__(self, "mass", tuple(mass))
        object.__setattr__(self, "damping", tuple(nonnegative_weights("damping", damping)))
        object.__setattr__(self, "stiffness", tuple(nonnegative_weights("stiffness", stiffness)))
        object.__setattr__(self, "admittance_form", check_admittance_form(form))

    @property
    def reference(self) -> str:
        """Deprecated name of :attr:`admittance_form`."""
        warnings.warn("AdmittanceConfig.reference is now called admittance_form", DeprecationWarning, stacklevel=2)
        return self.admittance_form

    @property
    def relative(self) -> bool:
        """Whether the form is "relative" (the dynamics on the deviation from the moving reference)."""
        return self.admittance_form == "relative"

    @property
    def natural_frequency(self) -> np.ndarray:
        """ω_n = √(k/m) per axis [rad/s]."""
        return np.sqrt(np.array(self.stiffness) / np.array(self.mass))

    @property
    def damping_ratio(self) -> np.ndarray:
        """ζ = b / (2√(km)) per axis (inf where k = 0)."""
        k, m, b = (np.array(v) for v in (self.stiffness, self.mass, self.damping))
        with np.errstate(divide="ignore"):
            return b / (2.0 * np.sqrt(k * m))


class Admittance:
    """Exact discrete-time integration of eq. 17 at a fixed step ``dt``.

    State: μ̂ (``position``) and μ̂̇ (``velocity``), (3,) each [m, m/s].
    """

    def __init__(self, config: AdmittanceConfig | None = None, dt: float = 0.001, **options: Any) -> None:
        if config is None:
            config = AdmittanceConfig(**options)
        elif options:
            raise VFError("pass either an AdmittanceConfig or keyword options, not both")
        self.config = config
        self.dt = positive_float("dt", dt)
        m, b, k = (np.array(v) for v in (config.mass, config.damping, config.stiffness))
        self._m, self._b, self._k = m, b, k
        # Per axis: z = [e, ė], ż = Ac z + Bc F with Bc = [0, 1/m] (1/m is inside B_d).
        self._ad = np.empty((3, 2, 2))
        self._bd = np.empty((3, 2))
        for i in range(3):
            aug = np.zeros((3, 3))
            aug[:2, :2] = [[0.0, 1.0], [-k[i] / m[i], -b[i] / m[i]]]
            aug[1, 2] = 1.0 / m[i]
            phi = sl.expm(aug * self.dt)
            self._ad[i], self._bd[i] = phi[:2, :2], phi[:2, 2]
        self._zero = np.zeros(3)
        #: Rows μ̂, μ̂̇, μ̂̈ and, for the "relative" form, the reference μ, μ̇ of
        #: the previous step (5, 3); updated in place by :meth:`step`.
        self.state = np.zeros((5, 3))
        self._relative = config.relative

    @property
    def position(self) -> np.ndarray:
        """μ̂ [m] (a view of :attr:`state`)."""
        return self.state[0]

    @property
    def velocity(self) -> np.ndarray:
        """μ̂̇ [m/s] (a view of :attr:`state`)."""
        return self.state[1]

    @property
    def acceleration(self) -> np.ndarray:
        """μ̂̈ [m/s²] (a view of :attr:`state`)."""
        return self.state[2]

    @property
    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A_d (3, 2, 2), B_d (3, 2), [m; b; k] (3, 3)) of the exact discretisation."""
        return self._ad, self._bd, np.vstack([self._m, self._b, self._k])

    def reset(
        self,
        position: np.ndarray,
        velocity: np.ndarray | None = None,
        reference: np.ndarray | None = None,
        reference_velocity: np.ndarray | None = None,
    ) -> None:
        """Set μ̂ and μ̂̇ (copied in), μ̂̈ = 0, and the current reference μ, μ̇.

        The reference matters to the "relative" form, which carries the
        deviation μ̂ - μ over; it defaults to μ̂ itself (no deviation).
        """
        self.state[0] = position
        self.state[1] = 0.0 if velocity is None else velocity
        self.state[2] = 0.0
        self.state[3] = self.state[0] if reference is None else reference
        self.state[4] = 0.0 if reference_velocity is None else reference_velocity

    def step(
        self,
        force: np.ndarray,
        reference: np.ndarray,
        reference_velocity: np.ndarray | None = None,
        reference_acceleration: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance one ``dt`` with F and μ(s) held over the step.

        Args:
            force: measured force F (3,) [N].
            reference: μ(s) (3,) [m].
            reference_velocity: μ̇ (eq. 4), used by the "relative" form only
                (zero if omitted).
            reference_acceleration: μ̈ (eq. 4), likewise.

        Returns:
            (μ̂, μ̂̇, μ̂̈) after the step -- the command of the inner controller
            (views of :attr:`state`, overwritten by the next step).
        """
        zero, relative = self._zero, self._relative
        admittance_step(relative, self._ad, self._bd, self._m, self._b, self._k, self.state, force, reference,
                        zero if reference_velocity is None or not relative else reference_velocity,
                        zero if reference_acceleration is None or not relative else reference_acceleration)  # fmt: skip
        return self.position, self.velocity, self.acceleration


@kernel
def admittance_step(relative, ad, bd, m, b, k, state, force, ref, ref_d, ref_dd):  # pragma: no cover - compiled
    """In place on state = [μ̂; μ̂̇; μ̂̈; μ_prev; μ̇_prev]: one exact step.

    "static": μ̂ is the state and the reference μ is held over the step, so
    the deviation entering the step is μ̂ - μ (new reference).
    "relative": the deviation e = μ̂ - μ(t) itself obeys eq. 17 whatever μ(t)
    does, so it is carried over from the previous reference and μ̂ = μ + e.
    """
    for i in range(3):
        if relative:
            e = state[0, i] - state[3, i]
            ed = state[1, i] - state[4, i]
            state[3, i] = ref[i]
            state[4, i] = ref_d[i]
        else:
            e = state[0, i] - ref[i]
            ed = state[1, i]
        e_n = ad[i, 0, 0] * e + ad[i, 0, 1] * ed + bd[i, 0] * force[i]
        ed_n = ad[i, 1, 0] * e + ad[i, 1, 1] * ed + bd[i, 1] * force[i]
        state[0, i] = ref[i] + e_n
        state[1, i] = ref_d[i] + ed_n
        state[2, i] = ref_dd[i] + (force[i] - b[i] * ed_n - k[i] * e_n) / m[i]
