"""Pinocchio's D, C, C q', G against the closed-form differential drive (parameters via yourdfpy)."""

from __future__ import annotations

import numpy as np
import pytest

from .conftest import N_SAMPLES, advance, rel_err
from .oracles.analytic import ClosedFormDiffDrive, diffdrive_params, to_planar

TOL = 1e-9


@pytest.fixture(scope="module")
def closed_form():
    from nonholo_pin.model.sources import read_urdf

    src = read_urdf("diffdrive")
    return ClosedFormDiffDrive(diffdrive_params(src.xml, ("wheel_left_joint", "wheel_right_joint")))


def _samples(robot, seed):
    rng = np.random.default_rng(seed)
    for _ in range(N_SAMPLES):
        q = robot.random_configuration(rng)
        v = rng.normal(scale=2.0, size=robot.nv)
        yield q, v


def _closed_form_terms(robot, cf, q, v):
    """Closed-form D, C, C v, G, J in the robot's own coordinates and joint order."""
    qt, vt = robot.textbook_state(q, v)
    perm = [0, 1, 2] + robot.spin_indices  # closed-form order -> model velocity index
    P = np.zeros((robot.nv, robot.nv))
    P[perm, range(robot.nv)] = 1.0  # model_vec = P @ closed_vec
    qc, vc = qt[perm], vt[perm]
    D, C, J = cf.mass_matrix(qc), cf.coriolis_matrix(qc, vc), cf.constraint_jacobian(qc)
    if robot.root == "planar":
        D, C, J = to_planar(D, C, J, qc[2], vc[2])
    D, C, J = P @ D @ P.T, P @ C @ P.T, J @ P.T
    return D, C, J, P @ cf.gravity(qc)


def test_mass_matrix_equals_closed_form(diffdrive, closed_form):
    worst = 0.0
    for q, v in _samples(diffdrive, 1):
        D_cf, _, _, _ = _closed_form_terms(diffdrive, closed_form, q, v)
        D = diffdrive.mass_matrix(q)
        assert np.array_equal(D, D.T)
        worst = max(worst, rel_err(D, D_cf))
    assert worst <= TOL, worst


def test_coriolis_equals_closed_form(diffdrive, closed_form):
    worst_cv, worst_c = 0.0, 0.0
    for q, v in _samples(diffdrive, 2):
        _, C_cf, _, _ = _closed_form_terms(diffdrive, closed_form, q, v)
        worst_cv = max(worst_cv, rel_err(diffdrive.coriolis_times_velocity(q, v), C_cf @ v))
        worst_c = max(worst_c, rel_err(diffdrive.coriolis_matrix(q, v), C_cf))
    assert worst_cv <= TOL, worst_cv
    assert worst_c <= TOL, worst_c


def test_gravity_is_zero_in_the_plane(diffdrive, closed_form):
    for q, v in _samples(diffdrive, 3):
        _, _, _, G_cf = _closed_form_terms(diffdrive, closed_form, q, v)
        assert np.abs(diffdrive.gravity(q) - G_cf).max() <= TOL
        assert rel_err(diffdrive.nonlinear_effects(q, v), diffdrive.coriolis_times_velocity(q, v)) <= TOL


def test_inverse_dynamics_equals_D_a_plus_C_v(diffdrive):
    rng = np.random.default_rng(4)
    for q, v in _samples(diffdrive, 4):
        a = rng.normal(size=diffdrive.nv)
        expected = diffdrive.mass_matrix(q) @ a + diffdrive.coriolis_matrix(q, v) @ v + diffdrive.gravity(q)
        assert rel_err(diffdrive.inverse_dynamics(q, v, a), expected) <= TOL


def test_D_dot_minus_2C_is_skew(diffdrive):
    h = 1e-6
    worst = 0.0
    for q, v in _samples(diffdrive, 5):
        D_dot = (diffdrive.mass_matrix(advance(diffdrive, q, h * v))
                 - diffdrive.mass_matrix(advance(diffdrive, q, -h * v))) / (2 * h)
        N = D_dot - 2 * diffdrive.coriolis_matrix(q, v)
        worst = max(worst, np.abs(N + N.T).max() / max(np.abs(D_dot).max(), 1.0))
    assert worst <= 1e-7, worst


def test_closed_form_parameters_match_urdf_by_hand(closed_form):
    # Independent hand values from the URDF text: 12 kg box at x = 0.05, 0.5 kg caster at x = +0.2,
    # two 1 kg wheels at y = +-0.2.
    p = closed_form.p
    assert p.mass == pytest.approx(14.5, abs=1e-12)
    assert p.first_moment == pytest.approx([12 * 0.05 + 0.5 * 0.2, 0.0], abs=1e-12)
    I_O = 0.2624 + 12 * 0.05**2 + 0.0005 + 0.5 * 0.2**2 + 2 * (0.0026333333333333334 + 1.0 * 0.2**2)
    assert p.yaw_inertia == pytest.approx(I_O, rel=1e-12)
    assert p.wheel_axes == pytest.approx(np.array([[0, 1.0], [0, -1.0]]), abs=1e-12)
