"""Actuation B and the motion/force split (control/actuation.py, DESIGN.md section 5).

Independent sources: R a null-space basis of a random J from scipy.linalg.null_space (mixed by a
random invertible matrix, so not orthonormal), lambda from (J J^T)^-1 J (w - B tau) by
numpy.linalg.solve, the assignable force directions L B N with N = scipy null_space(R^T B), and the
KKT solver ``allocate`` against the pseudo-inverse solver ``ForceAllocation``.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sl

import nonholo_pin as nh
from nonholo_pin.control.actuation import ForceAllocation, actuation_matrix, allocate

N_DOF, M_ROWS = 7, 3
K = N_DOF - M_ROWS
SEEDS = range(20)


def _problem(seed, r, n=N_DOF, m=M_ROWS):
    """Random J (m, n), R spanning null(J) (not orthonormal), B (n, r), w (n,), lambda_d (m,)."""
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(m, n))
    mix = rng.normal(size=(n - m, n - m)) + 3 * np.eye(n - m)
    R = sl.null_space(J) @ mix
    B = rng.normal(size=(n, r))
    return R, J, B, rng.normal(size=n), rng.normal(size=m)


def _lambda_of(J, w, B, tau):
    return np.linalg.solve(J @ J.T, J @ (w - B @ tau))


def _assignable(R, J, B):
    """L B N: how the force rows move with the torques that leave the motion rows alone."""
    L = np.linalg.solve(J @ J.T, J)
    return L @ B @ sl.null_space(R.T @ B)


# ---------------------------------------------------------------------------- actuation_matrix
def _check_unit_columns(robot, B, labels, expected):
    assert labels == expected
    assert B.shape == (robot.nv, len(expected))
    assert set(np.unique(B)) <= {0.0, 1.0} and np.array_equal(B.sum(axis=0), np.ones(len(expected)))
    for col, name in enumerate(labels):
        jm = robot.model.joints[robot.model.getJointId(name)]
        assert B[jm.idx_v, col] == 1.0  # looked up by name, not by position


@pytest.mark.parametrize("root", ["planar", "xyyaw"])
def test_default_actuation_diffdrive_is_the_driven_wheels(root):
    robot = nh.load_robot("diffdrive", root=root)
    B, labels = actuation_matrix(robot)
    _check_unit_columns(robot, B, labels, ["wheel_left_joint", "wheel_right_joint"])
    assert np.abs(B[:3]).max() == 0.0  # the base is not actuated


def test_default_actuation_carlike_is_the_rear_wheels_and_the_steering():
    robot = nh.load_robot("carlike")
    B, labels = actuation_matrix(robot)
    _check_unit_columns(robot, B, labels, ["wheel_left_joint", "wheel_right_joint", "steering_joint"])
    front = robot.model.joints[robot.model.getJointId("front_wheel_joint")].idx_v
    assert np.abs(B[front]).max() == 0.0  # the steered wheel rolls freely
    assert np.abs(B[:3]).max() == 0.0


def test_default_actuation_tiago_is_the_wheels_and_every_free_joint():
    robot = nh.load_robot("tiago_no_hand")
    B, labels = actuation_matrix(robot)
    free = ["torso_lift_joint"] + [f"arm_{i}_joint" for i in range(1, 8)] + ["head_1_joint", "head_2_joint"]
    _check_unit_columns(robot, B, labels, ["wheel_left_joint", "wheel_right_joint"] + free)
    assert B.shape == (robot.nv, robot.nv - 3)
    assert np.abs(B[:3]).max() == 0.0


@pytest.mark.parametrize("name", ["diffdrive", "carlike"])
def test_all_actuates_every_coordinate(name):
    robot = nh.load_robot(name)
    B, labels = actuation_matrix(robot, "all")
    assert np.array_equal(B, np.eye(robot.nv))
    assert labels == ["root_vx", "root_vy", "root_omega"] + robot.joint_names()[1:]


def test_explicit_joint_list_and_unknown_joint():
    robot = nh.load_robot("diffdrive")
    B, labels = actuation_matrix(robot, ["wheel_right_joint"])
    _check_unit_columns(robot, B, labels, ["wheel_right_joint"])
    with pytest.raises(nh.OptionError, match=r"'arm_joint' not found.*wheel_left_joint.*wheel_right_joint") as info:
        actuation_matrix(robot, ["wheel_left_joint", "arm_joint"])
    assert (info.value.option, info.value.value) == ("actuated", "arm_joint")
    assert info.value.known == robot.joint_names()


# ---------------------------------------------------------------------------- ForceAllocation
@pytest.mark.parametrize(
    "r, case",
    [(K, "motion-only"), (K + 1, "least-squares"), (K + 2, "least-squares"), (N_DOF, "exact")],
)
def test_force_allocation_meets_the_motion_rows_and_reports_the_case(r, case):
    for seed in SEEDS:
        R, J, B, w, lam_d = _problem(seed, r)
        fa = ForceAllocation(R, J, B)
        assert fa.case == case
        for target in (lam_d, None):
            tau, lam = fa.solve(w, target)
            assert tau.shape == (r,) and lam.shape == (M_ROWS,)
            # motion rows exactly
            assert np.abs(R.T @ B @ tau - R.T @ w).max() <= 1e-10 * max(1.0, np.abs(R.T @ w).max())
            # lambda is what the constrained dynamics make of tau
            assert np.abs(lam - _lambda_of(J, w, B, tau)).max() <= 1e-10 * max(1.0, np.abs(lam).max())


def test_motion_only_ignores_lambda_d():
    for seed in SEEDS:
        R, J, B, w, lam_d = _problem(seed, K)
        fa = ForceAllocation(R, J, B)
        tau1, lam1 = fa.solve(w, lam_d)
        tau2, lam2 = fa.solve(w, None)
        tau_unique = np.linalg.solve(R.T @ B, R.T @ w)  # R^T B square and invertible
        assert np.abs(tau1 - tau_unique).max() <= 1e-9 * max(1.0, np.abs(tau_unique).max())
        assert np.abs(tau1 - tau2).max() <= 1e-9 and np.abs(lam1 - lam2).max() <= 1e-9


def test_exact_case_assigns_lambda_d():
    for seed in SEEDS:
        R, J, B, w, lam_d = _problem(seed, N_DOF)
        tau, lam = ForceAllocation(R, J, B).solve(w, lam_d)
        assert np.abs(lam - lam_d).max() <= 1e-9
        # B square: B tau = w - J^T lambda_d itself
        assert np.abs(B @ tau - (w - J.T @ lam_d)).max() <= 1e-9 * max(1.0, np.abs(w).max())


@pytest.mark.parametrize("r", [K + 1, K + 2])
def test_least_squares_residual_is_orthogonal_to_the_assignable_directions(r):
    worst = 0.0
    for seed in SEEDS:
        R, J, B, w, lam_d = _problem(seed, r)
        tau, lam = ForceAllocation(R, J, B).solve(w, lam_d)
        G = _assignable(R, J, B)
        assert G.shape == (M_ROWS, r - K)
        worst = max(worst, np.abs(G.T @ (lam - lam_d)).max())
        # not solvable exactly (else the case would be "exact"), and no better point nearby
        resid = np.linalg.norm(lam - lam_d)
        assert resid > 1e-6
        rng = np.random.default_rng(seed + 1000)
        for _ in range(5):
            xi = 1e-3 * rng.normal(size=r - K)
            assert np.linalg.norm(lam - G @ xi - lam_d) >= resid - 1e-12
    assert worst <= 1e-9, worst


@pytest.mark.parametrize("r", [K, K + 1, K + 2, N_DOF])
def test_force_allocation_and_allocate_agree(r):
    worst = 0.0
    for seed in SEEDS:
        R, J, B, w, lam_d = _problem(seed, r)
        fa = ForceAllocation(R, J, B)
        for target in (lam_d, None):
            tau1, lam1 = fa.solve(w, target)
            tau2, lam2 = allocate(R, J, B, w, target)
            scale = max(1.0, np.abs(tau1).max())
            worst = max(worst, np.abs(tau1 - tau2).max() / scale, np.abs(lam1 - lam2).max() / scale)
            # allocate meets the motion rows too
            assert np.abs(R.T @ B @ tau2 - R.T @ w).max() <= 1e-10 * max(1.0, np.abs(R.T @ w).max())
    assert worst <= 1e-9, worst


def test_force_allocation_on_a_robot_body_frame_matrices():
    """tiago_no_hand, default actuation: R^T B square (motion-only); B = I: exact."""
    robot = nh.load_robot("tiago_no_hand")
    R, J = robot.R_body, robot.J_body
    rng = np.random.default_rng(7)
    w, lam_d = rng.normal(size=robot.nv), rng.normal(size=robot.m)
    B, _ = actuation_matrix(robot)
    fa = ForceAllocation(R, J, B)
    assert fa.case == "motion-only"
    tau, lam = fa.solve(w, lam_d)
    assert np.abs(R.T @ B @ tau - R.T @ w).max() <= 1e-10
    assert np.abs(lam - _lambda_of(J, w, B, tau)).max() <= 1e-10
    B_all, _ = actuation_matrix(robot, "all")
    fa = ForceAllocation(R, J, B_all)
    assert fa.case == "exact"
    tau, lam = fa.solve(w, lam_d)
    assert np.abs(lam - lam_d).max() <= 1e-9
    assert np.abs(tau - (w - J.T @ lam_d)).max() <= 1e-9


def test_actuators_that_cannot_move_every_motion_direction_are_refused():
    R, J, _, _, _ = _problem(0, K)
    rng = np.random.default_rng(1)
    too_few = rng.normal(size=(N_DOF, K - 1))
    with pytest.raises(nh.VehicleError, match=r"move only 3 of the robot's 4 motion directions"):
        ForceAllocation(R, J, too_few)
    # as many columns as motion directions, but all pushing along the constraint forces J^T
    along_constraints = J.T @ rng.normal(size=(M_ROWS, K + 1))
    with pytest.raises(nh.VehicleError, match=r"motion directions \(rank R\^T B = 0\)"):
        ForceAllocation(R, J, along_constraints)
    # one motion direction lost: two columns equal
    B = rng.normal(size=(N_DOF, K))
    B[:, 1] = B[:, 0]
    with pytest.raises(nh.VehicleError, match=r"rank R\^T B = 3"):
        ForceAllocation(R, J, B)


# ---------------------------------------------------------------------------- allocate failures
def test_allocate_with_singular_J_JT_raises_with_info_and_time():
    """J with two equal rows, J J^T exactly singular (integer entries: the Cholesky pivot is exactly 0)."""
    J = np.zeros((3, N_DOF))
    J[0, 0] = J[1, 0] = 1.0
    J[2, 1] = 1.0
    R = sl.null_space(J)
    rng = np.random.default_rng(2)
    B = rng.normal(size=(N_DOF, R.shape[1] + 1))
    w = rng.normal(size=N_DOF)
    with pytest.raises(nh.SimulationError, match=r"^t = 1\.5 s: .*J J\^T.*LAPACK info") as exc:
        allocate(R, J, B, w, np.zeros(3), t=1.5)
    assert exc.value.info != 0 and exc.value.t == 1.5
    with pytest.raises(nh.SimulationError) as exc:
        allocate(R, J, B, w, None)
    assert exc.value.info != 0 and not str(exc.value).startswith("t =")


@pytest.mark.parametrize(
    "solve,error,extra_columns",
    [
        (lambda R, J, B, rng: allocate(R, J, B, rng.normal(size=N_DOF), rng.normal(size=3), t=1.5),
         nh.SimulationError, 1),
        (lambda R, J, B, rng: ForceAllocation(R, J, B), nh.VehicleError, 0),
    ],
    ids=["allocate", "ForceAllocation"],
)
def test_every_random_J_with_two_equal_rows_is_refused(solve, error, extra_columns):
    """J J^T exactly singular: LAPACK often leaves a round-off pivot and reports success; still refused."""
    missed = []
    for seed in range(30):
        rng = np.random.default_rng(seed)
        J = rng.normal(size=(3, N_DOF))
        J[1] = J[0]
        R = sl.null_space(J)
        B = rng.normal(size=(N_DOF, R.shape[1] + extra_columns))
        try:
            solve(R, J, B, rng)
        except error as exc:
            assert error is nh.VehicleError or exc.info != 0
        else:
            missed.append(seed)
    assert not missed, f"no {error.__name__} for seeds {missed}"


def test_a_singular_force_split_names_the_system_that_failed():
    """Each solve of the split says which system failed: the KKT system (five actuators pushing along one
    direction: M = R^T B has rank 1), the square R^T B (two equal actuator columns), the steered square
    [B B^T R, J^T] (here all zero)."""
    from nonholo_pin.control.actuation import SteeredAllocation

    rng = np.random.default_rng(5)
    J = rng.normal(size=(M_ROWS, N_DOF))
    R = sl.null_space(J)
    w = rng.normal(size=N_DOF)
    one_way = np.tile(rng.normal(size=(N_DOF, 1)), K + 1)
    with pytest.raises(nh.SimulationError, match=r"^t = 2 s: the force split's KKT system is singular"):
        allocate(R, J, one_way, w, np.zeros(M_ROWS), t=2.0)
    B = rng.normal(size=(N_DOF, K))
    B[:, 1] = B[:, 0]
    with pytest.raises(nh.SimulationError, match=r"^the force split's R\^T B \(actuators miss a motion direction\) "
                                                 r"is singular"):
        allocate(R, J, B, w, np.zeros(M_ROWS))
    car = nh.load_robot("carlike")
    ex = car.vehicle.steering_expansion
    B = np.eye(car.nv)[:, [i for i in range(car.nv) if i >= car.nv - ex.k]]
    split = SteeredAllocation(ex, B)
    with pytest.raises(nh.SimulationError, match=r"^t = 0\.5 s: the force split's \[B B\^T R, J\^T\] is singular"):
        split.solve_with(np.zeros((car.nv, car.nv)), np.zeros((split.r, split.k)), np.ones(car.nv), t=0.5)
