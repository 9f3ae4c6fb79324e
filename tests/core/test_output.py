"""JSON output of summaries (``rutlab.core.output``): JSON has no NaN or inf."""

import json
import math

import pytest

from rutlab.core.output import finite_or_null, write_json_atomic


def test_non_finite_values_are_written_as_null(tmp_path):
    """A bound that does not exist (the Rayleigh step of a linear-law gravel is inf) is written
    as null instead of failing the summary at the end of a run; finite values are unchanged."""
    summary = {"time_step_limits_s": {"rayleigh": math.inf, "collision": 2.7e-4}, "rows": [1.0, math.nan, -math.inf],
               "name": "run", "n": 3}
    path = tmp_path / "summary.json"
    with pytest.raises(ValueError):
        write_json_atomic(path, summary)
    write_json_atomic(path, finite_or_null(summary))
    assert json.loads(path.read_text()) == {"time_step_limits_s": {"rayleigh": None, "collision": 2.7e-4},
                                            "rows": [1.0, None, None], "name": "run", "n": 3}
