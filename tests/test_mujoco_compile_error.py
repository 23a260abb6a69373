"""MuJoCo's compile error as the library words it: MuJoCo's own text kept whole but for its final period."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

from nonholo_pin.sim.mujoco_model import _compile_error


def test_only_the_final_period_of_mujocos_message_is_dropped():
    """A message that ends in letters or digits that are not a period (an axis named X, a joint id) keeps them all;
    one or more trailing periods become the single period the library's sentence ends with."""
    src = SimpleNamespace(path=Path("robot.urdf"))
    for text, kept in (("Error: inertia not positive about axis X", "Error: inertia not positive about axis X"),
                       ("Error: limits must be given for joint XX.", "Error: limits must be given for joint XX"),
                       ("Error: mesh BOX...", "Error: mesh BOX")):
        err = _compile_error(src, ValueError(text))
        assert str(err) == (f"MuJoCo cannot compile robot.urdf: {kept}. Fix the URDF, or use the KKT plant "
                            "(--plant kkt)"), text
