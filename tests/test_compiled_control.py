"""The compiled control step (nonholo_pin.control.compiled_control) against the Python step it replaces and the
reference implementation kept as the oracle, at states drawn at random and on closed-loop runs.

Independent source: ``tests/oracles/control_step.step_reference`` (arrays through the generic builders: the
transforms' array methods, ``Frame.to_local``, ``virtual_control``, the ForceAllocation's solve) and, for the
Python fast path, ``python_step``. Tolerance 1e-12 relative per output (|a - b| <= 1e-12 max(1, |b|)); measured
when written: 4e-16 and below. The recorded closed-loop states of test_fast_paths go through the same
comparison there (``step`` is the compiled step on the robots it fits).
"""

from __future__ import annotations

import pickle
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

import nonholo_pin as nh
from nonholo_pin.control import compiled_control
from nonholo_pin.control.controller import ControlOutput, MotionForceController
from nonholo_pin.control.joint_target import JointTarget
from nonholo_pin.control.presets import joint_preset, make_reference
from nonholo_pin.errors import OptionError
from nonholo_pin.model import kernels
from nonholo_pin.model.frames import Frame
from nonholo_pin.sim.scenario import initial_state

from .conftest import check_installed_where_required, needs_compiled
from .oracles.control_step import step_reference

TOL = 1e-12
DATA = Path(__file__).parent / "data"
needs_kernel = needs_compiled(compiled_control.unavailable_reason)


def _err(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    nan = np.isnan(b)
    assert np.array_equal(np.isnan(a), nan)
    a, b = a[~nan], b[~nan]
    return float(np.abs(a - b).max() / max(1.0, np.abs(b).max())) if b.size else 0.0


def _same_output(fast: ControlOutput, ref: ControlOutput, tol=TOL) -> float:
    assert fast.saturated == ref.saturated
    worst = 0.0
    for f in fields(ControlOutput):
        if f.name != "saturated":
            err = _err(getattr(fast, f.name), getattr(ref, f.name))
            assert err <= tol, (f.name, err)
            worst = max(worst, err)
    return worst


def _random_states(robot, rng, count, spread=1.0):
    """(q, v) with the base anywhere (heading over several turns), joints and velocities at random."""
    for _ in range(count):
        q = robot.random_configuration(rng)
        x, y, th = rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-7, 7)
        robot.root_coordinates.set_pose(q, x, y, th)
        yield q, spread * rng.normal(size=robot.nv)


def test_the_kernel_is_installed_where_it_is_required():
    check_installed_where_required(compiled_control.unavailable_reason)


@needs_kernel
def test_a_build_older_than_its_source_is_not_used(monkeypatch):
    class Stale:
        source_sha256 = "0" * 64

    monkeypatch.setattr(compiled_control, "_control_kernel", Stale)
    assert compiled_control.unavailable_reason().startswith("the compiled control step is older than")
    robot = nh.load_robot("diffdrive")
    ref = make_reference("circle", vehicle=robot.vehicle)
    assert MotionForceController(robot, ref).kernel == "python"  # auto: the Python step
    with pytest.raises(OptionError, match="reinstall the package") as err:
        MotionForceController(robot, ref, kernel="compiled")
    assert (err.value.option, err.value.value) == ("kernel", "compiled")


def _controllers(robot, ref, **kw):
    """(compiled, Python) controllers; the compiled one counts the steps it hands to the Python step in
    ``.fallbacks`` (so a test can tell the kernel computed the steps it compares)."""
    fast = MotionForceController(robot, ref, kernel="compiled", **kw)
    python_step = fast.python_step
    fast.fallbacks = 0

    def counted(*args):
        fast.fallbacks += 1
        return python_step(*args)

    fast.python_step = counted
    return fast, MotionForceController(robot, ref, kernel="python", **kw)


@needs_kernel
@pytest.mark.parametrize("reference", ["circle", "sine"])
def test_random_states_diffdrive(reference):
    """Heading (wrapped angle error) and x-aligned forms, a reference frame away from the world's, gains off
    their defaults (two Kz, other poles), states off the reference and off the rolling manifold."""
    robot = nh.load_robot("diffdrive")
    rng = np.random.default_rng(11)
    kw = dict(Kz=(7.0, 13.0), gains=nh.gains_from_poles([-1.1, -2.3], 0.8))
    for origin in ((0.0, 0.0, 0.0), (0.3, -0.7, 2.9)):
        ref = make_reference(reference, vehicle=robot.vehicle, origin=origin)
        fast, slow = _controllers(robot, ref, **kw)
        assert fast.kernel == "compiled" and slow.kernel == "python"
        compared = 0
        for q, v in _random_states(robot, rng, 200):
            t = float(rng.uniform(0, 20))
            try:
                ref_out = step_reference(slow, t, q, v)
            except nh.StateError:  # beyond the x-aligned form's heading bound: test_fallbacks
                continue
            _same_output(fast.step(t, q, v), ref_out)
            _same_output(slow.step(t, q, v), ref_out)
            compared += 1
        assert compared >= 50
        assert fast.fallbacks == 0  # the kernel computed every step compared


@needs_kernel
def test_random_states_carlike():
    """The steered structure: the steering snapshot's sums, the projection, the square force split, the car's
    n = 4 chained form; steering angles across the joint's range, a reference frame away from the world's."""
    robot = nh.load_robot("carlike")
    rng = np.random.default_rng(13)
    steer = robot.vehicle.steering_idx_q
    for origin in ((0.0, 0.0, 0.0), (-0.4, 0.9, 0.3)):
        ref = make_reference("sine", vehicle=robot.vehicle, origin=origin)
        fast, slow = _controllers(robot, ref, Kz=(6.0, 11.0))
        assert fast.kernel == "compiled"
        compared = 0
        for q, v in _random_states(robot, rng, 300):
            robot.root_coordinates.set_pose(q, q[0], q[1], origin[2] + rng.uniform(-1.2, 1.2))
            q[steer] = rng.uniform(-1.1, 1.1)
            t = float(rng.uniform(0, 20))
            try:
                ref_out = step_reference(slow, t, q, v)
            except nh.StateError:  # beyond the car form's heading or steering bound: the Python step raises
                with pytest.raises(nh.StateError):
                    fast.step(t, q, v)
                continue
            before = fast.fallbacks
            _same_output(fast.step(t, q, v), ref_out)
            assert fast.fallbacks == before  # computed by the kernel
            _same_output(slow.step(t, q, v), ref_out)
            compared += 1
        assert compared >= 100


@needs_kernel
@pytest.mark.parametrize("target", ["preset", "hold", "hold-given", "two-kz"])
def test_random_states_tiago_with_its_arm(target):
    """The free joints' law: a moving target (the preset's sinusoids), held where the first state has them,
    held at a given q_d, and with a Kz per joint (the Python step's general branch)."""
    robot = nh.load_robot("tiago_no_hand")
    ref = make_reference("circle", vehicle=robot.vehicle)
    q_joints, moving = joint_preset(robot)
    nf = len(robot.free_indices)
    kw = {"preset": dict(joint_target=moving, q_hold=q_joints),
          "hold": {},
          "hold-given": dict(joint_target=JointTarget(hold=robot.free_positions(q_joints))),
          "two-kz": dict(joint_target=moving, Kz=[10.0, 10.0] + list(np.linspace(4.0, 9.0, nf)))}[target]
    fast, slow = _controllers(robot, ref, **kw)
    assert fast.kernel == "compiled"
    rng = np.random.default_rng(12)
    worst = 0.0
    for q, v in _random_states(robot, rng, 30, spread=0.3):
        t = float(rng.uniform(0, 10))
        worst = max(worst, _same_output(fast.step(t, q, v), step_reference(slow, t, q, v)))
        _same_output(slow.step(t, q, v), step_reference(slow, t, q, v))
    assert fast.fallbacks == 0
    if target == "hold":  # both held the free joints where their own first state had them
        np.testing.assert_array_equal(fast.hold_position, slow.hold_position)


@needs_kernel
def test_fallbacks_raise_and_saturate_as_the_python_step():
    """A state the kernel does not decide goes to the Python step: the same exception, the same saturated
    output."""
    robot = nh.load_robot("diffdrive")
    ref = make_reference("sine", vehicle=robot.vehicle)
    fast, slow = _controllers(robot, ref)
    q0, v0 = initial_state(robot, ref)
    bad = v0.copy()
    bad[2] = np.inf
    beyond = robot.configuration(0.0, 0.0, 1.5)  # heading past the x-aligned form's 80 degrees
    for q, v, kind in ((q0, bad, nh.StateError), (beyond, v0, nh.StateError)):
        with pytest.raises(kind) as a:
            fast.step(0.0, q, v)
        with pytest.raises(kind) as b:
            slow.step(0.0, q, v)
        assert str(a.value) == str(b.value)
    rev = nh.UserReference(nh.XAligned(), x_d=lambda t: np.array([0.5 * t, 0.0, 0.0]),
                           u_d=lambda t: np.array([0.5 if t < 1.0 else -0.5, 0.0]),
                           u_d_dot=lambda t: np.zeros(2), name="reversing")
    with pytest.raises(nh.TrajectoryError) as err:
        MotionForceController(robot, rev, kernel="compiled").step(1.0, q0, v0)
    assert err.value.u1d == -0.5
    # limits that clip: the kernel hands the step over, which clips and recomputes lambda
    fast, slow = _controllers(robot, ref, torque_limits=0.05)
    out = fast.step(0.0, q0 + 0.0, v0 + 0.5)
    assert out.saturated and fast.fallbacks == 1
    _same_output(out, step_reference(slow, 0.0, q0 + 0.0, v0 + 0.5))
    assert np.abs(out.tau).max() <= 0.05


@needs_kernel
def test_the_state_is_checked_before_the_reference_target_and_hold():
    """The Python step's order: a non-finite state is refused even where the reference fails at t (its error
    does not mask the state's), a refused first state does not set the hold, and the reference is evaluated
    once a step."""
    robot = nh.load_robot("tiago_no_hand")
    calls = []

    class Counting(nh.Circle):
        def evaluate_floats(self, t):
            calls.append(t)
            if t > 5.0:
                raise nh.TrajectoryError("beyond the horizon", t=t)
            return super().evaluate_floats(t)

    ref = Counting()
    fast, slow = _controllers(robot, ref)
    q, v = initial_state(robot, ref)
    bad = v.copy()
    bad[5] = np.nan
    for ctrl in (fast, slow):
        with pytest.raises(nh.StateError):
            ctrl.step(6.0, q, bad)
        assert ctrl.hold_position is None  # not taken from the refused state
    assert fast.fallbacks == 1  # the refused state went to the Python step, which refused it
    calls.clear()
    _same_output(fast.step(1.0, q, v + 0.05), slow.step(1.0, q, v + 0.05))
    assert calls == [1.0, 1.0] and fast.fallbacks == 1  # once a step each; the kernel computed the step
    np.testing.assert_array_equal(fast.hold_position, slow.hold_position)
    # a joint target reassigned after construction is the one used
    held = JointTarget(hold=fast.hold_position + 0.1)
    fast.joint_target = slow.joint_target = held
    _same_output(fast.step(1.2, q, v), slow.step(1.2, q, v))


@needs_kernel
def test_a_kernel_built_on_other_pinocchio_headers_is_not_used(monkeypatch):
    class Other:
        source_sha256 = kernels.source_digest(compiled_control._SOURCE)
        pinocchio_version = "0.0.1"

    monkeypatch.setattr(compiled_control, "_control_kernel", Other)
    assert "built against Pinocchio 0.0.1" in compiled_control.unavailable_reason()
    robot = nh.load_robot("diffdrive")
    assert MotionForceController(robot, make_reference("circle", vehicle=robot.vehicle)).kernel == "python"


@needs_kernel
def test_anchored_reference_moves_the_kernels_frame():
    """A reference whose frame changes at t = 0.4 s: the kernel's frame follows frame_at(t), both ways."""
    robot = nh.load_robot("diffdrive")
    second = Frame((0.05, -0.02, 0.04))

    class Reanchored(nh.SinePath):
        anchor_times = (0.4,)

        def frame_at(self, t):
            return self.frame if t < 0.4 else second

    ref = Reanchored(origin=(0.1, 0.0, 0.05))
    fast, slow = _controllers(robot, ref)
    assert fast.kernel == "compiled"
    q, v = initial_state(robot, ref)
    for t in (0.0, 0.5, 0.1, 0.9):
        _same_output(fast.step(t, q, v), step_reference(slow, t, q, v))
    assert fast.fallbacks == 0


@needs_kernel
def test_what_the_kernel_does_not_fit_takes_the_python_step_or_is_refused(monkeypatch):
    car = nh.load_robot("carlike", root="xyyaw")
    sine = make_reference("sine", vehicle=car.vehicle)
    assert MotionForceController(car, sine).kernel == "python"
    xy = nh.load_robot("diffdrive", root="xyyaw")
    circle = make_reference("circle", vehicle=xy.vehicle)
    assert MotionForceController(xy, circle).kernel == "python"
    with pytest.raises(OptionError, match="XYYawRoot, not the planar root"):
        MotionForceController(xy, circle, kernel="compiled")
    robot = nh.load_robot("diffdrive")
    circle = make_reference("circle", vehicle=robot.vehicle)
    with pytest.raises(OptionError, match="force reference"):
        MotionForceController(robot, circle, force_reference=lambda t: np.zeros(robot.m), kernel="compiled")
    class Waving(JointTarget):  # a user's own target: its __call__ may be anything, the kernel cannot run it
        pass

    assert MotionForceController(robot, circle, joint_target=Waving()).kernel == "python"
    with pytest.raises(OptionError, match="its joint target is a Waving, not a JointTarget"):
        MotionForceController(robot, circle, joint_target=Waving(), kernel="compiled")
    with pytest.raises(OptionError, match="kernel must be") as err:
        MotionForceController(robot, circle, kernel="fast")
    assert (err.value.option, err.value.value) == ("kernel", "fast")
    # a joint model the kernel does not rebuild: auto takes the Python step, "compiled" is refused saying which
    three = nh.load_robot(str(DATA / "three_support.urdf"))
    circle = make_reference("circle", vehicle=three.vehicle)
    monkeypatch.delitem(kernels.JOINT_TYPES, "JointModelRevoluteUnboundedUnaligned")
    assert MotionForceController(three, circle).kernel == "python"
    with pytest.raises(OptionError, match="is a JointModelRevoluteUnboundedUnaligned") as err:
        MotionForceController(three, circle, kernel="compiled")
    assert (err.value.option, err.value.value) == ("kernel", "compiled")


@needs_kernel
def test_a_continuous_wheel_about_an_unaligned_axis_is_rebuilt_and_steps_as_the_oracle():
    """three_support's wheels spin about an axis no coordinate axis is (Pinocchio's RevoluteUnboundedUnaligned):
    the kernel rebuilds that joint from its motion subspace; its step is the reference step's at random states."""
    three = nh.load_robot(str(DATA / "three_support.urdf"))
    assert any(three.model.joints[j].shortname() == "JointModelRevoluteUnboundedUnaligned"
               for j in range(1, three.model.njoints))
    fast, slow = _controllers(three, make_reference("circle", vehicle=three.vehicle))
    assert fast.kernel == "compiled"
    rng = np.random.default_rng(41)
    for q, v in _random_states(three, rng, 30, spread=0.3):
        _same_output(fast.step(0.7, q, v), step_reference(slow, 0.7, q, v))
    assert fast.fallbacks == 0


@needs_kernel
def test_kernel_refuses_wrong_sizes():
    robot = nh.load_robot("diffdrive")
    ctrl = MotionForceController(robot, make_reference("circle", vehicle=robot.vehicle))
    q, v = initial_state(robot, ctrl.reference)
    with pytest.raises(ValueError, match="sizes nq"):
        ctrl._kernel.step(q, np.zeros(robot.nv + 1), 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="nf = 0"):
        ctrl._kernel.set_hold(np.zeros(2))


@needs_kernel
def test_a_pickled_controller_rebuilds_its_kernel_and_steps_the_same():
    robot = nh.load_robot("tiago_no_hand")
    ref = make_reference("circle", vehicle=robot.vehicle)
    ctrl = MotionForceController(robot, ref)  # the arm held where the first state has it
    q, v = initial_state(robot, ref)
    ctrl.step(0.0, q, v)
    copy = pickle.loads(pickle.dumps(ctrl))
    assert copy.kernel == "compiled"
    a, b = ctrl.step(0.3, q, v + 0.1), copy.step(0.3, q, v + 0.1)
    for f in fields(ControlOutput):
        np.testing.assert_array_equal(getattr(a, f.name), getattr(b, f.name))
