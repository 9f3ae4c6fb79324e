"""``rutlab`` command line: a thin layer over the scripting API.

    rutlab bench dem [--problem settle|clumps] [--n N] [--steps S] [--threads T] [--data FILE] [--layers L]
                     [--peers DIR] [--json]
    rutlab bench fem [--elements N] [--steps S] [--threads T] [--json]
    rutlab bench soil-bin [SCENARIO] [--steps S] [--threads T] [--workdir DIR] [--from RUN_DIR] [--json]
    rutlab bench coupled [--elements N] [--steps S] [--threads T] [--length L] [--width W]
                         [--layers K] [--press-depth D] [--json]
    rutlab repose [--shape S] [--seeds 0,1,2] [--diameter-ratio R] [--lift-speed V]
                  [--friction MU] [--rolling-friction MUR] [--max-time T] [--out DIR] [--json]
    rutlab triaxial [--shape S] [--confinements 25e3,50e3,100e3] [--seeds 0,1,2] [--friction MU]
                    [--rolling-friction MUR] [--strain-rate R | --inertial-number I] [--out DIR] [--json]
    rutlab calibrate --target-peak-angle DEG[,DEG,DEG] [--target-repose-angle DEG] [--shape S]
                     [--tolerance DEG] [--max-evaluations N] [--fast] [--out DIR] [--json]
    rutlab shear [--shape S] [--normal-stresses 25e3,50e3,100e3] [--seeds 0] [--diameter-ratio R]
                 [--displacement-ratio U] [--inertial-number I] [--friction MU] [--out DIR] [--json]

    rutlab run [SCENARIO.toml] [--out DIR] [--stop-at T] [--overwrite]   the soil-bin tire test
    rutlab resume RUN_DIR [--stop-at T]                    continue a stopped or killed run
    rutlab sweep [SCENARIO.toml] --param KEY=v1,v2,... [--param ...] [--out DIR] [--workers N]
                 [--threads T] [--scheduler ADDRESS] [--retry-failed] [--one-at-a-time]   one run per combination, on Dask
    rutlab check [SCENARIO.toml]                           validate a scenario, print warnings and estimates
    rutlab report RUN_DIR [RUN_DIR ...] [--out FILE]       one HTML page of a run, a comparison or a sweep

Exit status: 0 done (or stopped at --stop-at), 2 bad input (:class:`rutlab.core.errors.InputError`,
one line, no traceback), 3 numerical failure (diagnostic.json in the run directory), 130 / 143
stopped by SIGINT / SIGTERM after writing a final checkpoint (``rutlab resume`` continues).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from rutlab.cli import calibration
from rutlab.core.errors import InputError, NumericalError, RunStopped


def _bench_dem(args) -> dict:
    from rutlab.benchmarks import dem

    data = Path(args.data) if args.data else None
    if data is None and (args.peers or args.problem == "clumps"):
        peers = Path(args.peers) if args.peers else Path(__file__).resolve().parents[4] / "shared" / "peers"
        data = dem.generate_peer_data(args.problem, args.n, peers.resolve(), Path(args.workdir))
    return dem.run(args.problem, args.n, args.steps, args.threads, data, args.layers)


def _bench_fem(args) -> dict:
    from rutlab.benchmarks import fem

    return fem.run(args.elements, args.steps, args.threads)


def _bench_coupled(args) -> dict:
    from rutlab.benchmarks import coupled

    return coupled.run(args.elements, args.steps, args.threads, args.length, args.width, args.layers,
                       args.press_depth)


def _bench_soil_bin(args) -> dict:
    from rutlab.rigs.scenario import absolute_paths
    from rutlab.rigs.soil_bin import bench

    if args.from_run is not None:
        return bench.run(None, args.steps, args.workdir, args.threads, from_run=args.from_run)
    path, scenario = _scenario(args)
    return bench.run(absolute_paths(scenario, path.parent), args.steps, args.workdir, args.threads)


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    if seconds < 3 * 86400:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"


def _scenario(args):
    from rutlab.rigs.scenario import DEFAULT_SCENARIO, load_scenario

    path = Path(args.scenario) if args.scenario else DEFAULT_SCENARIO
    return path, load_scenario(path)


def _report(path, out, scenario, check: dict) -> None:
    """The pre-run report on stderr: size, steps, run time, warnings."""
    est = check["estimate"]
    lines = [f"rutlab: scenario {path}" + (f" -> {out}" if out else ""),
             f"  about {est['particles']:,} particles, {est['spheres']:,} spheres, {est['tire_elements']:,} tire "
             f"elements, {est['steps']:,} steps of {est['dt_s']:.3g} s with {est['fe_substeps']} FE sub-steps",
             f"  estimated run time: {_duration(est['this_machine_s'])} on 2 cores like this machine, "
             f"{_duration(est['workstation_16_core_s'])} on a 16-core workstation (ideal scaling); memory about "
             f"{est['memory_bytes'] / 2**20:,.0f} MiB"]
    lines += [f"  warning: {w}" for w in check["warnings"]]
    print("\n".join(lines), file=sys.stderr)


def _check(args) -> dict:
    from rutlab.rigs.soil_bin.preflight import preflight

    from rutlab.rigs.scenario import absolute_paths

    path, scenario = _scenario(args)
    check = preflight(absolute_paths(scenario, path.parent))
    _report(path, None, scenario, check)
    est, lim = check["estimate"], check["limits"]
    return {"scenario": str(path), "valid": True, "warnings": len(check["warnings"]),
            "dt_s": est["dt_s"], "stable_limit_s": lim["coupled_max_stable"], "steps": est["steps"],
            "particles": est["particles"], "spheres": est["spheres"], "estimated_wall_s": est["this_machine_s"],
            "memory_MiB": est["memory_bytes"] / 2**20}


def _run(args) -> dict:
    from rutlab.rigs.soil_bin.preflight import preflight
    from rutlab.rigs.scenario import absolute_paths
    from rutlab.rigs.soil_bin.run import run_scenario

    path, scenario = _scenario(args)
    out = Path(args.out) if args.out else Path("runs") / scenario.run.name
    _report(path, out, scenario, preflight(absolute_paths(scenario, path.parent)))
    return _result(run_scenario(scenario, out, scenario_dir=path.parent, stop_at=args.stop_at,
                                overwrite=args.overwrite), out)


def _bed(args) -> dict:
    from rutlab.rigs.soil_bin.run import bed_only

    path, scenario = _scenario(args)
    out = Path(args.out) if args.out else Path("runs") / scenario.run.name
    print(f"rutlab bed: scenario {path} -> {out / 'bed.h5'}", file=sys.stderr)
    rep = bed_only(scenario, out, scenario_dir=path.parent)
    keys = ("file", "prepared", "particles", "spheres", "surface_height_m", "packing_fraction", "settled", "wall_s")
    return {k: rep.get(k) for k in keys} | ({"resettled": rep["resettled"]} if "resettled" in rep else {})


def _resume(args) -> dict:
    from rutlab.rigs.soil_bin.run import resume_run

    print(f"rutlab resume: {args.run_dir}", file=sys.stderr)
    return _result(resume_run(Path(args.run_dir), stop_at=args.stop_at), Path(args.run_dir))


def _sweep(args) -> dict:
    from rutlab.rigs.soil_bin.sweep import parse_param, run_sweep

    path, scenario = _scenario(args)
    params = [parse_param(p) for p in args.param]
    out = Path(args.out) if args.out else Path("sweeps") / scenario.run.name
    result = run_sweep(scenario, params, out, scenario_dir=path.parent, threads=args.threads, workers=args.workers,
                       scheduler=args.scheduler, retry_failed=args.retry_failed,
                       one_at_a_time=args.one_at_a_time, report=lambda line: print(line, file=sys.stderr))
    if result["failed"]:
        _print(result, args.json, "sweep")
        raise NumericalError(f"{result['failed']} of {result['runs']} runs failed (errors in {result['sweep_csv']}, "
                             f"diagnostic.json in their run directories)")
    return result


def _report_page(args) -> dict:
    from rutlab.rigs.soil_bin.report import write_report

    return write_report(args.run_dirs, args.out, half_width=args.slice_half_width, max_frames=args.max_frames)


def _result(summary: dict, out: Path) -> dict:
    from rutlab.rigs.soil_bin.run import peak_warnings
    from rutlab.rigs.soil_bin.steadiness import failed

    st = summary["steady"]
    report = summary["steadiness"]
    if not report["steady"]:
        print("rutlab: warning: the steady window is not steady (summary.json 'steadiness'):\n  "
              + "\n  ".join(failed(report)), file=sys.stderr)
    for w in peak_warnings(summary.get("overlap_peaks", {})):
        print(f"rutlab: warning: {w}", file=sys.stderr)
    return {"run_dir": str(out), "steady": report["steady"], "vertical_force_N": st["vertical_force_N"]["mean"],
            "tractive_force_N": st["tractive_force_N"]["mean"], "torque_Nm": st["torque_Nm"]["mean"],
            "sinkage_m": st["sinkage_m"]["mean"], "steady_window_s": st["window_s"],
            "particles": summary["particles"], "spheres": summary["spheres"], "elements": summary["elements"],
            "wall_s": summary["wall_s"]}


def _print(result: dict, as_json: bool, title: str = "") -> None:
    if as_json:
        print(json.dumps(result))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"rutlab {title}")
    table.add_column("figure")
    table.add_column("value", justify="right")
    for k, v in result.items():
        table.add_row(k, f"{v:.4g}" if isinstance(v, float) else str(v))
    Console().print(table)


def _time(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (value > 0.0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: a simulated time > 0 s")
    return value


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rutlab", description="rutlab: virtual soil-bin lab (DE-FE tire on gravel)")
    sub = p.add_subparsers(dest="command", required=True)
    bench = sub.add_parser("bench", help="time the standard problems")
    bsub = bench.add_subparsers(dest="what", required=True)
    d = bsub.add_parser("dem", help="DEM problems of shared/peers (settle, clumps)")
    d.add_argument("--problem", default="settle", choices=["settle", "clumps"])
    d.add_argument("--n", type=int, default=10000, help="spheres (settle) or clumps (clumps)")
    d.add_argument("--steps", type=int, default=2000)
    d.add_argument("--threads", type=int, default=None)
    d.add_argument("--data", default=None, help="peers' LAMMPS data file to read the initial state from")
    d.add_argument("--peers", default=None, help="folder of peers/gen_pack.py to generate the data file")
    d.add_argument("--workdir", default="bench-work", help="where generated data files go")
    d.add_argument("--layers", type=int, default=None,
                   help="settle: this many layers, the plan grown with --n (self-similar; default: the peers' "
                        "80 x 50 plan, the depth grown with --n)")
    d.add_argument("--json", action="store_true", help="print one JSON object")
    d.set_defaults(func=_bench_dem)
    f = bsub.add_parser("fem", help="explicit FE tire mesh")
    f.add_argument("--elements", type=int, default=None, help="approximate element count (default: two resolutions)")
    f.add_argument("--steps", type=int, default=200)
    f.add_argument("--threads", type=int, default=None)
    f.add_argument("--json", action="store_true")
    f.set_defaults(func=_bench_fem)
    c = bsub.add_parser("coupled", help="FE tire pressed into a settled bed (DE-FE coupling cost)")
    c.add_argument("--elements", type=int, default=5000, help="approximate tire element count")
    c.add_argument("--steps", type=int, default=200)
    c.add_argument("--threads", type=int, default=None)
    c.add_argument("--length", type=float, default=0.8, help="bed length along the travel, m")
    c.add_argument("--width", type=float, default=0.45, help="bed width, m")
    c.add_argument("--layers", type=int, default=6, help="lattice layers of the bed")
    c.add_argument("--press-depth", type=float, default=0.01, help="depth the tire is pressed in, m")
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=_bench_coupled)
    sb = bsub.add_parser("soil-bin", help="the soil-bin test's own coupled step (from a start state after the "
                         "load ramp, cached in --workdir) against the same bed without the tire")
    sb.add_argument("scenario", nargs="?", default=None, help="scenario TOML file (default: the built-in one)")
    sb.add_argument("--steps", type=int, default=200)
    sb.add_argument("--threads", type=int, default=None)
    sb.add_argument("--workdir", default="bench-work", help="where the start states are kept")
    sb.add_argument("--from", dest="from_run", default=None, metavar="RUN_DIR",
                    help="start from the last checkpoint of this run directory (rutlab run), with its scenario")
    sb.add_argument("--json", action="store_true")
    sb.set_defaults(func=_bench_soil_bin)
    run = sub.add_parser("run", help="soil-bin tire test (rigs/soil_bin/run.py); no argument: the built-in scenario")
    run.add_argument("scenario", nargs="?", default=None, help="scenario TOML file (docs/scenario.md)")
    run.add_argument("--out", default=None, help="run directory (default: runs/<run.name>)")
    run.add_argument("--stop-at", type=_time, default=None, metavar="T",
                     help="stop after reaching simulated time T s with a checkpoint (continue with rutlab resume)")
    run.add_argument("--overwrite", action="store_true",
                     help="start again in a run directory that holds an unfinished (stopped or killed) run")
    run.add_argument("--json", action="store_true", help="print the result as one JSON object")
    run.set_defaults(func=_run)
    bd = sub.add_parser("bed", help="prepare a scenario's bed only (DIR/bed.h5, for bed.file of many runs); "
                        "an interrupted preparation continues when run again")
    bd.add_argument("scenario", nargs="?", default=None, help="scenario TOML file (default: the built-in one)")
    bd.add_argument("--out", default=None, help="directory of bed.h5 (default: runs/<run.name>)")
    bd.add_argument("--json", action="store_true", help="print the result as one JSON object")
    bd.set_defaults(func=_bed)
    chk = sub.add_parser("check", help="check a scenario before running it: errors (exit 2), warnings, "
                         "time step, size and run-time estimate")
    chk.add_argument("scenario", nargs="?", default=None, help="scenario TOML file (default: the built-in one)")
    chk.add_argument("--json", action="store_true", help="print the result as one JSON object")
    chk.set_defaults(func=_check)
    res = sub.add_parser("resume", help="continue a stopped or killed run from its checkpoint.h5, bit-identically")
    res.add_argument("run_dir", help="run directory written by rutlab run")
    res.add_argument("--stop-at", type=_time, default=None, metavar="T", help="stop again at simulated time T s")
    res.add_argument("--json", action="store_true", help="print the result as one JSON object")
    res.set_defaults(func=_resume)
    sw = sub.add_parser("sweep", help="one soil-bin run per combination of swept keys, on Dask (docs/sweep.md)")
    sw.add_argument("scenario", nargs="?", default=None, help="scenario TOML file (default: built-in)")
    sw.add_argument("--param", action="append", required=True, metavar="KEY=V1,V2,...",
                    help="swept key (dotted, or slip, load, velocity, pressure) and its values, or KEY=start:stop:step "
                         "(inclusive); repeat for the Cartesian product")
    sw.add_argument("--out", default=None, help="sweep directory (default: sweeps/<run.name>)")
    sw.add_argument("--workers", type=int, default=None, help="LocalCluster worker processes (default: cores / threads)")
    sw.add_argument("--threads", type=int, default=1, help="Numba threads of each run (run.threads; default 1)")
    sw.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="address of an existing Dask scheduler (workers started with --nthreads 1) instead of a LocalCluster")
    sw.add_argument("--retry-failed", action="store_true", help="start failed runs again from scratch")
    sw.add_argument("--one-at-a-time", action="store_true",
                    help="the scenario itself (run base) and each --param varied alone, the others at the "
                         "scenario's values (a convergence study), instead of the Cartesian product")
    sw.add_argument("--json", action="store_true", help="print the result as one JSON object")
    sw.set_defaults(func=_sweep)
    rep = sub.add_parser("report", help="one self-contained HTML page of a run, of several runs compared, or of a "
                         "sweep directory (rigs/soil_bin/report.py)")
    rep.add_argument("run_dirs", nargs="+", metavar="RUN_DIR", help="run directories, or one sweep directory")
    rep.add_argument("--out", default=None, help="the page (default: RUN_DIR/report.html or SWEEP_DIR/report.html; "
                     "several runs: ./report.html)")
    rep.add_argument("--slice-half-width", type=float, default=None, metavar="W",
                     help="half-width of the animation's slice about the tire's centre plane, m (default: one mean "
                          "particle diameter)")
    rep.add_argument("--max-frames", type=int, default=None, help="frames of the side view animation at most "
                     "(default 40)")
    rep.add_argument("--json", action="store_true", help="print the result as one JSON object")
    rep.set_defaults(func=_report_page)
    r = sub.add_parser("repose", help="angle of repose, lifting-cylinder test (rigs/calibration/repose.py)")
    r.add_argument("--shape", default="sphere", help="sphere, cylinder, cone, cube or mix")
    r.add_argument("--seeds", default="0,1,2", help="comma-separated random seeds")
    r.add_argument("--diameter-ratio", type=float, default=20.0, help="cylinder diameter / particle diameter")
    r.add_argument("--lift-speed", type=float, default=0.05, help="m/s")
    r.add_argument("--friction", type=float, default=None, help="particle friction (default: the scenario's, 0.8)")
    r.add_argument("--rolling-friction", type=float, default=None,
                   help="particle EPSD2 rolling friction (default: the scenario's, 0)")
    r.add_argument("--max-time", type=float, default=3.0, help="limit of each phase, s")
    r.add_argument("--out", default=None, help="output directory (default: runs/repose-<shape>)")
    r.add_argument("--profiles", action="store_true", help="include the surface profiles in the printed result")
    r.add_argument("--json", action="store_true")
    r.set_defaults(func=calibration.repose)
    sh = sub.add_parser("shear", help="direct shear box series: Mohr-Coulomb and Janosi-Hanamoto K "
                                      "(rigs/calibration/shear_box.py)")
    sh.add_argument("--shape", default="mix", help="sphere, cylinder, cone, cube or mix (the scenario's GPM mix)")
    sh.add_argument("--normal-stresses", default="25e3,50e3,100e3", help="comma-separated sigma_n, Pa")
    sh.add_argument("--seeds", default="0", help="comma-separated random packings")
    sh.add_argument("--diameter-ratio", type=float, default=12.0, help="box diameter / mean particle diameter")
    sh.add_argument("--displacement-ratio", type=float, default=0.1, help="shear displacement / box diameter")
    sh.add_argument("--inertial-number", type=float, default=2.5e-4, help="I of the shear (sets the speed)")
    sh.add_argument("--friction", type=float, default=None, help="particle friction (default: the scenario's, 0.8)")
    sh.add_argument("--rolling-friction", type=float, default=None,
                    help="particle EPSD2 rolling friction (default: the scenario's, 0)")
    sh.add_argument("--out", default=None, help="output directory (default: runs/shear-<shape>)")
    sh.add_argument("--json", action="store_true", help="print the result as one JSON object")
    sh.set_defaults(func=calibration.shear)
    for name, help_text in (("triaxial", "triaxial series and Mohr-Coulomb envelope (rigs/calibration/triaxial_series.py)"),
                            ("calibrate", "fit the particle friction (and rolling friction) to target angles "
                                          "(rigs/calibration/fit.py)")):
        t = sub.add_parser(name, help=help_text)
        t.add_argument("--shape", default="mix", help="sphere, cylinder, cone, cube or mix (the scenario's GPM mix)")
        t.add_argument("--confinements", default="25e3,50e3,100e3", help="comma-separated sigma_3, Pa")
        t.add_argument("--seeds", default=None, help="comma-separated random packings (default 0,1,2; --fast: 0)")
        fixed = "; fixed unless a repose target is given" if name == "calibrate" else ""
        t.add_argument("--rolling-friction", type=float, default=None,
                       help=f"particle EPSD2 rolling friction (default: the scenario's, 0){fixed}")
        t.add_argument("--diameter-ratio", type=float, default=None,
                       help="lattice diameter / particle diameter (default: per shape, rigs/calibration/triaxial_series.py)")
        t.add_argument("--axial-strain", type=float, default=0.15, help="axial strain to reach")
        rate = t.add_mutually_exclusive_group()
        rate.add_argument("--inertial-number", type=float, default=None, help="I of the shear (default 2.5e-4)")
        rate.add_argument("--strain-rate", type=float, default=None, help="axial strain rate, 1/s (instead of I)")
        t.add_argument("--out", default=None, help=f"output directory (default: runs/{name}-<shape>)")
        t.add_argument("--json", action="store_true", help="print the result as one JSON object")
    tx = sub.choices["triaxial"]
    tx.add_argument("--friction", type=float, default=None, help="particle friction (default: the scenario's, 0.8)")
    tx.set_defaults(func=calibration.triaxial)
    cal = sub.choices["calibrate"]
    cal.add_argument("--target-peak-angle", default=None, metavar="DEG[,DEG,...]",
                     help="peak friction angle (c = 0), one for all confinements or one per confinement")
    cal.add_argument("--target-repose-angle", type=float, default=None, metavar="DEG",
                     help="angle of repose; also fits the rolling friction")
    cal.add_argument("--friction", type=float, default=None,
                     help="fixed particle friction (the one the gravel is tested with): fit only the rolling "
                          "friction, to --target-repose-angle alone")
    cal.add_argument("--repose-diameter-ratio", type=float, default=None,
                     help="repose cylinder diameter / particle diameter (default 20; --fast: 8)")
    cal.add_argument("--tolerance", type=float, default=0.5, metavar="DEG",
                     help="stop when the residuals are this small")
    cal.add_argument("--max-evaluations", type=int, default=12, help="simulations at most")
    cal.add_argument("--fast", action="store_true",
                     help="tiny specimens and one seed, to try the loop (not a calibration)")
    cal.set_defaults(func=calibration.calibrate)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        result = args.func(args)
    except InputError as exc:
        print(f"rutlab: error: {exc}", file=sys.stderr)
        return 2
    except NumericalError as exc:
        print(f"rutlab: numerical failure: {exc}", file=sys.stderr)
        return 3
    except RunStopped as exc:
        print(f"rutlab: {exc}", file=sys.stderr)
        if getattr(args, "json", False):
            print(json.dumps({"status": "stopped", "reason": exc.reason, "time_s": exc.time, "step": exc.step,
                              "run_dir": exc.run_dir}))
        return exc.exit_status
    except KeyboardInterrupt:
        print("rutlab: interrupted; every file written so far is intact (atomic writes)", file=sys.stderr)
        return 130
    _print(result, getattr(args, "json", False), args.command)
    return 0


if __name__ == "__main__":
    sys.exit(main())
