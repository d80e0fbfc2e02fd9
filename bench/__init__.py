"""The paper's tables and figures measured with our planners (``uavtp bench NAME``, one module
each, registered in :mod:`bench.runner`) and the performance measurements
(``python -m bench.perf_planner``, ``bench.perf_classic``, ``bench.perf_sim``,
``bench.perf_endpoint``). Installed with uavtp; imports nothing of the command line."""
