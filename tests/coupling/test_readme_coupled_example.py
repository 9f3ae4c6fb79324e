"""The coupled example of README.md runs as written and ends in static equilibrium."""

import re
from pathlib import Path

import numpy as np
import pytest


def test_readme_coupled_example():
    """At rest the rubber carries the clump's weight M g through its surface contacts, and the
    nodal reactions are exactly the opposite of the forces on the clump."""
    text = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    code = re.findall(r"```python\n(.*?)```", text, re.S)[2]
    ns: dict = {}
    exec(compile(code, "README.md", "exec"), ns)
    model, state, contacts = ns["model"], ns["state"], ns["contacts"]
    weight = model.dem.body_mass[0] * 9.81
    assert contacts["force"].shape[0] >= 2                      # the cylinder lies on several spheres
    assert contacts["force"].sum(axis=0)[2] == pytest.approx(weight, rel=0.02)
    np.testing.assert_allclose(state.coupling.node_force.sum(axis=0), -contacts["force"].sum(axis=0),
                               rtol=1e-12, atol=1e-12 * weight)
    assert np.linalg.norm(state.dem.body_velocity[0]) < 0.01
