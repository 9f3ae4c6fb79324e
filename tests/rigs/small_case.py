"""The suite's small soil-bin case, shared by test_soil_bin_run.py and test_slip_trends.py (one
run and one bed per xdist worker: both modules are in the xdist group ``soil_bin_run``).

The built-in scenario made cheaper: coarser upscaled gravel (equivalent radius 16-20 mm) with
the built-in gravel's EPSD2 rolling friction 0.45 (without it the cylinders and cones roll
under the tread and the tire digs in: docs/soil-bin.md §4), a 1,500-element tire, the paper's
load, pressure, slip and protocol times, and 0.2 m of travel with a lighter rig damper
(3,000 N s/m)."""

CASE = {
    "run": {"name": "small", "output_interval": 2.5e-3, "vtk_interval": 0.05, "checkpoint_interval": 0.05,
            "progress": False},
    "gravel": {"radius_min": 0.016, "radius_max": 0.020, "rolling_friction": 0.45},
    "bin": {"length": 0.8, "width": 0.48},
    "bed": {"height": 0.15, "rest_energy": 5e-4, "deposition_friction": 0.1},
    "tire": {"elements": 1500, "mass_scaling_time_step": 5.5e-6},
    "test": {"velocity": 1.0, "slip": 0.2, "travel": 0.2, "vertical_damping": 3000.0, "steady_window": 0.08,
             "end_clearance": 0.05},
}

GROUP = "soil_bin_run"
"""The xdist group of the modules that use the small case's run and bed."""
