"""Real robots have limits: effort limits from the URDF, torque bounds kept in the loop with exact lambda,
friction use, tip-over and slip reported, gains tuned to fit, bad input refused."""

from __future__ import annotations

import json
import shlex
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import nonholo_pin as nh
from nonholo_pin.control.presets import joint_preset, make_reference
from nonholo_pin.model.limits import ActuatorLimits, torque_limits
from nonholo_pin.model.sources import read_urdf
from nonholo_pin.sim.scenario import run_tracking

ROOT = Path(__file__).resolve().parents[1]


def run_cli(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "nonholo_pin", *args], capture_output=True, text=True, timeout=timeout)


def _urdf_limits(name):
    """joint -> (type, effort or None), read from the URDF text by hand."""
    out = {}
    for j in ET.fromstring(read_urdf(name).xml).findall("joint"):
        lim = j.find("limit")
        effort = None if lim is None or lim.get("effort") is None else float(lim.get("effort"))
        out[j.get("name")] = (j.get("type"), effort)
    return out


@pytest.fixture(scope="module")
def tiago_sine():
    """tiago_no_hand on the sine path from 0.5 m / 0.3 rad with the URDF's limits (6 N m wheels)."""
    robot = nh.load_robot("tiago_no_hand")
    q_joints, target = joint_preset(robot, "tiago_no_hand")
    sine = make_reference("sine")
    law = nh.MotionForceController(robot, sine, joint_target=target, torque_limits="urdf")
    return run_tracking(robot, sine, law, duration=8.0, q_joints=q_joints)


def test_limits_are_the_urdfs(tiago_sine):
    s = tiago_sine.summary
    by_hand = _urdf_limits("tiago_no_hand")
    assert s["actuators"][:2] == ["wheel_left_joint", "wheel_right_joint"]
    for name, limit, unit in zip(s["actuators"], s["torque_limits"], s["torque_limit_units"]):
        kind, effort = by_hand[name]
        assert limit == effort
        assert unit == ("N" if kind == "prismatic" else "N m")
    assert s["torque_limits"][0] == 6.0 and s["torque_limit_units"][s["actuators"].index("torso_lift_joint")] == "N"


def test_torques_stay_within_the_limits_and_lambda_stays_exact(tiago_sine):
    """The ideal law asks 23 N m of 6 N m wheels at t = 0; bounded, every |tau_i| <= limit_i, and on saturated
    steps too the controller's lambda (the constrained dynamics under the applied tau) equals the plant's."""
    a, s = tiago_sine.arrays, tiago_sine.summary
    limits = np.array([np.inf if v is None else v for v in s["torque_limits"]])
    assert np.all(np.abs(a["tau"]) <= limits * (1 + 1e-12))
    assert a["saturated"][0] and 0.0 < s["saturated_fraction"] < 0.5
    assert s["peak_torque_ratio"] == pytest.approx(1.0, abs=1e-12)
    assert np.abs(a["lam_controller"] - a["lam"]).max() <= 1e-8
    assert np.abs(a["lam_controller"][a["saturated"]] - a["lam"][a["saturated"]]).max() <= 1e-8
    # peak_torque_Nm counts revolute joints only (the torso's prismatic force in N is not a torque)
    kinds = _urdf_limits("tiago_no_hand")
    revolute = [kinds[n][0] in ("revolute", "continuous") for n in s["actuators"]]
    assert s["peak_torque_Nm"] == pytest.approx(np.abs(a["tau"][:, revolute]).max(), rel=1e-12)


def test_the_ideal_law_asks_more_than_the_motors_give():
    robot = nh.load_robot("tiago_no_hand")
    q_joints, target = joint_preset(robot, "tiago_no_hand")
    sine = make_reference("sine")
    run = run_tracking(robot, sine, nh.MotionForceController(robot, sine, joint_target=target), duration=0.01,
                       q_joints=q_joints, feasibility="off")  # the law's own demand, unfiltered
    assert np.abs(run.arrays["tau"][0, :2]).max() > 3 * 6.0  # 23 N m measured, the number
    assert run.summary["peak_torque_ratio"] > 3 and run.summary["saturated_fraction"] == 0.0


def test_friction_use_splits_the_shared_lateral_row_by_normal_force():
    """Diffdrive on its circle: the left wheel's lateral row carries both wheels' lateral forces; each wheel
    gets its share in proportion to its normal force, and friction use = |f_t| / (mu N) (written here)."""
    mu = 0.6
    run = run_tracking(nh.load_robot("diffdrive"), make_reference("circle"), duration=2.0, friction=mu)
    a, s = run.arrays, run.summary
    labels = s["constraint_labels"]
    lam, N = a["lam"], a["normal_force"]
    NL, NR = N[:, 0], N[:, 1]
    lat = lam[:, labels.index("wheel_left_joint:lateral")]
    fL = np.hypot(lam[:, labels.index("wheel_left_joint:longitudinal")], lat * NL / (NL + NR))
    fR = np.hypot(lam[:, labels.index("wheel_right_joint:longitudinal")], lat * NR / (NL + NR))
    expected = np.column_stack((fL / (mu * NL), fR / (mu * NR)))
    assert np.abs(a["friction_use"] - expected).max() <= 1e-12
    assert s["peak_friction_use"] == pytest.approx(expected.max(), rel=1e-12)
    assert s["friction_coefficient"] == mu and s["slip_predicted"] == bool(expected.max() > 1)


def test_ice_predicts_slip_and_strong_motors_predict_tip_over(tmp_path):
    """A run that predicts slip or tip-over still writes its files, exits 0 and says so on the terminal (the law as
    it is: with the feasibility filter, neither is predicted)."""
    res = run_cli("track", "--duration", "2", "--friction", "0.02", "--feasibility", "off", "--out",
                  str(tmp_path / "ice"))
    assert res.returncode == 0, res.stderr
    assert "slip predicted" in res.stderr
    assert json.loads((tmp_path / "ice" / "summary.json").read_text())["slip_predicted"] is True
    res = run_cli("track", "--duration", "2", "--torque-limit", "40", "--feasibility", "off", "--out",
                  str(tmp_path / "strong"))
    assert res.returncode == 0, res.stderr
    summary = json.loads((tmp_path / "strong" / "summary.json").read_text())
    assert summary["tip_over_predicted"] is True and summary["min_normal_force_N"] < 0
    assert "tip-over predicted" in res.stderr and (tmp_path / "strong" / "run.npz").exists()


@pytest.mark.parametrize("name,reference", [("diffdrive", "circle"), ("diffdrive", "sine"), ("carlike", "sine")])
def test_shipped_robots_stand_and_hold_along_their_scenarios(name, reference):
    """Every support carries load at rest and along the shipped scenario (URDF limits, mu = 0.8)."""
    run = run_tracking(nh.load_robot(name), make_reference(reference, vehicle=nh.load_robot(name).vehicle),
                       duration=25.0)
    s = run.summary
    assert s["min_normal_force_N"] > 0 and not s["tip_over_predicted"]
    assert not s["slip_predicted"]
    assert s["final_position_error_m"] <= 1e-4  # still converges with the bounded law


def test_bad_limit_input_is_refused(tmp_path):
    robot = nh.load_robot("diffdrive")
    ref = make_reference("circle")
    for mu in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(nh.SimulationError, match="friction coefficient") as err:
            run_tracking(robot, ref, duration=0.1, friction=mu)
        assert err.value.option == "friction" and err.value.value is mu
    with pytest.raises(nh.OptionError, match="positive") as err:
        nh.MotionForceController(robot, ref, torque_limits=-1.0)
    assert err.value.option == "torque_limits" and err.value.value == -1.0
    with pytest.raises(nh.OptionError, match="3 torque limits given for 2 actuators") as err:
        nh.MotionForceController(robot, ref, torque_limits=[1.0, 2.0, 3.0])
    assert err.value.value == [1.0, 2.0, 3.0]
    with pytest.raises(nh.OptionError, match="'urdf', 'none' or a number") as err:
        nh.MotionForceController(robot, ref, torque_limits="max")
    assert err.value.value == "max" and err.value.known == ("urdf", "none")
    empty = ActuatorLimits([], np.zeros(0), np.zeros(0), [], np.zeros(0, dtype=bool))
    with pytest.raises(nh.OptionError, match="no actuators"):
        torque_limits(2.0, empty)
    res = run_cli("track", "--duration", "1", "--torque-limit=-2", "--out", str(tmp_path / "neg"))
    assert res.returncode == 2 and "positive" in res.stderr and "Traceback" not in res.stderr
    assert not (tmp_path / "neg").exists()
    res = run_cli("track", "--duration", "1", "--friction", "0", "--out", str(tmp_path / "mu"))
    assert res.returncode == 2 and "friction coefficient" in res.stderr and not (tmp_path / "mu").exists()


def test_a_robot_that_cannot_stand_runs_without_normal_forces_and_says_why(tmp_path):
    """Two wheels and no caster: all supports on one line, no stable stance: the run goes on, its normal-force
    fields null and its stance saying why."""
    text = (ROOT / "urdf" / "diffdrive.urdf").read_text()
    tree = ET.fromstring(text)
    for tag in ("link", "joint"):
        for el in tree.findall(tag):
            if el.get("name") in ("caster_link", "caster_joint"):
                tree.remove(el)
    path = tmp_path / "segway.urdf"
    path.write_text(ET.tostring(tree, encoding="unicode"))
    res = run_cli("track", "--robot", str(path), "--duration", "1", "--out", str(tmp_path / "out"))
    assert res.returncode == 0 and "Traceback" not in res.stderr
    assert res.stderr.count("warning: no stable stance: 2 support(s) found") == 1
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["stance"].startswith("no stable stance: 2 support(s) found")
    assert summary["min_normal_force_N"] is None and summary["tip_over_predicted"] is None


def test_info_shows_the_limits():
    res = run_cli("info", "tiago_no_hand")
    assert res.returncode == 0, res.stderr
    assert "wheel_left_joint" in res.stdout and "effort 6 N m" in res.stdout and "effort 2000 N" in res.stdout


def test_tune_finds_gains_that_fit_and_its_command_reproduces_the_run(tmp_path):
    out = tmp_path / "tune"
    res = run_cli("tune", "--robot", "diffdrive", "--duration", "12", "--settle-tol", "0.05", "--kz-ratios", "1",
                  "--quiet", "--out", str(out))
    assert res.returncode == 0, res.stderr
    tuned = json.loads((out / "tuned.json").read_text())
    rows, chosen = tuned["candidates"], None
    for r in rows:
        if r["scale"] == tuned["scale"] and r["kz_ratio"] == tuned["kz_ratio"]:
            chosen = r
    assert chosen["fits"] and chosen["saturated_fraction"] == 0.0
    assert not chosen["slip_predicted"] and not chosen["tip_over_predicted"]
    assert tuned["poles"] == pytest.approx([-1.5 * tuned["scale"]] * 2, rel=1e-12)
    assert tuned["k1"] == pytest.approx(tuned["scale"]) and tuned["kz"] == pytest.approx(10 * tuned["scale"])
    # the default gains saturate the 3 N m motors from this start: the tuner had to come down
    assert rows[0]["scale"] == 1.0 and not rows[0]["fits"] and tuned["scale"] < 1.0
    # no fitting candidate settles sooner than the chosen one
    settle = [r["settling_time_s"] for r in rows if r["fits"] and r["settling_time_s"] is not None]
    assert settle and tuned["settling_time_s"] == min(settle)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["saturated_fraction"] == 0.0
    # the recorded command line reproduces the tuned run bit for bit
    args = shlex.split(tuned["command"])
    assert args[:2] == ["nonholo-pin", "track"]
    rerun = run_cli(*args[1:], "--quiet")
    assert rerun.returncode == 0, rerun.stderr
    again = np.load(Path(args[args.index("--out") + 1]) / "run.npz")
    first = np.load(out / "run.npz")
    assert np.array_equal(again["tau"], first["tau"]) and np.array_equal(again["q"], first["q"])


@pytest.mark.slow
def test_tune_meets_the_tiago_no_hand_target():
    """The issue's target: tiago_no_hand from 0.5 m / 0.3 rad within its 6 N m wheels converges to <= 1 mm
    in 30 s with gains the tuner finds (measured: 1.26e-4 m, settled at 16.8 s, 16 runs, about 2 minutes)."""
    from nonholo_pin.sim.tuning import tune_gains

    robot = nh.load_robot("tiago_no_hand")
    q_joints, target = joint_preset(robot)
    result = tune_gains(robot, make_reference("circle"), duration=30.0, q_joints=q_joints, joint_target=target)
    s = result.run.summary
    assert result.chosen["fits"] and s["saturated_fraction"] == 0.0
    assert s["final_position_error_m"] <= 1e-3


def test_one_value_bounds_the_revolute_actuators_and_leaves_prismatic_ones_their_urdf_limit():
    robot = nh.load_robot("tiago_no_hand")
    c = nh.MotionForceController(robot, make_reference("circle"), torque_limits=3.0)
    kinds = _urdf_limits("tiago_no_hand")
    for name, bound in zip(c.actuator_names, c.torque_bound):
        kind, effort = kinds[name]
        assert bound == (3.0 if kind in ("revolute", "continuous") else effort), name


def test_peak_torque_ratio_is_taken_against_the_urdf_effort_not_the_applied_bound():
    """tiago_no_hand bounded at 3 N m (its wheels' URDF effort is 6 N m) saturates from 0.5 m off: the wheels
    reach the 3 N m bound and the ratio is max |tau_i| / effort_i with the efforts read from the URDF text: 0.5."""
    robot = nh.load_robot("tiago_no_hand")
    q_joints, target = joint_preset(robot, "tiago_no_hand")
    circle = make_reference("circle")
    law = nh.MotionForceController(robot, circle, joint_target=target, torque_limits=3.0)
    run = run_tracking(robot, circle, law, duration=0.05, q_joints=q_joints)
    s, tau = run.summary, run.arrays["tau"]
    efforts = _urdf_limits("tiago_no_hand")
    effort = np.array([np.nan if efforts[n][1] is None else efforts[n][1] for n in s["actuators"]])
    assert effort[:2].tolist() == [6.0, 6.0] and np.abs(tau[:, :2]).max() == pytest.approx(3.0, abs=1e-12)
    has = ~np.isnan(effort)
    assert s["peak_torque_ratio"] == pytest.approx(np.max(np.abs(tau[:, has]) / effort[has]), rel=1e-12)
    assert s["peak_torque_ratio"] == pytest.approx(0.5, abs=1e-12)


def test_a_tuning_candidate_that_stops_is_a_candidate_that_does_not_fit():
    """The car's strongest candidates steer past the chained form's limit and stop with a StateError: the
    search records them (with the error) and goes on, instead of losing every run that fitted."""
    from nonholo_pin.sim.tuning import tune_gains

    car = nh.load_robot("carlike")
    result = tune_gains(car, make_reference("sine", vehicle=car.vehicle), duration=6.0, kz_ratios=(0.25,),
                        settle_tol_m=0.05, bisections=0)
    stopped = [r for r in result.candidates if r.get("error")]
    assert stopped and all(not r["fits"] for r in stopped)
    assert result.chosen["fits"] and result.run.summary["saturated_fraction"] == 0.0


@pytest.mark.parametrize("joint", ["wheel_left_joint", "wheel_right_joint"])
def test_a_joint_name_with_a_colon_is_reported(tmp_path, joint):
    """Row labels are '<joint>:<kind>': a joint name holding ':' still maps to its wheel, on the wheel that
    keeps the shared lateral row (left) and on the one whose lateral row is dropped (right)."""
    renamed = joint.replace("wheel_", "").replace("_joint", "") + ":wheel"
    text = (ROOT / "urdf" / "diffdrive.urdf").read_text().replace(joint, renamed)
    path = tmp_path / "colon.urdf"
    path.write_text(text)
    run = run_tracking(nh.load_robot(path), make_reference("circle"), duration=0.5)
    assert f"{renamed}:longitudinal" in run.summary["constraint_labels"]
    assert np.all(np.isfinite(run.arrays["friction_use"]))


def test_friction_use_of_a_lifted_wheel_is_infinite_without_a_warning():
    """|f_t| / (mu N): 3-4-5 forces over mu N = 0.5 x 10 N is 1; a wheel with N = 0 or N < 0 carries nothing
    (inf), silently (no division warning escapes)."""
    import warnings

    from nonholo_pin.model.friction import friction_use

    forces = np.array([[[3.0, 4.0], [3.0, 4.0], [0.0, 0.0]]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        use = friction_use(forces, np.array([[10.0, 0.0, -2.0]]), 0.5)
    np.testing.assert_array_equal(use, [[1.0, np.inf, np.inf]])


def test_a_base_actuator_pushing_above_the_ground_shifts_load_forward():
    """At rest, an actuator on the base coordinate pushes forward with F at the base origin, h = 0.1 m above
    the ground; the ground's friction holds it. Moments about the ground point below the base origin:
    sum x_i N_i = m g x_com + h F (the push pitches the robot nose down); sum N = m g."""
    import pinocchio as pin

    from nonholo_pin.model.loads import GroundLoads

    robot = nh.load_robot("diffdrive")
    loads = GroundLoads(robot)
    q = robot.neutral()
    zero = np.zeros((1, robot.nv))
    F, h = 20.0, 0.1
    N = loads.normal_forces_many(q[None], zero, zero, base_force=np.array([[F, 0.0, 0.0]]))[0]
    x = np.array([s.position[0] for s in loads.supports])
    data = robot.model.createData()
    x_com = pin.centerOfMass(robot.model, data, q)[0]
    m, g = loads.mass, loads.gravity
    assert N.sum() == pytest.approx(m * g, rel=1e-12)
    assert x @ N == pytest.approx(m * g * x_com + h * F, rel=1e-9)


def test_a_lateral_push_above_the_ground_loads_the_wheel_on_its_side():
    """At rest, the base actuators push to the left (+y) with F = 20 N at the base origin, h = 0.1 m above the
    ground (from the URDF: the wheels' centres at the base origin, radius 0.1 m). Moments about the ground
    point below the base origin: sum y_i N_i = m g y_com + h F (the push rolls the robot onto its left wheel),
    sum x_i N_i = m g x_com, sum N = m g; the left wheel (y > 0) carries h F / (its y) more than at rest."""
    import pinocchio as pin

    from nonholo_pin.model.loads import GroundLoads

    robot = nh.load_robot("diffdrive")
    loads = GroundLoads(robot)
    assert -robot.ground_height == pytest.approx(0.1, abs=1e-15)
    q = robot.neutral()
    zero = np.zeros((1, robot.nv))
    F, h = 20.0, 0.1
    N = loads.normal_forces_many(q[None], zero, zero, base_force=np.array([[0.0, F, 0.0]]))[0]
    N1 = loads.normal_forces(q, zero[0], zero[0], base_force=np.array([0.0, F, 0.0]))
    np.testing.assert_allclose(N1, N, rtol=1e-12, atol=0)
    xy = np.array([s.position[:2] for s in loads.supports])
    com = pin.centerOfMass(robot.model, robot.model.createData(), q)
    m, g = loads.mass, loads.gravity
    assert N.sum() == pytest.approx(m * g, rel=1e-12)
    assert xy[:, 1] @ N == pytest.approx(m * g * com[1] + h * F, rel=1e-9)
    assert xy[:, 0] @ N == pytest.approx(m * g * com[0], abs=1e-9 * m * g)
    left = next(i for i, s in enumerate(loads.supports) if s.kind == "wheel" and s.position[1] > 0)
    right = next(i for i, s in enumerate(loads.supports) if s.kind == "wheel" and s.position[1] < 0)
    rest = loads.at_rest()
    assert N[left] - rest[left] > 0 > N[right] - rest[right]


# ------------------------------------------------------------------------------------------------ summaries
def _limits_controller(effort, velocity, revolute, bound, supports=("w1", "w2", "caster")):
    from types import SimpleNamespace

    lim = ActuatorLimits(["a", "b", "c"], np.array(effort, dtype=float), np.array(velocity, dtype=float),
                         ["N m", "N m", "N"], np.array(revolute, dtype=bool))
    robot = SimpleNamespace(supports=[SimpleNamespace(name=n) for n in supports])
    return SimpleNamespace(limits=lim, torque_bound=bound, B=np.eye(3), robot=robot)


def test_limits_summary_reads_its_numbers_off_the_arrays():
    """Two samples written by hand, every entry worked out here: the peak torque over the revolute actuators
    (|-3| = 3 N m), the peak ratio to the URDF effort where there is one (90 / 100 on the prismatic one beats
    1.5 / 2), the speed ratio (8 / 10), the friction use over the held wheels (1.2 > 1: slip), a negative
    normal force (tip-over), the saturated fraction (1 of 2)."""
    from types import SimpleNamespace

    from nonholo_pin.sim.run_arrays import limits_summary

    nan, inf = float("nan"), float("inf")
    law = _limits_controller([2.0, nan, 100.0], [10.0, nan, 0.5], [True, True, False], np.array([1.5, inf, 80.0]))
    a = {"tau": np.array([[1.0, -3.0, 50.0], [-1.5, 2.0, -90.0]]), "v": np.array([[5.0, 1.0, 0.2], [-8.0, 7.0, 0.1]]),
         "friction_use": np.array([[0.3, inf], [1.2, 0.5]]), "normal_force": np.array([[10.0, 5.0, -1.0],
                                                                                       [12.0, 3.0, 2.0]]),
         "saturated": np.array([True, False])}
    s = limits_summary(law, SimpleNamespace(names=["w1", "w2", "caster"]), a, 0.7)
    assert s == {"supports": ["w1", "w2", "caster"], "actuators": ["a", "b", "c"], "torque_limits": [2.0, None, 100.0],
                 "torque_limit_units": ["N m", "N m", "N"], "torque_limits_applied": [1.5, None, 80.0],
                 "peak_torque_Nm": 3.0, "peak_torque_ratio": pytest.approx(0.9, rel=1e-15),
                 "saturated_fraction": 0.5, "velocity_limits": [10.0, None, 0.5],
                 "peak_velocity_ratio": pytest.approx(0.8, rel=1e-15), "min_normal_force_N": -1.0,
                 "peak_friction_use": 1.2, "friction_coefficient": 0.7, "slip_predicted": True,
                 "tip_over_predicted": True}
    # no stance, no limits, no revolute actuator: the robot's own supports named, the rest None (peak torque 0)
    bare = _limits_controller([nan] * 3, [nan] * 3, [False] * 3, None)
    s = limits_summary(bare, None, dict(a, friction_use=np.full((2, 2), inf)), 0.7)
    assert s["supports"] == ["w1", "w2", "caster"] and s["peak_torque_Nm"] == 0.0
    assert s["torque_limits"] == [None] * 3 and s["torque_limits_applied"] is None
    assert (s["peak_torque_ratio"], s["peak_velocity_ratio"], s["peak_friction_use"]) == (None, None, None)
    assert (s["min_normal_force_N"], s["slip_predicted"], s["tip_over_predicted"]) == (None, None, None)
    # within every bound: no slip, no tip-over
    calm = dict(a, friction_use=np.array([[0.3, 0.2], [0.9, 0.5]]), normal_force=np.abs(a["normal_force"]))
    s = limits_summary(law, SimpleNamespace(names=["w1", "w2", "caster"]), calm, 0.7)
    assert (s["slip_predicted"], s["tip_over_predicted"], s["min_normal_force_N"]) == (False, False, 1.0)


def test_contact_summary_compares_the_predicted_and_measured_contact_forces():
    """A friction plant's arrays written by hand: lambda measured 0.3 N rms off the prediction (second half),
    the normal forces 1 N off 50 N, one wheel slipping at 5 mm/s (3-4-5), a stray contact of 7.5 N at one
    instant; without predicted normal forces (no stance) their comparison is None and the strays are 0."""
    from nonholo_pin.sim.run_arrays import contact_summary

    n = 101
    t = np.linspace(0.0, 10.0, n)
    lam_p = np.full((n, 3), 3.0)
    lam_m = lam_p + np.where(np.arange(n) % 2, 0.3, -0.3)[:, None]
    lam_m[t < 5.0] = 100.0  # the first half is left out
    slip = np.zeros((n, 2, 2))
    slip[70, 1] = (3e-3, -4e-3)
    stray = np.zeros((n, 2))
    stray[80, 1] = 7.5
    a = {"t": t, "lam_controller": lam_p, "contact_force": lam_m, "wheel_slip": slip,
         "normal_force": np.full((n, 2), 50.0), "measured_normal_force": np.full((n, 2), 51.0),
         "stray_contact_force": stray}
    s = contact_summary(a)
    assert s["contact_force_rms_error_N"] == pytest.approx(0.3, rel=1e-12)
    assert s["normal_force_rms_error_N"] == pytest.approx(1.0, rel=1e-12)
    assert s["normal_force_rms_relative"] == pytest.approx(0.02, rel=1e-12)
    assert s["max_slip_m_per_s"] == pytest.approx(5e-3, rel=1e-12) and not s["slip_detected"]
    assert s["max_stray_contact_force_N"] == 7.5
    bare = contact_summary(dict(a, normal_force=np.zeros((n, 0)), stray_contact_force=np.zeros((n, 0))))
    assert bare["normal_force_rms_error_N"] is None and bare["max_stray_contact_force_N"] == 0.0
    assert bare["contact_force_rms_error_N"] == pytest.approx(0.3, rel=1e-12)


def test_wheel_forces_are_each_wheels_longitudinal_and_lateral_force():
    """The diffdrive's rows (left longitudinal, left lateral shared by both wheels, right longitudinal): (N, 2
    wheels, 2) forces, the longitudinal rows as they are, the shared lateral row split 3 : 1 by normal forces
    30 N and 10 N (the right wheel's sign from the duplicate row), all of it to the left wheel when the right
    one lifts."""
    from nonholo_pin.model.friction import wheel_forces

    robot = nh.load_robot("diffdrive")
    cons = robot.constraints
    labels = list(cons.labels)
    lam = np.zeros((2, len(labels)))
    lam[:, labels.index("wheel_left_joint:longitudinal")] = 5.0
    lam[:, labels.index("wheel_right_joint:longitudinal")] = -2.0
    lam[:, labels.index("wheel_left_joint:lateral")] = 8.0
    f = wheel_forces(cons, lam, np.array([[30.0, 10.0], [30.0, 0.0]]))
    (k, sign), = [v for key, v in cons.duplicates.items() if key == "wheel_right_joint:lateral"]
    assert f.shape == (2, 2, 2)
    np.testing.assert_array_equal(f[:, :, 0], [[5.0, -2.0], [5.0, -2.0]])
    np.testing.assert_allclose(f[0, :, 1], [6.0, sign * 2.0], rtol=1e-15)
    np.testing.assert_allclose(f[1, :, 1], [8.0, 0.0], rtol=1e-15)
