"""A tracking run's post-processing, column-wise, against the per-sample implementation it replaced.

Whole runs (2 s): diffdrive circle and sine, carlike sine, tiago_no_hand circle with its arm preset, a path
reference from ``examples/waypoints.csv`` (10.5 s: past its first re-anchoring, so two frames), a law sampled
at 100 Hz (held outputs), a baseline (outputs that
are not views of one array), B = I (actuators push at the base), and the x-y-yaw root (the row-by-row
fallbacks). Each run's arrays are compared with the oracles ``arrays_per_sample`` and
``contact_arrays_per_sample`` (tests/oracles/run_arrays.py) on the same simulation log and control outputs:
bit for bit where
the computation is the same one (the stacked ControlOutput fields, everything read from the log), and to
1e-12 relative (max |a - b| <= 1e-12 max |b|, per array) where numpy's elementwise cos, sin, atan2 stand in
for ``math``'s or the work is done in another order: lambda_d, the poses and errors built from them, the
normal forces, the friction use and the joint errors. Measured when written: lambda_d 3e-17 (diffdrive, tiago),
1e-15 (path), 7e-14 (the car: R(phi) as a steering sum against the generic null space), the poses 2e-16,
the heading error 2e-15, everything else bit for bit. The summaries agree in every entry but the wall
time.

The pieces are checked against independent sources: the per-state methods (``vehicle_pose``,
``configuration_from_state``, ``free_positions``, ``set_free_positions``, ``pin.rnea``, the transforms'
``nu_from_u`` and ``nu_dot``, ``allocate``, ``GroundLoads.normal_forces_many``) on random states, and
``ConstraintForceAlongReference.__call__`` for :meth:`many`, including its fallbacks. No timing is asserted.
"""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

import nonholo_pin as nh
from nonholo_pin.control import force_reference
from nonholo_pin.control.actuation import allocate
from nonholo_pin.control.baselines import make_controller
from nonholo_pin.control.controller import ControlOutput, MotionForceController
from nonholo_pin.control.force_reference import ConstraintForceAlongReference
from nonholo_pin.control.path import PathReference
from nonholo_pin.control.presets import joint_preset, make_reference
from nonholo_pin.model import dynamics as dynamics_module
from nonholo_pin.model.chained import CarXAligned, Heading, XAligned, inputs_many
from nonholo_pin.model.loads import GroundLoads
from nonholo_pin.sim import run_arrays, scenario

from .oracles.run_arrays import arrays_per_sample, contact_arrays_per_sample, normal_forces_per_sample

#: The contact arrays against the momentum-balance oracle (central differences of the momentum, 1e-5 s): their
#: truncation and round-off (measured when written: at most 8e-12 m g on the normal forces, 5e-12 on the friction
#: use, over the runs below), far below what a lost term costs (tiago's arm and torso: 0.1 m g).
CONTACT_TOL = 1e-9
#: The instants the contact oracle is evaluated at: this many, evenly spread over the run.
CONTACT_ROWS = 81

TOL = 1e-12
DURATION = 2.0
WAYPOINTS = Path(__file__).resolve().parents[1] / "examples" / "waypoints.csv"
#: Arrays whose computation changed (another order, numpy's trig): compared to TOL; all others bit for bit.
RECOMPUTED = {"lam_d", "pose", "pose_d", "position_error", "heading_error", "joint_error"}


def _assert_close(name, a, b, tol=TOL):
    """a == b bit for bit where b is NaN or inf, and max |a - b| <= tol max |b| elsewhere."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, (name, a.shape, b.shape)
    odd = ~np.isfinite(b)
    np.testing.assert_array_equal(a[odd], b[odd], err_msg=name)
    if (~odd).any():
        err = np.abs(a[~odd] - b[~odd]).max()
        assert err <= tol * max(np.abs(b[~odd]).max(), 1e-300), f"{name}: {err:.3g} relative to {np.abs(b).max():.3g}"


def _robot_and_reference(robot_name, ref_name, root="planar"):
    robot = nh.load_robot(robot_name, root=root)
    ref = make_reference(ref_name, vehicle=robot.vehicle, path=WAYPOINTS if ref_name == "path" else None)
    return robot, ref


_RUNS = {
    "diffdrive-circle": ("diffdrive", "circle", {}),
    "diffdrive-sine": ("diffdrive", "sine", {}),
    "carlike-sine": ("carlike", "sine", {}),
    "tiago-circle": ("tiago_no_hand", "circle", {}),
    "diffdrive-path": ("diffdrive", "path", {"duration": 10.5}),
    "diffdrive-100Hz": ("diffdrive", "circle", {"faults": nh.Faults(control_rate_hz=100.0)}),
    "diffdrive-baseline": ("diffdrive", "circle", {"controller": "fierro-lewis"}),
    "diffdrive-B=I": ("diffdrive", "circle", {"actuated": "all"}),
    "diffdrive-B=I-xyyaw": ("diffdrive", "circle", {"actuated": "all", "root": "xyyaw"}),
    "diffdrive-xyyaw": ("diffdrive", "circle", {"root": "xyyaw"}),
}


@pytest.fixture(scope="module", params=list(_RUNS))
def recorded(request):
    """(new arrays, new summary, oracle arrays, oracle-time summary inputs) of one short run."""
    robot_name, ref_name, kw = _RUNS[request.param]
    kw = dict(kw)
    robot, ref = _robot_and_reference(robot_name, ref_name, kw.pop("root", "planar"))
    duration = kw.pop("duration", DURATION)
    if ref_name == "path":
        assert isinstance(ref, PathReference) and 0.0 < ref.anchor_times[0] < duration
    q_joints, target = joint_preset(robot)
    law = MotionForceController(robot, ref, torque_limits="urdf", joint_target=target,
                                actuated=kw.pop("actuated", None))
    law = make_controller(kw.pop("controller", "paper"), law)
    if target is not None:
        kw.update(q_joints=q_joints)
    captured = {}
    original = scenario.tracking_arrays

    def capture(*args, **kwargs):
        captured["args"] = args
        return original(*args, **kwargs)

    mp = pytest.MonkeyPatch()
    mp.setattr(scenario, "tracking_arrays", capture)
    try:
        run = scenario.run_tracking(robot, ref, law, duration=duration, **kw)
    finally:
        mp.undo()
    rob, reference, controller, log, outputs, lam_d_of_t = captured["args"]
    oracle = arrays_per_sample(rob, reference, controller, log, outputs, lam_d_of_t)
    loads = GroundLoads(rob)
    rows = np.unique(np.linspace(0, len(log.t) - 1, CONTACT_ROWS).astype(int))
    contact = rows, contact_arrays_per_sample(rob, log, scenario.DEFAULT_FRICTION, controller.B, rows)
    oracle["saturated"] = np.array([o.saturated for o in outputs], dtype=bool)
    oracle.update(log.extra)
    return request.param, run, oracle, (rob, reference, controller, loads), contact


def test_arrays_equal_the_per_sample_oracle(recorded):
    name, run, oracle, _, _ = recorded
    arrays = run.arrays
    assert set(oracle) <= set(arrays), set(oracle) - set(arrays)
    for key, expected in oracle.items():
        if key in RECOMPUTED:
            _assert_close(f"{name}: {key}", arrays[key], expected)
        else:
            assert arrays[key].dtype == expected.dtype, (name, key)
            np.testing.assert_array_equal(arrays[key], expected, err_msg=f"{name}: {key}")


def test_contact_arrays_equal_the_momentum_balance_and_the_wheels_own_forces(recorded):
    """Normal forces against the robot's momentum balance (every link's momentum, central differences; the
    actuators' push on the base from the base Jacobian), friction use against each wheel's ground force (the
    contact forces whose generalized force is J^T lambda): no code shared with GroundLoads or wheel_forces."""
    name, run, _, (robot, *_), (rows, expected) = recorded
    mg = robot.total_mass * float(np.linalg.norm(robot.model.gravity.linear))
    normal = run.arrays["normal_force"][rows]
    assert normal.shape == expected["normal_force"].shape, name
    err = np.abs(normal - expected["normal_force"]).max()
    assert err <= CONTACT_TOL * mg, f"{name}: normal forces {err:.3g} N off the momentum balance"
    use, want = run.arrays["friction_use"][rows], expected["friction_use"]
    finite = np.isfinite(want)
    np.testing.assert_array_equal(use[~finite], want[~finite], err_msg=name)
    err = np.abs(use[finite] - want[finite]).max()
    assert err <= CONTACT_TOL * max(1.0, np.abs(want[finite]).max()), f"{name}: friction use {err:.3g} off"


def test_summary_from_the_oracle_arrays_is_the_same(recorded):
    """The summary's entries are functions of the arrays: the oracle's arrays give the same ones."""
    name, run, oracle, (robot, reference, controller, loads), _ = recorded
    if run.summary["plant"] != "kkt":
        pytest.skip("the ideal plant only")
    a = dict(run.arrays, **oracle)
    limits = run_arrays.limits_summary(controller, loads, a, scenario.DEFAULT_FRICTION)
    for key, value in limits.items():
        if isinstance(value, float):
            assert run.summary[key] == pytest.approx(value, rel=TOL, abs=0.0), (name, key)
        else:
            assert run.summary[key] == value, (name, key)
    for key in ("final_position_error_m", "final_heading_error_rad", "rms_position_error_m", "max_force_error_N",
                "final_joint_error_max"):
        assert run.summary[key] == pytest.approx(_summary_value(key, oracle), rel=1e-10, abs=1e-15), (name, key)


#: summary.json's fields every run writes (public: added to, never renamed or removed); the plant's, the
#: reference's and the faults' extra fields come on top.
PUBLIC_SUMMARY_FIELDS = (
    "robot", "root", "vehicle", "reference", "transform", "reference_origin", "chained_dim", "chained_units",
    "duration_s", "dt_s", "steps", "sampling", "offset", "k1_per_s", "poles_s_time", "c", "Kz_per_s", "force_case",
    "assumption1_D", "assumption1_T", "designed_slowest_rate_per_s", "final_position_error_m",
    "final_heading_error_rad", "rms_position_error_m", "final_chained_error_norm", "final_z_norm",
    "max_force_error_N", "max_lambda_mismatch_N", "max_constraint_violation", "final_joint_error_max",
    "constraint_labels", "wall_time_s", "realtime_factor", "supports", "actuators", "torque_limits",
    "torque_limit_units", "torque_limits_applied", "peak_torque_Nm", "peak_torque_ratio", "saturated_fraction",
    "velocity_limits", "peak_velocity_ratio", "min_normal_force_N", "peak_friction_use", "friction_coefficient",
    "slip_predicted", "tip_over_predicted", "stance", "snapped_joints", "controller", "plant")


def test_summary_has_the_public_fields_with_the_runs_numbers(recorded):
    """Every public field is there, and the run-level ones are the run's: the reference's and transform's names
    and units, the steps and step, Assumption 1's D and T from check_reference on the same horizon, the
    lambda mismatch, chained and z norms and constraint violation from the oracle's arrays, the speed ratio from
    v B over the URDF velocity limits, and duration = realtime factor x wall time."""
    from nonholo_pin.control.references import check_reference

    name, run, oracle, (robot, reference, controller, _), _ = recorded
    s = run.summary
    missing = [k for k in PUBLIC_SUMMARY_FIELDS if k not in s]
    assert not missing, (name, missing)
    t = oracle["t"]
    dt = s["dt_s"]
    assert s["steps"] == len(t) - 1 and t[-1] == pytest.approx(s["duration_s"], rel=1e-12)
    assert np.diff(t) == pytest.approx(dt, rel=1e-9)
    assert (s["root"], s["vehicle"], s["constraint_labels"]) == (robot.root, robot.vehicle.name,
                                                                  robot.constraint_labels)
    tr = reference.transform
    assert (s["reference"], s["transform"], s["chained_dim"], s["chained_units"]) == (
        reference.name, tr.name, len(tr.units), list(tr.units))
    check = check_reference(reference, s["duration_s"], dt)
    assert (s["assumption1_D"], s["assumption1_T"]) == (check.D, check.T)
    assert s["max_lambda_mismatch_N"] == np.abs(oracle["lam"] - oracle["lam_controller"]).max()
    assert s["final_chained_error_norm"] == pytest.approx(np.linalg.norm(oracle["y"][-1]), rel=1e-14, abs=1e-300)
    assert s["final_z_norm"] == pytest.approx(np.linalg.norm(oracle["z"][-1]), rel=1e-14, abs=1e-300)
    assert s["max_constraint_violation"] == pytest.approx(np.linalg.norm(oracle["constraint_velocity_rows"],
                                                                         axis=1).max(), rel=1e-14)
    vel = controller.limits.velocity
    known = ~np.isnan(vel)
    want = np.max(np.abs(oracle["v"] @ controller.B)[:, known] / vel[known]) if known.any() else None
    assert s["peak_velocity_ratio"] == (None if want is None else pytest.approx(want, rel=1e-14)), name
    assert s["realtime_factor"] * s["wall_time_s"] == pytest.approx(s["duration_s"], rel=1e-12)
    g = controller.gains  # the law's record: its gains as built
    assert (s["k1_per_s"], s["c"], s["Kz_per_s"]) == (g.k1, list(g.c), list(controller.Kz))
    assert s["poles_s_time"] == list(np.real(g.poles)) and s["robot"] == str(robot.source.path)
    assert s["force_case"] == controller.allocation.case and s["sampling"] in ("zoh", "stage")


def _summary_value(key, a):
    """The summary entries that read recomputed arrays, from their definitions (run_arrays.run_summary)."""
    N = a["t"].size
    last = slice(int(0.75 * (N - 1)), N)
    return {
        "final_position_error_m": lambda: float(a["position_error"][-1]),
        "final_heading_error_rad": lambda: float(abs(a["heading_error"][-1])),
        "rms_position_error_m": lambda: float(np.sqrt(np.mean(a["position_error"] ** 2))),
        "max_force_error_N": lambda: float(np.abs(a["lam"][last] - a["lam_d"][last]).max()),
        "final_joint_error_max": lambda: float(np.abs(a["joint_error"][-1]).max()) if a["joint_error"].size else 0.0,
    }[key]()


# ---------------------------------------------------------------------------------------------- lambda_d
def _lambda_d(robot_name, ref_name, root="planar"):
    robot, ref = _robot_and_reference(robot_name, ref_name, root)
    q_joints, target = joint_preset(robot)
    q0 = robot.configuration_from_state(np.asarray(ref.pose(ref.evaluate(0.0)[0]), dtype=float), q_joints)
    c = MotionForceController(robot, ref, joint_target=target, q_hold=q0)
    return ConstraintForceAlongReference(c, q0)


@pytest.mark.parametrize("case", [("diffdrive", "circle", "planar"), ("diffdrive", "sine", "planar"),
                                  ("carlike", "sine", "planar"), ("tiago_no_hand", "circle", "planar"),
                                  ("carlike", "path", "planar"), ("diffdrive", "circle", "xyyaw"),
                                  ("carlike", "sine", "xyyaw")])
def test_lambda_d_many_equals_the_calls(case):
    lam = _lambda_d(*case)
    times = np.linspace(0.0, 16.0, 321) if case[1] == "path" else np.linspace(0.0, 3.0, 301)  # path: 3 re-anchorings
    expected = np.array([lam(t) for t in times])
    _assert_close(str(case), lam.many(times), expected)
    assert lam.batched == (case[2] == "planar")  # the x-y-yaw root goes call by call


def test_lambda_d_many_takes_the_callers_joint_targets():
    lam = _lambda_d("tiago_no_hand", "circle")
    times = np.linspace(0.0, 1.0, 101)
    targets = force_reference.joint_targets_many(lam.c, times, lam.q_template)
    np.testing.assert_array_equal(lam.many(times, targets), lam.many(times))
    moved = (targets[0] + 0.1, targets[1], targets[2])  # the targets given are the ones used
    assert np.abs(lam.many(times, moved) - lam.many(times)).max() > 1e-3


def test_steered_split_falls_back_to_allocate_state_by_state(monkeypatch):
    lam = _lambda_d("carlike", "sine")
    times = np.linspace(0.0, 2.0, 201)
    batched = lam.many(times)
    monkeypatch.setattr(force_reference, "motion_only_lambda_many", lambda *a: None)
    _assert_close("per-state allocate", lam.many(times), batched)


def test_motion_only_split_matches_allocate_on_random_matrices():
    rng = np.random.default_rng(3)
    N, nv, k, m = 40, 7, 2, 5
    R, J, W = rng.normal(size=(N, nv, k)), rng.normal(size=(N, m, nv)), rng.normal(size=(N, nv))
    B = np.eye(nv)[:, [3, 4, 5]]
    expected = np.array([allocate(R[i], J[i], B, W[i], None)[1] for i in range(N)])
    _assert_close("lambda", force_reference.motion_only_lambda_many(R, J, B, W), expected, tol=1e-10)
    # square R^T B: allocate's LU branch
    assert force_reference.motion_only_lambda_many(R, J, np.eye(nv)[:, [3, 4]], W) is None
    J[7, 1] = J[7, 0]  # dependent rows at one state: allocate refuses it, so the batch hands over
    assert force_reference.motion_only_lambda_many(R, J, B, W) is None


@pytest.mark.parametrize("tr", [Heading(), XAligned(), CarXAligned(wheelbase=0.43)], ids=lambda t: t.name)
def test_reference_inputs_many_match_the_transform_methods(tr):
    rng = np.random.default_rng(1)
    N = 50
    S = rng.uniform(-1.0, 1.0, size=(N, 4 if tr.n == 4 else 3))
    U, UD = rng.normal(size=(N, 2)), rng.normal(size=(N, 2))
    nu, nu_dot = inputs_many(tr, S, U, UD)
    _assert_close("nu", nu, np.array([tr.nu_from_u(s, u) for s, u in zip(S, U)]))
    _assert_close("nu'", nu_dot, np.array([tr.nu_dot(s, u, ud) for s, u, ud in zip(S, U, UD)]))


def test_reference_inputs_many_of_another_transform_go_state_by_state():
    class Shifted(Heading):  # a subclass may change the maps: it is not taken for the shipped one
        def nu_from_u(self, s, u):
            return super().nu_from_u(s, u) + 1.0

    rng = np.random.default_rng(2)
    S, U, UD = rng.normal(size=(5, 3)), rng.normal(size=(5, 2)), rng.normal(size=(5, 2))
    nu, _ = inputs_many(Shifted(), S, U, UD)
    _assert_close("nu", nu, inputs_many(Heading(), S, U, UD)[0] + 1.0)


# ---------------------------------------------------------------------------------------------- robot
@pytest.mark.parametrize("name,root", [("diffdrive", "planar"), ("diffdrive", "xyyaw"), ("carlike", "planar"),
                                       ("tiago_no_hand", "planar")])
def test_batched_robot_read_outs_match_the_per_state_methods(name, root):
    robot = nh.load_robot(name, root=root)
    rng = np.random.default_rng(4)
    Q = np.array([robot.random_configuration(rng) for _ in range(30)])
    _assert_close("poses", robot.vehicle_poses(Q), np.array([robot.vehicle_pose(q) for q in Q]))
    S = np.array([robot.vehicle_state(q) for q in Q])
    template = Q[0]
    _assert_close("configurations", robot.configurations_from_states(S, template),
                  np.array([robot.configuration_from_state(s, template) for s in S]))
    _assert_close("neutral template", robot.configurations_from_states(S),
                  np.array([robot.configuration_from_state(s) for s in S]))
    if robot.free_indices:
        P = robot.free_positions_many(Q)
        _assert_close("free positions", P, np.array([robot.free_positions(q) for q in Q]))
        P2 = rng.uniform(-1.0, 1.0, size=P.shape)
        _assert_close("set free positions", robot.set_free_positions_many(Q, P2),
                      np.array([robot.set_free_positions(q, p) for q, p in zip(Q, P2)]))


@pytest.mark.parametrize("batched", [True, False])
def test_rnea_many_equals_pinocchio_rnea_bit_for_bit(batched, monkeypatch):
    if batched and not dynamics_module._HAS_BATCHED_RNEA:
        pytest.skip("this Pinocchio has no rneaInParallel")
    monkeypatch.setattr(dynamics_module, "_HAS_BATCHED_RNEA", batched)
    robot = nh.load_robot("tiago_no_hand")
    rng = np.random.default_rng(5)
    Q = np.array([robot.random_configuration(rng) for _ in range(20)])
    V, A = rng.normal(size=(20, robot.nv)), rng.normal(size=(20, robot.nv))
    data = robot.model.createData()
    expected = np.array([pin.rnea(robot.model, data, q, v, a) for q, v, a in zip(Q, V, A)])
    np.testing.assert_array_equal(dynamics_module.rnea_many(robot.model, Q, V, A), expected)
    assert dynamics_module.rnea_many(robot.model, Q[:0], V[:0], A[:0]).shape == (0, robot.nv)


@pytest.mark.parametrize("name,root", [("diffdrive", "planar"), ("diffdrive", "xyyaw"), ("carlike", "planar"),
                                       ("tiago_no_hand", "planar")])
def test_normal_forces_many_match_the_momentum_balance(name, root):
    """contact_arrays (GroundLoads.normal_forces_many and the base push's axes) at random states, accelerations
    (every joint's: wheels, steering, torso, arm), pushes on the base and multipliers, against the momentum
    balance and the wheels' own forces (tests/oracles/run_arrays.py); and normal_forces, one state at a time,
    equals normal_forces_many."""
    robot = nh.load_robot(name, root=root)
    loads = GroundLoads(robot)
    rng = np.random.default_rng(6)
    n = 12
    Q = np.array([robot.random_configuration(rng) for _ in range(n)])
    V, A = rng.normal(size=(n, robot.nv)), rng.normal(size=(n, robot.nv))
    mg = loads.mass * loads.gravity
    rows = np.arange(n)
    for B in (np.eye(robot.nv)[:, 3:], np.eye(robot.nv)):  # wheels (and joints) only; every coordinate
        tau = rng.normal(scale=20.0, size=(n, B.shape[1]))
        lam = rng.normal(scale=10.0, size=(n, robot.m))
        log = SimpleNamespace(t=np.arange(n) * 1e-3, q=Q, v=V, a=A, tau=tau, lam=lam)
        got = run_arrays.contact_arrays(robot, loads, log, 0.8, B)
        want = contact_arrays_per_sample(robot, log, 0.8, B, rows)
        assert np.abs(got["normal_force"] - want["normal_force"]).max() <= CONTACT_TOL * mg
        fin = np.isfinite(want["friction_use"])
        assert np.array_equal(np.isfinite(got["friction_use"]), fin)
        assert np.abs(got["friction_use"][fin] - want["friction_use"][fin]).max() <= CONTACT_TOL * max(
            1.0, np.abs(want["friction_use"][fin]).max())
    one = np.array([loads.normal_forces(q, v, a) for q, v, a in zip(Q, V, A)])
    _assert_close("normal_forces", loads.normal_forces_many(Q, V, A), one)
    assert normal_forces_per_sample(robot, Q[:2], V[:2], A[:2]).shape == (2, len(loads.supports))


# ---------------------------------------------------------------------------------------------- stacking
def _output(rng, n=3, k=2, shared=True):
    flat = rng.normal(size=2 * n + 3 * k)
    if not shared:
        flat = [flat[i:j].copy() for i, j in ((0, n), (n, 2 * n), (2 * n, 2 * n + k), (2 * n + k, 2 * n + 2 * k),
                                              (2 * n + 2 * k, 2 * n + 3 * k))]
        views = flat
    else:
        views = [flat[0:n], flat[n:2 * n], flat[2 * n:2 * n + k], flat[2 * n + k:2 * n + 2 * k], flat[2 * n + 2 * k:]]
    x, y, u, u_c, z = views
    return ControlOutput(rng.normal(size=2), rng.normal(size=3), np.full(3, math.nan), x, rng.normal(size=n), y, u,
                         u_c, z)


def _per_field(outputs):
    return {f: np.array([getattr(o, f) for o in outputs]) for f in run_arrays._OUTPUT_FIELDS}


@pytest.mark.parametrize("mix", ["shared", "separate", "one-separate", "one-held"])
def test_stack_outputs_equals_field_by_field(mix):
    rng = np.random.default_rng(7)
    outputs = [_output(rng, shared=mix != "separate") for _ in range(12)]
    if mix == "one-separate":  # an output whose fields are not views of one array: the views are not trusted
        outputs[5] = _output(rng, shared=False)
    if mix == "one-held":  # a sampled law repeats its held output
        outputs[6] = outputs[5]
    got, expected = run_arrays._stack_outputs(outputs, shared_views=True), _per_field(outputs)
    assert set(got) == set(expected)
    for f in expected:
        np.testing.assert_array_equal(got[f], expected[f], err_msg=f"{mix}: {f}")


def test_the_summary_records_the_start_offset_the_run_began_from():
    """summary.json's ``offset``: the (dx m, dy m, dth rad) the run started off the reference, the same numbers
    the first logged state shows against the circle's start pose (0, -R) heading +x (closed form)."""
    robot = nh.load_robot("diffdrive")
    circle = nh.Circle()
    run = scenario.run_tracking(robot, circle, duration=0.01, offset=(0.1, -0.2, 0.05), feasibility="off")
    assert run.summary["offset"] == [0.1, -0.2, 0.05]
    q0 = run.arrays["q"][0]
    assert q0[:2] == pytest.approx([0.1, -circle.radius - 0.2], abs=1e-12)
    assert math.atan2(q0[3], q0[2]) == pytest.approx(0.05, abs=1e-12)
