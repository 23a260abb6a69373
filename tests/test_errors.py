"""The error hierarchy: every class a NonholoError, bad input also a ValueError, fields declared and checked, and
real refusals carrying the fields that say what went wrong."""

from __future__ import annotations

import inspect
import pickle

import numpy as np
import pytest

import nonholo_pin as nh
from nonholo_pin import errors

CLASSES = [getattr(errors, name) for name in errors.__all__]
#: The classes about a value the caller gave (and so also ValueErrors).
BAD_INPUT = {errors.OptionError, errors.RobotLoadError, errors.WheelError, errors.VehicleError, errors.TrajectoryError,
             errors.GainError, errors.SweepError}


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_every_class_is_a_nonholo_error_in_the_flat_api(cls):
    assert issubclass(cls, errors.NonholoError)
    assert getattr(nh, cls.__name__) is cls and cls.__name__ in nh.__all__


def test_bad_input_errors_are_value_errors_and_the_others_are_not():
    assert {cls for cls in CLASSES if issubclass(cls, ValueError)} == BAD_INPUT
    assert issubclass(errors.MissingExtraError, ImportError)  # `except ImportError` around an import still works
    assert not issubclass(errors.StateError, ValueError) and not issubclass(errors.SimulationError, ValueError)


@pytest.mark.parametrize("cls", CLASSES[1:], ids=lambda c: c.__name__)
def test_declared_fields_are_the_keyword_only_arguments(cls):
    params = inspect.signature(cls.__init__).parameters.values()
    assert tuple(p.name for p in params if p.kind is p.KEYWORD_ONLY) == cls.fields
    assert all(p.default is None for p in params if p.kind is p.KEYWORD_ONLY)
    exc = cls("message")
    assert all(getattr(exc, name) is None for name in cls.fields) and exc.data() == {} and str(exc) == "message"


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_an_undeclared_field_is_a_type_error_naming_the_fields(cls):
    with pytest.raises(TypeError, match=f"^{cls.__name__} has no field bogus") as info:
        cls("message", bogus=1)
    assert f"(its fields: {', '.join(cls.fields) or 'none'})" in str(info.value)


def test_data_returns_the_known_fields_and_survives_pickling():
    exc = nh.TrajectoryError("too slow", t=2.5, value=0.0, limit=1e-3)
    assert exc.data() == {"t": 2.5, "value": 0.0, "limit": 1e-3}  # a zero is known; the Nones are left out
    assert exc.u1d is None and exc.index is None
    back = pickle.loads(pickle.dumps(exc))
    assert type(back) is nh.TrajectoryError and str(back) == "too slow" and back.data() == exc.data()


# ------------------------------------------------------------------------------------- real refusals
def test_a_pole_set_that_is_not_hurwitz_is_a_gain_error_with_the_poles():
    with pytest.raises(nh.GainError, match="not Hurwitz") as info:
        nh.gains_from_poles([-1.5, 0.5])
    assert info.value.gain == "poles" and info.value.value == [0.5 + 0j]
    with pytest.raises(nh.GainError) as info:
        nh.gains_from_poles([-1.5, -1.5], k1=0.0)
    assert (info.value.gain, info.value.value) == ("k1", 0.0)


def test_an_unknown_kernel_is_an_option_error():
    robot = nh.load_robot("diffdrive")
    with pytest.raises(nh.OptionError, match="kernel must be") as info:
        nh.MotionForceController(robot, nh.Circle(), kernel="fast")
    assert info.value.option == "kernel" and info.value.value == "fast"
    assert info.value.known == ("auto", "compiled", "python")
    assert isinstance(info.value, ValueError)  # what `except ValueError` caught before still is


def test_a_reference_breaking_assumption_1_is_a_trajectory_error_with_t_and_u1d():
    ref = nh.UserReference(nh.XAligned(), x_d=lambda t: np.array([0.5 * t - 0.25 * t * t, 0.0, 0.0]),
                           u_d=lambda t: np.array([0.5 - 0.5 * t, 0.0]), u_d_dot=lambda t: np.array([-0.5, 0.0]),
                           name="stopping")
    with pytest.raises(nh.TrajectoryError, match="violates Assumption 1") as info:
        nh.check_reference(ref, 2.0, 0.01)
    assert info.value.t == pytest.approx(1.0) and abs(info.value.u1d) < 1e-3  # u1d = 0.5 (1 - t) stops at t = 1 s


def test_a_bad_time_step_is_a_simulation_error_naming_dt():
    robot = nh.load_robot("diffdrive")
    with pytest.raises(nh.SimulationError, match="time step dt must be a positive number") as info:
        nh.run_tracking(robot, nh.Circle(), duration=1.0, dt=0.0)
    assert (info.value.option, info.value.value) == ("dt", 0.0) and info.value.t is None
    with pytest.raises(nh.SimulationError, match="longer than the duration") as info:
        nh.run_tracking(robot, nh.Circle(), duration=0.01, dt=0.1)
    assert (info.value.option, info.value.value) == ("dt", 0.1)


def test_an_unknown_robot_name_is_a_robot_load_error():
    with pytest.raises(nh.RobotLoadError, match="unknown robot name 'no_such_robot'") as info:
        nh.load_robot("no_such_robot")
    assert isinstance(info.value, ValueError) and all(name in str(info.value) for name in nh.known_robot_names())
    from nonholo_pin.model.perturb import perturbed_urdf

    xml = nh.load_robot("diffdrive").locked_xml
    with pytest.raises(nh.RobotLoadError, match="chassis link 'ghost' not found") as info:
        perturbed_urdf(xml, com_shift=(0.01, 0.0), chassis_link="ghost")
    assert info.value.link == "ghost"


def test_a_missing_extra_names_its_fix_and_the_cli_exits_2(tmp_path, capsys, monkeypatch):
    from nonholo_pin.cli import main
    from nonholo_pin.sim import mujoco_plant
    from nonholo_pin.sim.mujoco_model import require_mujoco

    with pytest.raises(nh.MissingExtraError, match="needs the mujoco package") as info:
        require_mujoco(False)
    assert info.value.extra == "mujoco" and info.value.fix == 'pip install "nonholo_pin[mujoco]"'
    monkeypatch.setattr(mujoco_plant, "HAS_MUJOCO", False)
    out = tmp_path / "out"
    assert main(["track", "--plant", "mujoco", "--duration", "0.01", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert 'nonholo-pin: error: the MuJoCo plant needs the mujoco package' in err and "Traceback" not in err
    assert not out.exists()


def test_options_that_would_be_ignored_or_are_unknown_are_option_errors():
    from nonholo_pin.control.presets import make_reference
    from nonholo_pin.sim.compare import run_comparison

    robot = nh.load_robot("diffdrive")
    with pytest.raises(nh.OptionError, match="only used with equal='peak-torque'") as info:
        run_comparison(robot, nh.Circle(), duration=0.2, peak_torque=1.0)
    assert (info.value.option, info.value.value) == ("peak_torque", 1.0)
    with pytest.raises(nh.OptionError, match="unknown controller 'lqr'") as info:
        run_comparison(robot, nh.Circle(), ["paper", "lqr"], duration=0.2)
    assert info.value.value == ["lqr"] and "paper" in info.value.known
    with pytest.raises(nh.OptionError, match="unknown reference 'spiral'") as info:
        make_reference("spiral")
    assert (info.value.option, info.value.value) == ("reference", "spiral") and "circle" in info.value.known
    with pytest.raises(nh.OptionError, match="--reference path needs --path FILE") as info:
        make_reference("path")
    assert info.value.option == "path"
    with pytest.raises(nh.OptionError, match="joint target names") as info:
        nh.JointTarget.sinusoids(robot, robot.neutral(), {"elbow": (0.1, 1.0)})
    assert (info.value.option, info.value.value, info.value.known) == ("moves", ["elbow"], [])
