"""The soil-bin tire test: the bed preparation (``bed``), the tire test protocol and its rig
(``tire_test``), the pre-run check (``preflight``), the run with its run directory, checkpoints
and outputs (``run``, ``plots``) and the sweeps over scenario parameters (``sweep``,
``sweep_plots``)."""
