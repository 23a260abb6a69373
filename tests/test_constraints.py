"""Rolling constraints: J R = 0, generic J vs closed form, drift vs finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from nonholo_pin.model.constraints import independent_rows
from nonholo_pin.model.sources import read_urdf

from .conftest import N_SAMPLES, advance
from .oracles.analytic import ClosedFormDiffDrive, diffdrive_params, to_planar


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
    """The constant-structure J (built once, at the neutral configuration) against the frame-Jacobian
    builder evaluated afresh at each q."""
    for q, v, _ in _states(diffdrive, 11, False):
        assert np.abs(diffdrive.constraint_jacobian(q) - diffdrive.constraint_jacobian_generic(q)).max() <= 1e-12
        assert np.abs(diffdrive.constraint_drift(q, v) - diffdrive.constraint_drift_generic(q, v)).max() <= 1e-12


def contact_velocity_by_finite_differences(robot, q, v, h=1e-6):
    """Per wheel (joint name -> (3,)): velocity of the wheel's MATERIAL point that touches the ground at q,
    from central differences of its world position along q(t) = q (+) t v. No Jacobian is used: the point is
    fixed in the wheel's joint frame at q and moved with forward kinematics."""
    model, data = robot.model, robot.model.createData()
    out = {}
    for w in robot.wheels:
        pin.forwardKinematics(model, data, q)
        oMi = data.oMi[w.joint_id].copy()
        local = oMi.actInv(oMi.translation - np.array([0.0, 0.0, w.radius]))
        pos = []
        for sgn in (1.0, -1.0):
            pin.forwardKinematics(model, data, pin.integrate(model, q, sgn * h * v))
            pos.append(data.oMi[w.joint_id].act(local))
        out[w.joint_name] = (pos[0] - pos[1]) / (2 * h)
    return out, data


def directions(robot, q, wheel):
    """(e_long, e_lat) of a wheel at q, from its spin axis in the world: e_lat along the axle, e_long = e_lat x e_z,
    each oriented as the library documents (longitudinal towards the base's heading, lateral to its left)."""
    model, data = robot.model, robot.model.createData()
    pin.forwardKinematics(model, data, q)
    a = data.oMi[wheel.joint_id].rotation @ wheel.axis_local
    heading = data.oMi[robot.root_joint_id].rotation[:, 0]
    e_long = np.cross(a, [0.0, 0.0, 1.0])
    e_long /= np.linalg.norm(e_long)
    if e_long @ heading < 0 or (abs(e_long @ heading) < 1e-9 and e_long @ np.cross([0, 0, 1.0], heading) < 0):
        e_long = -e_long
    return e_long, np.cross([0.0, 0.0, 1.0], e_long)


@pytest.mark.parametrize("name", ["diffdrive", "carlike"])
def test_fast_path_J_rows_equal_contact_velocities_by_finite_differences(name):
    """Each kept row of the fast-path J times v is the contact point's velocity along that row's direction,
    in m/s (scale and sign, not only the row space), against an independent evaluation at the same q."""
    import nonholo_pin as nh

    robot = nh.load_robot(name)
    rng = np.random.default_rng(21)
    for _ in range(10):
        q = robot.random_configuration(rng)
        v = rng.normal(size=robot.nv)
        vel, _ = contact_velocity_by_finite_differences(robot, q, v)
        J = robot.constraint_jacobian(q)
        for k, label in enumerate(robot.constraint_labels):
            joint, kind = label.split(":")
            wheel = next(w for w in robot.wheels if w.joint_name == joint)
            e_long, e_lat = directions(robot, q, wheel)
            expected = vel[joint] @ (e_long if kind == "longitudinal" else e_lat)
            assert J[k] @ v == pytest.approx(expected, abs=1e-7), label


def test_generic_J_rows_equal_closed_form(diffdrive):
    """Row by row (scale and sign): the library's rows are labelled <wheel>:longitudinal|lateral and the closed
    form's are [long_1, lat_1, long_2, lat_2] in the order the wheels are given to it."""
    wheels = ("wheel_left_joint", "wheel_right_joint")
    cf = ClosedFormDiffDrive(diffdrive_params(read_urdf("diffdrive").xml, wheels))
    spin = {w.joint_name: w.idx_v for w in diffdrive.wheels}
    perm = [0, 1, 2] + [spin[n] for n in wheels]
    rows = [2 * wheels.index(label.split(":")[0]) + (label.endswith(":lateral"))
            for label in diffdrive.constraint_labels]
    assert diffdrive.constraint_labels == ["wheel_left_joint:longitudinal", "wheel_left_joint:lateral",
                                           "wheel_right_joint:longitudinal"]
    for q, v, _ in _states(diffdrive, 12, False):
        qt, vt = diffdrive.textbook_state(q, v)
        J_cf = cf.constraint_jacobian(qt[perm])
        if diffdrive.root == "planar":
            J_cf = to_planar(np.eye(5), np.zeros((5, 5)), J_cf, qt[2], vt[2])[2]
        J_model = np.zeros_like(J_cf)
        J_model[:, perm] = J_cf
        for J in (diffdrive.constraint_jacobian_generic(q), diffdrive.constraint_jacobian(q)):
            assert np.abs(J - J_model[rows]).max() <= 1e-12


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
