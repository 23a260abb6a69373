"""Chained-form transforms: Psi, Omega1, R2 = R Omega1, R2' u against finite differences and (8)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from nonholo_pin.model.chained import Heading, XAligned

from .oracles.projection import chained_null_space, chained_null_space_dot_u

TRANSFORMS = [XAligned(), Heading()]


def chain_rhs(x, u):
    out = np.empty_like(x)
    out[0], out[1] = u[0], u[1]
    out[2:] = x[1:-1] * u[0]
    return out


def _unicycle(s, nu):
    return np.array([nu[0] * np.cos(s[2]), nu[0] * np.sin(s[2]), nu[1]])


@pytest.mark.parametrize("tr", TRANSFORMS, ids=lambda t: t.name)
def test_psi_omega1_give_the_chained_ode(tr):
    rng = np.random.default_rng(20)
    h = 1e-6
    for _ in range(100):
        s = np.array([*rng.uniform(-2, 2, 2), rng.uniform(-1.2, 1.2)])
        u = rng.normal(size=2)
        nu = tr.nu_from_u(s, u)
        assert tr.u_from_nu(s, nu) == pytest.approx(u, abs=1e-12)
        assert tr.omega1(s) @ u == pytest.approx(nu, abs=1e-12)
        assert tr.state_from_x(tr.psi(s)) == pytest.approx(s, abs=1e-12)
        sd = _unicycle(s, nu)
        x_dot = (tr.psi(s + h * sd) - tr.psi(s - h * sd)) / (2 * h)
        assert np.abs(x_dot - chain_rhs(tr.psi(s), u)).max() <= 1e-7
        om_dot = (tr.omega1(s + h * sd) - tr.omega1(s - h * sd)) / (2 * h)
        assert np.abs(om_dot @ u - tr.omega1_dot_u(s, u)).max() <= 1e-7
        du = rng.normal(size=2)
        assert tr.nu_dot(s, u, du) == pytest.approx(tr.omega1(s) @ du + tr.omega1_dot_u(s, u), abs=1e-12)


@pytest.mark.parametrize("tr", TRANSFORMS, ids=lambda t: t.name)
def test_R2_and_R2_dot_u_against_finite_differences(diffdrive, tr):
    """v = R2 u satisfies J v = 0 and (d/dt R2) u equals central differences along the motion."""
    rng = np.random.default_rng(21)
    h = 1e-6
    for _ in range(50):
        q = diffdrive.configuration(*rng.uniform(-2, 2, 2), rng.uniform(-1.2, 1.2))
        u = rng.normal(size=2)
        R2 = chained_null_space(diffdrive, tr, q)
        v = R2 @ u
        assert np.abs(diffdrive.constraint_jacobian(q) @ R2).max() <= 1e-12
        fd = (chained_null_space(diffdrive, tr, pin.integrate(diffdrive.model, q, h * v))
              - chained_null_space(diffdrive, tr, pin.integrate(diffdrive.model, q, -h * v))) / (2 * h)
        assert np.abs(fd @ u - chained_null_space_dot_u(diffdrive, tr, q, u)).max() <= 1e-6


@pytest.mark.parametrize("tr", TRANSFORMS, ids=lambda t: t.name)
def test_robot_kinematics_follow_the_chained_ode(diffdrive, tr):
    """Integrate q' = R2(q) u(t) on the robot and x' = (8) on its own: Psi(q(t)) = x(t)."""
    rng = np.random.default_rng(22)
    a0, a1, w = rng.normal(scale=0.3, size=(3, 2))
    u_of = lambda t: a0 + a1 * np.sin(w * t + 0.3) + np.array([0.6, 0.0])  # noqa: E731
    q = diffdrive.configuration(0.3, -0.2, 0.1)
    x = tr.psi(diffdrive.vehicle_pose(q))
    dt, T = 1e-3, 3.0
    model = diffdrive.model
    for k in range(int(T / dt)):
        t = k * dt
        # RK4 on both, Lie-group stages for the robot (tangent space at the step start)
        f = lambda qq, tt: chained_null_space(diffdrive, tr, qq) @ u_of(tt)  # noqa: E731
        k1 = f(q, t)
        k2 = f(pin.integrate(model, q, 0.5 * dt * k1), t + 0.5 * dt)
        k3 = f(pin.integrate(model, q, 0.5 * dt * k2), t + 0.5 * dt)
        k4 = f(pin.integrate(model, q, dt * k3), t + dt)
        q = pin.integrate(model, q, dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
        g = lambda xx, tt: chain_rhs(xx, u_of(tt))  # noqa: E731
        m1 = g(x, t)
        m2 = g(x + 0.5 * dt * m1, t + 0.5 * dt)
        m3 = g(x + 0.5 * dt * m2, t + 0.5 * dt)
        m4 = g(x + dt * m3, t + dt)
        x = x + dt / 6 * (m1 + 2 * m2 + 2 * m3 + m4)
    assert np.abs(tr.psi(diffdrive.vehicle_pose(q)) - x).max() <= 1e-6


def test_x_aligned_singularity_is_reported():
    tr = XAligned()
    assert tr.singularity(np.array([0, 0, 0.5])) is None
    assert "singularity" in tr.singularity(np.array([0, 0, 1.5]))
    assert Heading().singularity(np.array([0, 0, np.pi / 2])) is None
