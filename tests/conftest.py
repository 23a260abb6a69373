"""Shared helpers for the test suite."""

from __future__ import annotations

import os

import numpy as np
import pinocchio as pin
import pytest

import nonholo_pin as nh

N_SAMPLES = 50

# CI sets NONHOLO_PIN_REQUIRE_COMPILED=1 (.ci/run): there a missing compiled step fails instead of skipping, so a
# broken build cannot hide behind the Python fallback
REQUIRE_COMPILED = os.environ.get("NONHOLO_PIN_REQUIRE_COMPILED") == "1"


def needs_compiled(unavailable_reason):
    """Skip mark for tests of a compiled step (``unavailable_reason``: its module's), unless REQUIRE_COMPILED."""
    reason = unavailable_reason()
    return pytest.mark.skipif(reason is not None and not REQUIRE_COMPILED, reason=f"{reason}")


def check_installed_where_required(unavailable_reason):
    """The compiled step is usable where REQUIRE_COMPILED says it must be; elsewhere the test skips."""
    if not REQUIRE_COMPILED:
        pytest.skip("NONHOLO_PIN_REQUIRE_COMPILED is not 1: the Python step is an accepted install")
    assert unavailable_reason() is None, unavailable_reason()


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
