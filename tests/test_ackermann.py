"""The Ackermann car: two steered front wheels held by a linkage (model/linkage.py, cars.Ackermann).

A URDF generator (below, own code) describes one car several ways: steering axes up or down, steering joints
revolute or continuous, spin axes flipped, all wheels driven; and cars that are refused: parallel steering (a
<mimic> of multiplier 1), another linear <mimic>, four-wheel steering, an asymmetric front axle. Every expected
number is computed here from the generator's own geometry (L, W, the signs) and the closed forms of the linkage
and of the bicycle (yaw rate v tan(phi) / L, cot phi = (cot dL + cot dR) / 2), never read from the library.
The real car is the MIT racecar (tests/data/robots/racecar: its xacro as published).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import nonholo_pin as nh
from nonholo_pin.model.linkage import AckermannLinkage
from nonholo_pin.model.wheels import SteeringJoint

RACECAR = Path(__file__).parent / "data" / "robots" / "racecar" / "racecar_description" / "urdf" / "racecar.xacro"
ROOTS = ("planar", "xyyaw")
L, W, TRACK, R_WHEEL, LIMIT = 0.4, 0.24, 0.3, 0.06, 0.6


def _needs_racecar():
    if not RACECAR.exists():
        pytest.skip("the racecar is not in this copy of the tests (tests/data/robots/README.md, Licences)")


# ============================================================================ the generator (own code)
def _inertial(link, mass, xyz=(0.0, 0.0, 0.0), inertia=1e-3):
    el = ET.SubElement(link, "inertial")
    ET.SubElement(el, "origin", xyz=" ".join(map(str, xyz)), rpy="0 0 0")
    ET.SubElement(el, "mass", value=str(mass))
    ET.SubElement(el, "inertia", ixx=str(inertia), iyy=str(inertia), izz=str(inertia), ixy="0", ixz="0", iyz="0")


def _wheel(robot, name, parent, xyz, flip, effort):
    """A wheel link (cylinder along its joint's axis) on a continuous joint; the joint frame rolled so that its
    local z is the world's y (or -y when flipped)."""
    link = ET.SubElement(robot, "link", name=name)
    _inertial(link, 0.3, inertia=5e-4)
    col = ET.SubElement(link, "collision")
    ET.SubElement(col, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(ET.SubElement(col, "geometry"), "cylinder", radius=str(R_WHEEL), length="0.04")
    j = ET.SubElement(robot, "joint", name=f"{name}_joint", type="continuous")
    ET.SubElement(j, "origin", xyz=" ".join(map(str, xyz)), rpy=f"{-math.pi / 2 if not flip else math.pi / 2} 0 0")
    ET.SubElement(j, "parent", link=parent)
    ET.SubElement(j, "child", link=name)
    ET.SubElement(j, "axis", xyz="0 0 1")
    if effort is not None:
        ET.SubElement(j, "limit", effort=str(effort), velocity="50")
    return j


def car_urdf(down=False, continuous=False, flip=False, awd=False, mimic=None, four=False, asym=0.0) -> str:
    """An Ackermann car: rear axle at x = 0 (track TRACK), steering axes at (L, +-W/2), wheels of R_WHEEL, steering
    limits +-LIMIT; ``down``: steering axes along -z; ``continuous``: steering joints continuous; ``flip``: spin
    axes flipped; ``awd``: the front wheels driven too; ``mimic``: the right steering joint mimics the left with
    this multiplier; ``four``: the rear wheels on steering joints too; ``asym``: the right steering axis moved
    outward by this (m)."""
    robot = ET.Element("robot", name="ackermann_test")
    base = ET.SubElement(robot, "link", name="base_link")
    _inertial(base, 3.0, (0.2, 0.0, 0.1), 0.05)
    for side, y in (("left", 0.5 * TRACK), ("right", -0.5 * TRACK)):
        parent = "base_link"
        if four:
            parent = f"rear_{side}_hinge"
            _steer(robot, parent, (0.0, y, R_WHEEL), down, continuous)
            xyz = (0.0, 0.0, 0.0)
        else:
            xyz = (0.0, y, R_WHEEL)
        _wheel(robot, f"rear_{side}_wheel", parent, xyz, flip, 5.0)
    for side, y in (("left", 0.5 * W), ("right", -0.5 * W - asym)):
        hinge = f"front_{side}_hinge"
        j = _steer(robot, hinge, (L, y, R_WHEEL), down, continuous)
        if mimic is not None and side == "right":
            ET.SubElement(j, "mimic", joint="front_left_hinge_joint", multiplier=str(mimic), offset="0")
        _wheel(robot, f"front_{side}_wheel", hinge, (0.0, 0.0, 0.0), flip, 5.0 if awd else 0.0)
    return ET.tostring(robot, encoding="unicode")


def _steer(robot, name, xyz, down, continuous):
    link = ET.SubElement(robot, "link", name=name)
    _inertial(link, 0.1, inertia=1e-4)
    j = ET.SubElement(robot, "joint", name=f"{name}_joint", type="continuous" if continuous else "revolute")
    ET.SubElement(j, "origin", xyz=" ".join(map(str, xyz)), rpy="0 0 0")
    ET.SubElement(j, "parent", link="base_link")
    ET.SubElement(j, "child", link=name)
    ET.SubElement(j, "axis", xyz="0 0 -1" if down else "0 0 1")
    ET.SubElement(j, "limit", effort="2", velocity="10", lower=str(-LIMIT), upper=str(LIMIT))
    return j


VARIANTS = {
    "plain": {},
    "axes-down": {"down": True},
    "continuous": {"continuous": True},
    "spin-flipped": {"flip": True},
    "all-wheel-drive": {"awd": True},
    "down-continuous-flipped": {"down": True, "continuous": True, "flip": True},
}


def _load(tmp_path, name, root="planar", **kw):
    f = tmp_path / f"{name}.urdf"
    f.write_text(car_urdf(**kw))
    return nh.load_robot(f, root=root)


def _closed_form_linkage(phi):
    """(dL, dR) on the linkage at phi, from cot dL = cot phi - W / (2 L), cot dR = cot phi + W / (2 L)."""
    if abs(phi) < 1e-15:
        return 0.0, 0.0
    cot = 1.0 / math.tan(phi)
    return math.atan(1.0 / (cot - W / (2 * L))), math.atan(1.0 / (cot + W / (2 * L)))


@pytest.fixture(scope="module", params=[(v, r) for v in VARIANTS for r in ROOTS], ids=lambda p: f"{p[0]}-{p[1]}")
def variant(request, tmp_path_factory):
    name, root = request.param
    return name, root, _load(tmp_path_factory.mktemp(name), name, root, **VARIANTS[name])


def test_every_variant_is_an_ackermann_car_with_its_geometry(variant):
    name, root, car = variant
    kw = VARIANTS[name]
    v = car.vehicle
    assert v.name == "ackermann" and v.chained_dim == 4
    assert v.wheelbase == pytest.approx(L, abs=1e-12) and v.front_track == pytest.approx(W, abs=1e-12)
    assert v.track == pytest.approx(TRACK, abs=1e-12)
    sign = -1.0 if kw.get("down") else 1.0
    assert [st.sign for st in v.steering_joints] == [sign, sign]
    assert [st.name for st in v.steering_joints] == ["front_left_hinge_joint", "front_right_hinge_joint"]
    driven = ["rear_left_wheel_joint", "rear_right_wheel_joint"]
    if kw.get("awd"):
        driven += ["front_left_wheel_joint", "front_right_wheel_joint"]
    assert sorted(v.driven) == sorted(driven)
    # two rear wheels share their lateral row; the linkage is the last row; nv - m = 2
    assert car.m == 7 and car.nv - car.m == 2
    assert car.constraint_labels[-1] == "front_left_hinge_joint+front_right_hinge_joint:linkage"
    assert set(car.dropped_rows) == {"rear_right_wheel_joint:lateral", "front_right_wheel_joint:lateral"}
    # the inner wheel's limit: at |phi| = max_steering the inner wheel is at LIMIT; a continuous joint has no
    # position limit (its <limit lower upper> is ignored, as the URDF says): the chained form's 60 degrees
    if kw.get("continuous"):
        assert v.max_steering == pytest.approx(math.radians(60.0), abs=1e-15)
    else:
        assert _closed_form_linkage(v.max_steering)[0] == pytest.approx(LIMIT, abs=1e-12)


def test_R_is_the_closed_form_bicycle_and_J_R_vanishes_across_the_steering_range(variant):
    _, _, car = variant
    rng = np.random.default_rng(31)
    h = 1e-6
    v = car.vehicle
    for phi in np.linspace(-v.max_steering, v.max_steering, 11).tolist() + [None] * 20:
        q = car.random_configuration(rng)
        if phi is not None:
            s = v.state(q)
            s[3] = phi
            q = v.configuration(q, s)
        s = v.state(q)
        dL, dR = (st.sign * q[st.idx_q] for st in v.steering_joints)
        # the joints are on the linkage, and phi is the bicycle angle of the cot average
        assert (dL, dR) == pytest.approx(_closed_form_linkage(s[3]), abs=1e-12)
        if abs(s[3]) > 1e-9:
            assert 1.0 / math.tan(s[3]) == pytest.approx(0.5 * (1 / math.tan(dL) + 1 / math.tan(dR)), rel=1e-12)
        J, R = car.constraint_jacobian(q), car.null_space(q)
        assert np.abs(J @ R).max() <= 1e-12
        nu = rng.normal(size=2)
        vel = R @ nu
        fd = (v.state(pin.integrate(car.model, q, h * vel)) - v.state(pin.integrate(car.model, q, -h * vel))) / (2 * h)
        bicycle = [nu[0] * math.cos(s[2]), nu[0] * math.sin(s[2]), nu[0] * math.tan(s[3]) / L, nu[1]]
        assert fd == pytest.approx(bicycle, abs=1e-7)


def test_the_drift_is_the_derivative_of_the_rows_along_the_motion(variant):
    _, root, car = variant
    rng = np.random.default_rng(32)
    h = 1e-6
    for off in (0.0, 1e-2):  # on the linkage, and off it (a friction plant's states)
        for _ in range(10):
            q = car.random_configuration(rng)
            for st in car.vehicle.steering_joints:
                q[st.idx_q] += off * rng.normal()
            v = car.null_space(q) @ rng.normal(size=2) + off * rng.normal(size=car.nv)
            fd = (car.constraint_jacobian(pin.integrate(car.model, q, h * v))
                  - car.constraint_jacobian(pin.integrate(car.model, q, -h * v))) @ v / (2 * h)
            assert np.abs(car.constraint_drift(q, v) - fd).max() <= 1e-6 * max(1.0, np.abs(fd).max())
            assert np.abs(car.constraint_jacobian(q) - car.constraint_jacobian_generic(q)).max() <= 1e-12
            assert np.abs(car.constraint_drift(q, v) - car.constraint_drift_generic(q, v)).max() <= 1e-12


def test_the_steering_sums_are_the_generic_builders_on_and_off_the_linkage(variant):
    _, root, car = variant
    ex = car.vehicle.steering_expansion
    assert ex is not None and len(ex.steering) == 2
    rng = np.random.default_rng(33)
    for off in (0.0, 1e-2):
        for _ in range(15):
            q = car.random_configuration(rng)
            car.root_coordinates.set_pose(q, 0.0, 0.0, 0.0)  # heading 0: the body frame is the world's
            for st in car.vehicle.steering_joints:
                q[st.idx_q] += off * rng.normal()
            s = car.vehicle.state(q)
            b = np.array(ex.basis(q))
            # the law's kinematics: the joints on the linkage at the state's phi (q itself on the linkage)
            qk = car.vehicle.kinematic_configuration(q)
            J = car.constraint_jacobian_generic(qk)
            assert np.abs(ex.jacobian(b) - J).max() <= 1e-13
            R = ex.null_space(b)
            assert np.abs(R - car.null_space_body(q)).max() <= 1e-13
            if off == 0.0:
                assert np.abs(J @ R).max() <= 1e-13
            v_b = R @ rng.normal(size=2) + 1e-3 * rng.normal(size=car.nv)
            assert np.abs(ex.drift(q, v_b) - car.constraints.drift_body(q, v_b)).max() <= 1e-12
            nu, nu_dot = rng.normal(size=2), rng.normal(size=2)
            a = ex.body_acceleration(R, ex.acceleration_matrix(b), s, v_b, nu, nu_dot)
            assert np.abs(a - car.body_acceleration(q, v_b, nu, nu_dot)).max() <= 1e-12
            assert np.abs(ex.inputs(R, v_b) - car.inputs_from_velocity(q, v_b)).max() <= 1e-12


@pytest.mark.parametrize("kw, words", [
    ({"mimic": 1.0}, ["parallel steering", "cannot roll without slipping on a turn", "Remove the <mimic>"]),
    ({"mimic": 0.8}, ["mimics 'front_left_hinge_joint' (multiplier 0.8", "linear coupling",
                      "refused rather than used"]),
    ({"four": True}, ["four-wheel steering: 4 steered wheels", "rear_left_wheel_joint", "steer one front axle"]),
    ({"asym": 0.02}, ["symmetric about the rear axle's centre line"]),
])
def test_cars_the_model_does_not_hold_are_refused_with_what_was_found(tmp_path, kw, words):
    with pytest.raises(nh.VehicleError) as err:
        _load(tmp_path, "refused", **kw)
    for w in words:
        assert w in str(err.value)
    assert err.value.found is not None


def test_parallel_steering_with_the_axes_down_is_still_parallel(tmp_path):
    """The mimic's multiplier is read in the physical angles: both axes down, multiplier 1, is parallel."""
    with pytest.raises(nh.VehicleError, match="parallel steering"):
        _load(tmp_path, "parallel-down", mimic=1.0, down=True)


# ============================================================================ the linkage's closed forms
def _linkage(L_=L, W_=W):
    z = np.zeros(3)
    left = SteeringJoint("l", 0, 0, np.array([0.0, 0, 1]), z, 1.0)
    right = SteeringJoint("r", 1, 1, np.array([0.0, 0, 1]), z, 1.0)
    return AckermannLinkage(left, right, L_, W_)


def test_the_linkage_closed_forms_against_finite_differences():
    lk = _linkage()
    h = 1e-6
    for phi in np.linspace(-1.0, 1.0, 21):
        dL, dR = lk.wheel_angles(phi)
        assert abs(lk.value(dL, dR)) <= 1e-15
        assert (dL, dR) == pytest.approx(_closed_form_linkage(phi), abs=1e-14)
        assert lk.bicycle_angle(dL, dR) == pytest.approx(phi, abs=1e-14)
        assert lk.bicycle_angle_floats(float(dL), float(dR)) == pytest.approx(phi, abs=1e-14)
        fd = (np.array(lk.wheel_angles(phi + h)) - np.array(lk.wheel_angles(phi - h))) / (2 * h)
        assert lk.rates(phi) == pytest.approx(fd, abs=1e-8)
        fd2 = (np.array(lk.rates(phi + h)) - np.array(lk.rates(phi - h))) / (2 * h)
        assert lk.rate_slopes(phi) == pytest.approx(fd2, abs=1e-7)
    rng = np.random.default_rng(34)
    for dL, dR in rng.uniform(-1.2, 1.2, (30, 2)):
        g = ((lk.value(dL + h, dR) - lk.value(dL - h, dR)) / (2 * h),
             (lk.value(dL, dR + h) - lk.value(dL, dR - h)) / (2 * h))
        assert lk.gradient(dL, dR) == pytest.approx(g, abs=1e-9)
        hll = (lk.gradient(dL + h, dR)[0] - lk.gradient(dL - h, dR)[0]) / (2 * h)
        hlr = (lk.gradient(dL, dR + h)[0] - lk.gradient(dL, dR - h)[0]) / (2 * h)
        hrr = (lk.gradient(dL, dR + h)[1] - lk.gradient(dL, dR - h)[1]) / (2 * h)
        assert lk.hessian(dL, dR) == pytest.approx((hll, hlr, hrr), abs=1e-8)


def test_the_steering_limit_is_the_inner_wheels():
    lk = _linkage()
    phi = lk.limit((-0.6, 0.6), (-0.6, 0.6))
    assert max(abs(a) for a in lk.wheel_angles(phi)) == pytest.approx(0.6, abs=1e-12)
    assert lk.limit((-0.6, 0.6), (-math.inf, math.inf)) == pytest.approx(phi, abs=1e-15)  # left turns bind
    assert lk.limit((-math.inf, math.inf), (-math.inf, math.inf)) == pytest.approx(math.pi / 2)
    assert lk.limit((0.0, 0.6), (-0.6, 0.6)) == 0.0  # the left wheel cannot turn right at all


def test_the_polynomial_stand_in_and_its_error():
    lk = _linkage()
    coef, err = lk.polynomial(0.5)
    phi = np.linspace(-0.5, 0.5, 1001)
    dL, dR = lk.wheel_angles(phi)
    assert np.abs(np.polynomial.polynomial.polyval(dL, coef) - dR).max() <= err * 1.01 + 1e-12
    assert 0.0 < err < 1e-2


# ============================================================================ the MIT racecar
@pytest.fixture(scope="module")
def racecar():
    _needs_racecar()
    return nh.load_robot(RACECAR)


def _cli(*argv):
    return subprocess.run([sys.executable, "-m", "nonholo_pin", *argv], capture_output=True, text=True, timeout=600)


def test_the_racecar_is_an_ackermann_car_with_its_authors_geometry(racecar):
    v = racecar.vehicle
    assert v.name == "ackermann"
    assert v.wheelbase == pytest.approx(0.325, abs=1e-12) and v.front_track == pytest.approx(0.2, abs=1e-12)
    assert v.track == pytest.approx(0.245, abs=1e-12)  # the rear joints' frames moved to the tyres
    assert [w.radius for w in racecar.wheels] == pytest.approx([0.05] * 4, abs=1e-12)
    assert [st.name for st in v.steering_joints] == ["left_steering_hinge_joint", "right_steering_hinge_joint"]
    assert [st.sign for st in v.steering_joints] == [1.0, 1.0]
    # left revolute +-1.0 rad, right continuous (no position limit): the left inner wheel binds both sides
    assert v.max_steering == pytest.approx(math.atan2(0.325 * math.sin(1.0), 0.325 * math.cos(1.0) + 0.1 *
                                                      math.sin(1.0)), abs=1e-12)
    assert sorted(v.driven) == sorted(w.joint_name for w in racecar.wheels)  # every wheel has effort 10
    assert racecar.m == 7 and racecar.nv == 9
    rng = np.random.default_rng(35)
    for _ in range(20):
        q = racecar.random_configuration(rng)
        assert np.abs(racecar.constraint_jacobian(q) @ racecar.null_space(q)).max() <= 1e-12


def test_info_shows_the_steering_the_linkage_and_the_wheels():
    _needs_racecar()
    out = _cli("info", str(RACECAR))
    assert out.returncode == 0, out.stderr
    text = out.stdout
    for words in ("vehicle    ackermann", "wheelbase 0.3250 m, front track 0.2000 m",
                  "left left_steering_hinge_joint (axis +z: +joint angle)",
                  "right right_steering_hinge_joint (axis +z: +joint angle)",
                  "driven wheels left_rear_wheel_joint, right_rear_wheel_joint, left_front_wheel_joint, "
                  "right_front_wheel_joint; spinning free none",
                  "|phi| <= 0.8111 rad (the inner wheel's limit)", "linkage    h = L sin(dL - dR) - W sin dL sin dR",
                  "left_steering_hinge_joint+right_steering_hinge_joint:linkage",
                  "dropped as dependent: right_rear_wheel_joint:lateral, right_front_wheel_joint:lateral"):
        assert words in text, words


def test_the_steering_sums_and_the_compiled_step_agree_with_the_oracle_on_the_racecar(racecar):
    from nonholo_pin.control.presets import make_reference

    from .oracles.control_step import step_reference

    ref = make_reference("sine", vehicle=racecar.vehicle)
    ctrl = nh.MotionForceController(racecar, ref)
    rng = np.random.default_rng(36)
    for off in (0.0, 1e-3):  # on the linkage, and off it (MuJoCo's states)
        for _ in range(30):
            q = racecar.random_configuration(rng)
            racecar.root_coordinates.set_pose(q, *rng.uniform(-0.5, 0.5, 2), rng.uniform(-0.5, 0.5))
            for st in racecar.vehicle.steering_joints:
                q[st.idx_q] += off * rng.normal()
            v = racecar.null_space(q) @ rng.normal(scale=0.3, size=2) + off * rng.normal(size=racecar.nv)
            ref_out = step_reference(ctrl, 1.0, q, v)
            for out in (ctrl.step(1.0, q, v), ctrl.python_step(1.0, q, v)):
                for name in ("tau", "lam", "x", "y", "u", "u_c", "z"):
                    a, b = getattr(out, name), getattr(ref_out, name)
                    assert np.abs(a - b).max() <= 1e-12 * max(1.0, np.abs(b).max()), name


def test_lambda_holds_the_linkage_force_and_the_plant_agrees(racecar):
    from nonholo_pin.control.presets import make_reference

    ref = make_reference("sine", vehicle=racecar.vehicle)
    run = nh.run_tracking(racecar, ref, duration=3.0)
    a = run.arrays
    assert np.abs(a["lam"] - a["lam_controller"]).max() <= 1e-8 * max(1.0, np.abs(a["lam"]).max())
    assert np.abs(a["lam"][:, -1]).max() > 1e-3  # the tie rod carries a force while the car steers
    assert np.abs(a["linkage_residual"]).max() <= 1e-13
    assert run.summary["max_linkage_residual_m"] == pytest.approx(float(np.abs(a["linkage_residual"]).max()))
    assert run.summary["linkage_fit_error_rad"] is None  # the ideal plant holds the model's own linkage


@pytest.mark.parametrize("rk4", ["auto", "python"])
def test_a_start_off_the_linkage_is_pulled_onto_it_critically_damped(racecar, rk4):
    """Baumgarte on the holonomic row: J_h v' + J_h' v + k_b J_h v + k_b^2 / 4 h = 0 is h'' + k_b h' + k_b^2 h / 4 = 0
    (J_h v = h' for one-coordinate joints), so from h(0) = h0, h'(0) = w0 the plant's h is the closed form
    (h0 + (w0 + a h0) t) exp(-a t), a = k_b / 2, here with no torque, the car rolling, the right wheel 2 mrad off."""
    from nonholo_pin.control.presets import make_reference
    from nonholo_pin.sim.constrained_plant import ConstrainedPlant

    ctrl = nh.MotionForceController(racecar, make_reference("sine", vehicle=racecar.vehicle))
    plant = ConstrainedPlant(racecar, ctrl.B, rk4=rk4)
    cons, (left, right) = racecar.constraints, racecar.vehicle.steering_joints
    q = racecar.configuration_from_state(np.array([0.0, 0.0, 0.0, 0.3]))
    q[right.idx_q] += right.sign * 2e-3
    v = racecar.null_space(racecar.vehicle.kinematic_configuration(q)) @ np.array([0.4, 0.2])
    v[left.idx_v] += 0.05  # h'(0) != 0 too
    J_h = cons.linkage_gradient(q)
    h0, w0, a = cons.linkage_value(q), float(J_h @ v), 0.5 * plant.kb
    assert abs(h0) > 1e-4 and abs(w0) > 1e-3
    plant.reset(q, v)
    worst, dt = 0.0, 1e-3
    for i in range(1, 1001):
        plant.step(np.zeros(ctrl.B.shape[1]), dt)
        t = i * dt
        h = cons.linkage_value(plant.state()[0])
        worst = max(worst, abs(h - (h0 + (w0 + a * h0) * t) * math.exp(-a * t)))
    assert worst <= 1e-9 * abs(h0)


@pytest.mark.parametrize("reference", ["sine", "path"])
def test_the_racecar_tracks_at_the_tricycles_level(racecar, reference):
    """From the CLI's default start (0.5 m / 0.3 rad at rest), URDF limits, default gains: the sine for 25 s, the
    U-turn of examples/waypoints.csv for its own 22.3 s (its horizon ends there), beside the shipped tricycle on the
    same. The U-turn's error is still falling at its end (about 1.2e-4 m for both cars, halving every 1.5 s after its
    three re-anchorings at 10-15 s), so there the target is the tricycle's level, not 1e-4 m."""
    from nonholo_pin.control.presets import make_reference

    path = Path(__file__).parents[1] / "examples" / "waypoints.csv"
    finals = {}
    for car in (racecar, nh.load_robot("carlike")):
        ref = make_reference(reference, vehicle=car.vehicle, path=path if reference == "path" else None)
        run = nh.run_tracking(car, ref, duration=min(25.0, float(getattr(ref, "duration", 25.0))))
        finals[car.vehicle.name] = run.summary["final_position_error_m"]
        if car is racecar:
            s = run.summary
            assert s["max_constraint_violation"] <= 1e-10
            assert s["max_linkage_residual_m"] <= 1e-12
    if reference == "sine":  # both far below the target (measured 2.0e-6 and 1.5e-6 m)
        assert finals["ackermann"] <= 1e-4 and finals["carlike"] <= 1e-4
    else:  # measured 1.17e-4 and 1.18e-4 m
        assert finals["ackermann"] <= 1.2 * finals["carlike"] and finals["ackermann"] <= 1.5e-4


def test_the_baselines_refuse_the_ackermann_car_as_the_tricycle(racecar):
    from nonholo_pin.control.baselines import make_controller
    from nonholo_pin.control.presets import make_reference

    paper = nh.MotionForceController(racecar, make_reference("sine", vehicle=racecar.vehicle))
    for name in ("fierro-lewis", "kinematic-pid"):
        with pytest.raises(nh.VehicleError, match="needs a vehicle driven by forward speed and yaw rate") as err:
            make_controller(name, paper)
        assert err.value.vehicle == "ackermann"


def test_the_racecar_on_the_command_line_with_its_outputs(tmp_path):
    _needs_racecar()
    out = _cli("track", "--robot", str(RACECAR), "--duration", "2", "--out", str(tmp_path / "run"), "--html",
               str(tmp_path / "replay.html"), "--plots", str(tmp_path / "plots"))
    assert out.returncode == 0, out.stderr
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["vehicle"] == "ackermann" and s["max_linkage_residual_m"] <= 1e-12
    assert len(s["actuators"]) == 6 and "left_steering_hinge_joint" in s["actuators"]
    a = np.load(tmp_path / "run" / "run.npz")
    assert a["friction_use"].shape[1] == 4 and a["normal_force"].shape[1] == 4
    assert (tmp_path / "replay.html").stat().st_size > 100_000
    assert (tmp_path / "plots" / "friction_use.png").exists()
    out = _cli("compare", "--robot", str(RACECAR), "--duration", "1", "--out", str(tmp_path / "cmp"))
    assert out.returncode == 2 and "needs a vehicle driven by forward speed and yaw rate" in out.stderr


# ============================================================================ the racecar on MuJoCo
def _mujoco():
    return pytest.importorskip("mujoco")


def test_mujoco_holds_the_linkage_as_a_joint_equality_and_projects_its_force(racecar):
    mujoco = _mujoco()
    from nonholo_pin.sim.mujoco_plant import MujocoPlant

    plant = MujocoPlant(racecar, timestep=1e-3)
    lk = racecar.constraints.linkage
    coef, err = lk.polynomial(racecar.vehicle.max_steering)
    assert np.array_equal(plant.mj.linkage_polynomial, coef) and plant.linkage_fit_error_rad == err
    assert 0.0 < err < 0.02  # degree 4 over |phi| <= 0.81 rad (model/linkage.py says why it is not smaller)
    q = racecar.configuration_from_state(np.array([0.0, 0.0, 0.0, 0.4]))
    plant.reset(q, np.zeros(racecar.nv))
    tau = np.zeros(plant.B.shape[1])
    tau[-2] = 0.05  # the left steering motor pushes: the tie rod answers
    q0, _ = plant.state()
    plant.step(tau, 1e-3)
    m, d = plant.model, plant.data
    row = int(np.nonzero(d.efc_type == int(mujoco.mjtConstraint.mjCNSTR_EQUALITY))[0][0])
    if d.efc_J.size == d.nefc * m.nv:  # MuJoCo's dense constraint Jacobian
        J = d.efc_J.reshape(d.nefc, m.nv)
    else:
        J = np.zeros((d.nefc, m.nv))
        mujoco.mju_sparse2dense(J, d.efc_J, d.efc_J_rownnz, d.efc_J_rowadr, d.efc_J_colind)
    dofs = [int(m.joint(st.name).dofadr[0]) for st in racecar.vehicle.steering_joints]
    F = J[row, dofs] * d.efc_force[row]  # MuJoCo's own generalized force of the equality on the two joints
    J_h = racecar.constraints.linkage_gradient(q0)[[st.idx_v for st in racecar.vehicle.steering_joints]]
    lam_h = plant.extra()[0][-1]
    assert lam_h == pytest.approx(float(J_h @ F / (J_h @ J_h)), rel=1e-12)
    assert abs(lam_h) > 1e-4


def test_a_short_mujoco_run_fills_the_slip_and_contact_force_fields(racecar):
    _mujoco()
    from nonholo_pin.control.presets import make_reference

    ref = make_reference("sine", vehicle=racecar.vehicle)
    run = nh.run_tracking(racecar, ref, plant=nh.MujocoPlantOptions(), duration=3.0, friction=1.0)
    a, s = run.arrays, run.summary
    assert a["contact_force"].shape == a["lam_controller"].shape == (a["t"].size, 7)
    assert a["wheel_slip"].shape == (a["t"].size, 4, 2) and a["measured_normal_force"].shape[1] == 4
    assert s["plant"] == "mujoco" and not s["slip_detected"] and s["max_slip_m_per_s"] < 1e-2
    assert s["contact_force_rms_relative"] < 5e-2 and s["linkage_fit_error_rad"] > 0.0
    assert s["max_linkage_residual_m"] < 1e-3  # the polynomial's error where the car steered
    assert a["position_error"][-1] < a["position_error"][0]  # converging (1 cm in 25 s: the slow test below)


@pytest.mark.slow
def test_the_racecar_tracks_the_sine_on_mujoco_within_a_centimetre(racecar):
    """25 s from the CLI's default start on MuJoCo's friction contacts (mu 1.0, tc 5 ms): about 15-40 s of wall
    time on this machine kind, so a slow study (python -m pytest -m slow)."""
    _mujoco()
    from nonholo_pin.control.presets import make_reference

    ref = make_reference("sine", vehicle=racecar.vehicle)
    run = nh.run_tracking(racecar, ref, plant=nh.MujocoPlantOptions(), duration=25.0, friction=1.0)
    a, s = run.arrays, run.summary
    assert s["final_position_error_m"] <= 1e-2
    assert a["position_error"][a["t"] >= 20.0].max() <= 1e-2
    assert not s["slip_detected"] and s["contact_force_rms_relative"] < 1e-2


def test_the_friction_split_is_the_weighted_least_norm_forces_on_the_linkage(racecar):
    """The wheels' forces that the kept multipliers stand for (model/friction.py, split_by_null_space) against the
    weighted least-norm solution computed directly: min sum_i |f_i|^2 / N_i s.t. J_all^T f = J_kept^T lambda, by a
    pseudo-inverse (no null-space basis), on the linkage across the steering range and with unequal normal forces."""
    from nonholo_pin.model.friction import split_by_null_space

    c = racecar.constraints
    rng = np.random.default_rng(4)
    phis = np.linspace(-0.75, 0.75, 11)
    Q = np.array([racecar.vehicle.kinematic_configuration(racecar.random_configuration(rng), p) for p in phis])
    k = len(racecar.wheels)
    lam = rng.normal(size=(len(phis), racecar.m))
    normal = rng.uniform(5.0, 20.0, size=(len(phis), k))
    f = split_by_null_space(c, lam, normal, Q).reshape(len(phis), -1)
    J_all = c.all_rows_body_many(Q)
    for i in range(len(phis)):
        b = J_all[i][c.rows].T @ lam[i, :len(c.rows)]
        s = np.repeat(np.sqrt(normal[i]), 2)  # f = s g, minimise |g|^2
        want = s * (np.linalg.pinv(J_all[i].T * s, rcond=1e-9) @ b)
        assert np.abs(J_all[i].T @ f[i] - b).max() <= 1e-9 * (1 + np.abs(b).max())
        assert np.abs(f[i] - want).max() <= 1e-8 * (1 + np.abs(want).max()), phis[i]


def test_a_car_without_a_motor_or_a_side_it_cannot_steer_to_is_refused_at_load(tmp_path):
    """No wheel with effort > 0 (the rear wheels' <limit> left out, the front ones' effort 0), or a steering joint
    whose range stops at 0 on one side: refused at load with the joints named, not later by the controller."""
    xml = car_urdf()
    root = ET.fromstring(xml)
    for j in root.iter("joint"):
        if j.get("name").startswith("rear_"):
            j.remove(j.find("limit"))
    f = tmp_path / "no_motor.urdf"
    f.write_text(ET.tostring(root, encoding="unicode"))
    with pytest.raises(nh.VehicleError, match="no wheel has a motor: .*rear_left_wheel_joint"):
        nh.load_robot(f)
    root = ET.fromstring(xml)
    for j in root.iter("joint"):
        if j.get("name") == "front_left_hinge_joint":
            j.find("limit").set("lower", "0")
    f = tmp_path / "one_side.urdf"
    f.write_text(ET.tostring(root, encoding="unicode"))
    with pytest.raises(nh.VehicleError, match="cannot turn both ways .*front_left_hinge_joint"):
        nh.load_robot(f)
