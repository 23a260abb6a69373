"""Cascaded virtual law on the pure chained kinematics (n = 3..6): designed rate, analytic u_c'."""

from __future__ import annotations

import math

import numpy as np
import pytest

import nonholo_pin as nh
from nonholo_pin.control.cascade import gains_from_bandwidth, gains_from_poles, virtual_control

from .test_chained import chain_rhs

U1D = -0.8  # negative on purpose: sigma = -1 exercises the sign bookkeeping


def u_d(t):
    return np.array([U1D, 0.3 * np.cos(0.7 * t)]), np.array([0.0, -0.21 * np.sin(0.7 * t)])


def closed_loop(g, sigma):
    n = g.n

    def f(t, X):
        x, xd = X[:n], X[n:]
        ud, udd = u_d(t)
        # kinematic loop u = u_c; u_c itself does not depend on the u passed (only u_c' does)
        u_c, _ = virtual_control(g, sigma, x, x - xd, ud, ud, udd)
        return np.concatenate((chain_rhs(x, u_c), chain_rhs(xd, ud)))

    return f


def rk4(f, t, X, h):
    k1 = f(t, X)
    k2 = f(t + h / 2, X + h / 2 * k1)
    k3 = f(t + h / 2, X + h / 2 * k2)
    k4 = f(t + h, X + h * k3)
    return X + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


@pytest.mark.parametrize("n", [3, 4, 5, 6])
def test_error_decays_at_the_designed_rate(n):
    poles = -np.array([1.0, 1.3, 1.6, 1.9, 2.2])[: n - 1]
    g = gains_from_poles(poles, k1=2.0)
    designed = g.slowest_rate(abs(U1D))
    assert designed == pytest.approx(0.8)
    f = closed_loop(g, -1.0)
    X = np.concatenate((np.array([0.3, -0.2, 0.4, -0.3, 0.2, 0.1])[:n], np.zeros(n)))
    h, T = 5e-3, 40.0
    ts, ny = [], []
    for k in range(int(T / h)):
        X = rk4(f, k * h, X, h)
        ts.append((k + 1) * h)
        ny.append(np.linalg.norm(X[:n] - X[n:]))
    ts, ny = np.array(ts), np.array(ny)
    window = (ny < 1e-3 * ny[0]) & (ny > 1e-11)
    assert window.sum() > 100
    rate = -np.polyfit(ts[window], np.log(ny[window]), 1)[0]
    assert abs(rate - designed) <= 0.2 * designed, (rate, designed)


def _x_second_derivative(x, u):
    """x'' under (8) with constant u: x_i'' = x_(i-1)' u1."""
    out = np.zeros_like(x)
    out[2:] = chain_rhs(x, u)[1:-1] * u[0]
    return out


def test_u_c_dot_is_the_time_derivative_of_u_c_with_the_actual_u():
    """u_c' (analytic) = d/dt u_c along x' = (8) with an arbitrary actual u, x_d' = (8) with u_d."""
    g = gains_from_poles([-1.0, -1.5, -2.0], k1=1.5)
    n = g.n
    rng = np.random.default_rng(30)
    h = 1e-4
    for _ in range(30):
        x, xd = rng.normal(size=n), rng.normal(size=n)
        u = rng.normal(size=2)  # actual input, not u_c: off the kinematic loop
        t = rng.uniform(0, 10)

        def xd_at(dtau):
            X = xd.copy()
            for k in range(10):
                X = rk4(lambda tt, Z: chain_rhs(Z, u_d(tt)[0]), t + k * dtau / 10, X, dtau / 10)
            return X

        def uc_at(dtau):
            ud, udd = u_d(t + dtau)
            xx = x + dtau * chain_rhs(x, u) + 0.5 * dtau**2 * _x_second_derivative(x, u)  # exact to O(h^3)
            return virtual_control(g, -1.0, xx, xx - xd_at(dtau), u, ud, udd)[0]

        ud, udd = u_d(t)
        fd = (uc_at(h) - uc_at(-h)) / (2 * h)
        _, uc_dot = virtual_control(g, -1.0, x, x - xd, u, ud, udd)
        assert np.abs(fd - uc_dot).max() <= 1e-6 * max(1.0, np.abs(uc_dot).max())


def test_gains_from_poles_and_bandwidth():
    g = gains_from_poles([-1.5, -1.5])
    assert g.c == pytest.approx([3.0, 2.25])
    g = gains_from_poles([-1 + 1j, -1 - 1j, -2])
    assert g.c == pytest.approx(np.poly([-1 + 1j, -1 - 1j, -2]).real[1:])
    b = gains_from_bandwidth(5, 2.0)
    assert b.n == 5 and b.k1 == 2.0 and np.allclose(np.roots(np.r_[1.0, b.c]), -2.0, atol=1e-3)
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(nh.GainError) as info:
            gains_from_bandwidth(5, bad)
        assert str(info.value).startswith(f"bandwidth must be a positive number, got {bad}")
        assert info.value.gain == "bandwidth" and (info.value.value == bad or math.isnan(bad))


@pytest.mark.parametrize("poles", [[-1.0, 0.5], [0.0, -1.0], [1j, -1j]])
def test_non_hurwitz_poles_are_refused(poles):
    with pytest.raises(nh.GainError, match="not Hurwitz"):
        gains_from_poles(poles)


def test_bad_gains_are_refused():
    """Each refusal names the gain (``.gain``) and carries what was given (``.value``)."""
    with pytest.raises(nh.GainError, match="k1 must be a positive") as info:
        gains_from_poles([-1, -1], k1=0.0)
    assert (info.value.gain, info.value.value) == ("k1", 0.0)
    with pytest.raises(nh.GainError, match="conjugate pairs") as info:
        gains_from_poles([-1 + 1j, -2])
    assert (info.value.gain, info.value.value) == ("poles", [-1 + 1j, -2 + 0j])
    with pytest.raises(nh.GainError, match="n - 1 >= 2 poles") as info:
        gains_from_poles([-1])
    assert (info.value.gain, info.value.value) == ("poles", [-1 + 0j])
