"""The fixture controller: everything between the phase and the joint torques, in one object.

One control tick (docs/design.md §1), given the phase state (s, ṡ, s̈) of the
updater and the measured force and robot state:

1. the reference of eq. 4, μ(s), μ̇ = μ'ṡ, μ̈ = μ''ṡ² + μ's̈, with ṡ and s̈
   low-passed first at ``reference_cutoff`` in the relative form (the filter
   of docs/design.md §7.3);
2. the admittance (eq. 17, "static", or relative to the moving reference,
   "relative"; :mod:`vf_envs.control.admittance`), advanced exactly over one step;
3. the Cartesian inverse dynamics tracking (μ̂, μ̂̇, μ̂̈) with the fixed tool
   orientation and the measured force compensated
   (:func:`vf_envs.control.cartesian.osc_torque`), on the robot's own bias
   forces: MuJoCo's bias minus the weight of the operator's hand, which the
   person carries.

Under an updater that does not guide (``"gc"``, :mod:`vf_envs.phase.null`)
the tick commands those bias torques only. Steps 1-3 run in one compiled
function (:func:`vf_envs.control.loop.fixture_tick`); the admittance's state
is the :class:`~vf_envs.control.admittance.Admittance` object's, advanced by
the same kernel as :meth:`Admittance.step`.
"""

from __future__ import annotations

import math

import numpy as np

from vf_envs._validation import bounded_float, positive_float
from vf_envs.control.admittance import Admittance, AdmittanceConfig
from vf_envs.control.cartesian import CartesianGains
from vf_envs.control.loop import FixtureLoop, fixture_tick
from vf_envs.curves import Curve
from vf_envs.errors import VFError

__all__ = ["FixtureController"]


class FixtureController:
    """Reference, admittance and inverse dynamics of one robot on one curve.

    Args:
        curve: the fixture's curve.
        guides: False for gravity compensation only (no fixture).
        admittance: the admittance's parameters and form.
        gains: the inverse-dynamics gains.
        dt: the control period [s] (the admittance's step).
        reference_cutoff: first-order low-pass of ṡ, s̈ in the relative form
            [Hz]; None for none.
        torque_limits: (n,) symmetric joint torque limits [N m].
        home: (n,) posture of the null-space task [rad].
    """

    def __init__(
        self,
        curve: Curve,
        *,
        guides: bool = True,
        admittance: AdmittanceConfig | None = None,
        gains: CartesianGains | None = None,
        dt: float = 0.001,
        reference_cutoff: float | None = 20.0,
        torque_limits: np.ndarray,
        home: np.ndarray,
    ) -> None:
        if not isinstance(curve, Curve):
            raise VFError(f"curve must be a Curve, got {type(curve).__name__}")
        self.curve = curve
        self.guides = bool(guides)
        self.dt = positive_float("dt", dt)
        self.admittance = Admittance(AdmittanceConfig() if admittance is None else admittance, dt=self.dt)
        self.gains = CartesianGains() if gains is None else gains
        if not isinstance(self.gains, CartesianGains):
            raise VFError(f"gains must be a CartesianGains, got {type(gains).__name__}")
        self.reference_cutoff = None if reference_cutoff is None else bounded_float(
            "reference_cutoff", reference_cutoff, 1e-3, 0.5 / self.dt,
            "Hz: from a thousandth of a hertz to the control rate's Nyquist frequency, 0.5/dt", low_open=True)
        self._alpha = 0.0 if reference_cutoff is None else 1.0 - math.exp(-2.0 * math.pi * self.reference_cutoff * dt)
        self.torque_limits = np.array(torque_limits, dtype=np.float64)
        self.home = np.array(home, dtype=np.float64)
        self._gain_array = self.gains.as_array()
        self._matrices = self.admittance.matrices
        self._relative = self.admittance.config.relative
        #: μ(s) of the last tick [m].
        self.mu = np.zeros(3)
        #: The joint torques of the last tick [N m].
        self.tau = np.zeros(self.torque_limits.shape[0])
        self._phase = np.zeros(3)
        #: ṡ, s̈ after the low-pass (the filter's state, advanced in place by :func:`fixture_tick`).
        self._rates = np.zeros(2)
        self.rotation = np.eye(3)
        self._loop = self._make_loop()

    def _make_loop(self) -> FixtureLoop:
        seg = self.curve.kernel_segments  # a closed curve: its phase may step past the seam before it wraps
        ad, bd, mbk = self._matrices
        return FixtureLoop(self.guides, self._relative, self.reference_cutoff is not None, self._alpha, self._rates,
                           seg.breaks, seg.h0, seg.h1, seg.h2, ad, bd, mbk, self.admittance.state, self.mu,
                           self.rotation, self.home, self._gain_array, self.torque_limits, self.tau)  # fmt: skip

    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "_loop"}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._loop = self._make_loop()

    def loop_state(self) -> FixtureLoop:
        """This controller's parameters and state as :func:`~vf_envs.control.loop.fixture_tick` takes them.

        The record holds the controller's own arrays: the env's compiled tick loop advances this controller.
        """
        return self._loop

    @property
    def admittance_form(self) -> str:
        """The admittance form, "static" or "relative"."""
        return self.admittance.config.admittance_form

    @property
    def mu_hat(self) -> np.ndarray:
        """The admittance's command μ̂ [m] (view)."""
        return self.admittance.state[0]

    @property
    def mu_hat_acc(self) -> np.ndarray:
        """The admittance's μ̂̈ [m/s²], the controller's feed-forward (view)."""
        return self.admittance.state[2]

    def reset(self, position: np.ndarray, s0: float, rotation: np.ndarray) -> None:
        """μ̂ at ``position`` at rest, the reference at μ(s0), the filter at zero; hold ``rotation``."""
        self.admittance.reset(position, reference=self.curve.position(s0))
        self._rates[:] = 0.0
        self.rotation[:] = rotation
        self.mu[:] = self.curve.position(s0)
        self.tau[:] = 0.0

    def tick(self, phase, force, x, jac, jminv, bias, jac_com, weight, q, qd, rot) -> np.ndarray:
        """Torques for one control tick (:attr:`tau`, updated in place and returned).

        The env's compiled loop runs the same function
        (:func:`vf_envs.control.loop.fixture_tick`) with this controller's state.

        Args:
            phase: the updater's (s, ṡ, s̈) (a PhaseState or a sequence).
            force: measured force F (3,) [N].
            x: measured EE position (3,) [m].
            jac: J (6, nv) at the EE.
            jminv: J M⁻¹ (6, nv).
            bias: MuJoCo's bias forces (nv,).
            jac_com: the Jacobian of the handle's centre of mass (3, nv).
            weight: the hand's weight m_h g (3,); J_comᵀ m_h g is added to ``bias`` (the person carries it).
            q: measured joint positions (n,).
            qd: measured joint velocities (n,).
            rot: EE rotation (3, 3).
        """
        buf = self._phase
        if self.guides:
            buf[0], buf[1], buf[2] = (phase.s, phase.sdot, phase.sddot) if hasattr(phase, "sdot") else phase
        fixture_tick(self._loop, buf, force, jac, jminv, bias, jac_com, weight, q, qd, x, rot)
        return self.tau
