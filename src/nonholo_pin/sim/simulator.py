"""The closed loop in time: a controller sampled on a plant, step by step, logged (docs/simulation.md)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import OptionError, SimulationError
from .plant import Plant

__all__ = ["SimulationLog", "simulate", "check_timing", "SAMPLINGS"]


@dataclass
class SimulationLog:
    """Arrays at the instants t_k = k dt, k = 0..N (SI units).

    t (N+1,) s; q (N+1, nq); v (N+1, nv); tau (N+1, r) N m (held over [t_k, t_k+1));
    lam (N+1, m) N, the constrained dynamics' multipliers at (q_k, v_k, tau_k) (a friction plant:
    its contact forces projected on the rows); jv (N+1, m) m/s, the constraint violation J(q_k) v_k;
    wall_time_s; a (N+1, nv), the acceleration at (q_k, v_k, tau_k) (model coordinates);
    extra: the plant's own per-step arrays by name (``Plant.extra_fields``), shape (N+1, ...);
    plant: the plant's name.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    lam: np.ndarray
    jv: np.ndarray
    wall_time_s: float
    a: np.ndarray | None = None
    extra: dict = field(default_factory=dict)
    plant: str = "kkt"


def check_timing(duration: float, dt: float) -> int:
    """Number of steps N = duration / dt; refuses non-positive, non-finite or mismatched values."""
    if not (np.isfinite(dt) and dt > 0):
        raise SimulationError(f"time step dt must be a positive number of seconds, got {dt}; try --dt 0.001",
                              option="dt", value=dt)
    if not (np.isfinite(duration) and duration > 0):
        raise SimulationError(f"duration must be a positive number of seconds, got {duration}; try --duration 25",
                              option="duration", value=duration)
    if dt > duration:
        raise SimulationError(f"time step dt = {dt} s is longer than the duration {duration} s", option="dt",
                              value=dt)
    return int(round(duration / dt))


SAMPLINGS = ("zoh", "stage")

#: states are checked finite by blocks of this many steps: a NaN is still named by its first step
_CHECK_BLOCK = 64


def _first_nonfinite(Q: np.ndarray, V: np.ndarray, lo: int, hi: int, q=None, v=None) -> int | None:
    """The first step in [lo, hi) whose logged state is not finite, else ``hi`` if the live (q, v) (when given)
    is not, else None."""
    bad = ~(np.isfinite(Q[lo:hi]).all(axis=1) & np.isfinite(V[lo:hi]).all(axis=1))
    if bad.any():
        return lo + int(np.argmax(bad))
    if q is not None and not (np.isfinite(q).all() and np.isfinite(v).all()):
        return hi
    return None


def _state_error(k: int, dt: float) -> SimulationError:
    t = k * dt
    return SimulationError(f"step {k} (t = {t:.6g} s): the state became NaN/inf; reduce dt or the gains",
                           t=float(t))


def simulate(plant: Plant, controller, q0, v0, duration: float, dt: float, progress=None,
             sampling: str = "zoh", stage_controller=None) -> SimulationLog:
    """Simulate the closed loop from (q0, v0) for ``duration`` seconds at fixed step ``dt``.

    Parameters
    ----------
    plant : Plant
        :class:`ConstrainedPlant` (ideal rolling) or a friction-contact plant such as ``MujocoPlant``.
    controller : callable
        ``tau = controller(t, q, v)``, called at every step start t_k.
    progress : callable, optional
        ``progress(k, N)``: k of the N steps are done; called every ceil(N / 1000) steps and after the last.
    sampling : {"zoh", "stage"}
        ``"zoh"``: tau held over each step (a digital controller at 1/dt). ``"stage"``: the
        controller is also evaluated at the RK4 stages (a continuous-time controller; plants that
        have stages); the logged tau and lambda stay those of the step starts.
    stage_controller : callable, optional
        What the stages call with ``sampling="stage"`` (default ``controller``), e.g. one that does
        not record.

    Raises
    ------
    SimulationError
        Bad timing (``.option``, ``.value``), or a state that stops being finite (the step index and time are
        named; ``.t`` holds the time).
    OptionError
        An unknown ``sampling``.
    """
    N = check_timing(duration, dt)
    if sampling not in SAMPLINGS:
        raise OptionError(f"sampling must be one of {SAMPLINGS}, got {sampling!r}", option="sampling", value=sampling,
                          known=SAMPLINGS)
    torque_at = None if sampling == "zoh" else (stage_controller or controller)
    q, v = np.array(q0, dtype=float), np.array(v0, dtype=float)
    nq, nv, m = plant.robot.model.nq, plant.robot.model.nv, plant.robot.m
    if q.shape != (nq,) or v.shape != (nv,):
        raise SimulationError(f"initial state has shapes {q.shape}, {v.shape}; the model needs ({nq},), ({nv},)",
                              option="q0" if q.shape != (nq,) else "v0", value=q.shape if q.shape != (nq,) else v.shape)
    r = plant.B.shape[1]
    T = np.arange(N + 1) * dt
    Q, V = np.empty((N + 1, nq)), np.empty((N + 1, nv))
    TAU, LAM = np.empty((N + 1, r)), np.empty((N + 1, m))
    ACC = np.empty((N + 1, nv))
    fields = plant.extra_fields
    extra = {name: [] for name in fields}
    # progress every `stride` steps and after the last: a bar needs no more, and a call per step costs
    stride = -(-N // 1000)  # ceil(N / 1000): at most 1000 reports
    checked = 0  # Q[:checked], V[:checked] are known finite (checked by blocks of _CHECK_BLOCK steps)
    start = time.perf_counter()
    plant.reset(q, v)
    for k, t in enumerate(T.tolist()):
        q, v = plant.state()
        try:
            tau = controller(t, q, v)
        except Exception:
            # a state gone NaN is the cause to report (the controller names a bad initial state)
            if k and (bad := _first_nonfinite(Q, V, checked, k, q, v)) is not None:
                raise _state_error(bad, dt) from None
            raise
        tau = np.asarray(tau, dtype=float)
        if tau.shape != (r,) or not math.isfinite(tau.dot(tau)):
            if k and (bad := _first_nonfinite(Q, V, checked, k, q, v)) is not None:
                raise _state_error(bad, dt)
            raise SimulationError(f"step {k} (t = {t:.6g} s): controller returned tau = {tau} (need {r} finite values)",
                                  t=float(t))
        Q[k], V[k], TAU[k] = q, v, tau
        try:
            # the last step is taken too: it gives (a, lambda) at the final state
            ACC[k], LAM[k] = plant.step(tau, dt, torque_at=torque_at, t=t)
        except SimulationError as exc:
            if (bad := _first_nonfinite(Q, V, checked, k + 1)) is not None:  # the plant failed on a NaN state
                raise _state_error(bad, dt) from None
            raise SimulationError(f"step {k} (t = {t:.6g} s): {exc}", **{**exc.data(), "t": float(t)}) from None
        if fields:
            for name, value in zip(fields, plant.extra()):
                extra[name].append(value)
        if k - checked >= _CHECK_BLOCK:
            if (bad := _first_nonfinite(Q, V, checked, k + 1)) is not None:
                raise _state_error(bad, dt)
            checked = k + 1
        if progress is not None and k < N and ((k + 1) % stride == 0 or k + 1 == N):
            progress(k + 1, N)
    if (bad := _first_nonfinite(Q, V, checked, N + 1)) is not None:
        raise _state_error(bad, dt)
    JV = plant.constraint_velocity_many(Q, V)
    extra = {name: np.array(values) for name, values in extra.items()}
    return SimulationLog(T, Q, V, TAU, LAM, JV, time.perf_counter() - start, ACC, extra, plant.name)
