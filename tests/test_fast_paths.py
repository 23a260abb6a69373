"""The hot paths against the implementations they replaced, and their pieces against independent sources.

Recorded states: closed-loop runs driven by the kept reference implementation
(``tests/oracles/control_step.step_reference`` on ``ConstrainedPlant.rk4_step_reference``), diffdrive circle and
sine (both roots), carlike sine, tiago_no_hand circle with its arm preset, one run with tight torque limits
(the URDF's torque limits: saturated steps) and one with a reference that re-anchors. On every recorded
state the fast ``MotionForceController.step`` must give the same ControlOutput, and the fast
``ConstrainedPlant.rk4_step`` (Python and compiled) the same next state, to 1e-12 relative
(|a - b| <= 1e-12 max(1, |b|), per
output; measured when written: the constant-structure robots bit for bit, tiago's arm 2e-15, the car 5e-14;
the RK4 steps 2e-14). The error paths raise the same exception with the same message and fields.
The pieces have independent sources:
``pin.dIntegrate`` for the planar root's Jr^-1, the frame-Jacobian builder for the steered J, the checked
Python KKT for the C++ one, the KKT force split ``allocate`` for the square one, the array methods of the
chained transforms (finite-difference tested in test_chained/test_carlike) for their scalar versions.
No timing is asserted anywhere (benchmarks/step_cost.py measures).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import nonholo_pin as nh
from nonholo_pin.control.actuation import SteeredAllocation, allocate
from nonholo_pin.control.controller import ControlOutput, MotionForceController
from nonholo_pin.control.presets import joint_preset, make_reference
from nonholo_pin.model.dynamics import constrained_acceleration_cpp, constrained_forward_dynamics
from nonholo_pin.model.frames import Frame
from nonholo_pin.sim import compiled_step
from nonholo_pin.sim.constrained_plant import ConstrainedPlant
from nonholo_pin.sim.scenario import initial_state

from .oracles.control_step import step_reference

TOL = 1e-12
DT = 1e-3
#: The MIT racecar (an Ackermann car): its xacro as published (tests/data/robots/racecar).
RACECAR = Path(__file__).parent / "data" / "robots" / "racecar" / "racecar_description" / "urdf" / "racecar.xacro"


def _close(a, b, tol=TOL) -> float:
    """|a - b|_max / max(1, |b|_max), asserted <= tol (NaN only where b has NaN: lambda_d's placeholder)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    nan = np.isnan(b)
    assert np.array_equal(np.isnan(a), nan)
    a, b = a[~nan], b[~nan]
    err = float(np.abs(a - b).max() / max(1.0, np.abs(b).max())) if b.size else 0.0
    assert err <= tol, err
    return err


@dataclass(frozen=True)
class _Reanchored(nh.SinePath):
    """A sine whose chained coordinates switch to another frame at t = 0.4 s (the re-anchoring branch)."""

    anchor_times = (0.4,)

    def frame_at(self, t):
        return self.frame if t < 0.4 else _SECOND_FRAME


_SECOND_FRAME = Frame((0.05, -0.02, 0.04))


def _scenario(name, reference, root="planar", preset=False, **kw):
    robot = nh.load_robot(name, root=root)
    ref = make_reference(reference, vehicle=robot.vehicle) if isinstance(reference, str) else reference(robot)
    q_joints, target = joint_preset(robot) if preset else (None, None)
    ctrl = MotionForceController(robot, ref, joint_target=target, q_hold=q_joints, **kw)
    q0, v0 = initial_state(robot, ref, q_joints=q_joints)
    return robot, ctrl, q0, v0


def _recorded(robot, ctrl, q0, v0, steps):
    """States (t, q, v, tau) of a closed loop driven by the reference implementations."""
    plant = ConstrainedPlant(robot, ctrl.B)
    out, q, v = [], q0.copy(), v0.copy()
    for k in range(steps):
        t = k * DT
        tau = step_reference(ctrl, t, q, v).tau
        out.append((t, q, v, tau))
        q, v = plant.rk4_step_reference(q, v, tau, DT)
    return out


CASES = {
    "diffdrive-circle": lambda: _scenario("diffdrive", "circle"),
    "diffdrive-sine": lambda: _scenario("diffdrive", "sine"),
    "diffdrive-circle-xyyaw": lambda: _scenario("diffdrive", "circle", root="xyyaw"),
    "diffdrive-saturated": lambda: _scenario("diffdrive", "circle", torque_limits="urdf"),
    "diffdrive-reanchored": lambda: _scenario("diffdrive", lambda r: _Reanchored(origin=(0.1, 0.0, 0.05))),
    "carlike-sine": lambda: _scenario("carlike", "sine"),
    "carlike-sine-xyyaw": lambda: _scenario("carlike", "sine", root="xyyaw"),
    "racecar-sine": lambda: _scenario(RACECAR, "sine"),
    "racecar-sine-xyyaw": lambda: _scenario(RACECAR, "sine", root="xyyaw"),
    "tiago_no_hand-circle-arm": lambda: _scenario("tiago_no_hand", "circle", preset=True),
}


@pytest.fixture(scope="module", params=list(CASES))
def recorded(request):
    if request.param.startswith("racecar") and not RACECAR.exists():
        pytest.skip("the racecar is not in this copy of the tests (tests/data/robots/README.md, Licences)")
    robot, ctrl, q0, v0 = CASES[request.param]()
    return request.param, robot, ctrl, _recorded(robot, ctrl, q0, v0, 600)


def test_fast_control_step_equals_the_reference_step_on_recorded_states(recorded):
    name, robot, ctrl, states = recorded
    saturated = 0
    for t, q, v, _ in states[::3]:
        ref, fast = step_reference(ctrl, t, q, v), ctrl.step(t, q, v)
        assert fast.saturated == ref.saturated
        saturated += ref.saturated
        for f in fields(ControlOutput):
            if f.name != "saturated":
                _close(getattr(fast, f.name), getattr(ref, f.name))
    if name == "diffdrive-saturated":  # the URDF's limits clip the first ~130 steps: both branches exercised
        assert 10 <= saturated < len(states[::3]) - 10
    else:
        assert saturated == 0


def test_fast_rk4_step_equals_the_reference_step_on_recorded_states(recorded):
    _, robot, ctrl, states = recorded
    # rk4 "auto": the compiled step where it is installed (constant J); "python": _rk4_constant / _rk4_held
    for kkt, rk4 in (("auto", "auto"), ("auto", "python"), ("python", "auto"), ("cpp", "auto")):
        if kkt == "cpp" and len(robot.steering_joints) > 1:  # no rank certificate over two steering joints
            with pytest.raises(nh.OptionError, match="proven over one steering joint's range only"):
                ConstrainedPlant(robot, ctrl.B, kkt=kkt, rk4=rk4)
            continue
        plant = ConstrainedPlant(robot, ctrl.B, kkt=kkt, rk4=rk4)
        steered = not robot.constant and robot.root == "planar"  # the compiled steered step (its own checked solve)
        if rk4 == "auto" and (plant._constant_cpp or steered) and compiled_step.unavailable_reason() is None:
            assert plant.rk4 == "compiled"  # the compiled step is the one compared here
        for t, q, v, tau in states[::25]:
            q1, v1 = plant.rk4_step(q, v, tau, DT)
            q2, v2 = plant.rk4_step_reference(q, v, tau, DT)
            _close(pin.difference(robot.model, q2, q1), np.zeros(robot.nv))
            _close(v1, v2)
            plant.reset(q, v)  # step() returns (a, lambda) at the start: the KKT's
            a, lam = plant.step(tau, DT)
            a_ref, lam_ref = plant.acceleration(q, v, tau)
            _close(a, a_ref, 1e-10)
            _close(lam, lam_ref, 1e-10)
            _close(plant.state()[1], v2)


def test_constant_structure_rk4_is_bit_for_bit_the_held_rk4(recorded):
    """ConstrainedPlant._rk4_constant (constant J, C++ solve: Pinocchio called inline) against _rk4_held, the
    general held-torque step: the same operations in the same order, so the same bits."""
    _, robot, ctrl, states = recorded
    plant = ConstrainedPlant(robot, ctrl.B)
    if not plant._constant_cpp:
        pytest.skip("not a constant-J robot on the C++ solve")
    for t, q, v, tau in states[::25]:
        for a, b in zip(plant._rk4_constant(q, v, tau, DT), plant._rk4_held(q, v, tau, DT)):
            assert np.array_equal(a, b)


def test_outputs_of_successive_steps_do_not_share_memory():
    robot, ctrl, q0, v0 = _scenario("tiago_no_hand", "circle", preset=True)
    first = ctrl.step(0.0, q0, v0)
    kept = {f.name: np.array(getattr(first, f.name)) for f in fields(ControlOutput) if f.name != "saturated"}
    second = ctrl.step(0.001, q0, v0 + 0.01)
    for name, value in kept.items():
        np.testing.assert_array_equal(getattr(first, name), value)  # not overwritten by the second step
        if name != "lam_d":  # the shared read-only NaN placeholder
            assert not np.shares_memory(getattr(first, name), getattr(second, name))


# ---------------------------------------------------------------------------- same exceptions
def _same_exception(ctrl, t, q, v):
    with pytest.raises(nh.NonholoError) as ref:
        step_reference(ctrl, t, q, v)
    with pytest.raises(type(ref.value)) as fast:
        ctrl.step(t, q, v)
    assert str(fast.value) == str(ref.value)
    assert getattr(fast.value, "t", None) == getattr(ref.value, "t", None)
    assert getattr(fast.value, "u1d", None) == getattr(ref.value, "u1d", None)
    return fast.value


def test_error_paths_raise_the_same_exceptions():
    robot, ctrl, q0, v0 = _scenario("diffdrive", "sine")
    bad = v0.copy()
    bad[1] = np.nan
    assert isinstance(_same_exception(ctrl, 0.0, q0, bad), nh.StateError)
    beyond = robot.configuration(0.0, 0.0, 1.5)  # heading past the x-aligned form's 80 degrees
    assert isinstance(_same_exception(ctrl, 0.0, beyond, v0), nh.StateError)
    # Assumption 1: a reference that reverses
    rev = nh.UserReference(nh.XAligned(), x_d=lambda t: np.array([0.5 * t, 0.0, 0.0]),
                           u_d=lambda t: np.array([0.5 if t < 1.0 else -0.5, 0.0]),
                           u_d_dot=lambda t: np.zeros(2), name="reversing")
    c2 = MotionForceController(robot, rev)
    err = _same_exception(c2, 1.0, q0, v0)
    assert isinstance(err, nh.TrajectoryError) and err.u1d == -0.5
    # the car beyond its steering range
    car, cc, qc, vc = _scenario("carlike", "sine")
    steer = car.vehicle.steering_idx_q
    qc = qc.copy()
    qc[steer] = 1.3 / car.vehicle.steering_joint.sign
    assert isinstance(_same_exception(cc, 0.0, qc, vc), nh.StateError)


# ---------------------------------------------------------------------------- the pieces
def test_planar_root_tangent_rate_is_dintegrate_inverse():
    robot = nh.load_robot("diffdrive")
    rc, model = robot.root_coordinates, robot.model
    rng = np.random.default_rng(7)
    for scale in (0.0, 1e-8, 1e-4, 1e-2, 0.3, 0.99, 1.01, 2.5):
        for _ in range(20):
            q = robot.random_configuration(rng)
            d, v = scale * rng.normal(size=model.nv), rng.normal(size=model.nv)
            Jr = pin.dIntegrate(model, q, d, pin.ArgumentPosition.ARG1)
            expected = np.linalg.solve(Jr[:3, :3], v[:3])
            # pin's own Jr carries ~4e-13 of round-off at small angles
            _close(rc.base_tangent_rate(d[:3].tolist(), v[:3].tolist()), expected, 2e-12)
    xy = nh.load_robot("diffdrive", root="xyyaw").root_coordinates
    assert xy.base_tangent_rate((0.1, 0.2, 0.3), (1.0, 2.0, 3.0)) == (1.0, 2.0, 3.0)


@pytest.mark.parametrize("name", ["x-aligned", "heading", "car-x-aligned"])
def test_scalar_transform_methods_equal_the_array_methods(name):
    tr = nh.load_robot("carlike" if name == "car-x-aligned" else "diffdrive").vehicle.transform(name)
    rng = np.random.default_rng(8)
    for _ in range(50):
        s = np.array([*rng.uniform(-2, 2, 2), rng.uniform(-1.2, 1.2), rng.uniform(-0.9, 0.9)][: 3 + (tr.n > 3)])
        nu, u, du = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
        x, u1, u2 = tr.chained_floats(tuple(s.tolist()), *nu.tolist())
        _close(x, tr.psi(s), 1e-14)
        _close([u1, u2], tr.u_from_nu(s, nu), 1e-14)
        _close(tr.nu_dot_floats(tuple(s.tolist()), *u, *du), tr.nu_dot(s, u, du), 1e-13)
        # the generic defaults (used by a transform without scalar overrides) agree too
        x0, v1, v2 = nh.ChainedTransform.chained_floats(tr, s, *nu)
        _close(x0 + [v1, v2], x + [u1, u2], 1e-14)
        _close(nh.ChainedTransform.nu_dot_floats(tr, s, *u, *du), tr.nu_dot(s, u, du), 1e-14)


@pytest.mark.parametrize("root", ["planar", "xyyaw"])
def test_steering_expansion_against_the_frame_jacobian_builder(root):
    car = nh.load_robot("carlike", root=root)
    ex = car.vehicle.steering_expansion
    assert ex is not None
    rng = np.random.default_rng(9)
    for _ in range(30):
        q = car.random_configuration(rng)
        q[ex.idx_q] = rng.uniform(-1.0, 1.0)
        q = car.configuration_from_state(np.r_[0.0, 0.0, 0.0, car.vehicle.state(q)[3]], q)  # heading 0: J_b = J
        b = np.array(ex.basis(q))
        J_generic = car.constraint_jacobian_generic(q)
        _close(ex.jacobian(b), J_generic, 1e-13)
        R = ex.null_space(b)
        assert np.abs(J_generic @ R).max() <= 1e-13
        _close(R, car.null_space_body(q), 1e-13)
        v_b = R @ rng.normal(size=2) + 1e-3 * rng.normal(size=car.nv)
        _close(ex.drift(q, v_b), car.constraints.drift_generic(q, v_b) if root == "planar"
               else car.constraint_drift_body(q, v_b), 1e-9)
        nu, nu_dot = rng.normal(size=2), rng.normal(size=2)
        _close(ex.body_acceleration(R, ex.acceleration_matrix(b), car.vehicle.state(q), v_b, nu, nu_dot),
               car.body_acceleration(q, v_b, nu, nu_dot), 1e-13)
        _close(ex.inputs(R, v_b), car.inputs_from_velocity(q, v_b), 1e-13)


def test_square_force_split_equals_the_kkt_split():
    car = nh.load_robot("carlike")
    ex = car.vehicle.steering_expansion
    ctrl = MotionForceController(car, make_reference("sine", vehicle=car.vehicle))
    split = SteeredAllocation(ex, ctrl.B)
    rng = np.random.default_rng(10)
    for _ in range(30):
        q = car.random_configuration(rng)
        w = rng.normal(scale=5.0, size=car.nv)
        b = np.array(ex.basis(q))
        tau, lam = split.solve(b, w)
        tau_ref, lam_ref = allocate(car.null_space_body(q), car.constraint_jacobian_body(q), ctrl.B, w, None)
        _close(tau, tau_ref, 1e-12)
        _close(lam, lam_ref, 1e-12)
    with pytest.raises(nh.VehicleError):
        SteeredAllocation(ex, 2.0 * ctrl.B)  # not unit columns


def test_steering_rank_bound_is_a_lower_bound_and_refuses_dependent_rows():
    car = nh.load_robot("carlike")
    ex = car.vehicle.steering_expansion
    bound = ConstrainedPlant.steering_rank_bound(ex, -math.pi, math.pi)
    assert ex.jacobian_names[:3] == [("one",), ("cos", 0), ("sin", 0)]
    sampled = min(np.linalg.svd(ex.jacobian([1.0, math.cos(p), math.sin(p)]), compute_uv=False)[-1]
                  for p in np.random.default_rng(12).uniform(-math.pi, math.pi, 2000))
    assert 0.0 < bound <= sampled

    class Toy:  # J(phi) = [[cos, sin], [1, 0]]: the rows coincide at phi = 0
        m = nv = 2
        J_stack = np.array([[0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])

    assert ConstrainedPlant.steering_rank_bound(Toy, -1.0, 1.0) <= 0.0
    assert ConstrainedPlant.steering_rank_bound(Toy, 0.5, 1.0) > 0.0


@pytest.mark.parametrize("name", ["diffdrive", "carlike", "tiago_no_hand"])
def test_cpp_acceleration_equals_the_checked_python_kkt(name):
    robot = nh.load_robot(name)
    data = robot.model.createData()
    rng = np.random.default_rng(11)
    for _ in range(20):
        q = robot.random_configuration(rng)
        v, f = rng.normal(size=robot.nv), rng.normal(scale=5.0, size=robot.nv)
        J = robot.constraint_jacobian(q)
        gamma = robot.constraint_drift(q, v) + 10.0 * J @ v
        a_ref, lam_ref = constrained_forward_dynamics(robot.model, robot.model.createData(), q, v, f, J, gamma)
        a = constrained_acceleration_cpp(robot.model, data, q, v, f, J, gamma)
        _close(a, a_ref, 1e-10)
        _close(data.lambda_c, lam_ref, 1e-10)


@pytest.mark.parametrize("name,reference", [("tiago_no_hand", "circle"), ("carlike", "sine")])
def test_reference_state_is_the_derivative_of_the_reference_configuration(name, reference):
    """v_d and a_d of reference_state against central differences of q_d(t) and v_d(t) (base and arm; base and
    steering angle for the car, whose R_b changes along the reference)."""
    robot, ctrl, q0, _ = _scenario(name, reference, preset=name == "tiago_no_hand")
    ctrl.step(0.0, q0, np.zeros(robot.nv))  # fixes the hold position
    h = 1e-5
    steer = [robot.vehicle.steering_idx_v] if name == "carlike" else []
    keep = [0, 1, 2] + robot.free_indices + steer  # wheel angles come from the template, not the motion
    for t in (0.3, 1.7, 4.2):
        q_d, v_d, a_d = ctrl.reference_state(t, q0)
        q_p, v_p, _ = ctrl.reference_state(t + h, q0)
        q_m, v_m, _ = ctrl.reference_state(t - h, q0)
        v_fd = pin.difference(robot.model, q_m, q_p) / (2 * h)
        _close(v_fd[keep], v_d[keep], 1e-7)
        _close(((v_p - v_m) / (2 * h))[keep], a_d[keep], 1e-6)
        assert np.abs(robot.constraint_jacobian(q_d) @ v_d).max() <= 1e-12


def test_a_whole_closed_loop_is_the_same_on_the_fast_and_the_reference_paths():
    """2 s of the car (varying structure) both ways: the same trajectory to 1e-10."""
    robot, ctrl, q0, v0 = _scenario("carlike", "sine")
    plant = ConstrainedPlant(robot, ctrl.B)
    ref = _recorded(robot, ctrl, q0, v0, 2000)
    q, v = q0.copy(), v0.copy()
    plant.reset(q, v)
    for k in range(2000):
        _, q_ref, v_ref, _ = ref[k]
        q, v = plant.state()
        assert np.abs(pin.difference(robot.model, q_ref, q)).max() <= 1e-10
        assert np.abs(v - v_ref).max() <= 1e-10
        plant.step(ctrl.step(k * DT, q, v).tau, DT)
    assert math.isfinite(float(np.sum(q)))
