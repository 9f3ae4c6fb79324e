"""``rutlab report``: one self-contained HTML page of a run, a comparison or a sweep
(rigs/soil_bin/report.py, rigs/soil_bin/rut_animation.py).

Reference: issue 19 §3: "the page is valid HTML, holds every figure, opens in a headless browser
without errors (where one is installable on the test machine; skip cleanly otherwise), and the
report of a tiny run is checked for its numbers against summary.json".  Expected values are
exact: every number the page takes from a summary.json carries its dotted key and its JSON value
(``data-key``, ``data-value``), which must equal that summary's value, and its text must be
:func:`format_value` of it.

The case is the tiny one of test_sweep.py and test_run_safety.py (about 1,100 particles, a
500-element tire, a 10-ms protocol), with a ParaView frame every ms for the animation.  One
module fixture makes a real sweep directory of slip = 0.1 and 0.3: it plans the sweep, prepares
the shared bed and runs both combinations in this process, then lets ``run_sweep`` gather
sweep.csv and its plots (every run is finished, so no Dask cluster starts).  Measured: about
100 s for the fixture on one thread of a busy 2-core machine, 2-7 s per report.
"""

import base64
import html
import io
import json
import shutil
import subprocess
from html.parser import HTMLParser

import pytest
from PIL import Image

from rutlab.cli.main import main
from rutlab.core.errors import InputError
from rutlab.rigs.scenario import scenario_from_dict
from rutlab.rigs.soil_bin.bed import prepare_bed, save_bed
from rutlab.rigs.soil_bin.report import (
    REPORT_HISTORIES,
    format_value,
    load_run,
    lookup,
    write_report,
)
from rutlab.rigs.soil_bin.run import run_scenario
from rutlab.rigs.soil_bin.sweep import parse_param, plan, run_sweep
from rutlab.rigs.soil_bin.tire_test import steady_statistics

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("report")]

CASE = {
    "run": {"name": "tiny", "output_interval": 5e-4, "vtk_interval": 1e-3, "checkpoint_interval": 5e-3,
            "progress": False, "threads": 1},
    "gravel": {"radius_min": 0.014, "radius_max": 0.016, "sphere": 0.5, "cylinder": 0.0, "cone": 0.0, "cube": 0.5},
    "bin": {"length": 0.62, "width": 0.44},
    "bed": {"height": 0.1, "rest_energy": 1e-3, "deposition_friction": 0.1},
    "tire": {"elements": 500, "mass_scaling_time_step": 5.5e-6},
    "test": {"inflation_time": 0.004, "load_start": 0.004, "load_end": 0.005, "drive_start": 0.005,
             "drive_end": 0.006, "duration": 0.01, "steady_window": 0.002, "end_clearance": 0.0,
             "vertical_damping": 3000.0},
}
RUN_SECTIONS = ["runs", "steady", "steadiness", "histories", "rut", "numerics", "run", "scenario"]
MAGIC = {"image/png": b"\x89PNG\r\n\x1a\n", "image/gif": b"GIF89a"}
BROWSERS = ("chromium-headless-shell", "chromium", "chromium-browser", "google-chrome", "chrome-headless-shell")


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """A sweep directory of slip = 0.1, 0.3 (sweep.csv, plots/, two finished run directories)."""
    out = tmp_path_factory.mktemp("report") / "sweep"
    scenario = scenario_from_dict(CASE)
    params = [parse_param("slip=0.1,0.3")]
    combos = plan(scenario, params, out)
    out.mkdir()
    save_bed(combos[0].bed, prepare_bed(combos[0].scenario))
    for c in combos:
        run_scenario(c.scenario, c.run_dir)
    result = run_sweep(scenario, params, out)
    assert (result["finished"], result["skipped"]) == (2, 2)
    assert all((out / "plots" / f"{stem}_slip.png").is_file() for stem in ("dp", "torque", "sinkage"))
    return out, [c.run_dir for c in combos]


class Page(HTMLParser):
    """A strict reading of a page: the doctype, balanced tags, unique ids; the sections, the
    images and the cells that carry summary.json values."""

    VOID = frozenset({"meta", "img", "br", "hr", "link", "input", "source", "wbr"})

    def __init__(self, text):
        super().__init__(convert_charrefs=True)
        self.doctype, self.stack, self.ids, self.sections, self.images, self.cells = None, [], [], [], [], []
        self._cell = None
        self.feed(text)
        self.close()
        assert self.doctype == "DOCTYPE html" and self.stack == []
        assert len(self.ids) == len(set(self.ids))

    def handle_decl(self, decl):
        assert self.doctype is None and not self.stack
        self.doctype = decl

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag not in self.VOID:
            self.stack.append(tag)
        if "id" in a:
            self.ids.append(a["id"])
        if tag == "section":
            self.sections.append(a["id"])
        elif tag == "img":
            self.images.append((self.sections[-1], a["src"], a["alt"]))
        elif tag == "td" and "data-key" in a:
            self._cell = [int(a["data-run"]), a["data-key"], a.get("data-value"), ""]

    def handle_startendtag(self, tag, attrs):
        assert tag in self.VOID, tag
        self.handle_starttag(tag, attrs)

    def handle_endtag(self, tag):
        assert tag not in self.VOID and self.stack and self.stack[-1] == tag, (tag, self.stack[-3:])
        self.stack.pop()
        if tag == "td" and self._cell is not None:
            self.cells.append(tuple(self._cell))
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[3] += data

    def decoded(self):
        """(section, mime, bytes) of every image, each a data: URL whose bytes start as its type says."""
        out = []
        for section, src, _ in self.images:
            head, _, data = src.partition(",")
            mime = head.removeprefix("data:").removesuffix(";base64")
            raw = base64.b64decode(data, validate=True)
            assert raw.startswith(MAGIC[mime]), (section, mime)
            out.append((section, mime, raw))
        return out


def _page(path):
    return Page(path.read_text(encoding="utf-8"))


def _summary(run_dir):
    return json.loads((run_dir / "summary.json").read_text())


def _check_numbers(page, summaries):
    """Every summary value on the page equals its summary.json value, exactly."""
    assert page.cells
    for run, key, value, text in page.cells:
        expected = lookup(summaries[run], key)
        assert text == format_value(expected), (run, key)
        if value is not None:
            assert json.loads(value) == expected, (run, key)


def test_run_report_is_valid_html_with_every_figure_and_summary_numbers(sweep):
    _, (run, _) = sweep
    result = write_report([run])
    assert result == {"report": str(run / "report.html"), "runs": 1, "figures": 9, "sweep": False}
    page = _page(run / "report.html")
    assert page.sections == RUN_SECTIONS
    images = page.decoded()
    # every history plot, the rut map and the animation
    assert [s for s, _, _ in images] == ["histories"] * len(REPORT_HISTORIES) + ["rut", "rut"]
    assert [m for _, m, _ in images] == ["image/png"] * (len(REPORT_HISTORIES) + 1) + ["image/gif"]
    gif = Image.open(io.BytesIO(images[-1][2]))
    assert gif.n_frames == 11 and gif.info["loop"] == 0          # frames at 0, 1, ..., 10 ms
    summary = _summary(run)
    _check_numbers(page, [summary])
    keys = {k for _, k, _, _ in page.cells}
    for q in ("vertical_force_N", "tractive_force_N", "torque_Nm", "sinkage_m", "deflection_m"):
        assert {f"steady.{q}.mean", f"steady.{q}.std"} <= keys
        # the mean's interval is shown where it is known (this tiny window has too few samples: n/a)
        assert (f"steady.{q}.ci95" in keys) == (summary["steady"][q]["ci95"] is not None)
    for c in summary["steadiness"]["criteria"]:
        assert {f"steadiness.criteria.{c}.ok", f"steadiness.criteria.{c}.value"} <= keys
    assert {"steadiness.steady", "steady.window_s.0", "steady.window_s.1", "dt_s", "fe_substeps",
            "time_step_limits_s.coupled_max_stable", "mass_scaling.added_mass", "wall_s", "rutlab_version",
            "threads", "coupling_scheme"} <= keys
    text = (run / "report.html").read_text()
    assert (run / "scenario.toml").read_text().split("\n")[0] in text
    assert all(w.split(":")[0] in text for w in summary["warnings"])


def test_comparison_overlays_the_histories_and_tabulates_each_run(sweep, tmp_path):
    _, runs = sweep
    out = tmp_path / "compare.html"
    assert write_report(runs, out)["figures"] == len(REPORT_HISTORIES) + 2
    page = _page(out)
    assert page.sections == RUN_SECTIONS
    assert [s for s, _, _ in page.decoded()] == ["histories"] * len(REPORT_HISTORIES) + ["rut", "rut"]
    _check_numbers(page, [_summary(r) for r in runs])
    means = {(run, key) for run, key, _, _ in page.cells if key.endswith(".mean")}
    assert {(0, "steady.tractive_force_N.mean"), (1, "steady.tractive_force_N.mean")} <= means
    text = out.read_text()
    assert "test.slip" in text and "animation of each run is in that run&#39;s own report" in text


def test_sweep_report_has_the_slip_curves_and_sweep_csv(sweep):
    sweep_dir, runs = sweep
    assert write_report([sweep_dir])["sweep"]
    page = _page(sweep_dir / "report.html")
    assert page.sections == ["runs", "sweep", *RUN_SECTIONS[1:]]
    sections = [s for s, _, _ in page.decoded()]
    assert sections.count("sweep") == 3 and sections.count("histories") == len(REPORT_HISTORIES)
    alts = [alt for s, _, alt in page.images if s == "sweep"]
    assert [a.split("(")[-1] for a in alts] == ["dp_slip.png)", "torque_slip.png)", "sinkage_slip.png)"]
    _check_numbers(page, [_summary(r) for r in runs])


def test_a_run_without_frames_says_so(sweep, tmp_path):
    _, (run, _) = sweep
    bare = tmp_path / "bare"
    shutil.copytree(run, bare, ignore=shutil.ignore_patterns("vtk", "report.html", "*.h5"))
    write_report([bare])
    page = _page(bare / "report.html")
    assert [m for s, m, _ in page.decoded() if s == "rut"] == ["image/png"]      # the run's own map
    text = (bare / "report.html").read_text()
    assert "No side view animation" in text and "plots/displacement_map.png of the run" in text


def test_an_unfinished_run_is_reported_as_not_a_result(sweep, tmp_path):
    """A failed run (no summary.json; status.json and diagnostic.json as the run loop writes
    them): the page says how far it got, why it ended and the diagnosis, and its steady table is
    steady_statistics of the partial history (the provisional summary's numbers, exactly)."""
    _, (run, _) = sweep
    failed = tmp_path / "failed"
    shutil.copytree(run, failed, ignore=shutil.ignore_patterns("report.html", "summary.json"))
    rows = (failed / "history.csv").read_text().splitlines()
    (failed / "history.csv").write_text("\n".join(rows[: len(rows) * 3 // 4]) + "\n")     # it stopped early
    reason = "coupling overlap: sphere 7 (clump 2) is 0.81 of its radius deep in segment 3"
    (failed / "status.json").write_text(json.dumps({"status": "failed", "reason": reason, "time_s": 0.0071}))
    (failed / "diagnostic.json").write_text(json.dumps({"summary": reason, "what": "overlap", "value": 0.81,
                                                        "bound": 0.8, "hint": "raise the modulus"}))
    write_report([failed])
    page = _page(failed / "report.html")
    assert page.sections == RUN_SECTIONS
    record = load_run(failed)
    provisional = record.summary
    assert provisional["provisional"] and provisional["steadiness"]["steady"] is False
    assert provisional["ended"].startswith(f"failed, history to t = {record.history['time_s'][-1]:.4g} s")
    assert provisional["surface_height_m"] == _summary(run)["surface_height_m"]   # from the run's bed.h5
    expected = steady_statistics(record.scenario, {k: list(v) for k, v in record.history.items()})
    assert provisional["steady"] == expected and expected["window_s"][1] == record.history["time_s"][-1]
    _check_numbers(page, [provisional])
    text = html.unescape((failed / "report.html").read_text())
    assert "unfinished run (no summary.json)" in text and "not a result" in text and reason in text
    assert "failed: hint: raise the modulus" in text and "failed: bound: 0.8" in text


@pytest.mark.parametrize("make, what", [
    (lambda d: d / "missing", "there is no such directory"),
    (lambda d: d, "scenario.toml is missing"),
    (lambda d: (d / "scenario.toml").write_text("") or d, "history.csv is missing"),
])
def test_bad_input_names_the_path_and_what_was_expected(tmp_path, make, what):
    path = make(tmp_path)
    with pytest.raises(InputError) as err:
        write_report([path])
    assert err.value.field == "RUN_DIR" and err.value.value == str(path) and what in str(err.value)


def test_cli_writes_the_page_and_refuses_bad_input(sweep, tmp_path, capsys):
    sweep_dir, (run, _) = sweep
    out = tmp_path / "page.html"
    assert main(["report", str(run), "--out", str(out), "--max-frames", "3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["report"] == str(out)
    gif = [raw for _, m, raw in _page(out).decoded() if m == "image/gif"]
    assert Image.open(io.BytesIO(gif[0])).n_frames == 3
    assert main(["report", str(tmp_path / "nowhere")]) == 2
    assert main(["report", str(sweep_dir), str(run)]) == 2
    err = capsys.readouterr().err
    assert str(tmp_path / "nowhere") in err and "run directories, or one sweep directory on its own" in err
    assert "Traceback" not in err


CHECK = """<script>
window.__errors = [];
window.addEventListener("error", e => window.__errors.push(String(e.message || (e.target && e.target.tagName))), true);
window.addEventListener("load", () => {
  const imgs = [...document.images];
  document.body.setAttribute("data-check", JSON.stringify({images: imgs.length,
    decoded: imgs.filter(i => i.complete && i.naturalWidth > 0).length, errors: window.__errors}));
});
</script>
"""


@pytest.fixture(scope="module")
def browser():
    """A headless Chromium's executable; the test is skipped without one, before the sweep is made
    (a fixture of the sweep's scope, asked for first)."""
    found = next((p for p in map(shutil.which, BROWSERS) if p), None)
    if found is None:
        pytest.skip(f"no headless browser installed (looked for {', '.join(BROWSERS)})")
    return found


def test_page_opens_in_a_headless_browser_without_errors(browser, sweep, tmp_path):
    """Chromium (headless) loads the page, decodes every image and reports no error; the page
    itself has no script, so the check is added to a copy of it."""
    _, (run, _) = sweep
    write_report([run], tmp_path / "page.html")
    page = (tmp_path / "page.html").read_text().replace("<head>", "<head>\n" + CHECK, 1)
    (tmp_path / "checked.html").write_text(page)
    r = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=20000",
                        "--dump-dom", (tmp_path / "checked.html").as_uri()], capture_output=True, text=True,
                       timeout=120, check=False)
    assert r.returncode == 0, r.stderr[-2000:]
    body = next(a for tag, a in _tags(r.stdout) if tag == "body")
    check = json.loads(body["data-check"])
    assert check == {"images": len(REPORT_HISTORIES) + 2, "decoded": len(REPORT_HISTORIES) + 2, "errors": []}


def _tags(html):
    out = []

    class Tags(HTMLParser):
        def handle_starttag(self, tag, attrs):
            out.append((tag, dict(attrs)))

    Tags().feed(html)
    return out
