"""The paper's controller end to end on the shipped differential drive (planar root, Lie group): the ideal
law (torque_limits=None), whose exact properties these tests check; tests/test_limits.py checks the bounded one."""

from __future__ import annotations

import numpy as np
import pytest

import nonholo_pin as nh
from nonholo_pin.control.references import Circle, SinePath
from nonholo_pin.model.chained import wrap_angle
from nonholo_pin.sim.scenario import run_tracking

OFFSET = (0.0, 0.5, 0.3)  # 0.5 m lateral, 0.3 rad heading, at rest


@pytest.fixture(scope="module")
def robot():
    return nh.load_robot("diffdrive", root="planar")


_RUN_OPTIONS = ("duration", "dt", "offset", "sampling")


def _ideal(robot, reference, **kw):
    """The ideal law (no torque limits, no feasibility filter: the paper's guarantees are the unfiltered law's) on
    the ideal plant; ``kw``: run_tracking's and the controller's keywords."""
    run = {k: kw.pop(k) for k in _RUN_OPTIONS if k in kw}
    return run_tracking(robot, reference, nh.MotionForceController(robot, reference, **kw), feasibility="off", **run)


@pytest.fixture(scope="module")
def circle60(robot):
    return _ideal(robot, Circle(), duration=60.0, dt=1e-3, offset=OFFSET)


@pytest.fixture(scope="module")
def sine25(robot):
    return _ideal(robot, SinePath(), duration=25.0, dt=1e-3, offset=OFFSET)


def _at(run, t):
    return int(round(t / run.summary["dt_s"]))


@pytest.mark.parametrize("which", ["circle60", "sine25"])
def test_converges_within_25_s(which, request):
    run = request.getfixturevalue(which)
    a = run.arrays
    k = _at(run, 25.0)
    assert a["t"][k] == pytest.approx(25.0)
    assert a["position_error"][0] == pytest.approx(np.hypot(*OFFSET[:2]), abs=1e-12)
    assert a["position_error"][k] <= 1e-4
    assert abs(a["heading_error"][k]) <= 1e-4
    assert np.abs(a["lam"][k] - a["lam_d"][k]).max() <= 1e-3


@pytest.mark.parametrize("which", ["circle60", "sine25"])
def test_controller_lambda_equals_simulator_lambda_at_every_step(which, request):
    a = request.getfixturevalue(which).arrays
    assert np.abs(a["lam_controller"] - a["lam"]).max() <= 1e-8


def test_constraint_violation_stays_below_1e_8_over_60_s(circle60):
    a = circle60.arrays
    assert a["t"][-1] == pytest.approx(60.0)
    assert a["constraint_violation"].max() <= 1e-8


def test_backstepping_error_decays_at_Kz(circle60):
    """z' = -Kz z in continuous time: z(t) = z(0) exp(-Kz t) while z is well above the O(dt) floor
    that the zero-order hold of tau leaves (z(0) ~ 0.5, floor ~ 1e-5)."""
    z = np.linalg.norm(circle60.arrays["z"], axis=1)
    t = circle60.arrays["t"]
    for tk in (0.1, 0.2, 0.3):
        k = _at(circle60, tk)
        assert z[k] / z[0] == pytest.approx(np.exp(-10.0 * t[k]), rel=0.02)


def test_lambda_d_is_the_reference_constraint_force(circle60):
    """On the circle at constant speed every point of the rigid robot accelerates at -omega^2 (x_i, y_i - rho)
    (body frame, from the circle's centre), so the ground supplies in total a lateral force M V^2 / rho and a
    longitudinal force -omega^2 S_x, with M = 14.5 kg and S_x = 12 * 0.05 + 0.5 * 0.2 = 0.7 kg m read from the
    URDF by hand (tests/test_closed_form_dynamics.py checks them). Exact in the model: asserted to 1e-9 N."""
    lam_d = circle60.arrays["lam_d"][-1]
    labels = circle60.robot.constraint_labels
    V, rho, M, S_x = 0.5, 1.0, 14.5, 0.7
    omega = V / rho
    # the lateral row carries both wheels' lateral force (the right wheel's row is dependent)
    assert lam_d[labels.index("wheel_left_joint:lateral")] == pytest.approx(M * V**2 / rho, abs=1e-9)
    longitudinal = lam_d[labels.index("wheel_left_joint:longitudinal")] + lam_d[
        labels.index("wheel_right_joint:longitudinal")]
    assert longitudinal == pytest.approx(-(omega**2) * S_x, abs=1e-9)


def test_fully_actuated_robot_tracks_a_desired_lateral_force(robot):
    lam_d = np.array([0.0, 5.0, 0.0])  # 5 N of lateral friction at the left wheel row, held constant
    run = _ideal(robot, Circle(), duration=25.0, dt=1e-3, offset=OFFSET, actuated="all",
                 force_reference=lambda t: lam_d)
    a = run.arrays
    assert run.summary["force_case"] == "exact"
    assert np.abs(a["lam"] - lam_d).max() <= 1e-6
    assert a["position_error"][-1] <= 1e-4 and abs(a["heading_error"][-1]) <= 1e-4


def test_textbook_root_gives_the_same_closed_loop(robot):
    rt = nh.load_robot("diffdrive", root="xyyaw")
    a = _ideal(rt, Circle(), duration=8.0, dt=1e-3, offset=OFFSET).arrays
    b = _ideal(robot, Circle(), duration=8.0, dt=1e-3, offset=OFFSET).arrays
    assert np.abs(a["lam_controller"] - a["lam"]).max() <= 1e-8
    assert np.abs(a["pose"][:, :2] - b["pose"][:, :2]).max() <= 1e-9
    assert np.abs(wrap_angle(a["pose"][:, 2] - b["pose"][:, 2])).max() <= 1e-9
    assert np.abs(a["tau"] - b["tau"]).max() <= 1e-7


def test_state_errors_are_refused(robot):
    from nonholo_pin.control.controller import MotionForceController

    c = MotionForceController(robot, SinePath())
    q = robot.configuration(0.0, 0.0, 0.0)
    v = np.zeros(robot.nv)
    with pytest.raises(nh.StateError, match=r"t = 0\.5 s: the state is not finite"):
        c.step(0.5, q, np.full(robot.nv, np.nan))
    with pytest.raises(nh.StateError, match=r"t = 0 s: heading 1\.5000 rad .*singularity"):
        c.step(0.0, robot.configuration(0.0, 0.0, 1.5), v)


def test_stage_sampling_removes_the_zero_order_hold_floor(robot):
    """With tau held for 1 ms the backstepping error z settles at an O(dt) floor; evaluating the law
    at every RK4 stage (a continuous-time controller) lets z keep decaying at Kz."""
    zoh = _ideal(robot, Circle(), duration=6.0, dt=1e-3, offset=OFFSET)
    stage = _ideal(robot, Circle(), duration=6.0, dt=1e-3, offset=OFFSET, sampling="stage")
    z_zoh, z_stage = zoh.summary["final_z_norm"], stage.summary["final_z_norm"]
    assert z_stage <= 1e-12 < 1e-9 <= z_zoh  # measured at 6 s: 3e-14 vs 1.8e-6
    assert np.abs(stage.arrays["lam_controller"] - stage.arrays["lam"]).max() <= 1e-8
