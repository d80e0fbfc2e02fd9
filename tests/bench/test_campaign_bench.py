"""bench.campaign's bookkeeping: where a second worker's gain goes, on rows made up so that
every figure is known."""

from __future__ import annotations

import pytest

from bench.campaign import phase


def rows(worker_starts: dict[str, list[float]], wall: float, cpu: float) -> list[dict]:
    return [{"worker": w, "finished_at": s + wall, "cell_time_s": wall, "cell_cpu_s": cpu,
             "cell_numba_loads": 0, "cell_numba_compiles": 0}
            for w, starts in worker_starts.items() for s in starts]


def test_one_worker_back_to_back():
    p = phase(rows({"a": [0.0, 2.0, 4.0, 6.0]}, wall=2.0, cpu=1.0))
    assert p["phase_s"] == 8.0 and p["cells_per_minute"] == 30.0
    assert p["busy"] == 1.0 and p["cpu_share"] == 0.5 and p["cores_used"] == 0.5
    assert p["head_idle_s"] == 0.0 and p["tail_idle_s"] == 0.0


def test_the_gain_is_the_product_of_its_factors():
    one = phase(rows({"a": [0.0, 2.0, 4.0, 6.0]}, wall=2.0, cpu=1.6))
    # two workers, the second a second late, cells slower (the load) and the tail uneven
    two = phase(rows({"a": [0.0, 3.0], "b": [1.0, 4.0]}, wall=3.0, cpu=1.5))
    assert two["head_idle_s"] == 1.0 and two["tail_idle_s"] == 1.0
    assert two["busy"] == pytest.approx(12 / 14, abs=1e-4)
    gain = one["phase_s"] / two["phase_s"]  # the same cells: the ratio of cells / min
    product = (2 * two["busy"] / one["busy"] * two["cpu_share"] / one["cpu_share"]
               * one["cpu_s"] / two["cpu_s"])
    assert gain == pytest.approx(8 / 7) and product == pytest.approx(gain, rel=1e-3)
