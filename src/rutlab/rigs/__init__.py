"""Test rigs, one package per family: ``soil_bin`` (bed preparation, the tire test, sweeps),
``calibration`` (triaxial, angle of repose, parameter fit), ``flat_ground`` (the tire on a rigid
plane); ``scenario`` is the validated input they share."""
