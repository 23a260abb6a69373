"""Rolling constraints: J R = 0, generic J vs closed form, drift vs finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from nonholo_pin.analytic import ClosedFormDiffDrive, diffdrive_params, to_planar
from nonholo_pin.constraints import independent_rows
from nonholo_pin.sources import read_urdf

from .conftest import N_SAMPLES, advance


def _states(robot, seed, on_manifold):
    rng = np.random.default_rng(seed)
    for _ in range(N_SAMPLES):
        q = robot.random_configuration(rng)
        if on_manifold:
            v = robot.null_space(q) @ rng.normal(size=robot.nv - robot.m)
        else:
            v = rng.normal(size=robot.nv)
        yield q, v, rng.normal(size=robot.nv)


def test_J_R_is_zero(diffdrive):
    worst = 0.0
    for q, _, _ in _states(diffdrive, 10, False):
        J, R = diffdrive.constraint_jacobian(q), diffdrive.null_space(q)
        assert J.shape == (3, diffdrive.nv) and R.shape == (diffdrive.nv, 2)
        assert np.linalg.matrix_rank(J) == 3
        worst = max(worst, np.abs(J @ R).max())
    assert worst <= 1e-12, worst


def test_fast_path_equals_generic_frame_jacobians(diffdrive):
    for q, v, _ in _states(diffdrive, 11, False):
        assert np.abs(diffdrive.constraint_jacobian(q) - diffdrive.constraint_jacobian_generic(q)).max() <= 1e-12
        assert np.abs(diffdrive.constraint_drift(q, v) - diffdrive.constraint_drift_generic(q, v)).max() <= 1e-12


def test_generic_J_row_space_equals_closed_form(diffdrive):
    cf = ClosedFormDiffDrive(diffdrive_params(read_urdf("diffdrive").xml, ("wheel_left_joint", "wheel_right_joint")))
    perm = [0, 1, 2] + diffdrive.spin_indices
    for q, v, _ in _states(diffdrive, 12, False):
        qt, vt = diffdrive.textbook_state(q, v)
        J_cf = cf.constraint_jacobian(qt[perm])
        if diffdrive.root == "planar":
            J_cf = to_planar(np.eye(5), np.zeros((5, 5)), J_cf, qt[2], vt[2])[2]
        J_model = np.zeros_like(J_cf)
        J_model[:, perm] = J_cf
        U, s, Vt = np.linalg.svd(J_model)
        rank = int((s > 1e-9 * s[0]).sum())
        assert rank == 3
        P = Vt[:rank].T @ Vt[:rank]
        Jg = diffdrive.constraint_jacobian_generic(q)
        assert np.abs(Jg - Jg @ P).max() <= 1e-12
        # and the closed-form rows lie in the generic row space
        Pg = np.linalg.pinv(Jg) @ Jg
        assert np.abs(J_model - J_model @ Pg).max() <= 1e-12


def test_closed_form_null_space(diffdrive):
    cf = ClosedFormDiffDrive(diffdrive_params(read_urdf("diffdrive").xml, ("wheel_left_joint", "wheel_right_joint")))
    rng = np.random.default_rng(13)
    for _ in range(N_SAMPLES):
        q = rng.normal(size=5)
        assert np.abs(cf.constraint_jacobian(q) @ cf.null_space(q)).max() <= 1e-12


@pytest.mark.parametrize("on_manifold", [True, False], ids=["on-manifold", "off-manifold"])
@pytest.mark.parametrize("which", ["fast", "generic"])
def test_drift_equals_finite_differences(diffdrive, on_manifold, which):
    """(d/dt J) v = d/dt [J(q(t)) v(t)] - J a along q' = v, v' = a (central differences, h = 1e-5)."""
    J = diffdrive.constraint_jacobian if which == "fast" else diffdrive.constraint_jacobian_generic
    drift = diffdrive.constraint_drift if which == "fast" else diffdrive.constraint_drift_generic
    h = 1e-5
    worst = 0.0
    for q, v, a in _states(diffdrive, 14, on_manifold):
        def Jv(t):
            qt = advance(diffdrive, q, t * v + 0.5 * t * t * a)
            return J(qt) @ (v + t * a)
        fd = (Jv(h) - Jv(-h)) / (2 * h) - J(q) @ a
        worst = max(worst, np.abs(fd - drift(q, v)).max())
    assert worst <= 1e-6, worst


def test_generic_drift_is_nonzero_off_manifold_in_textbook_coordinates():
    import nonholo_pin as nh

    robot = nh.load_robot("diffdrive", root="xyyaw")
    q = np.array([0.3, -0.2, 0.7, 0.1, 0.2])
    v = np.array([0.5, 0.4, 1.3, 2.0, -1.0])
    assert np.abs(robot.constraint_drift_generic(q, v)).max() > 0.1


def test_independent_rows_drops_the_coaxial_lateral_row(diffdrive):
    assert diffdrive.constraint_labels == [
        "wheel_left_joint:longitudinal",
        "wheel_left_joint:lateral",
        "wheel_right_joint:longitudinal",
    ]
    assert diffdrive.dropped_rows == ["wheel_right_joint:lateral"]
    J = np.array([[1.0, 0, 0], [2.0, 0, 0], [0, 1.0, 0], [1.0, 1.0, 1e-3]])
    assert independent_rows(J) == [0, 2, 3]


def test_rows_point_forward_and_left_whatever_the_axis_sign(diffdrive):
    # Pure forward motion at th = 0: both longitudinal rows see +v at the contact if wheels locked.
    q = diffdrive.configuration(0.0, 0.0, 0.0)
    v = np.zeros(diffdrive.nv)
    v[0] = 1.0
    assert diffdrive.constraint_jacobian(q) @ v == pytest.approx([1.0, 0.0, 1.0], abs=1e-12)
    v = np.zeros(diffdrive.nv)
    v[1] = 1.0
    assert diffdrive.constraint_jacobian(q) @ v == pytest.approx([0.0, 1.0, 0.0], abs=1e-12)
