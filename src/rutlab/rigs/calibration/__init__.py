"""Calibration of the gravel: the triaxial test (``triaxial``) and its series over confining
stresses (``triaxial_series``), the angle-of-repose test (``repose``, ``repose_output``) and the
fit of the DEM parameters to measured targets (``fit``)."""
