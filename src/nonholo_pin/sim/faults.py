"""Faults between the plant and the law (a slower digital controller, noisy sensors) and the one check of every fault
option. See docs/simulation.md ("Faults").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SimulationError
from ..model.perturb import check_com_shift, check_mass_scale

__all__ = ["Faults", "SampledController", "SensorNoise", "check_control_rate", "check_sensor_noise", "check_payload",
           "check_faults"]

#: Relative tolerance of "rate_hz divides 1/dt" (a whole number of plant steps per sample).
_DIVIDES_TOL = 1e-9


@dataclass(frozen=True)
class Faults:
    """What stands between the plant and the law (docs/simulation.md, "Faults"); the default is none.

    Parameters
    ----------
    plant_mass_scale : float
        The plant's masses and inertias times this (the controller keeps the nominal model).
    plant_com_shift : (float, float)
        The plant's chassis centre of mass moved by (dx, dy), m.
    control_rate_hz : float, optional
        The law sampled at this rate (zero-order hold) while the plant steps at 1/dt; default 1/dt.
    sensor_noise : (float, float, float)
        Standard deviations of Gaussian noise on the measured position (m), heading (rad) and velocities (m/s,
        rad/s), drawn from ``seed``.
    seed : int
    plant_payload : tuple, optional
        (LINK, KG) or (LINK, KG, X, Y, Z): a point mass of KG kg added to the plant's URDF at (X, Y, Z) m in LINK's
        frame (default at its origin); the controller keeps the nominal model.
    """

    plant_mass_scale: float = 1.0
    plant_com_shift: tuple = (0.0, 0.0)
    control_rate_hz: float | None = None
    sensor_noise: tuple = (0.0, 0.0, 0.0)
    seed: int = 0
    plant_payload: tuple | None = None


def check_control_rate(rate_hz: float | None, dt: float) -> int:
    """Plant steps per control sample, N = 1 / (rate_hz dt) (1 for None).

    Raises
    ------
    SimulationError
        A rate that is not a positive number, above the plant's 1/dt, or that does not divide 1/dt
        (the message names the nearest rates that do).
    """
    if rate_hz is None:
        return 1
    try:
        rate = float(rate_hz)
    except (TypeError, ValueError):
        raise SimulationError(f"control rate must be a number of Hz, got {rate_hz!r}", option="control_rate_hz",
                              value=rate_hz) from None
    if not (math.isfinite(rate) and rate > 0):
        raise SimulationError(f"control rate must be a positive number of Hz, got {rate}", option="control_rate_hz",
                              value=rate)
    plant_hz = 1.0 / dt
    ratio = plant_hz / rate
    if ratio < 1.0 - _DIVIDES_TOL:
        raise SimulationError(f"control rate {rate:g} Hz is above the plant's step rate 1/dt = {plant_hz:g} Hz; give "
                              f"at most {plant_hz:g} Hz or a smaller dt", option="control_rate_hz", value=rate)
    n = round(ratio)
    if abs(ratio - n) > _DIVIDES_TOL * ratio:
        near = sorted({plant_hz / max(1, math.floor(ratio)), plant_hz / math.ceil(ratio)}, reverse=True)
        raise SimulationError(
            f"control rate {rate:g} Hz does not divide the plant's step rate 1/dt = {plant_hz:g} Hz ({ratio:.6g} steps "
            f"per sample); the nearest rates that do: {', '.join(f'{r:g}' for r in near)} Hz",
            option="control_rate_hz", value=rate)
    return int(n)


def check_sensor_noise(levels) -> tuple[float, float, float]:
    """(sp m, sh rad, sv) as floats; refuses anything but three finite numbers >= 0 (SimulationError)."""
    try:
        lv = tuple(float(x) for x in levels)
    except (TypeError, ValueError):
        raise SimulationError(f"sensor noise must be three numbers SP,SH,SV, got {levels!r}", option="sensor_noise",
                              value=levels) from None
    if len(lv) != 3 or not all(math.isfinite(x) for x in lv):
        raise SimulationError(f"sensor noise must be three finite numbers SP,SH,SV (m, rad, velocity units), got "
                              f"{levels!r}", option="sensor_noise", value=levels)
    if any(x < 0 for x in lv):
        raise SimulationError(f"sensor noise levels are standard deviations and cannot be negative, got {list(lv)}",
                              option="sensor_noise", value=list(lv))
    return lv


def check_payload(payload) -> dict | None:
    """{"link", "mass_kg", "xyz_m"} of a payload (LINK, KG[, X, Y, Z]), or None for None.

    Raises
    ------
    SimulationError
        Not a link name and 1 or 4 numbers, a mass that is not finite and > 0, a point that is not finite. (That the
        link exists is checked on the URDF: :func:`nonholo_pin.model.perturb.payload_urdf`.)
    """
    if payload is None:
        return None
    items = list(payload)
    if len(items) not in (2, 5) or not isinstance(items[0], str) or not items[0]:
        raise SimulationError(f"a payload is LINK,KG or LINK,KG,X,Y,Z, got {payload!r}", option="plant_payload",
                              value=payload)
    try:
        nums = [float(x) for x in items[1:]]
    except (TypeError, ValueError):
        raise SimulationError(f"a payload is LINK,KG[,X,Y,Z] with numbers after the link, got {payload!r}",
                              option="plant_payload", value=payload) from None
    if not (math.isfinite(nums[0]) and nums[0] > 0):
        raise SimulationError(f"a payload's mass must be a positive number of kg, got {nums[0]}",
                              option="plant_payload", value=payload)
    if not all(math.isfinite(x) for x in nums[1:]):
        raise SimulationError(f"a payload's point X,Y,Z must be finite (m), got {nums[1:]}", option="plant_payload",
                              value=payload)
    return {"link": items[0], "mass_kg": nums[0], "xyz_m": nums[1:] or [0.0, 0.0, 0.0]}


def check_faults(mass_scale: float = 1.0, com_shift=(0.0, 0.0), control_rate_hz: float | None = None,
                 sensor_noise=(0.0, 0.0, 0.0), dt: float = 1e-3, sampling: str = "zoh", seed: int = 0,
                 payload=None) -> dict:
    """Every fault option checked and normalised, before anything is built.

    Returns
    -------
    dict
        ``plant_mass_scale``, ``plant_com_shift_m`` (list), ``control_rate_hz`` (float or None),
        ``control_period_steps``, ``sensor_noise`` (list), ``seed``, ``plant_payload`` (:func:`check_payload`):
        the summary's record.

    Raises
    ------
    SimulationError
        A bad value (see the ``check_*`` functions), a control rate with ``sampling="stage"`` (a
        sampled law cannot also be evaluated at every RK4 stage), or a seed that is not a whole
        number >= 0.
    """
    s = check_mass_scale(mass_scale)
    d = check_com_shift(com_shift)
    n = check_control_rate(control_rate_hz, dt)
    if control_rate_hz is not None and sampling != "zoh":
        raise SimulationError(f"a control rate samples the law with a zero-order hold; it cannot be combined with "
                              f"sampling={sampling!r}", option="control_rate_hz", value=control_rate_hz)
    lv = check_sensor_noise(sensor_noise)
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise SimulationError(f"seed must be a whole number >= 0, got {seed!r}", option="seed", value=seed)
    return {"plant_mass_scale": s, "plant_com_shift_m": list(d),
            "control_rate_hz": None if control_rate_hz is None else float(control_rate_hz),
            "control_period_steps": n, "sensor_noise": list(lv), "seed": int(seed),
            "plant_payload": check_payload(payload)}


class SampledController:
    """The law ``step_fn(t, q, v) -> ControlOutput`` sampled at ``rate_hz`` with a zero-order hold.

    Parameters
    ----------
    step_fn : callable
        ``(t, q, v) -> ControlOutput`` (a controller's ``step``).
    rate_hz : float or None
        Control rate, Hz; None: every plant step (the law at 1/dt).
    dt : float
        The plant's step, s.

    Attributes
    ----------
    period_steps : int
        N: plant steps per sample.
    samples : int
        How many times the law has run.

    Raises
    ------
    SimulationError
        As :func:`check_control_rate`.
    """

    def __init__(self, step_fn, rate_hz: float | None, dt: float):
        self.step_fn = step_fn
        self.dt = float(dt)
        self.period_steps = check_control_rate(rate_hz, dt)
        self.rate_hz = None if rate_hz is None else float(rate_hz)
        self.samples = 0
        self._held = None
        self._next_k = 0

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray):
        """The law's output at the last sample instant <= t (it runs when t is one)."""
        k = int(round(t / self.dt))
        if self._held is None or k >= self._next_k:
            self._held = self.step_fn(t, q, v)
            self._next_k = k + self.period_steps
            self.samples += 1
        return self._held


class SensorNoise:
    """Seeded Gaussian noise on the measured state (module docstring).

    Parameters
    ----------
    robot : Robot
        Gives the root coordinates and nv.
    levels : (float, float, float)
        Standard deviations (sp m, sh rad, sv m/s or rad/s).
    seed : int

    Raises
    ------
    SimulationError
        As :func:`check_sensor_noise`.
    """

    def __init__(self, robot, levels=(0.0, 0.0, 0.0), seed: int = 0):
        self.levels = check_sensor_noise(levels)
        self.seed = int(seed)
        self.active = any(self.levels)
        self._root = robot.root_coordinates
        self._nv = robot.nv
        self._rng = np.random.default_rng(self.seed)

    def measure(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) as the controller measures them: the noisy copies (or the arguments when noiseless)."""
        if not self.active:
            return q, v
        sp, sh, sv = self.levels
        d = self._rng.standard_normal(3 + self._nv)
        x, y, th, _, _ = self._root.pose(q)
        qn = np.array(q, dtype=float)
        self._root.set_pose(qn, x + sp * d[0], y + sp * d[1], th + sh * d[2])
        return qn, v + sv * d[3:]
