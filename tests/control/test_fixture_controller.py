"""The fixture controller's compiled tick against a plain-numpy implementation of the same equations.

Reference implementation, written from the equations and nothing else: eq. 4 (μ̇ = μ'ṡ, μ̈ = μ''ṡ² + μ's̈, with the
first-order low-pass of ṡ, s̈ in the relative form), eq. 17 in both forms integrated exactly (the matrix exponential
of the augmented per-axis system, from scipy), and the operational-space law of vf_envs.control.cartesian with Λ
from a dense inverse of J M⁻¹ Jᵀ (M from ``mj_fullM``). Several consecutive ticks on a Panda in a random state, with
the operator's hand mass on the handle, agree to 1e-10.
"""

import math

import mujoco
import numpy as np
import pytest
import scipy.linalg as sl

from vf_envs.control import AdmittanceConfig, CartesianGains, FixtureController
from vf_envs.curves import library
from vf_envs.sim import panda_data
from vf_envs.sim.robot import PandaSim

DT = 0.001
CUTOFF = 20.0


class NumpyFixture:
    """Eqs. 4 and 17 and the OSC, one tick at a time, in numpy."""

    def __init__(self, curve, config, gains, home, limits, rotation):
        self.curve, self.config, self.gains = curve, config, gains
        self.home, self.limits, self.rotation = home, limits, rotation
        self.relative = config.admittance_form == "relative"
        self.alpha = 1.0 - math.exp(-2.0 * math.pi * CUTOFF * DT)

    def reset(self, x0, s0):
        self.pos, self.vel, self.acc = np.array(x0, dtype=float), np.zeros(3), np.zeros(3)
        self.ref, self.ref_d = self.curve.position(s0), np.zeros(3)
        self.rates = np.zeros(2)

    def _admittance(self, force, mu, mu_d, mu_dd):
        m, b, k = (np.array(v) for v in (self.config.mass, self.config.damping, self.config.stiffness))
        if self.relative:
            e, ed = self.pos - self.ref, self.vel - self.ref_d
        else:
            e, ed = self.pos - mu, self.vel.copy()
        for i in range(3):
            aug = np.array([[0.0, 1.0, 0.0], [-k[i] / m[i], -b[i] / m[i], 1.0 / m[i]], [0.0, 0.0, 0.0]])
            phi = sl.expm(aug * DT)
            e[i], ed[i] = phi[:2] @ np.array([e[i], ed[i], force[i]])
        self.pos, self.vel = mu + e, mu_d + ed
        self.acc = mu_dd + (force - b * ed - k * e) / m
        self.ref, self.ref_d = mu, mu_d

    def tick(self, phase, force, x, jac, minv, bias_robot, q, qd, rot):
        s, sd, sdd = phase
        if self.relative:
            self.rates += self.alpha * (np.array([sd, sdd]) - self.rates)
            sd, sdd = self.rates
        mu, d1, d2 = self.curve.evaluate(s)
        mu_d = d1 * sd if self.relative else np.zeros(3)
        mu_dd = d2 * sd**2 + d1 * sdd if self.relative else np.zeros(3)
        self._admittance(force, mu, mu_d, mu_dd)
        g = self.gains
        v = jac @ qd
        e_rot = 0.5 * sum(np.cross(rot[:, c], self.rotation[:, c]) for c in range(3))
        a = np.r_[self.acc + g.stiffness * (self.pos - x) + g.damping * (self.vel - v[:3]),
                  g.rotational_stiffness * e_rot - g.rotational_damping * v[3:]]  # fmt: skip
        lam = np.linalg.inv(jac @ minv @ jac.T + g.regularization * np.eye(6))
        tau0 = g.null_stiffness * (self.home - q) - g.null_damping * qd
        null = np.eye(len(q)) - jac.T @ lam @ jac @ minv
        tau = jac.T @ lam @ a + bias_robot - jac[:3].T @ force + null @ tau0
        return np.clip(tau, -self.limits, self.limits), mu


@pytest.fixture(scope="module")
def scene():
    curve = library.make_curve("demonstrated_arc")
    sim = PandaSim(curve)
    q0, rotation = sim.configuration_at(curve.position(0.1))
    return curve, sim, q0, rotation


def _robot_state(sim, rng, q0):
    sim.reset(q0 + rng.normal(0.0, 0.005, 7), hand_mass=0.4)
    sim.data.qvel[:7] = rng.normal(0.0, 0.05, 7)
    mujoco.mj_forward(sim.model, sim.data)
    jac, jminv = sim.jacobians()
    full = np.zeros((sim.nv, sim.nv))
    mujoco.mj_fullM(sim.model, sim.data, full)
    jac_com, weight = sim.weight_correction()
    bias = sim.data.qfrc_bias.copy()
    robot_bias = bias + jac_com.T @ weight
    return jac.copy(), jminv.copy(), np.linalg.inv(full), bias, jac_com.copy(), weight.copy(), robot_bias


@pytest.mark.parametrize("form", ["relative", "static"])
def test_compiled_tick_matches_the_numpy_equations(scene, form):
    curve, sim, q0, rotation = scene
    rng = np.random.default_rng(7)
    home = np.array(panda_data().home)
    config = AdmittanceConfig(admittance_form=form, mass=(1.5, 2.0, 1.2), damping=(15.0, 9.0, 20.0),
                              stiffness=(200.0, 150.0, 260.0))  # fmt: skip
    gains = CartesianGains()
    ctrl = FixtureController(curve, admittance=config, gains=gains, dt=DT, reference_cutoff=CUTOFF,
                             torque_limits=sim.torque_limits, home=home)  # fmt: skip
    ref = NumpyFixture(curve, config, gains, home, sim.torque_limits, rotation)
    x0 = curve.position(0.1) + rng.normal(0.0, 0.002, 3)
    ctrl.reset(x0, 0.1, rotation)
    ref.reset(x0, 0.1)
    s = 0.1
    for _ in range(6):  # consecutive ticks: the relative form carries its deviation and the filter its state
        s += 0.0002  # 0.2 m/s
        phase = (s, rng.normal(0.0, 0.3), rng.normal(0.0, 3.0))
        force = rng.normal(0.0, 2.0, 3)
        jac, jminv, minv, bias, jac_com, weight, robot_bias = _robot_state(sim, rng, q0)
        q, qd = sim.data.qpos[:7].copy(), sim.data.qvel[:7].copy()
        x = sim.ee_position() + rng.normal(0.0, 1e-4, 3)
        rot = sim.ee_rotation()
        tau = ctrl.tick(phase, force, x, jac, jminv, bias, jac_com, weight, q, qd, rot).copy()
        tau_ref, mu_ref = ref.tick(phase, force, x, jac, minv, robot_bias, q, qd, rot)
        np.testing.assert_allclose(ctrl.mu, mu_ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ctrl.mu_hat, ref.pos, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ctrl.mu_hat_acc, ref.acc, rtol=0, atol=1e-9)
        np.testing.assert_allclose(tau, tau_ref, rtol=0, atol=1e-10 * max(1.0, np.abs(tau_ref).max()))
        assert np.abs(tau).max() < sim.torque_limits.max()  # a state inside the limits: clipping does not hide errors


def test_without_guidance_the_tick_is_the_robots_own_bias(scene):
    """Under "gc" the torques are qfrc_bias + J_comᵀ m_h g: the arm's weight and dynamics, not the hand's weight."""
    curve, sim, q0, rotation = scene
    rng = np.random.default_rng(3)
    ctrl = FixtureController(curve, guides=False, torque_limits=sim.torque_limits, home=np.array(panda_data().home))
    ctrl.reset(curve.position(0.1), 0.1, rotation)
    jac, jminv, _, bias, jac_com, weight, robot_bias = _robot_state(sim, rng, q0)
    tau = ctrl.tick((0.1, 0.0, 0.0), np.ones(3), sim.ee_position(), jac, jminv, bias, jac_com, weight,
                    sim.data.qpos[:7], sim.data.qvel[:7], sim.ee_rotation())  # fmt: skip
    np.testing.assert_allclose(tau, np.clip(robot_bias, -sim.torque_limits, sim.torque_limits), atol=1e-12)
    assert np.abs(robot_bias - bias).max() > 0.1  # the hand's 0.4 kg matters
