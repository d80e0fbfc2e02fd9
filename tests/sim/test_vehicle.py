"""The vehicle interface's geodesy and terrain, and the JSBSim loader."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.world import Origin, World
from sim import fdm
from sim.vehicle import GeoFrame, heading_deg, terrain_of, wrap_pi
from tests.sim.helpers import scenario


@pytest.mark.parametrize("origin", [Origin(), Origin(-33.9, 151.2, 10.0), Origin(64.1, -21.9, 0.0)])
def test_geoframe_agrees_with_the_world(origin):
    w = World(np.zeros((2, 2, 2), bool), 1.0, origin)
    g = GeoFrame(origin)
    rng = np.random.default_rng(7)
    enu = np.column_stack([rng.uniform(-12000, 12000, 300), rng.uniform(-12000, 12000, 300),
                           rng.uniform(-50, 900, 300)])
    lla = w.to_geodetic(enu)
    back = np.array([g.enu(*p) for p in lla])
    assert np.abs(back - enu).max() < 1e-6  # metres
    fwd = np.array([g.geodetic(*p) for p in enu])
    assert np.abs(fwd[:, :2] - lla[:, :2]).max() < 1e-11  # degrees (~1 micrometre)
    assert np.abs(fwd[:, 2] - lla[:, 2]).max() < 1e-9


def test_angles():
    assert heading_deg(1.0, 0.0) == 90.0 and heading_deg(0.0, -1.0) == 180.0
    assert heading_deg(-1.0, 0.0) == 270.0
    assert wrap_pi(3 * math.pi / 2) == pytest.approx(-math.pi / 2)


def test_terrain_is_the_hills():
    flat = scenario()
    assert terrain_of(flat.world) is None
    hilly = scenario(obstacles=[{"kind": "hill", "center": [100, 100], "height": 40, "sigma": 30},
                                {"kind": "hill", "center": [250, 100], "height": 20,
                                 "sigma": 20}])
    ground = terrain_of(hilly.world)
    assert ground(100.0, 100.0) == pytest.approx(40.0)
    assert ground(130.0, 100.0) == pytest.approx(40.0 * math.exp(-0.5))
    assert ground(250.0, 100.0) == pytest.approx(20.0)


def test_unknown_model_is_an_error():
    with pytest.raises(RuntimeError, match="nosuchplane"):
        fdm.load_aircraft("nosuchplane", 1 / 120)


def test_nodes_are_cached_properties():
    f = fdm.load_aircraft("F450", 1 / 120)
    n = fdm.Nodes(f)
    set_thr, get_thr = n.set("fcs/throttle-cmd-norm"), n.get("fcs/throttle-cmd-norm")
    set_thr(0.25)
    assert get_thr() == 0.25 and f["fcs/throttle-cmd-norm"] == 0.25
    with pytest.raises(KeyError):
        n.get("no/such/property")


@pytest.mark.parametrize("cls", ["multirotor", "fixed-wing"])
def test_health_names_the_failure(cls):
    from sim.fixed_wing import FixedWing
    from sim.multirotor import Multirotor

    v = Multirotor() if cls == "multirotor" else FixedWing()
    v.reset((0.0, 0.0, 0.0 if cls == "multirotor" else 300.0))
    s = v.read()
    assert v.health() is None
    s.roll = math.radians(85.0)
    assert v.health().startswith("lost attitude control (roll 85 deg")
    s.roll = 0.0
    s.vu = float("nan")
    assert v.health() == "non-finite state (the dynamics diverged)"
    if cls == "fixed-wing":
        s.vu = 0.0
        s.airspeed = 15.0
        assert v.health() == "stalled (airspeed 15.0 m/s)"
