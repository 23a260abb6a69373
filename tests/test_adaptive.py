"""The adaptive law and integral action: regressor identities, the Slotine-Li factorisation against Pinocchio's
Coriolis matrix, the Lyapunov function, bit-for-bit off and 1e-9 at zero gains, the compiled step against the
Python one, the payload fault, identifiability, logs and summary, and bad input (exit 2)."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

import nonholo_pin as nh
from nonholo_pin.cli import main
from nonholo_pin.control import regressor as rg
from nonholo_pin.control.adaptive import AdaptiveController, adapted_bodies, equivalent_parameters
from nonholo_pin.control.baselines import make_controller
from nonholo_pin.control.compiled_control import unavailable_reason
from nonholo_pin.errors import GainError, OptionError, SimulationError
from nonholo_pin.model.perturb import perturbed_robot

compiled = pytest.mark.skipif(unavailable_reason() is not None, reason=str(unavailable_reason()))


@pytest.fixture(scope="module")
def diffdrive():
    return nh.load_robot("diffdrive")


@pytest.fixture(scope="module")
def tiago():
    return nh.load_robot("tiago_no_hand")


@pytest.fixture(scope="module")
def circle():
    return nh.Circle(radius=1.0, speed=0.5)


def _random_states(robot, n=5, seed=0):
    rng = np.random.default_rng(seed)
    model = robot.model
    for _ in range(n):
        yield (pin.integrate(model, robot.neutral(), rng.uniform(-3, 3, model.nv)), rng.standard_normal(model.nv),
               rng.standard_normal(model.nv))


@pytest.mark.parametrize("name", ["diffdrive", "tiago_no_hand"])
def test_regressor_times_parameters_is_rnea(name, diffdrive, tiago):
    robot = diffdrive if name == "diffdrive" else tiago
    model, data = robot.model, robot.model.createData()
    pi = rg.model_parameters(model)
    for q, v, a in _random_states(robot):
        tau = pin.rnea(model, data, q, v, a)
        assert np.allclose(rg.regressor(model, data, q, v, a) @ pi, tau, rtol=0, atol=1e-12 * max(1, abs(tau).max()))


def test_payload_map_is_the_se3_action_on_an_inertia(tiago):
    model = tiago.model
    fr = model.frames[model.getFrameId("arm_tool_link")]
    rng = np.random.default_rng(1)
    for _ in range(3):
        inertia = pin.Inertia.Random()
        expected = fr.placement.act(inertia).toDynamicParameters()
        assert np.allclose(rg.payload_map(fr.placement) @ inertia.toDynamicParameters(), expected, atol=1e-12)
        r = rng.standard_normal(3)
        point = pin.Inertia(2.0, r, np.zeros((3, 3)))
        assert np.allclose(rg.point_mass_parameters(2.0, r), point.toDynamicParameters(), atol=1e-12)


@pytest.mark.parametrize("name", ["diffdrive", "tiago_no_hand"])
def test_slotine_li_regressor_gives_pinocchio_coriolis_and_a_skew_d_dot_minus_2c(name, diffdrive, tiago):
    """Y_SL(q, v, e_i, 0) pi - G = C e_i with C = computeCoriolisMatrix (two calls, bracket on the planar root);
    the four-call polarisation agrees; D' - 2 C is skew (D' by central differences along v)."""
    robot = diffdrive if name == "diffdrive" else tiago
    model = robot.model
    d1, d2, d3 = model.createData(), model.createData(), model.createData()
    pi = rg.model_parameters(model)
    nv = model.nv
    for q, v, _ in _random_states(robot, 3, seed=2):
        G = pin.computeGeneralizedGravity(model, d3, q).copy()
        C = pin.computeCoriolisMatrix(model, d3, q, v).copy()
        C_sl = np.empty((nv, nv))
        for i in range(nv):
            e = np.zeros(nv)
            e[i] = 1.0
            a_star = np.zeros(nv)
            a_star[:3] = 0.5 * rg.root_bracket(v[:3], e[:3])
            Y1, Y2 = rg.slotine_li_regressor(model, d1, d2, q, v, e, a_star)
            Ysl = 2.0 * Y1 - Y2
            ref = rg.slotine_li_regressor_reference(model, d3, q, v, e, np.zeros(nv),
                                                    np.r_[rg.root_bracket(v[:3], e[:3]), np.zeros(nv - 3)])
            assert np.allclose(Ysl, ref, atol=1e-10)
            C_sl[:, i] = Ysl @ pi - G
        assert np.allclose(C_sl, C, atol=1e-10 * max(1.0, abs(C).max()))
        h = 1e-6
        Dp = pin.crba(model, d3, pin.integrate(model, q, h * v)).copy()
        Dm = pin.crba(model, d3, pin.integrate(model, q, -h * v)).copy()
        Dp, Dm = np.triu(Dp) + np.triu(Dp, 1).T, np.triu(Dm) + np.triu(Dm, 1).T
        N = (Dp - Dm) / (2 * h) - 2 * C
        assert np.abs(N + N.T).max() < 1e-6 * max(1.0, abs(C).max())


def test_pseudo_inertia_is_pinocchios():
    rng = np.random.default_rng(3)
    for _ in range(5):
        pi = pin.Inertia.Random().toDynamicParameters() + 0.1 * rng.standard_normal(10)
        J = pin.PseudoInertia.FromDynamicParameters(pi).toMatrix()
        assert np.allclose(rg.pseudo_inertia(pi), J, atol=1e-14)


def test_planar_cone_projection_satisfies_the_projection_inequality():
    """p = P(x) onto the convex cone {(m - m_min)(I - i_min) >= |h|^2, m >= m_min} in the metric Gamma^-1 of
    planar_gain: p is in the set, a point inside is kept, and (x - p)' W (c - p) <= 0 for every c of the set (the
    characterisation of the projection onto a closed convex set), on sampled c."""
    L, m_min, i_min = 0.3, 1.25, 0.027
    W = 1.0 / rg.planar_gain(1.0, L)
    rng = np.random.default_rng(4)
    a = rng.uniform(0, 20, 3000)
    b = rng.uniform(0, 1, 3000)
    u = rng.standard_normal((3000, 2))
    u *= (rng.uniform(0, 1, 3000) ** 0.5 / np.linalg.norm(u, axis=1))[:, None]
    u[:500] /= np.linalg.norm(u[:500], axis=1)[:, None]  # some on the boundary
    C = np.column_stack([m_min + a, np.sqrt(a * b)[:, None] * u, i_min + b])
    moved = 0
    for _ in range(40):
        x = np.array([rng.uniform(-5, 20), *rng.uniform(-3, 3, 2), rng.uniform(-0.5, 1.0)])
        p, was_moved = rg.project_planar_cone(x, L, m_min, i_min)
        m, hx, hy, izz = p
        assert m >= m_min - 1e-12 and (m - m_min) * (izz - i_min) >= hx * hx + hy * hy - 1e-9
        inside = x[0] >= m_min and (x[0] - m_min) * (x[3] - i_min) >= x[1] ** 2 + x[2] ** 2
        assert was_moved == (not inside) and (inside <= np.array_equal(p, x))
        moved += was_moved
        assert np.max((C - p) @ (W * (x - p))) <= 1e-9 * max(1.0, np.abs(x).max()) ** 2
    assert moved >= 10


def test_pseudo_inertia_projection_is_the_nearest_in_the_scaled_metric():
    """The projected scaled pseudo-inertia Js has eigenvalues >= eps and <Jx - Jp, C - Jp>_F <= 0 for sampled C with
    eigenvalues >= eps (the nearest such matrix in the Frobenius norm)."""
    L, eps = 0.3, 1e-3
    s = np.array([1 / L] * 3 + [1.0])
    rng = np.random.default_rng(5)
    for _ in range(10):
        pi = pin.Inertia.Random().toDynamicParameters() + rng.standard_normal(10)
        p, moved = rg.project_pseudo_inertia(pi, L, eps)
        Jx = s[:, None] * rg.pseudo_inertia(pi) * s[None, :]
        Jp = s[:, None] * rg.pseudo_inertia(p) * s[None, :]
        assert np.linalg.eigvalsh(Jp)[0] >= eps * (1 - 1e-9)
        assert moved == (np.linalg.eigvalsh(Jx)[0] < eps)
        for _ in range(200):
            A = rng.standard_normal((4, 4))
            C = A @ A.T * rng.uniform(0, 2) + eps * np.eye(4)
            assert np.sum((Jx - Jp) * (C - Jp)) <= 1e-9 * max(1.0, np.abs(Jx).max()) ** 2


def test_chassis_identifiability_and_fixed_parameters(diffdrive):
    (body,) = adapted_bodies(diffdrive, ["chassis"])
    assert body.names == ("chassis.m", "chassis.mcx", "chassis.mcy", "chassis.Izz")
    assert body.fixed == tuple(f"chassis.{p}" for p in ("mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz"))
    assert body.projection == "planar-cone"
    model = diffdrive.model
    wheel = next(f.name for f in model.frames
                 if f.type == pin.FrameType.BODY and f.parentJoint == diffdrive.wheels[0].joint_id)
    (w,) = adapted_bodies(diffdrive, [wheel])
    assert "m" not in [n.split(".")[-1] for n in w.fixed] and len(w.names) < 10  # m_w and its spin inertia mix


def test_identifiable_values_under_a_mass_scale(diffdrive, circle):
    """The chassis estimate can converge to the identifiable 15.6 kg (m_eq), not the plant's 15 kg chassis body."""
    law = AdaptiveController(nh.MotionForceController(diffdrive, circle), ["chassis"])
    plant, ident = equivalent_parameters(law, perturbed_robot(diffdrive, 1.2))
    assert plant[0] == pytest.approx(15.0) and ident[0] == pytest.approx(15.6, rel=1e-9)
    assert ident[1] == pytest.approx(0.84, rel=1e-9) == plant[1]


def _run(robot, reference, law, duration, **faults):
    # the laws as they are: the feasibility filter wraps the paper's law only, so a comparison with it runs unfiltered
    return nh.run_tracking(robot, reference, law, duration=duration, faults=nh.Faults(**faults), feasibility="off")


def test_off_is_the_paper_and_zero_gains_are_within_1e9(diffdrive, circle):
    paper = nh.MotionForceController(diffdrive, circle, torque_limits="urdf")
    assert make_controller("paper", paper) is paper  # off: the paper's own object, its step untouched
    ref = _run(diffdrive, circle, paper, 3.0)
    for kernel in ("python", "auto"):
        base = nh.MotionForceController(diffdrive, circle, torque_limits="urdf", kernel=kernel)
        law = AdaptiveController(base, ["chassis"], adapt_gain=0.0, integral=0.0)
        run = _run(diffdrive, circle, law, 3.0)
        assert np.abs(run.arrays["q"] - ref.arrays["q"]).max() <= 1e-9
        assert np.abs(run.arrays["tau"] - ref.arrays["tau"]).max() <= 1e-9
        assert np.array_equal(run.arrays["theta_hat"][-1], law.theta0)
    py = nh.MotionForceController(diffdrive, circle, torque_limits="urdf", kernel="python")
    a = _run(diffdrive, circle, py, 3.0)
    b = _run(diffdrive, circle, AdaptiveController(
        nh.MotionForceController(diffdrive, circle, torque_limits="urdf", kernel="python"), ["chassis"],
        adapt_gain=0.0, integral=0.0), 3.0)
    assert np.array_equal(a.arrays["q"], b.arrays["q"]) and np.array_equal(a.arrays["tau"], b.arrays["tau"])


@compiled
@pytest.mark.parametrize("integral", [None, 0.75])
def test_compiled_adaptive_step_is_the_python_one(diffdrive, circle, integral):
    runs = []
    for kernel in ("auto", "python"):
        law = AdaptiveController(nh.MotionForceController(diffdrive, circle, torque_limits="urdf", kernel=kernel),
                                 ["chassis"], integral=integral)
        assert law.kernel == ("compiled" if kernel == "auto" else "python")
        runs.append(_run(diffdrive, circle, law, 4.0, plant_mass_scale=1.5))
    a, b = runs
    assert np.abs(a.arrays["tau"] - b.arrays["tau"]).max() < 1e-8
    assert np.abs(a.arrays["theta_hat"] - b.arrays["theta_hat"]).max() < 1e-6


@compiled
def test_compiled_composite_term_and_leak_are_the_python_ones(diffdrive, circle):
    """The update compiled in the adaptive step (the leak, the schedule's rho, the composite energy term and its
    dissipated power's estimate, whose state the kernel holds) against the Python step, on the same recorded states
    (mass x 1.5 from the 0.5 m start: saturated steps too, where the Python step asks the kernel for the composite
    term): tau, theta_hat, rho and the dissipation estimate to 1e-9 at every step."""
    record = _run(diffdrive, circle, AdaptiveController(
        nh.MotionForceController(diffdrive, circle, torque_limits="urdf", kernel="python"), ["chassis"]), 3.0,
        plant_mass_scale=1.5)
    a = record.arrays
    laws = [AdaptiveController(nh.MotionForceController(diffdrive, circle, torque_limits="urdf", kernel=kernel),
                               ["chassis"], leak=0.01, composite=10.0) for kernel in ("auto", "python")]
    assert [law.kernel for law in laws] == ["compiled", "python"]
    saturated, worst, worst_d = 0, 0.0, 0.0
    for t, q, v in zip(a["t"], a["q"], a["v"]):
        oc, op = (law.step(t, q, v) for law in laws)
        saturated += bool(op.saturated)
        assert oc.saturated == op.saturated
        worst = max(worst, np.abs(oc.tau - op.tau).max(), np.abs(oc.theta_hat - op.theta_hat).max(),
                    abs(oc.rho - op.rho))
        worst_d = max(worst_d, abs(laws[0].dissipation - laws[1].dissipation))
    assert saturated > 0  # the kernel's composite() on the Python step is exercised
    assert worst <= 1e-9 and worst_d <= 1e-9
    assert np.abs(laws[0].theta_hat - laws[0].theta0).max() > 0.1  # the estimate moved: the comparison has content


def test_composite_energy_balance_closes_on_the_nominal_plant(diffdrive, circle):
    """The composite term's window sums on a nominal run from the default start (unbounded torque, 2 s): the
    energy change F theta_0 (Pinocchio's kinetic and potential energy regressors at the nominal parameters) equals
    the actuators' work W (the run's applied torque times the wheels' angle change), the plant being lossless and
    its RK4 step exact to round-off at this step; |F theta_0 - W| <= 1e-10 J where W reaches joules. The torque
    of the next step in its place (a timing slip) leaves 5e-2 J: the check sees it."""
    a = _run(diffdrive, circle, AdaptiveController(
        nh.MotionForceController(diffdrive, circle, torque_limits=None, kernel="python"), ["chassis"]), 2.0).arrays
    assert not a["saturated"].any()
    for lag, bound in ((0, 1e-10), (1, None)):
        probe = AdaptiveController(nh.MotionForceController(diffdrive, circle, torque_limits=None, kernel="python"),
                                   ["chassis"], composite=10.0, dissipation_gain=0.0, leak=0.0)
        gap, work = 0.0, 0.0
        for t, q, v, tau in zip(a["t"], a["q"], a["v"], np.roll(a["tau"], -lag, axis=0)):
            probe._composite_term(t, q, v, tau)
            gap, work = max(gap, abs(probe._F.dot(probe._pi0) - probe._W)), max(work, abs(probe._W))
        assert work > 1.0
        if bound is not None:
            assert gap <= bound
        else:
            assert gap > 1e-3


@pytest.mark.parametrize("kernel", ["python", "auto"])
def test_composite_term_gives_work_the_energy_does_not_explain_to_the_dissipated_power(diffdrive, circle, kernel):
    """A steady turn (constant joint velocities on the rolling manifold: every body's kinetic energy constant) under
    a held torque tau: the actuators' work per second is P = tau . B^T v, the energy balance's change 0, so the
    whole of it is dissipated. The composite term must attribute it to the dissipated power (d_hat -> P at its rate,
    1/s) and leave the parameters alone (their energy regressor does not change)."""
    paper = nh.MotionForceController(diffdrive, circle, torque_limits=None, kernel=kernel)
    law = AdaptiveController(paper, ["chassis"], leak=0.0, composite=10.0)
    model = diffdrive.model
    R = diffdrive.vehicle.constant_null_space
    v = R @ np.array([0.4, 0.5])  # (nu_1, nu_2) body rates: a turn
    tau = 0.5 * (law.B.T @ v) + np.array([0.1, -0.05])  # pushing along the motion: the actuators put work in
    P = float(tau @ (law.B.T @ v))
    assert P > 0.1
    q = diffdrive.neutral()
    h = 1e-3
    grad = np.zeros(len(law.theta0))
    for k in range(20001):  # 20 s at the dissipation estimate's rate, 1/s: converged to e^-20
        grad = law._composite_term(k * h, q, v, tau)
        q = pin.integrate(model, q, v * h)
    assert law.dissipation == pytest.approx(P, rel=1e-6)
    assert np.abs(grad).max() <= 1e-6 * np.abs(law._gamma).max()


@pytest.mark.parametrize("kernel, law_name", [("python", "nominal-gain"), ("python", "ce"), ("auto", "nominal-gain")])
def test_a_law_pickled_mid_run_steps_as_the_original(diffdrive, circle, kernel, law_name):
    """A default law (composite term on) pickled after 0.3 s of a mass x 1.2 run, as a process pool or a Dask worker
    would: the copy's next 300 steps on the run's recorded states give the original's tau and theta_hat exactly
    (pinocchio's Data buffers are made anew on load: pickled, they lose the energy regressors' storage)."""
    import pickle

    def make():
        return AdaptiveController(nh.MotionForceController(diffdrive, circle, torque_limits="urdf", kernel=kernel),
                                  ["chassis"], law=law_name)

    a = _run(diffdrive, circle, make(), 0.6, plant_mass_scale=1.2).arrays
    law = make()
    for t, q, v in zip(a["t"][:300], a["q"][:300], a["v"][:300]):
        law.step(t, q, v)
    other = pickle.loads(pickle.dumps(law))
    for t, q, v in zip(a["t"][300:600], a["q"][300:600], a["v"][300:600]):
        o1, o2 = law.step(t, q, v), other.step(t, q, v)
        assert np.array_equal(o1.tau, o2.tau) and np.array_equal(o1.theta_hat, o2.theta_hat)
    assert np.abs(law.theta_hat - law.theta0).max() > 1e-3  # the estimate moved: the state carried has content


@compiled
def test_compiled_adaptive_step_with_free_joints(tiago, circle):
    from nonholo_pin.control.presets import joint_preset

    q_joints, target = joint_preset(tiago)
    runs = []
    for kernel in ("auto", "python"):
        paper = nh.MotionForceController(tiago, circle, torque_limits="urdf", kernel=kernel, joint_target=target)
        law = AdaptiveController(paper, ["payload@arm_tool_link"])
        runs.append(nh.run_tracking(tiago, circle, law, duration=0.5, q_joints=q_joints,
                                    faults=nh.Faults(plant_payload=("arm_tool_link", 2.0))))
    assert np.abs(runs[0].arrays["tau"] - runs[1].arrays["tau"]).max() < 1e-8


def test_lyapunov_function_does_not_increase_on_the_nominal_plant(diffdrive, circle):
    """V = z'Mz/2 + theta~'(rho Gamma)^-1 theta~/2 (theta~ = theta_hat - theta: nominal plant, theta = theta_0) is
    non-increasing along an unsaturated run. gamma 3e4: at the default 3e5 the explicit Euler update's
    h^2/2 g' Gamma g term shows as increases of 1e-4 V(0) in the first 30 ms (the continuous law's V' <= 0 holds)."""
    paper = nh.MotionForceController(diffdrive, circle, torque_limits=None, kernel="python")
    law = AdaptiveController(paper, ["chassis"], schedule=None, adapt_gain=3e4, leak=0.0, composite=0.0)
    run = nh.run_tracking(diffdrive, circle, law, duration=2.0, offset=(0.0, 0.02, 0.02))
    a = run.arrays
    model, data = diffdrive.model, diffdrive.model.createData()
    R = diffdrive.vehicle.constant_null_space
    tr = circle.transform
    gamma = 3e4 * np.array([1.0, 0.5 * 0.3**2, 0.5 * 0.3**2, 0.3**4])  # Gamma's diagonal for the chassis
    V, Vz = [], []
    for q, z, th in zip(a["q"], a["z"], a["theta_hat"]):
        s = diffdrive.vehicle_state(q)
        x3 = s[0] * np.sin(s[2]) - s[1] * np.cos(s[2])
        R2 = R @ np.array([[x3, 1.0], [1.0, 0.0]])
        assert np.allclose(tr.omega1(s), [[x3, 1.0], [1.0, 0.0]])
        D = pin.crba(model, data, q)
        D = np.triu(D) + np.triu(D, 1).T
        dth = th - law.theta0
        Vz.append(0.5 * z @ (R2.T @ D @ R2) @ z)
        V.append(Vz[-1] + 0.5 * dth @ (dth / gamma))
    V = np.array(V)
    assert not a["saturated"].any()
    assert np.max(np.diff(V)) <= 1e-9 * V[0]
    assert Vz[-1] < 1e-2 * Vz[0]


def test_adaptive_law_rejects_a_mass_mismatch_in_seconds(diffdrive, circle):
    """A fast form of the 25 s target: COM + 3 cm, 8 s from 2 cm / 0.02 rad off: the adaptive law's error at the end
    is a small fraction of the paper's, and m c_x (which the circle excites) has converged to the identifiable
    value."""
    errs = {}
    for name in ("paper", "paper-adaptive"):
        law = make_controller(name, nh.MotionForceController(diffdrive, circle, torque_limits="urdf"))
        run = nh.run_tracking(diffdrive, circle, law, duration=8.0, offset=(0.0, 0.02, 0.02),
                              faults=nh.Faults(plant_com_shift=(0.03, 0.0)))
        errs[name] = run.arrays["position_error"][-1]
    assert errs["paper-adaptive"] < 0.05 * errs["paper"]
    assert run.summary["theta_hat_final"][1] == pytest.approx(run.summary["theta_identifiable"][1], rel=1e-2)


def test_payload_fault_adds_the_point_mass_to_the_link_body(tiago):
    plant = perturbed_robot(tiago, payload=("arm_tool_link", 2.0, (0.0, 0.0, 0.1)))
    model = tiago.model
    fr = model.frames[model.getFrameId("arm_tool_link")]
    j = fr.parentJoint
    added = rg.payload_map(fr.placement) @ rg.point_mass_parameters(2.0, (0.0, 0.0, 0.1))
    diff = plant.model.inertias[j].toDynamicParameters() - model.inertias[j].toDynamicParameters()
    assert np.allclose(diff, added, atol=1e-8)
    with pytest.raises(SimulationError) as exc:
        perturbed_robot(tiago, payload=("no_such_link", 2.0, (0.0, 0.0, 0.0)))
    assert exc.value.option == "plant_payload"


def test_bad_options_raise_with_their_fields(diffdrive, circle):
    paper = nh.MotionForceController(diffdrive, circle)
    with pytest.raises(OptionError) as exc:
        AdaptiveController(paper, ["no_link"])
    assert exc.value.option == "adapt" and "base_link" in exc.value.known
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(GainError):
            AdaptiveController(paper, ["chassis"], adapt_gain=bad)
        with pytest.raises(GainError):
            AdaptiveController(paper, ["chassis"], integral=bad)
    with pytest.raises(OptionError):
        AdaptiveController(paper, None)
    with pytest.raises(OptionError):
        AdaptiveController(paper, ["chassis"], law="other")


def test_run_logs_and_summary(tmp_path):
    out, plots = tmp_path / "run", tmp_path / "plots"
    assert main(["track", "--quiet", "--duration", "1", "--controller", "paper-adaptive", "--integral", "0.5",
                 "--plant-mass-scale", "1.2", "--out", str(out), "--plots", str(plots)]) == 0
    data = np.load(out / "run.npz")
    summary = json.loads((out / "summary.json").read_text())
    assert data["theta_hat"].shape == (1001, 4) and data["integral_state"].shape == (1001, 2)
    assert summary["controller"] == "paper-adaptive"
    assert summary["theta_hat_names"] == ["chassis.m", "chassis.mcx", "chassis.mcy", "chassis.Izz"]
    assert summary["theta_identifiable"][0] == pytest.approx(15.6)
    assert summary["theta_plant"][0] == pytest.approx(15.0)
    assert len(summary["theta_error_vs_identifiable"]) == 4 and summary["integral_gain_per_s"] == 0.5
    # the documented defaults (docs/adaptive.md "Options") recorded, the dissipated power a finite estimate
    assert (summary["adapt_composite_per_s"], summary["adapt_leak_per_s"], summary["adapt_dissipation_gain"]) == (
        10.0, 0.01, 0.3)
    assert np.isfinite(summary["dissipation_estimate_W"])
    assert (plots / "parameters.png").is_file()
    assert "lam" in data and "lam_controller" in data


@pytest.mark.parametrize("argv, words", [
    (["--controller", "paper-adaptive", "--adapt", "no_such_link"], ["no link 'no_such_link'"]),
    (["--controller", "paper-adaptive", "--adapt-gain=-1"], ["adapt-gain", ">= 0"]),
    (["--controller", "paper-adaptive", "--adapt-gain", "nan"], ["adapt-gain"]),
    (["--controller", "paper-adaptive", "--integral=-0.5"], ["integral gain"]),
    (["--controller", "paper", "--integral", "inf"], ["integral gain"]),
    (["--controller", "fierro-lewis", "--integral", "0.5"], ["--integral"]),
    (["--adapt", "chassis"], ["--adapt", "paper-adaptive"]),
    (["--controller", "paper-adaptive", "--adapt", "chassis,chassis"], ["adapted twice"]),
    (["--plant-payload", "no_link,2"], ["no link 'no_link'"]),
    (["--plant-payload", "base_link,-2"], ["positive"]),
    (["--controller", "paper-adaptive", "--adapt-leak=-1"], ["adapt_leak"]),
    (["--controller", "paper-adaptive", "--adapt-dissipation", "nan"], ["adapt_dissipation"]),
    (["--adapt-dissipation", "1"], ["--adapt-dissipation", "paper-adaptive"]),
])
def test_cli_bad_input_exits_2_with_a_message(argv, words, tmp_path, capsys):
    assert main(["track", "--quiet", "--duration", "0.01", "--out", str(tmp_path / "o"), *argv]) == 2
    err = capsys.readouterr().err
    for w in words:
        assert w in err
    assert not (tmp_path / "o").exists()


def test_parameters_the_motion_cannot_excite_are_kept_fixed_and_said(tmp_path, capsys):
    """The chassis's six parameters a planar root does not transmit: listed in the summary, kept at nominal, and
    said on stderr."""
    out = tmp_path / "o"
    assert main(["track", "--duration", "0.01", "--out", str(out), "--controller", "paper-adaptive"]) == 0
    err = capsys.readouterr().err
    assert "chassis.mcz" in err and "kept at nominal" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["fixed_parameters"] == [f"chassis.{p}" for p in ("mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz")]


def test_a_body_without_identifiable_parameters_is_refused(diffdrive, circle, monkeypatch):
    from nonholo_pin.control import adaptive

    monkeypatch.setattr(adaptive.rg, "column_rank", lambda Ys, rtol=1e-8: ([], list(range(Ys.shape[1]))))
    with pytest.raises(OptionError, match="never moves this body") as exc:
        adapted_bodies(diffdrive, ["chassis"])
    assert exc.value.option == "adapt" and exc.value.value == "chassis"


def test_compare_has_the_adaptive_and_integral_columns(tmp_path):
    out = tmp_path / "cmp"
    assert main(["compare", "--quiet", "--duration", "1", "--controllers", "paper,paper-adaptive,paper-integral",
                 "--integral", "0.5", "--out", str(out)]) == 0
    rows = json.loads((out / "comparison.json").read_text())["rows"]
    assert [r["controller"] for r in rows] == ["paper", "paper-adaptive", "paper-integral"]


@pytest.mark.slow
@pytest.mark.parametrize("fault", [{"plant_mass_scale": 0.8}, {"plant_mass_scale": 1.2}, {"plant_mass_scale": 1.5},
                                   {"plant_com_shift": (0.03, 0.0)}])
def test_target_circle_faults_within_1e5(diffdrive, circle, fault):
    law = make_controller("paper-adaptive", nh.MotionForceController(diffdrive, circle, torque_limits="urdf"))
    run = _run(diffdrive, circle, law, 25.0, **fault)
    a = run.arrays
    assert a["position_error"][a["t"] >= 20.0].max() <= 1e-5


@pytest.mark.slow
@pytest.mark.parametrize("options", [{}, {"leak": 0.05, "composite": 0.0}])
def test_target_noise_600s_bounded_with_sigma_modification(diffdrive, circle, options):
    """1 cm sensor noise, mass x 1.2, 600 s: the error stays bounded and, at the defaults (sigma-modification
    0.01/s with the composite term) or with sigma-modification 0.05/s on the tracking term alone, the estimates do
    not drift (the slope of each over the last 300 s is small against its value)."""
    law = make_controller("paper-adaptive", nh.MotionForceController(diffdrive, circle, torque_limits="urdf"),
                          **options)
    run = _run(diffdrive, circle, law, 600.0, plant_mass_scale=1.2, sensor_noise=(1e-2, 1e-2, 1e-2))
    t, th, pos = run.arrays["t"], run.arrays["theta_hat"], run.arrays["position_error"]
    assert pos[t >= 60].max() < 0.05
    late = t >= 300
    slopes = [abs(np.polyfit(t[late] / 60.0, th[late, i], 1)[0]) for i in range(th.shape[1])]
    assert all(s < 0.01 * max(1.0, abs(th[-1, i])) for i, s in enumerate(slopes))


@pytest.mark.slow
@pytest.mark.parametrize("leak", [0.0, None])
def test_target_sine_mass_estimate_within_2_percent(diffdrive, leak):
    """Sine path, mass x 1.2, 25 s, the defaults (composite term 10/s, sigma-modification 0.01/s, which pulls the
    estimate a little towards theta_0) and without the leak: the chassis mass estimate within 2 % of what the base's
    motion shows, m_eq = the plant's chassis mass + each wheel's added m_w + I_spin / r^2 (from the URDF's values: a
    wheel translates with the chassis and spins at v / r, so its mass cannot be told from the chassis's)."""
    from nonholo_pin.control.presets import make_reference

    reference = make_reference("sine", vehicle=diffdrive.vehicle)
    law = make_controller("paper-adaptive", nh.MotionForceController(diffdrive, reference, torque_limits="urdf"),
                          **({} if leak is None else {"leak": leak}))
    run = nh.run_tracking(diffdrive, reference, law, duration=25.0, faults=nh.Faults(plant_mass_scale=1.2))
    model = diffdrive.model
    chassis = model.inertias[diffdrive.root_joint_id].mass
    wheels = sum(model.inertias[w.joint_id].mass + w.axis_local @ model.inertias[w.joint_id].inertia @ w.axis_local
                 / w.radius**2 for w in diffdrive.wheels)
    m_eq = 1.2 * chassis + 0.2 * wheels
    assert m_eq == pytest.approx(15.6, rel=1e-12)
    m_hat = run.arrays["theta_hat"][:, 0]
    assert abs(m_hat[-1] - m_eq) <= 0.02 * m_eq
    assert abs(m_hat[0] - m_eq) > 0.15 * m_eq  # it started 20 % off: the estimate moved there


@pytest.mark.slow
def test_target_mujoco_with_integral_action_at_the_default_adaptation(diffdrive, circle):
    """The MuJoCo plant (mu 1), circle, 25 s, the default adaptation with integral action 0.75/s: the final error
    within 3e-4 m, and the mass estimate stays physical (within a factor 2 of the model's 12.5 kg: the soft contacts'
    losses go to the dissipated power's estimate, which is positive), not the hundreds of kg a lossless energy
    balance drives it to."""
    pytest.importorskip("mujoco")
    law = make_controller("paper-adaptive", nh.MotionForceController(diffdrive, circle, torque_limits="urdf"),
                          integral=0.75)
    run = nh.run_tracking(diffdrive, circle, law, nh.MujocoPlantOptions(), duration=25.0, friction=1.0)
    assert run.arrays["position_error"][-1] <= 3e-4
    assert 6.25 <= law.theta_hat[0] <= 25.0
    assert law.dissipation > 0.0


def test_a_slow_controller_keeps_the_adaptation_stable(diffdrive, circle):
    """At 10 Hz the update is scaled by (1 ms / 100 ms)^2: the law converges as at 1 kHz (unscaled, gamma 3e5 over a
    100 ms hold diverged)."""
    law = make_controller("paper-adaptive", nh.MotionForceController(diffdrive, circle, torque_limits="urdf"))
    run = _run(diffdrive, circle, law, 25.0, control_rate_hz=10.0)
    a = run.arrays
    assert a["position_error"][a["t"] >= 20.0].max() < 1e-4
