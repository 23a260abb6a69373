"""The compiled constant-J RK4 step (nonholo_pin.sim.compiled_step) against an RK4 written here on the checked
Python KKT solve, on models with every joint type it rebuilds, and through the plant on the robots.

Independent source: the oracle below integrates with ``constrained_forward_dynamics`` (our Schur-complement
solve on ABA and computeMinverse, not the kernel's tree Cholesky) and ``pin.dIntegrate`` for the planar root,
the textbook RK4 stage by stage (ConstrainedPlant.rk4_step_reference's scheme). Tolerance 1e-12 relative
(|a - b| <= 1e-12 max(1, |b|)); measured when written: 1e-14 and below.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import nonholo_pin as nh
from nonholo_pin.control.controller import MotionForceController
from nonholo_pin.control.presets import make_reference
from nonholo_pin.errors import OptionError, SimulationError
from nonholo_pin.model.dynamics import constrained_forward_dynamics
from nonholo_pin.sim import compiled_step
from nonholo_pin.sim.constrained_plant import ConstrainedPlant
from nonholo_pin.sim.scenario import initial_state
from nonholo_pin.sim.simulator import simulate

from .conftest import check_installed_where_required, needs_compiled

TOL = 1e-12
DT = 1e-3
RACECAR = Path(__file__).parent / "data" / "robots" / "racecar" / "racecar_description" / "urdf" / "racecar.xacro"
needs_kernel = needs_compiled(compiled_step.unavailable_reason)


def _rel(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.abs(a - b).max() / max(1.0, np.abs(b).max()))


def test_the_kernel_is_installed_where_it_is_required():
    check_installed_where_required(compiled_step.unavailable_reason)


@needs_kernel
def test_a_build_older_than_its_source_is_not_used(monkeypatch):
    class Stale:
        source_sha256 = "0" * 64

    monkeypatch.setattr(compiled_step, "_rk4_kernel", Stale)
    assert "is older than" in compiled_step.unavailable_reason()
    with pytest.raises(OptionError, match="reinstall the package") as err:
        compiled_step.constant_jacobian_rk4(pin.Model(), np.zeros((0, 0)), np.zeros((0, 0)), 10.0, False)
    assert (err.value.option, err.value.value) == ("rk4", "compiled")


def _model(planar_root: bool):
    """A tree with every joint type of the kernel (planar root optional), random inertias, armature, offsets
    and a tilted gravity, all drawn from one seeded generator."""
    rng = np.random.default_rng(7)
    m = pin.Model()

    def place():
        return pin.SE3(pin.exp3(rng.normal(size=3) * 0.5), rng.normal(size=3) * 0.2)

    def inertia():
        A = rng.normal(size=(3, 3))
        return pin.Inertia(rng.uniform(0.5, 3.0), rng.normal(size=3) * 0.1, A @ A.T + 0.1 * np.eye(3))

    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    joints = [pin.JointModelRX(), pin.JointModelRY(), pin.JointModelRZ(), pin.JointModelRUBX(), pin.JointModelRUBY(),
              pin.JointModelRUBZ(), pin.JointModelPX(), pin.JointModelPY(), pin.JointModelPZ(),
              pin.JointModelRevoluteUnaligned(axis), pin.JointModelPrismaticUnaligned(axis)]
    parent = 0
    if planar_root:
        parent = m.addJoint(0, pin.JointModelPlanar(), place(), "root")
        m.appendBodyToJoint(parent, inertia(), pin.SE3.Identity())
    for i, jm in enumerate(joints):
        # a branching tree: every third joint hangs from the root (or the universe), the others chain
        j = m.addJoint(parent if i % 3 else (1 if planar_root else 0), jm, place(), f"j{i}")
        m.appendBodyToJoint(j, inertia(), pin.SE3.Identity())
        parent = j
    m.armature = rng.uniform(0.0, 0.05, m.nv)
    m.gravity.linear = np.array([1.5, -2.0, -9.5])  # not Pinocchio's default: the kernel must take the model's
    return m, rng


def _oracle(model, B, J, kb, q, v, tau, dt, lie):
    """The textbook RK4 (stage rates k_i = Jr(delta_i)^-1 v_i on the planar root) on the Python KKT solve."""
    data = model.createData()
    f = B @ tau

    def acc(qq, vv):
        return constrained_forward_dynamics(model, data, qq, vv, f, J, kb * (J @ vv))

    return _textbook_rk4(model, acc, q, v, dt, lie)


def _textbook_rk4(model, acc, q, v, dt, lie):
    """(q+, v+, a_1, lambda_1) of the textbook RK4 with accelerations ``acc(q, v) -> (a, lambda)``, stage rates
    k_i = Jr(delta_i)^-1 v_i on the planar root (``lie``)."""

    def rate(delta, vv):
        if not lie:
            return vv
        Jr = pin.dIntegrate(model, q, delta, pin.ArgumentPosition.ARG1)
        out = vv.copy()
        out[:3] = np.linalg.solve(Jr[:3, :3], vv[:3])
        return out

    a1, lam1 = acc(q, v)
    ks, accs, a, k = [v], [a1], a1, v
    for c in (0.5 * dt, 0.5 * dt, dt):
        d = c * k
        vi = v + c * a
        a = acc(pin.integrate(model, q, d), vi)[0]
        k = rate(d, vi)
        ks.append(k)
        accs.append(a)
    w = np.array([1.0, 2.0, 2.0, 1.0]) * dt / 6.0
    q_new = pin.integrate(model, q, sum(wi * ki for wi, ki in zip(w, ks)))
    v_new = v + sum(wi * ai for wi, ai in zip(w, accs))
    return q_new, v_new, a1, lam1


@needs_kernel
@pytest.mark.parametrize("planar_root", [False, True])
def test_kernel_step_equals_the_textbook_rk4_on_every_joint_type(planar_root):
    model, rng = _model(planar_root)
    nv, m_rows, r = model.nv, 4, 3
    J = rng.normal(size=(m_rows, nv))
    B = rng.normal(size=(nv, r))
    kernel = compiled_step.constant_jacobian_rk4(model, B, J, 10.0, planar_root)
    for _ in range(5):
        q = pin.integrate(model, pin.neutral(model), rng.normal(size=nv))
        v, tau = rng.normal(size=nv), rng.normal(size=r)
        got = kernel.step(q, v, tau, DT)
        want = _oracle(model, B, J, 10.0, q, v, tau, DT, planar_root)
        assert _rel(pin.difference(model, want[0], got[0]), np.zeros(nv)) <= TOL
        for x, y in zip(got[1:], want[1:]):
            assert _rel(x, y) <= TOL


@needs_kernel
def test_kernel_refuses_what_it_cannot_rebuild():
    m = pin.Model()
    j = m.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    m.appendBodyToJoint(j, pin.Inertia(1.0, np.zeros(3), np.eye(3)), pin.SE3.Identity())
    with pytest.raises(OptionError, match="joint 'ball' is a JointModelSpherical"):
        compiled_step.constant_jacobian_rk4(m, np.eye(3), np.eye(1, 3), 10.0, False)
    model, _ = _model(False)
    with pytest.raises(OptionError, match="Lie-group root must be the planar joint 1"):
        compiled_step.constant_jacobian_rk4(model, np.eye(model.nv), np.eye(1, model.nv), 10.0, True)
    with pytest.raises(OptionError, match="must have nv"):
        compiled_step.constant_jacobian_rk4(model, np.eye(model.nv + 1), np.eye(1, model.nv), 10.0, False)


@needs_kernel
def test_dependent_rows_raise_instead_of_returning_garbage():
    model, _ = _model(False)
    J = np.ones((2, model.nv))  # two equal rows: J D^-1 J^T singular
    kernel = compiled_step.constant_jacobian_rk4(model, np.eye(model.nv), J, 10.0, False)
    with pytest.raises(RuntimeError, match="not positive definite"):
        kernel.step(pin.neutral(model), np.zeros(model.nv), np.zeros(model.nv), DT)
    with pytest.raises(ValueError, match="sizes nq"):
        kernel.step(pin.neutral(model), np.zeros(model.nv + 1), np.zeros(model.nv), DT)


def _diffdrive():
    robot = nh.load_robot("diffdrive")
    ref = make_reference("circle", vehicle=robot.vehicle)
    return robot, MotionForceController(robot, ref), initial_state(robot, ref)


@needs_kernel
def test_plant_chooses_and_refuses_the_compiled_step():
    robot, ctrl, _ = _diffdrive()
    assert ConstrainedPlant(robot, ctrl.B).rk4 == "compiled"
    assert ConstrainedPlant(robot, ctrl.B, rk4="python").rk4 == "python"
    assert ConstrainedPlant(robot, ctrl.B, kkt="python").rk4 == "python"  # the checked solve keeps Python's step
    with pytest.raises(OptionError, match="rk4 must be") as err:
        ConstrainedPlant(robot, ctrl.B, rk4="fast")
    assert (err.value.option, err.value.value) == ("rk4", "fast")
    car = nh.load_robot("carlike")
    car_ctrl = MotionForceController(car, make_reference("sine", vehicle=car.vehicle))
    assert ConstrainedPlant(car, car_ctrl.B).rk4 == "compiled"  # the steering sums on the planar root
    assert ConstrainedPlant(car, car_ctrl.B, rk4="python").rk4 == "python"
    car = nh.load_robot("carlike", root="xyyaw")  # world-frame velocity: no steering sums, the Python step
    assert ConstrainedPlant(car, car_ctrl.B).rk4 == "python"
    with pytest.raises(OptionError, match="or steered wheels on the planar root") as err:
        ConstrainedPlant(car, car_ctrl.B, rk4="compiled")
    assert (err.value.option, err.value.value) == ("rk4", "compiled")


def _steered_oracle(robot, B, kb, q, v, tau, dt):
    """The textbook RK4 of a steered plant on the Python KKT solve, J and its drift from the frame-Jacobian
    builders (constraint_jacobian_generic, constraint_drift_generic), Baumgarte k_b J v and, on a linkage row,
    k_b^2 / 4 h(q) (the plant's documented gains)."""
    model, cons = robot.model, robot.constraints

    def acc(qq, vv):
        J = robot.constraint_jacobian_generic(qq)
        gamma = robot.constraint_drift_generic(qq, vv) + kb * (J @ vv)
        if cons.linkage is not None:
            gamma[cons.linkage_row] += 0.25 * kb * kb * cons.linkage.value(*cons.linkage.angles(qq))
        return constrained_forward_dynamics(model, model.createData(), qq, vv, B @ tau, J, gamma)

    return _textbook_rk4(model, acc, q, v, dt, True)


@needs_kernel
@pytest.mark.parametrize("source", ["carlike", "racecar"])
def test_steered_kernel_step_equals_the_textbook_rk4_on_the_frame_jacobian_builders(source):
    """The compiled steered step (J and drift as steering sums, linkage row with its Baumgarte terms) against the
    textbook RK4 on the generic builders, at random states on and off the linkage. Tolerance 1e-11 relative:
    the builders agree to about 1e-13 (Pinocchio's frame accelerations against the closed-form sums), and the
    racecar's light steering hinges (cond D 1.5e4) carry that to 2.2e-12 in the accelerations (measured when
    written; the carlike 1e-13). Against the plant's own textbook step (rk4_step_reference, the same sums) the
    recorded states of test_fast_paths hold 1e-12."""
    if source == "racecar":
        if not RACECAR.exists():
            pytest.skip("the racecar is not in this copy of the tests (tests/data/robots/README.md, Licences)")
        source = RACECAR
    robot = nh.load_robot(source)
    ctrl = MotionForceController(robot, make_reference("sine", vehicle=robot.vehicle))
    plant = ConstrainedPlant(robot, ctrl.B)
    assert plant.rk4 == "compiled"
    rng = np.random.default_rng(17)
    for off in (0.0, 1e-3):
        for _ in range(8):
            q = robot.random_configuration(rng)
            for name in robot.steering_joints:
                q[robot.model.joints[robot.model.getJointId(name)].idx_q] += off * rng.normal()
            v = robot.null_space(q) @ rng.normal(scale=0.5, size=robot.nv - robot.m) + off * rng.normal(size=robot.nv)
            tau = rng.normal(size=ctrl.B.shape[1])
            got = plant._kernel.step(q, v, tau, DT)
            want = _steered_oracle(robot, ctrl.B, plant.kb, q, v, tau, DT)
            assert _rel(pin.difference(robot.model, want[0], got[0]), np.zeros(robot.nv)) <= 1e-11
            for x, y in zip(got[1:], want[1:]):
                assert _rel(x, y) <= 1e-11


@needs_kernel
def test_a_kernel_failure_is_a_simulation_error_with_the_step():
    robot, ctrl, (q0, v0) = _diffdrive()
    plant = ConstrainedPlant(robot, ctrl.B)
    plant._kernel = compiled_step.constant_jacobian_rk4(robot.model, ctrl.B, np.ones((2, robot.nv)), 10.0, True)
    msg = r"the Schur complement J D\^-1 J\^T is not positive definite"
    with pytest.raises(SimulationError, match=msg):
        plant.rk4_step(q0, v0, np.zeros(ctrl.B.shape[1]), DT)
    with pytest.raises(SimulationError, match=r"step 0 \(t = 0 s\): " + msg):
        simulate(plant, lambda t, q, v: np.zeros(ctrl.B.shape[1]), q0, v0, 0.01, DT)


@needs_kernel
def test_a_pickled_plant_rebuilds_its_kernel_and_steps_the_same():
    robot, ctrl, (q0, v0) = _diffdrive()
    plant = ConstrainedPlant(robot, ctrl.B)
    plant.reset(q0, v0)
    copy = pickle.loads(pickle.dumps(plant))
    assert copy.rk4 == "compiled"
    tau = np.array([0.3, -0.2])
    for x, y in zip(plant.step(tau, DT), copy.step(tau, DT)):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(plant.state()[0], copy.state()[0])


@needs_kernel
def test_closed_loop_on_the_compiled_step_follows_the_python_step():
    """2 s of the paper controller on both steps: the same trajectory to rounding (closed loop, stable)."""
    robot, ctrl, (q0, v0) = _diffdrive()
    logs = [simulate(ConstrainedPlant(robot, ctrl.B, rk4=rk4), ctrl, q0, v0, 2.0, DT) for rk4 in ("compiled", "python")]
    assert _rel(logs[0].v, logs[1].v) <= 1e-10
    assert np.abs(pin.difference(robot.model, logs[0].q[-1], logs[1].q[-1])).max() <= 1e-10
    assert _rel(logs[0].lam, logs[1].lam) <= 1e-10
