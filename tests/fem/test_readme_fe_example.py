"""The finite element example of README.md runs as written and gives the Mooney-Rivlin answer."""

import re
from pathlib import Path

import numpy as np
import pytest


def test_readme_fe_example():
    """Uniaxial Cauchy stress of the pulled bar against the incompressible closed form
    sigma = 2 (lambda^2 - 1/lambda)(C10 + C01/lambda) (verification.md 5.1); K/mu = 100 lowers
    it by about 0.5 % and the pull is slightly dynamic, hence 2 %."""
    text = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    code = re.findall(r"```python\n(.*?)```", text, re.S)[1]
    ns: dict = {}
    exec(compile(code, "README.md", "exec"), ns)
    model, state, sigma = ns["model"], ns["state"], ns["sigma"]
    x1 = model.mesh.node_sets["x1"]
    lam = float(state.x[x1, 0].mean()) / 0.04
    c10, c01 = 0.5e6, 0.1e6
    expected = 2.0 * (lam**2 - 1.0 / lam) * (c10 + c01 / lam)
    assert lam > 1.05
    assert float(sigma[:, 0, 0].mean()) == pytest.approx(expected, rel=0.02)
    assert abs(state.energies()["balance_error"]) < 1e-3
    assert np.all(np.isfinite(state.x))
