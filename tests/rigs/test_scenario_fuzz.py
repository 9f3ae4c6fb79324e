"""Malformed and out-of-range scenario files give one clear InputError, never a traceback or a hang.

Reference: issue "Long runs are safe" §2: "A property-based test (hypothesis) feeds malformed and
out-of-range scenario files and asserts that each gives such an error [naming the key, the value
and what is allowed; exit status 2 without a traceback] and never a traceback or a hang."

Each example starts from the built-in scenario and replaces one to three values (of a known key
or of a made-up one, in a table or at the top level) by arbitrary TOML values: integers of any
size, floats including nan and inf, strings, booleans, dates, arrays, tables; or it is raw bytes.
The file then goes through the same path as ``rutlab check``: ``load_scenario`` then
``preflight``.  Either the scenario is accepted, or an InputError names a key of the file (or the
file itself); any other exception fails the test.  Hypothesis's deadline catches a hang.
"""

import datetime
import subprocess
import sys
import tomllib

import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rutlab.core.errors import InputError
from rutlab.rigs.soil_bin.preflight import preflight
from rutlab.rigs.scenario import DEFAULT_SCENARIO, Scenario, load_scenario

BASE = tomllib.loads(DEFAULT_SCENARIO.read_text())
TABLES = {name: list(field.annotation.model_fields) for name, field in Scenario.model_fields.items()}

toml_scalars = st.one_of(
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1e-300, 1e300, -0.0, 0.5, 1.0, 2.0, 1e9]),
    st.floats(min_value=-1.0, max_value=10.0),                  # near the ranges: the cross-checks
    st.integers(min_value=-10, max_value=10000),
    st.text(max_size=20),
    st.booleans(),
    st.dates(min_value=datetime.date(1900, 1, 1)),
)
toml_values = st.one_of(toml_scalars, st.lists(toml_scalars, max_size=3),
                        st.dictionaries(st.text(min_size=1, max_size=5), toml_scalars, max_size=2))
keys = st.one_of(
    st.sampled_from([(t, k) for t, ks in TABLES.items() for k in ks]),           # a known key
    st.tuples(st.sampled_from(list(TABLES)), st.text(min_size=1, max_size=8)),    # unknown key in a table
    st.tuples(st.just(None), st.sampled_from(list(TABLES) + ["extra"])),          # a table replaced
)


@st.composite
def scenario_files(draw) -> bytes:
    if draw(st.integers(0, 9)) == 0:
        return draw(st.binary(max_size=200))
    data = {t: dict(v) for t, v in BASE.items()}
    for table, key in draw(st.lists(keys, min_size=1, max_size=3)):
        value = draw(toml_values)
        if table is None or not isinstance(data.get(table, {}), dict):
            data[key if table is None else table] = value
        else:
            data.setdefault(table, {})[key] = value
    return tomli_w.dumps(data).encode()


def _check(path):
    """True if accepted; the InputError's field if refused."""
    try:
        preflight(load_scenario(path))
        return True
    except InputError as exc:
        return exc


@settings(max_examples=150, deadline=5000, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                  HealthCheck.too_slow])
@given(content=scenario_files())
def test_any_file_is_accepted_or_refused_with_the_key_named(tmp_path, content):
    path = tmp_path / "scenario.toml"
    path.write_bytes(content)
    result = _check(path)
    if result is True:
        return
    assert result.field and result.allowed, result
    try:
        top = set(tomllib.loads(content.decode()))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError):
        top = set()                     # not TOML: the error must name the file
    assert result.field.split(".")[0] in {*TABLES, *top, "scenario"}, result.field
    assert str(result).startswith(f"{result.field} = "), str(result)


BAD = {
    "nan": (b"[gravel]\nyoung = nan\n", "gravel.young"),
    "inf travel": (b"[test]\ntravel = inf\n", "test.travel"),
    "negative radius": (b"[gravel]\nradius_min = -0.005\n", "gravel.radius_min"),
    "text for a number": (b"[tire]\nelements = \"many\"\n", "tire.elements"),
    "unstable dt": (b"[run]\ndt = 1e-3\n", "run.dt"),
    "path in the name": (b"[run]\nname = \"../../etc\"\n", "run.name"),
    "missing bed file": (b"[bed]\nfile = \"no-such-bed.h5\"\n", "bed.file"),
    "not TOML": (b"[run\nname = 1", "scenario"),
    "binary": (bytes(range(256)), "scenario"),
}


def test_the_cli_exits_2_with_one_line_and_no_traceback(tmp_path):
    """``rutlab check`` on typical bad files (one subprocess, many files): status 2, the key in
    the message, no traceback."""
    script = ("import sys\nfrom rutlab.cli.main import main\nfor f in sys.argv[1:]:\n"
              "    print('STATUS', main(['check', f]), flush=True)\n")
    files = []
    for i, (content, _) in enumerate(BAD.values()):
        f = tmp_path / f"bad{i}.toml"
        f.write_bytes(content)
        files.append(str(f))
    out = subprocess.run([sys.executable, "-c", script, *files], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["STATUS", "2"] * len(BAD)
    assert "Traceback" not in out.stderr
    errors = [line for line in out.stderr.splitlines() if line.startswith("rutlab: error: ")]
    assert len(errors) == len(BAD)
    for line, (_, key) in zip(errors, BAD.values()):
        assert line.startswith(f"rutlab: error: {key}"), line
