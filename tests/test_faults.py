"""Faults: the perturbed URDF (checked with yourdfpy and Pinocchio's centre of mass), the sampled law's hold,
seeded sensor noise (statistics, the Lie group, bit-for-bit reruns), and every bad fault option refused."""

from __future__ import annotations

import io
import math

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

import nonholo_pin as nh
from nonholo_pin.control.baselines import make_controller
from nonholo_pin.model.perturb import find_chassis_link, perturbed_robot, perturbed_urdf
from nonholo_pin.sim.faults import (
    SampledController,
    SensorNoise,
    check_control_rate,
    check_faults,
    check_payload,
    check_sensor_noise,
)
from nonholo_pin.sim.scenario import run_tracking


def _load(xml: str) -> yourdfpy.URDF:
    return yourdfpy.URDF.load(io.StringIO(xml), build_scene_graph=False, load_meshes=False,
                              build_collision_scene_graph=False, load_collision_meshes=False)


def _com(link) -> np.ndarray:
    o = link.inertial.origin
    return np.zeros(3) if o is None else np.asarray(o)[:3, 3]


@pytest.fixture(scope="module")
def diffdrive():
    return nh.load_robot("diffdrive")


# ------------------------------------------------------------------------ model mismatch
@pytest.mark.parametrize("name,chassis", [("diffdrive", "base_link"), ("tiago_no_hand", "base_link")])
def test_perturbed_urdf_has_scaled_masses_and_inertias_and_the_chassis_com_moved(name, chassis):
    """yourdfpy reads every link: mass and inertia x 1.3; the chassis's COM moved by (0.03, -0.02) m in the root
    link's frame (tiago's root is the massless base_footprint: the chassis is base_link below it)."""
    robot = nh.load_robot(name)
    assert find_chassis_link(robot.source.xml) == chassis
    nominal = _load(robot.source.xml)
    moved = _load(perturbed_urdf(robot.source.xml, 1.3, (0.03, -0.02)))
    checked = 0
    for link in nominal.robot.links:
        other = moved.link_map[link.name]
        if link.inertial is None:
            assert other.inertial is None
            continue
        assert other.inertial.mass == pytest.approx(1.3 * link.inertial.mass, rel=1e-12)
        assert other.inertial.inertia == pytest.approx(1.3 * link.inertial.inertia, rel=1e-12, abs=1e-15)
        shift = _com(other) - _com(link)
        expected = np.array([0.03, -0.02, 0.0]) if link.name == chassis else np.zeros(3)
        # base_link sits unrotated on base_footprint in tiago: the root-frame shift is the link-frame one
        assert shift == pytest.approx(expected, abs=1e-12)
        checked += 1
    assert checked >= 3
    assert [j.name for j in moved.robot.joints] == [j.name for j in nominal.robot.joints]


_ROTATED = """<robot name="r">
  <link name="footprint"/>
  <link name="chassis"><inertial><origin xyz="0.1 0.2 0.3" rpy="0 0 0"/><mass value="2"/>
    <inertia ixx="1" ixy="0" ixz="0" iyy="2" iyz="0" izz="3"/></inertial></link>
  <joint name="j" type="fixed"><parent link="footprint"/><child link="chassis"/>
    <origin xyz="0.5 0 0" rpy="0 0 1.5707963267948966"/></joint>
</robot>"""


def test_the_com_shift_is_taken_in_the_root_frame_for_a_rotated_chassis():
    """Chassis yawed by +90 degrees under a massless root: the COM moves by (0.03, -0.01) in the root frame,
    read back through the joint's rotation (x_root = -y_chassis, y_root = x_chassis)."""
    moved = _load(perturbed_urdf(_ROTATED, 1.0, (0.03, -0.01)))
    shift_chassis = _com(moved.link_map["chassis"]) - np.array([0.1, 0.2, 0.3])
    c, s = 0.0, 1.0  # cos, sin of the joint's yaw
    assert np.array([c * shift_chassis[0] - s * shift_chassis[1], s * shift_chassis[0] + c * shift_chassis[1]]) \
        == pytest.approx([0.03, -0.01], abs=1e-12)
    assert find_chassis_link(_ROTATED) == "chassis"


@pytest.mark.parametrize("name", ["diffdrive", "tiago_no_hand"])
def test_perturbed_robot_total_mass_and_centre_of_mass_in_pinocchio(name):
    """Total mass x S; the whole robot's COM moves by m_chassis d / M_total (S cancels), Pinocchio's
    centerOfMass at the neutral configuration."""
    robot = nh.load_robot(name)
    S, d = 1.2, np.array([0.03, 0.01])
    plant = perturbed_robot(robot, S, tuple(d))
    assert (plant.nq, plant.nv, plant.m) == (robot.nq, robot.nv, robot.m)
    assert [w.joint_name for w in plant.wheels] == [w.joint_name for w in robot.wheels]
    assert plant.total_mass == pytest.approx(S * robot.total_mass, rel=1e-12)
    m_chassis = float(_load(robot.source.xml).link_map["base_link"].inertial.mass)
    q = robot.neutral()
    c0 = pin.centerOfMass(robot.model, robot.model.createData(), q)
    c1 = pin.centerOfMass(plant.model, plant.model.createData(), q)
    assert (c1 - c0)[:2] == pytest.approx(m_chassis * d / robot.total_mass, abs=1e-12)
    assert perturbed_robot(robot) is robot


def test_a_mismatched_plant_is_what_the_run_simulates(diffdrive):
    """The law predicts lambda with the nominal model: equal to the plant's to round-off when nominal, off when
    the plant is 20 % heavier; the summary records the fault."""
    ref = nh.Circle()
    nominal = run_tracking(diffdrive, ref, nh.MotionForceController(diffdrive, ref, torque_limits=None), duration=0.5)
    heavy = run_tracking(diffdrive, ref, nh.MotionForceController(diffdrive, ref, torque_limits=None), duration=0.5,
                         faults=nh.Faults(plant_mass_scale=1.2, plant_com_shift=(0.03, 0.0)))
    assert nominal.summary["max_lambda_mismatch_N"] <= 1e-8
    assert heavy.summary["max_lambda_mismatch_N"] >= 0.1
    assert heavy.summary["plant_mass_scale"] == 1.2 and heavy.summary["plant_com_shift_m"] == [0.03, 0.0]


# ------------------------------------------------------------------------ sampled law
def test_sampled_controller_holds_between_samples_at_the_rate():
    calls = []

    def law(t, q, v):
        calls.append(t)
        return ("out", t)

    dt = 1e-3
    step = SampledController(law, 200.0, dt)
    held = [step(k * dt, None, None) for k in range(23)]
    assert step.period_steps == 5
    assert calls == pytest.approx([0.0, 0.005, 0.010, 0.015, 0.020], abs=1e-15)
    assert [h[1] for h in held] == pytest.approx([dt * 5 * (k // 5) for k in range(23)], abs=1e-15)
    every = SampledController(law, None, dt)
    calls.clear()
    for k in range(4):
        every(k * dt, None, None)
    assert len(calls) == 4


def test_the_sampled_law_runs_on_the_control_grid_for_the_whole_run():
    """The simulator's instants are t_k = k dt as float products (np.arange(N + 1) * dt), many a hair below
    k dt (t/dt = 2.9999999999999996): a 100 Hz law on a 1 ms plant runs at exactly the instants t_0, t_10,
    t_20, ... over 20 s (the file's own grid), 2001 samples, none off it."""
    dt, N = 1e-3, 20000
    T = (np.arange(N + 1) * dt).tolist()
    calls = []
    step = SampledController(lambda t, q, v: calls.append(t) or t, 100.0, dt)
    held = [step(t, None, None) for t in T]
    assert calls == T[::10] and step.samples == 2001
    assert held == [T[10 * (k // 10)] for k in range(N + 1)]


def test_a_sampled_run_holds_the_torque_over_each_control_period(diffdrive):
    circle = nh.Circle()
    law = make_controller("fierro-lewis", nh.MotionForceController(diffdrive, circle, torque_limits="urdf"))
    run = run_tracking(diffdrive, circle, law, duration=0.2, faults=nh.Faults(control_rate_hz=100.0))
    tau = run.arrays["tau"]
    blocks = tau[:200].reshape(20, 10, -1)
    assert np.array_equal(blocks, np.repeat(blocks[:, :1], 10, axis=1))
    assert np.all(np.abs(np.diff(blocks[:, 0], axis=0)).max(axis=1) > 0)
    assert run.summary["control_rate_hz"] == 100.0 and run.summary["controller"] == "fierro-lewis"


@pytest.mark.parametrize("rate,why", [(2000.0, "above"), (300.0, "divide"), (0.0, "positive"), (-5.0, "positive"),
                                      (math.nan, "positive")])
def test_bad_control_rates_are_refused(rate, why):
    with pytest.raises(nh.SimulationError) as err:
        SampledController(lambda t, q, v: None, rate, 1e-3)
    assert err.value.option == "control_rate_hz" and why in str(err.value)
    assert err.value.value == rate or (math.isnan(rate) and math.isnan(err.value.value))


@pytest.mark.parametrize("rate,near", [(300.0, "333.333, 250 Hz"), (700.0, "1000, 500 Hz"),
                                       (45.0, "45.4545, 43.4783 Hz")])
def test_a_rate_that_does_not_divide_names_the_nearest_rates_that_do(rate, near):
    """On a 1 kHz plant the rates that divide it are 1000 / n: the two around 1000 / rate (700 Hz is 1.43 steps:
    1000 and 500 Hz; 45 Hz is 22.2 steps: 1000/22 and 1000/23 Hz)."""
    with pytest.raises(nh.SimulationError) as err:
        check_control_rate(rate, 1e-3)
    assert f"the nearest rates that do: {near}" in str(err.value)


def test_refusals_carry_the_value_refused_and_say_what_is_wrong():
    with pytest.raises(nh.SimulationError) as err:
        check_faults(seed=-1)
    assert err.value.option == "seed" and err.value.value == -1 and "whole number >= 0, got -1" in str(err.value)
    with pytest.raises(nh.SimulationError) as err:
        check_sensor_noise("abc")
    assert err.value.option == "sensor_noise" and err.value.value == "abc"
    assert str(err.value) == "sensor noise must be three numbers SP,SH,SV, got 'abc'"


# ------------------------------------------------------------------------ sensor noise
def test_sensor_noise_statistics_and_the_lie_group(diffdrive):
    """20000 draws: std of x, y, heading and each velocity within 3 % of the levels (the std of a sample std
    is 0.5 % here), means near zero; q stays on the group (cos^2 + sin^2 = 1)."""
    sp, sh, sv = 1e-2, 2e-3, 5e-2
    noise = SensorNoise(diffdrive, (sp, sh, sv), seed=1)
    q = diffdrive.configuration(0.4, -0.3, 2.9)
    v = np.arange(diffdrive.nv, dtype=float)
    draws = [noise.measure(q, v) for _ in range(20000)]
    Q = np.array([d[0] for d in draws])
    Vn = np.array([d[1] for d in draws]) - v
    dx, dy = Q[:, 0] - 0.4, Q[:, 1] + 0.3
    dth = np.angle(np.exp(1j * (np.arctan2(Q[:, 3], Q[:, 2]) - 2.9)))
    for sample, level in ((dx, sp), (dy, sp), (dth, sh)) + tuple((Vn[:, i], sv) for i in range(diffdrive.nv)):
        assert np.std(sample) == pytest.approx(level, rel=0.03)
        assert abs(np.mean(sample)) <= 4 * level / math.sqrt(len(sample))
    assert np.abs(Q[:, 2] ** 2 + Q[:, 3] ** 2 - 1.0).max() <= 1e-15
    assert np.array_equal(Q[:, 4:], np.repeat(q[None, 4:], len(Q), axis=0))  # wheel angles are not measured noisily


def test_noiseless_sensor_is_the_identity(diffdrive):
    q, v = diffdrive.neutral(), np.ones(diffdrive.nv)
    qm, vm = SensorNoise(diffdrive, (0.0, 0.0, 0.0), seed=5).measure(q, v)
    assert qm is q and vm is v


def test_a_seed_reproduces_a_noisy_run_bit_for_bit(diffdrive):
    def run(seed):
        circle = nh.Circle()
        law = make_controller("kinematic-pid", nh.MotionForceController(diffdrive, circle, torque_limits="urdf"))
        return run_tracking(diffdrive, circle, law, duration=0.3,
                            faults=nh.Faults(sensor_noise=(1e-3, 1e-3, 1e-2), seed=seed)).arrays

    a, b, c = run(3), run(3), run(4)
    for key in ("q", "v", "tau", "lam"):
        assert np.array_equal(a[key], b[key])
    assert not np.array_equal(a["tau"], c["tau"])


# ------------------------------------------------------------------------ bad input
@pytest.mark.parametrize("kwargs,option", [
    ({"mass_scale": 0.0}, "plant_mass_scale"), ({"mass_scale": -1.0}, "plant_mass_scale"),
    ({"mass_scale": math.inf}, "plant_mass_scale"), ({"com_shift": (0.1, 0.0, 0.0)}, "plant_com_shift"),
    ({"com_shift": (math.nan, 0.0)}, "plant_com_shift"), ({"sensor_noise": (-1e-3, 0.0, 0.0)}, "sensor_noise"),
    ({"sensor_noise": (0.0, 0.0, -1.0)}, "sensor_noise"), ({"sensor_noise": (1.0, 1.0)}, "sensor_noise"),
    ({"control_rate_hz": 1500.0}, "control_rate_hz"), ({"control_rate_hz": 300.0}, "control_rate_hz"),
    ({"control_rate_hz": 100.0, "sampling": "stage"}, "control_rate_hz"), ({"seed": -1}, "seed"),
])
def test_check_faults_refuses_bad_options(kwargs, option):
    with pytest.raises(nh.SimulationError) as err:
        check_faults(**kwargs)
    assert err.value.option == option


def test_check_faults_normalises_good_options():
    rec = check_faults(1.2, [0.03, 0], 250, [0.001, 0, 0], dt=1e-3, seed=2)
    assert rec == {"plant_mass_scale": 1.2, "plant_com_shift_m": [0.03, 0.0], "control_rate_hz": 250.0,
                   "control_period_steps": 4, "sensor_noise": [0.001, 0.0, 0.0], "seed": 2, "plant_payload": None}


def test_a_bad_mass_scale_is_refused_by_the_perturbation_itself(diffdrive):
    with pytest.raises(nh.SimulationError):
        perturbed_robot(diffdrive, 0.0)
    with pytest.raises(nh.SimulationError):
        SensorNoise(diffdrive, (0.0, -0.1, 0.0))


def test_normal_forces_carry_the_plants_mass_under_mismatch():
    """With the plant 1.5x heavier, the supports carry 1.5x the weight at rest (sum of normal forces = m g)."""
    import nonholo_pin as nh
    from nonholo_pin.control.presets import make_reference
    from nonholo_pin.sim.scenario import run_tracking

    robot = nh.load_robot("diffdrive")
    ref = make_reference("circle", vehicle=robot.vehicle)
    totals = []
    for scale in (1.0, 1.5):
        a = run_tracking(robot, ref, duration=0.01, faults=nh.Faults(plant_mass_scale=scale)).arrays
        totals.append(a["normal_force"][0].sum())
    g = 9.81
    assert totals[0] == pytest.approx(robot.total_mass * g, rel=1e-3)
    assert totals[1] == pytest.approx(1.5 * robot.total_mass * g, rel=1e-3)


# ------------------------------------------------------------------------ payload
def test_a_payload_is_a_link_and_a_positive_mass_with_an_optional_point():
    """LINK,KG puts the mass at the link's origin; LINK,KG,X,Y,Z at the point; any other count of items, and a
    mass that is not above zero (a massless payload is no payload), are refused."""
    assert check_payload(None) is None
    assert check_payload(("base_link", 2)) == {"link": "base_link", "mass_kg": 2.0, "xyz_m": [0.0, 0.0, 0.0]}
    assert check_payload(["base_link", "1.5", 0.1, -0.2, 0.3]) == {"link": "base_link", "mass_kg": 1.5,
                                                                   "xyz_m": [0.1, -0.2, 0.3]}
    for bad in (("base_link",), ("base_link", 1.0, 0.0), ("base_link", 1.0, 0.0, 0.0, 0.0, 0.0), ("", 1.0),
                ("base_link", 0.0), ("base_link", -1.0), ("base_link", math.inf), ("base_link", 1.0, math.nan, 0, 0)):
        with pytest.raises(nh.SimulationError) as err:
            check_payload(bad)
        assert err.value.option == "plant_payload" and err.value.value == bad


def test_negative_sensor_noise_is_refused_with_the_levels_read():
    with pytest.raises(nh.SimulationError) as err:
        check_sensor_noise(("0.01", 0, -2e-3))
    assert err.value.option == "sensor_noise" and err.value.value == [0.01, 0.0, -2e-3]
    assert "cannot be negative" in str(err.value)
