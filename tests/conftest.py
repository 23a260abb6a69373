"""Shared helpers for the test suite."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import nonholo_pin as nh

N_SAMPLES = 50


@pytest.fixture(scope="session", params=["planar", "xyyaw"])
def diffdrive(request):
    return nh.load_robot("diffdrive", root=request.param)


def rel_err(a, b) -> float:
    """||a - b|| / max(||b||, 1) in the Frobenius norm."""
    a, b = np.asarray(a), np.asarray(b)
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1.0))


def advance(robot, q, dq):
    """q (+) dq on the robot's configuration space (Lie group for a planar root)."""
    return pin.integrate(robot.model, q, dq)
