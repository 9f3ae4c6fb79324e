"""Fixtures shared by the rig tests."""

import pytest
from small_case import CASE

from rutlab.rigs.scenario import scenario_from_dict
from rutlab.rigs.soil_bin.run import run_scenario


@pytest.fixture(scope="session")
def small_case_run(tmp_path_factory):
    """The small case (:mod:`small_case`) run once per worker: (scenario, summary, run
    directory); the run directory's ``bed.h5`` is the bed the slip-trend sweep reuses."""
    out = tmp_path_factory.mktemp("run")
    scenario = scenario_from_dict(CASE)
    return scenario, run_scenario(scenario, out), out
