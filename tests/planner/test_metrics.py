"""Peak memory as the benchmarks and ``PlanResult.peak_rss_mb`` report it."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from planner.metrics import peak_rss_mb


def test_a_child_does_not_inherit_its_parents_peak():
    ballast = np.ones(40_000_000)  # 320 MB touched in this process
    parent = peak_rss_mb()
    code = "from planner.metrics import peak_rss_mb; print(peak_rss_mb())"
    child = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                 check=True).stdout)
    assert parent > 320 and child < parent - 250
    del ballast


def test_the_peak_grows_with_what_is_touched():
    before = peak_rss_mb()
    ballast = np.ones(int(before * 1024 * 1024 / 8) + 25_000_000)  # beyond the old peak
    assert peak_rss_mb() > before + 150
    del ballast
