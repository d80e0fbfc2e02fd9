"""planner.tracking on the table the repository ships: the grid values are the measurement
times the safety factor, a query between grid values never takes less than the cells on
either side, beyond the table is refused, and the default margin covers every corner."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import tracking

T = tracking.table()
VEHICLES = list(T["vehicles"])
SF = T["safety_factor"]


def _grid(v: str) -> dict:
    return T["vehicles"][v]


def _between(g: list[float]) -> list[tuple[float, int]]:
    """Queries strictly between grid values, and the index of the grid value above them."""
    return [((a + b) / 2, i + 1) for i, (a, b) in enumerate(zip(g[:-1], g[1:], strict=True))] \
        + [(g[i] - 1e-6, i) for i in range(1, len(g))] + [(g[i] + 1e-6, i + 1)
                                                         for i in range(len(g) - 1)]


def _around(g: list[float], x: float) -> list[int]:
    """The grid indices a query must cover: the value at or above, and the one below when
    strictly between."""
    i = next(i for i, v in enumerate(g) if x <= v + 1e-9)
    return [i] if i == 0 or abs(x - g[i]) <= 1e-9 else [i - 1, i]


def test_the_shipped_table_is_complete():
    assert set(VEHICLES) == {"multirotor", "fixed-wing"} and SF == 1.25
    for v in VEHICLES:
        t = _grid(v)
        e = np.array(t["error_m"], dtype=float)
        assert e.shape == (len(t["speeds"]), len(t["turns"]), len(t["winds"]))
        assert np.all(np.isfinite(e)) and np.all(e > 0), v  # every configuration flown
        for k in ("speeds", "turns", "winds"):
            assert t[k] == sorted(t[k]) and len(set(t[k])) == len(t[k])
        assert t["turns"][0] == 0 and t["winds"][0] == 0
    assert _grid("multirotor")["speeds"][-1] >= 12 and _grid("multirotor")["turns"][-1] == 180
    assert _grid("fixed-wing")["speeds"][0] <= 28 and _grid("fixed-wing")["speeds"][-1] >= 55


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_grid_values_are_the_measurement_times_the_safety_factor(vehicle):
    t = _grid(vehicle)
    floor = t["floor_m"]
    assert floor == {"multirotor": 0.8, "fixed-wing": 10.0}[vehicle]  # NAV_*_ALT_RAD
    for i, s in enumerate(t["speeds"]):
        for j, th in enumerate(t["turns"]):
            for k, w in enumerate(t["winds"]):
                assert tracking.envelope(vehicle, s, th, w) == pytest.approx(
                    t["error_m"][i][j][k] * SF + floor, rel=1e-12)


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_between_grid_values_the_larger_neighbour_is_taken(vehicle):
    t = _grid(vehicle)
    e = np.array(t["error_m"]) * SF + t["floor_m"]
    for i, s in enumerate(t["speeds"]):
        for j, th in enumerate(t["turns"]):
            for k, w in enumerate(t["winds"]):
                for x, up in _between(t["speeds"]):
                    assert tracking.envelope(vehicle, x, th, w) == pytest.approx(
                        max(e[up, j, k], e[up - 1, j, k]))
                for x, up in _between(t["turns"]):
                    assert tracking.envelope(vehicle, s, x, w) == pytest.approx(
                        max(e[i, up, k], e[i, up - 1, k]))
                for x, up in _between(t["winds"]):
                    assert tracking.envelope(vehicle, s, th, x) == pytest.approx(
                        max(e[i, j, up], e[i, j, up - 1]))
    # below the lowest speed measured (a hover, a climb): the lowest speed's envelope
    assert tracking.envelope(vehicle, 0.0, 0.0) == pytest.approx(e[0, 0, 0])


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_never_less_than_the_grid_value_at_or_above_nor_the_one_below(vehicle):
    # a dense sweep: the envelope is the largest of the cells around the query, so at least
    # the next measured value up (never interpolated down) and the measured value below
    t = _grid(vehicle)
    e = np.array(t["error_m"]) * SF + t["floor_m"]
    for s in np.linspace(0, t["speeds"][-1], 19):
        for th in np.linspace(0, t["turns"][-1], 16):
            for w in np.linspace(0, t["winds"][-1], 5):
                box = e[np.ix_(_around(t["speeds"], s), _around(t["turns"], th),
                               _around(t["winds"], w))]
                got = tracking.envelope(vehicle, s, th, w)
                assert got == pytest.approx(box.max())
                up = [t[k][_around(t[k], x)[-1]] for k, x in
                      (("speeds", s), ("turns", th), ("winds", w))]
                assert got >= tracking.envelope(vehicle, *up)


def test_turns_are_clipped_to_0_180():
    mr = _grid("multirotor")
    assert tracking.envelope("multirotor", 6, -40) == tracking.envelope("multirotor", 6, 0)
    assert tracking.envelope("multirotor", 6, 250) == tracking.envelope("multirotor", 6, 180)
    assert mr["turns"][-1] == 180


def test_beyond_the_table_is_refused_with_the_limit_named():
    mr, fw = _grid("multirotor"), _grid("fixed-wing")
    with pytest.raises(ValueError, match=r"^no tracking envelope measured above 10 m/s wind "
                       r"for the multirotor$"):
        tracking.envelope("multirotor", 4, 30, mr["winds"][-1] + 0.5)
    with pytest.raises(ValueError, match=f"above {mr['speeds'][-1]:g} m/s speed for the "
                       "multirotor"):
        tracking.envelope("multirotor", mr["speeds"][-1] + 0.01, 30)
    with pytest.raises(ValueError, match=f"above {fw['speeds'][-1]:g} m/s speed for the "
                       "fixed-wing"):
        tracking.default_margin("fixed-wing", fw["speeds"][-1] + 1)
    if fw["turns"][-1] < 180:  # a reversal sharper than any measured
        with pytest.raises(ValueError, match=f"above {fw['turns'][-1]:g} deg turn"):
            tracking.envelope("fixed-wing", 40, fw["turns"][-1] + 5)
    with pytest.raises(ValueError, match="no tracking envelope for the vehicle 'vtol'"):
        tracking.envelope("vtol", 5, 0)
    for bad in (-1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="finite number"):
            tracking.envelope("multirotor", bad, 0)
        with pytest.raises(ValueError, match="finite number"):
            tracking.envelope("multirotor", 5, 0, bad)
    with pytest.raises(ValueError, match="finite number"):
        tracking.envelope("multirotor", 5, math.inf)
    # a turn not known (NaN): the worst turn measured at that speed
    mc = _grid("multirotor")
    assert tracking.envelope("multirotor", 5, math.nan) == max(
        tracking.envelope("multirotor", 5, th) for th in mc["turns"])


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_default_margin_covers_every_corner_at_that_speed(vehicle):
    t = _grid(vehicle)
    turns = np.linspace(0, t["turns"][-1], 31)
    for s in np.linspace(0, t["speeds"][-1], 13):
        for w in np.linspace(0, t["winds"][-1], 7):
            m = tracking.default_margin(vehicle, s, w)
            worst = max(tracking.envelope(vehicle, s, th, w) for th in turns)
            assert worst <= m < worst + 0.1 + 1e-9
            assert m * 10 == pytest.approx(round(m * 10), abs=1e-9)  # whole decimetres
