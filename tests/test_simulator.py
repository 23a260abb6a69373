"""Simulator: our KKT solve vs pin.forwardDynamics, RK4 order on the Lie group, Baumgarte decay."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import nonholo_pin as nh
from nonholo_pin.control.actuation import actuation_matrix
from nonholo_pin.model.dynamics import constrained_forward_dynamics
from nonholo_pin.sim.constrained_plant import ConstrainedPlant
from nonholo_pin.sim.simulator import simulate


@pytest.mark.parametrize("name,root", [("diffdrive", "planar"), ("diffdrive", "xyyaw"), ("tiago_no_hand", "planar")])
def test_kkt_equals_pinocchio_forward_dynamics(name, root):
    robot = nh.load_robot(name, root=root)
    data = robot.model.createData()
    rng = np.random.default_rng(40)
    for _ in range(50):
        q = robot.random_configuration(rng)
        v = rng.normal(size=robot.nv)
        f = rng.normal(scale=5.0, size=robot.nv)
        J = robot.constraint_jacobian(q)
        gamma = robot.constraint_drift(q, v) + 10.0 * J @ v
        a, lam = constrained_forward_dynamics(robot.model, data, q, v, f, J, gamma)
        a_ref = pin.forwardDynamics(robot.model, robot.model.createData(), q, v, f, J, gamma)
        d2 = robot.model.createData()
        pin.forwardDynamics(robot.model, d2, q, v, f, J, gamma)
        assert np.abs(a - a_ref).max() <= 1e-9 * max(1.0, np.abs(a_ref).max())
        assert np.abs(lam - d2.lambda_c).max() <= 1e-9 * max(1.0, np.abs(d2.lambda_c).max())
        # and the solution satisfies both KKT rows
        assert (np.abs(robot.mass_matrix(q) @ a + robot.nonlinear_effects(q, v) - f - J.T @ lam).max()
                <= 1e-9 * max(1, np.abs(f).max()))
        assert np.abs(J @ a + gamma).max() <= 1e-9


def _open_loop(robot, dt, T=3.0):
    B, _ = actuation_matrix(robot)
    plant = ConstrainedPlant(robot, B)
    q0 = robot.configuration(0.1, -0.2, 0.3)
    v0 = robot.R_body @ np.array([0.6, 0.8])
    tau = np.array([0.4, -0.15])
    log = simulate(plant, lambda t, q, v: tau, q0, v0, T, dt)
    return log.q[-1], log.v[-1]


def test_rk4_is_fourth_order_on_the_lie_group():
    robot = nh.load_robot("diffdrive")
    q_ref, v_ref = _open_loop(robot, 0.0025)
    errs = []
    for dt in (0.04, 0.02, 0.01):
        q, v = _open_loop(robot, dt)
        errs.append(np.linalg.norm(np.concatenate((pin.difference(robot.model, q_ref, q), v - v_ref))))
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    assert all(12.0 <= r <= 20.0 for r in ratios), (errs, ratios)


def test_baumgarte_pulls_a_violated_constraint_back():
    robot = nh.load_robot("diffdrive")
    B, _ = actuation_matrix(robot)
    plant = ConstrainedPlant(robot, B, baumgarte=10.0)
    q0 = robot.configuration(0.0, 0.0, 0.0)
    v0 = robot.R_body @ np.array([0.5, 0.2])
    v0[1] += 1e-3  # 1 mm/s of lateral slip
    log = simulate(plant, lambda t, q, v: np.zeros(2), q0, v0, 1.0, 1e-3)
    jv = np.abs(log.jv).max(axis=1)
    assert jv[0] == pytest.approx(1e-3, rel=1e-9)
    assert jv[-1] / jv[0] == pytest.approx(np.exp(-10.0), rel=1e-3)


def test_bad_timing_is_refused():
    robot = nh.load_robot("diffdrive")
    B, _ = actuation_matrix(robot)
    plant = ConstrainedPlant(robot, B)
    q0, v0 = robot.neutral(), np.zeros(robot.nv)
    for dur, dt, what in [(1.0, 0.0, "time step"), (1.0, -1e-3, "time step"), (0.0, 1e-3, "duration"),
                          (-2.0, 1e-3, "duration"), (1.0, np.nan, "time step")]:
        with pytest.raises(nh.SimulationError, match=what):
            simulate(plant, lambda t, q, v: np.zeros(2), q0, v0, dur, dt)


def test_non_finite_state_is_named_with_its_step():
    robot = nh.load_robot("diffdrive")
    B, _ = actuation_matrix(robot)
    plant = ConstrainedPlant(robot, B)
    q0, v0 = robot.neutral(), np.zeros(robot.nv)
    with pytest.raises(nh.SimulationError, match=r"step 3 \(t = 0\.003 s\).*controller returned"):
        simulate(plant, lambda t, q, v: np.full(2, np.nan) if t > 0.0025 else np.zeros(2), q0, v0, 1.0, 1e-3)


class _PlantGoingNaN(ConstrainedPlant):
    """The ideal plant, whose velocity turns NaN after ``after`` steps (a blow-up, without waiting for one)."""

    def __init__(self, robot, B, after, kkt="auto"):
        super().__init__(robot, B, kkt=kkt)
        self.after, self.steps = after, 0

    def step(self, tau, dt, torque_at=None, t=0.0):
        out = super().step(tau, dt, torque_at, t)
        self.steps += 1
        if self.steps == self.after:
            self._v = self._v.copy()
            self._v[0] = np.nan
        return out


@pytest.mark.parametrize("kkt", ["cpp", "python"])
@pytest.mark.parametrize("after", [5, 70, 200, 1000])
def test_a_state_gone_nan_is_named_by_its_first_step_even_if_the_controller_ignores_it(after, kkt):
    """States are checked by blocks, not per step: a controller that never looks at the state (zeros) keeps
    returning finite torques, and the error still names the first non-finite step, whatever block it falls in
    (1000: the last state of the run, in the last partial block), whether the plant's KKT solve fails on it
    (the checked Python one may) or not (the C++ one reports nothing)."""
    robot = nh.load_robot("diffdrive")
    B, _ = actuation_matrix(robot)
    plant = _PlantGoingNaN(robot, B, after, kkt)
    with pytest.raises(nh.SimulationError,
                       match=rf"step {after} \(t = {after * 1e-3:.6g} s\): the state became NaN") as err:
        simulate(plant, lambda t, q, v: np.zeros(2), robot.neutral(), np.zeros(robot.nv), 1.0, 1e-3)
    assert err.value.__context__ is None or err.value.__suppress_context__  # no "during handling of" chain


def test_a_controller_error_on_a_finite_state_is_raised_as_it_is():
    robot = nh.load_robot("diffdrive")
    B, _ = actuation_matrix(robot)

    def controller(t, q, v):
        if t > 0.0035:
            raise ValueError("the law's own failure")
        return np.zeros(2)

    with pytest.raises(ValueError, match="the law's own failure"):
        simulate(ConstrainedPlant(robot, B), controller, robot.neutral(), np.zeros(robot.nv), 1.0, 1e-3)


def test_a_state_gone_nan_under_the_paper_law_is_named_by_the_loop():
    """The paper law refuses a non-finite state (StateError); the loop reports it as the state going NaN at
    that step, as it does for any controller."""
    from nonholo_pin.control.presets import make_reference
    from nonholo_pin.sim.scenario import initial_state

    robot = nh.load_robot("diffdrive")
    ref = make_reference("circle", vehicle=robot.vehicle)
    ctrl = nh.MotionForceController(robot, ref)
    q0, v0 = initial_state(robot, ref)
    with pytest.raises(nh.SimulationError, match=r"step 9 \(t = 0\.009 s\): the state became NaN"):
        simulate(_PlantGoingNaN(robot, ctrl.B, 9), ctrl, q0, v0, 1.0, 1e-3)


@pytest.mark.parametrize("name", ["diffdrive", "carlike"])
def test_constraint_velocity_of_a_whole_run_equals_the_per_state_one(name):
    """ConstrainedPlant.constraint_velocity_many (one product for a constant J; row by row otherwise) against
    J(q) v from the robot's own Jacobian at each logged state."""
    from nonholo_pin.control.presets import make_reference
    from nonholo_pin.sim.scenario import initial_state

    robot = nh.load_robot(name)
    ref = make_reference(robot.vehicle.default_reference, vehicle=robot.vehicle)
    ctrl = nh.MotionForceController(robot, ref)
    q0, v0 = initial_state(robot, ref)
    v0 = v0 + 1e-3  # off the constraint, so J v is not zero
    plant = ConstrainedPlant(robot, ctrl.B)
    log = simulate(plant, ctrl, q0, v0, 0.2, 1e-3)
    Js = [robot.constraint_jacobian(q) for q in log.q]
    expected = np.array([J @ v for J, v in zip(Js, log.v)])
    assert np.abs(expected).max() > 1e-6
    # round-off of a product J v is relative to |J| |v|, not to the (small) result
    scale = max(np.abs(J).max() * np.abs(v).max() for J, v in zip(Js, log.v))
    assert np.abs(log.jv - expected).max() <= 1e-14 * scale


def test_progress_is_reported_a_thousand_times_at_most_and_after_the_last_step():
    robot = nh.load_robot("diffdrive")
    B, _ = actuation_matrix(robot)
    calls = []
    simulate(ConstrainedPlant(robot, B), lambda t, q, v: np.zeros(2), robot.neutral(), np.zeros(robot.nv), 2.5, 1e-3,
             progress=lambda k, N: calls.append((k, N)))
    ks = [k for k, _ in calls]
    assert {N for _, N in calls} == {2500} and ks[-1] == 2500
    assert len(ks) <= 1000 and ks == sorted(set(ks)) and max(np.diff([0] + ks)) <= 3  # ceil(2500 / 1000)


@pytest.mark.parametrize("name,root,expected", [("diffdrive", "planar", "cpp"), ("diffdrive", "xyyaw", "cpp"),
                                                 ("tiago_no_hand", "planar", "cpp"), ("carlike", "planar", "cpp"),
                                                 ("carlike", "xyyaw", "cpp")])
def test_the_cpp_and_python_kkt_plants_give_the_same_closed_loop(name, root, expected):
    """The C++ KKT (forwardDynamics' J/gamma overload) where J has a constant rank, our checked solve
    elsewhere; forced either way, the two plants give the same run (2 s, default controller)."""
    from nonholo_pin.control.presets import make_reference
    from nonholo_pin.sim.scenario import initial_state

    robot = nh.load_robot(name, root=root)
    ref = make_reference(robot.vehicle.default_reference, vehicle=robot.vehicle)
    controller = nh.MotionForceController(robot, ref)
    assert ConstrainedPlant(robot, controller.B).kkt == expected
    q0, v0 = initial_state(robot, ref)
    logs = [simulate(ConstrainedPlant(robot, controller.B, kkt=k), nh.MotionForceController(robot, ref), q0, v0, 2.0,
                     1e-3) for k in ("cpp", "python")]
    assert np.abs(logs[0].q - logs[1].q).max() <= 1e-10
    assert np.abs(logs[0].lam - logs[1].lam).max() <= 1e-8 * max(1.0, np.abs(logs[1].lam).max())
