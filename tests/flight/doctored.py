"""The doctored missions of issue 14, as fixtures: the demo's mission on
``missions/paper_3d.toml`` (A*, so that a planner change does not move them) and the
fixed-wing mission of ``tests/data/tlog/fw_strip.plan``, each changed the way an outside pass
changed them, with the item and the reason the check must give."""

from __future__ import annotations

from dataclasses import dataclass, replace

import planner
from flight import mission as fm
from flight.mission import FRAME_MISSION, MissionItem, from_plan, resequence
from flight.plan_file import read_plan
from flight.sequence import DO_JUMP
from planner.scenario import Scenario, load_scenario
from sim.vehicle import GeoFrame
from tests.flight.helpers import PAPER_3D, ROOT

FW_DIR = ROOT / "tests" / "data" / "tlog"


@dataclass(frozen=True)
class Doctored:
    name: str
    scenario: Scenario
    good: fm.Mission
    bad: fm.Mission
    item: int  # the item the first error names
    reason: str  # words of that error's message


def _items(m: fm.Mission, items: list) -> fm.Mission:
    return replace(m, items=resequence(items, fm.MISSION))


def _at(scn: Scenario, x: float, y: float) -> tuple[int, int]:
    lat, lon, _ = GeoFrame(scn.world.origin).geodetic(x, y, 0.0)
    return round(lat * 1e7), round(lon * 1e7)


def _circle(scn: Scenario, x: float, y: float, r: float, inclusion: bool) -> MissionItem:
    lat, lon = _at(scn, x, y)
    cmd = fm.NAV_FENCE_CIRCLE_INCLUSION if inclusion else fm.NAV_FENCE_CIRCLE_EXCLUSION
    return MissionItem(0, fm.FRAME_GLOBAL, cmd, param1=r, x=lat, y=lon, z=0.0,
                       mission_type=fm.FENCE)


def _polygon(scn: Scenario, corners: list[tuple[float, float]], inclusion: bool
             ) -> list[MissionItem]:
    cmd = fm.NAV_FENCE_POLYGON_VERTEX_INCLUSION if inclusion else \
        fm.NAV_FENCE_POLYGON_VERTEX_EXCLUSION
    return [MissionItem(0, fm.FRAME_GLOBAL, cmd, param1=len(corners), x=_at(scn, *c)[0],
                        y=_at(scn, *c)[1], z=0.0, mission_type=fm.FENCE) for c in corners]


def _fence(m: fm.Mission, extra: list[MissionItem]) -> fm.Mission:
    return replace(m, fence=resequence([*m.fence, *extra], fm.FENCE))


def paper() -> tuple[Scenario, fm.Mission]:
    scn = load_scenario(PAPER_3D)
    return scn, from_plan(planner.plan_scenario(scn, "astar"), scn)


def fixed_wing() -> tuple[Scenario, fm.Mission]:
    scn = load_scenario(FW_DIR / "fw_strip.toml")
    return scn, read_plan(FW_DIR / "fw_strip.plan")


def doctored() -> list[Doctored]:
    scn, m = paper()
    it = list(m.items)
    wps = [i for i, x in enumerate(it) if x.command == fm.NAV_WAYPOINT]
    out = []

    def add(name: str, bad: fm.Mission, item: int, reason: str, s=scn, good=m) -> None:
        out.append(Doctored(name, s, good, bad, item, reason))

    wide = [replace(x, param2=600.0) if x.command == fm.NAV_WAYPOINT else x for x in it]
    add("acceptance radius 600 m", _items(m, wide), 4, "acceptance radius")
    rtl = it[:-1] + [replace(it[-1], command=fm.NAV_RETURN_TO_LAUNCH, x=0, y=0, z=0.0)]
    add("rtl at the end", _items(m, rtl), 8, "return of item 8 goes into the exclusion")
    back = it[:-1] + [MissionItem(0, FRAME_MISSION, DO_JUMP, param1=3, param2=1), it[-1]]
    add("do-jump back across the slab", _items(m, back), 3, "exclusion polygon")
    itself = it[:4] + [MissionItem(0, FRAME_MISSION, DO_JUMP, param1=4, param2=20)] + it[4:]
    add("do-jump to itself 20 times", _items(m, itself), 4, "DO_JUMP")
    far = it[:4] + [MissionItem(0, FRAME_MISSION, DO_JUMP, param1=999, param2=1)] + it[4:]
    add("do-jump to item 999", _items(m, far), 4, "999")
    hold = [replace(x, param1=3e38) if k == wps[2] else x for k, x in enumerate(it)]
    add("hold 3e38 s", _items(m, hold), wps[2], "duration")
    p4 = it[wps[2]]
    lat, lon = p4.x / 1e7, p4.y / 1e7
    x4, y4, _ = GeoFrame(scn.world.origin).enu(lat, lon, 0.0)
    add("waypoint in an exclusion circle",
        _fence(m, [_circle(scn, x4 + 5.0, y4, 25.0, inclusion=False)]), wps[2], "fence")
    # a leg through an exclusion polygon: a square across the leg from item 5 to item 6
    # (from (260, 140) to (380, 140) at 120 m), away from both ends
    add("leg through an exclusion polygon",
        _fence(m, _polygon(scn, [(300, 120), (330, 120), (330, 160), (300, 160)], False)),
        wps[4], "exclusion polygon")
    add("takeoff outside the inclusion polygon",
        replace(m, fence=resequence(_polygon(scn, [(-2, -2), (482, -2), (482, 320),
                                                    (60, 320)], True), fm.FENCE)),
        0, "outside every inclusion zone")
    hx, hy, _ = GeoFrame(scn.world.origin).enu(*m.home)
    add("home under an exclusion circle",
        _fence(m, [_circle(scn, hx + 10.0, hy, 20.0, inclusion=False)]), -1, "home is inside")

    fw, fm_ = fixed_wing()
    f_it = list(fm_.items)
    slow = [replace(x, param2=15.0) if x.command == fm.DO_CHANGE_SPEED else x for x in f_it]
    add("c172x below its stall speed", _items(fm_, slow), 1, "15 m/s", fw, fm_)
    climb = [replace(x, z=x.z + 500.0) if x.seq == 3 else x for x in f_it]
    add("c172x +500 m climb", _items(fm_, climb), 3, "reaches 650 m", fw, fm_)
    return out
