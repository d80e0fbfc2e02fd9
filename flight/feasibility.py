"""The pre-upload feasibility report: item by item, what PX4's FeasibilityChecker would refuse
and what the scenario forbids, in words a pilot understands.

PX4-side checks (with PX4's default parameters): supported commands and frames, takeoff first
and above home, landing last, the geofence (every waypoint and every leg), distance from home
to the first waypoint (MIS_DIST_1WP) and between waypoints, the fixed-wing landing glide
slope (FW_LND_ANG). Scenario checks: every waypoint and every leg keeps d_min from the
obstacles (exactly along the leg, :meth:`planner.world.World.segment_clearance`), altitudes
stay in [h_min, h_max], speeds stay <= v_max, and a fixed-wing aircraft can make each turn
(radius v^2 / (g tan(bank))) and each climb (climb rate / speed).

Findings carry the MAVLink ``seq`` of the item they are about (``-1``: the mission as a whole).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from flight import px4_params
from flight.mission import (
    ACCEPTANCE_RADIUS,
    AMSL_FRAMES,
    DO_CHANGE_SPEED,
    FENCE,
    FRAME_GLOBAL,
    FRAME_GLOBAL_INT,
    FRAME_GLOBAL_RELATIVE_ALT,
    FRAME_GLOBAL_RELATIVE_ALT_INT,
    MISSION,
    MISSION_TYPE_NAMES,
    NAV_LAND,
    NAV_LOITER_TIME,
    NAV_LOITER_TO_ALT,
    NAV_LOITER_TURNS,
    NAV_LOITER_UNLIM,
    NAV_RALLY_POINT,
    NAV_RETURN_TO_LAUNCH,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    RALLY,
    RELATIVE_FRAMES,
    TERRAIN_FRAMES,
    Mission,
    MissionItem,
    fence_zones,
    height_above_origin,
    wire_problem,
)
from planner.errors import UserError
from planner.scenario import VehicleKind
from planner.shaping import turn_radius
from planner.world import Origin, World

# PX4 defaults the checks use (flight.px4_params)
_MC, _FW = px4_params.defaults(VehicleKind.MULTIROTOR), px4_params.defaults(VehicleKind.FIXED_WING)
MIS_DIST_1WP = _MC["MIS_DIST_1WP"]
MIS_DIST_WPS = _MC["MIS_DIST_WPS"]
ALT_ACCEPTANCE = {v: px4_params.altitude_acceptance(v) for v in VehicleKind}
DEFAULT_SPEED = {v: px4_params.default_speed(v)[0] for v in VehicleKind}
DEFAULT_SPEED_PARAM = {v: px4_params.default_speed(v)[1] for v in VehicleKind}
FW_AIRSPD_MIN = _FW["FW_AIRSPD_MIN"]
FW_T_CLMB_MAX = _FW["FW_T_CLMB_MAX"]
FW_T_SINK_MAX = _FW["FW_T_SINK_MAX"]
FW_LND_ANG = _FW["FW_LND_ANG"]
RTL_RETURN_ALT = _MC["RTL_RETURN_ALT"]
FW_BANK_DEG = 30.0  # bank the turn-radius check assumes
POSITION_TOL = 0.02  # m: degE7 coordinates round positions by up to ~7 mm

TAKEOFFS = {NAV_TAKEOFF, mavlink.MAV_CMD_NAV_VTOL_TAKEOFF}
LANDINGS = {NAV_LAND, mavlink.MAV_CMD_NAV_VTOL_LAND}
NAV_PATH = {NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TURNS, NAV_LOITER_TIME, NAV_LOITER_TO_ALT,
            mavlink.MAV_CMD_CONDITION_GATE} | TAKEOFFS | LANDINGS
# what PX4's mission parser accepts in a mission
SUPPORTED = NAV_PATH | {NAV_RETURN_TO_LAUNCH, DO_CHANGE_SPEED} | {
    getattr(mavlink, f"MAV_CMD_{name}") for name in (
        "NAV_DELAY", "CONDITION_DELAY", "DO_JUMP", "DO_SET_HOME", "DO_SET_SERVO",
        "DO_LAND_START", "DO_SET_ROI_LOCATION", "DO_SET_ROI_WPNEXT_OFFSET", "DO_SET_ROI_NONE",
        "DO_CONTROL_VIDEO", "DO_SET_ROI", "DO_DIGICAM_CONTROL", "DO_MOUNT_CONFIGURE",
        "DO_MOUNT_CONTROL", "DO_SET_CAM_TRIGG_DIST", "DO_PARACHUTE", "DO_GRIPPER",
        "DO_AUTOTUNE_ENABLE", "DO_SET_CAM_TRIGG_INTERVAL", "OBLIQUE_SURVEY", "SET_CAMERA_MODE",
        "SET_CAMERA_ZOOM", "SET_CAMERA_FOCUS", "DO_GIMBAL_MANAGER_PITCHYAW",
        "DO_GIMBAL_MANAGER_CONFIGURE", "IMAGE_START_CAPTURE", "IMAGE_STOP_CAPTURE",
        "DO_TRIGGER_CONTROL", "CAMERA_TRACK_POINT", "VIDEO_START_CAPTURE",
        "VIDEO_STOP_CAPTURE", "DO_VTOL_TRANSITION", "DO_WINCH")}
PX4_FRAMES = {FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_INT,
              FRAME_GLOBAL_RELATIVE_ALT_INT}


@dataclass(frozen=True)
class Finding:
    item: int
    severity: str  # "error" | "warning"
    code: str
    message: str

    def to_json(self) -> dict:
        return {"item": self.item, "severity": self.severity, "code": self.code,
                "message": self.message}


@dataclass
class Report:
    findings: list[Finding] = field(default_factory=list)
    vehicle: str = VehicleKind.MULTIROTOR

    @property
    def errors(self) -> list[Finding]:
        return [f for f in self.findings if f.severity == "error"]

    @property
    def warnings(self) -> list[Finding]:
        return [f for f in self.findings if f.severity == "warning"]

    @property
    def feasible(self) -> bool:
        return not self.errors

    def codes(self) -> list[tuple[int, str]]:
        return [(f.item, f.code) for f in self.findings]

    def to_json(self) -> dict:
        """docs/formats.md §3: ``{"feasible": bool, "findings": [...]}``."""
        return {"feasible": self.feasible, "findings": [f.to_json() for f in self.findings]}


@dataclass
class _Point:
    item: MissionItem
    p: np.ndarray  # ENU metres, z above the world origin (NaN when unknown)
    z_rel: float  # above home
    speed: float  # speed flown toward this point, m/s


class _Checker:
    def __init__(self, mission: Mission, scenario, vehicle: str, bank_deg: float) -> None:
        self.m, self.scn, self.vehicle, self.bank = mission, scenario, vehicle, bank_deg
        self.out: list[Finding] = []
        if scenario is not None:
            self.geo = scenario.world
        else:  # geodesy only reads the origin
            self.geo = World(np.zeros((1, 1), dtype=bool), 1.0, Origin(*mission.home))
        self.origin_alt = self.geo.origin.alt

    def err(self, item: int, code: str, msg: str) -> None:
        self.out.append(Finding(item, "error", code, msg))

    def warn(self, item: int, code: str, msg: str) -> None:
        self.out.append(Finding(item, "warning", code, msg))

    # -- geometry ---------------------------------------------------------------------------
    def enu(self, it: MissionItem) -> np.ndarray:
        z = height_above_origin(it, self.m.home[2], self.origin_alt)
        xy = self.geo.from_geodetic(np.array([[it.lat, it.lon, self.origin_alt]]))[0, :2]
        return np.array([xy[0], xy[1], z])

    def to_enu(self, lla: np.ndarray) -> np.ndarray:
        return self.geo.from_geodetic(lla)

    # -- the checks -------------------------------------------------------------------------
    def run(self) -> list[Finding]:
        items = self.m.items
        if not items:
            self.err(-1, "empty", "the mission has no items")
            return self.out
        pts = self.items_and_speeds(items)
        if not pts:
            self.err(-1, "no-waypoints", "the mission has no position items to fly")
            return self.out
        self.takeoff_and_landing(items, pts)
        self.spacing(pts)
        legs = self.legs(pts)
        self.fence(pts, legs)
        if self.scn is not None:
            self.scenario_checks(pts, legs, items)
        if self.vehicle == VehicleKind.FIXED_WING:
            self.fixed_wing(pts, legs)
        return self.out

    def items_and_speeds(self, items: tuple[MissionItem, ...]) -> list[_Point]:
        speed = DEFAULT_SPEED[self.vehicle]
        speed_set = False
        v_max = self.scn.mission.v_max if self.scn is not None else math.inf
        pts: list[_Point] = []
        for it in items:
            n = it.seq
            why = wire_problem(it)
            if why:  # e.g. an infinite parameter, or current = 24, straight off the wire
                self.err(n, "invalid-value", f"item {n}: {why}")
                continue
            if it.mission_type != MISSION:
                self.err(n, "mission-type", f"item {n}: mission_type {it.mission_type} in the "
                         "mission list (fence and rally items belong in their own lists)")
                continue
            if it.command not in SUPPORTED:
                self.err(n, "unsupported-command",
                         f"item {n}: command {it.command} is not supported in a PX4 mission")
                continue
            if it.command == DO_CHANGE_SPEED:
                v = float(it.param2)
                if math.isfinite(v) and v > 0:
                    speed, speed_set = v, True
                    if v > v_max + 1e-9:
                        self.err(n, "speed", f"item {n}: speed {v:g} m/s exceeds v_max "
                                 f"{v_max:g} m/s")
                    if self.vehicle == VehicleKind.FIXED_WING and v < FW_AIRSPD_MIN:
                        self.err(n, "speed-stall", f"item {n}: {v:g} m/s is below the "
                                 f"fixed-wing minimum airspeed {FW_AIRSPD_MIN:g} m/s "
                                 "(FW_AIRSPD_MIN)")
                continue
            if it.command not in NAV_PATH:
                continue
            if it.frame not in PX4_FRAMES:
                why = ("terrain-relative altitudes need terrain data PX4 does not use in "
                       "missions" if it.frame in TERRAIN_FRAMES else "not a global frame")
                self.err(n, "unsupported-frame", f"item {n}: frame {it.frame} is not "
                         f"supported for command {it.command} ({why})")
                continue
            if not (-90e7 <= it.x <= 90e7 and -180e7 <= it.y <= 180e7):
                self.err(n, "bad-position", f"item {n}: latitude {it.lat:g} / longitude "
                         f"{it.lon:g} is not a position on Earth")
                continue
            p = self.enu(it)
            z_rel = float(p[2]) + self.origin_alt - self.m.home[2]
            if not math.isfinite(p[2]):
                self.err(n, "altitude-unknown", f"item {n}: no altitude (NaN in frame "
                         f"{it.frame}); an altitude above terrain needs terrain data")
                continue
            if not speed_set and it.command not in TAKEOFFS and speed > v_max + 1e-9:
                self.err(n, "speed", f"item {n}: no DO_CHANGE_SPEED before this waypoint, so "
                         f"the vehicle flies at its default {speed:g} m/s "
                         f"({DEFAULT_SPEED_PARAM[self.vehicle]}), above v_max {v_max:g} m/s")
                speed_set = True  # say it once
            pts.append(_Point(it, p, z_rel, speed))
        return pts

    def takeoff_and_landing(self, items: tuple[MissionItem, ...], pts: list[_Point]) -> None:
        first = pts[0].item
        if first.command not in TAKEOFFS:
            self.err(first.seq, "takeoff-first", f"item {first.seq}: the first position item "
                     f"is command {first.command}, not a takeoff (NAV_TAKEOFF)")
        else:
            need = ALT_ACCEPTANCE[self.vehicle]
            if pts[0].z_rel < need:
                self.err(first.seq, "takeoff-altitude",
                         f"item {first.seq}: takeoff altitude {pts[0].z_rel:g} m above home is "
                         f"below the {need:g} m the vehicle must climb to count it reached")
        for q in pts[1:]:
            if q.item.command in TAKEOFFS:
                self.err(q.item.seq, "takeoff-first",
                         f"item {q.item.seq}: a takeoff after the mission has started")
        for k, q in enumerate(pts[:-1]):
            if q.item.command in LANDINGS:
                nxt = pts[k + 1].item.seq
                self.err(q.item.seq, "land-not-last",
                         f"item {q.item.seq}: landing is not the last position item "
                         f"(item {nxt} follows it)")
        last = pts[-1].item
        rtl_after = any(it.command == NAV_RETURN_TO_LAUNCH and it.seq > last.seq for it in items)
        if last.command not in LANDINGS and not rtl_after:
            self.warn(last.seq, "no-landing", f"item {last.seq}: the mission ends without a "
                      "landing or return to launch; PX4 then holds position there")

    def spacing(self, pts: list[_Point]) -> None:
        home = self.geo.from_geodetic(np.array([self.m.home]))[0]
        if pts:  # PX4 measures to the first item with a position, a takeoff too, and refuses
            d = float(np.linalg.norm(pts[0].p[:2] - home[:2]))
            if d > MIS_DIST_1WP:
                self.err(pts[0].item.seq, "first-waypoint-distance",
                         f"item {pts[0].item.seq}: first waypoint is {d:.0f} m from home; "
                         f"PX4 refuses a mission whose first waypoint is farther than "
                         f"{MIS_DIST_1WP:g} m (MIS_DIST_1WP)")
        for a, b in zip(pts, pts[1:], strict=False):
            d = float(np.linalg.norm(b.p[:2] - a.p[:2]))
            n = b.item.seq
            if d > MIS_DIST_WPS:
                self.warn(n, "waypoint-spacing", f"item {n}: {d:.0f} m from item {a.item.seq}; "
                          f"PX4's default limit is {MIS_DIST_WPS:g} m (MIS_DIST_WPS)")
            if b.item.command == NAV_WAYPOINT and a.item.command == NAV_WAYPOINT:
                acc = b.item.param2 if b.item.param2 > 0 else ACCEPTANCE_RADIUS[self.vehicle]
                d3 = float(np.linalg.norm(b.p - a.p))
                if d3 < acc:
                    self.warn(n, "waypoint-spacing",
                              f"item {n}: only {d3:.1f} m from item {a.item.seq}, inside its "
                              f"{acc:g} m acceptance radius: both count as reached at once")

    def legs(self, pts: list[_Point]) -> list[tuple[_Point, _Point, np.ndarray, np.ndarray]]:
        """Straight flight legs (start point, end point, a, b); a landing is approached at the
        previous altitude (the descent is vertical)."""
        out = []
        for a, b in zip(pts, pts[1:], strict=False):
            pa, pb = a.p.copy(), b.p.copy()
            if b.item.command in LANDINGS:
                pb[2] = pa[2]
            out.append((a, b, pa, pb))
        return out

    def fence(self, pts: list[_Point], legs: list) -> None:
        try:
            zones = fence_zones(self.m.fence, self.to_enu)
        except ValueError as e:
            self.err(-1, "fence-malformed", str(e))
            return
        for z in zones:
            ref = f" (fence item {z.first_item})" if z.first_item >= 0 else ""
            for q in pts:
                if z.breached_by(q.p, q.p):
                    where = "outside" if z.inclusion else "inside"
                    self.err(q.item.seq, "geofence", f"item {q.item.seq}: waypoint is {where} "
                             f"the {z.label}{ref}")
            for a, b, pa, pb in legs:
                if z.breached_by(pa, pb) and not z.breached_by(pa, pa) and \
                        not z.breached_by(pb, pb):
                    self.err(b.item.seq, "geofence", f"item {b.item.seq}: segment "
                             f"{a.item.seq}->{b.item.seq} crosses the {z.label}{ref}")

    def scenario_checks(self, pts: list[_Point], legs: list, items) -> None:
        m, w = self.scn.mission, self.scn.world
        nd = w.ndim
        for q in pts:
            n = q.item.seq
            if q.item.command in LANDINGS:
                continue  # it descends to the ground
            z = float(q.p[2])
            if z > m.h_max + 1e-6:
                self.err(n, "altitude-high", f"item {n}: altitude {z:g} m is above h_max "
                         f"{m.h_max:g} m")
            elif z < m.h_min - 1e-6:
                self.err(n, "altitude-low", f"item {n}: altitude {z:g} m is below h_min "
                         f"{m.h_min:g} m")
            if nd == 2 and w.altitude is not None and abs(z - w.altitude) > 1e-6:
                self.warn(n, "altitude-plane", f"item {n}: flies at {z:g} m but the 2-D "
                          f"scenario maps its obstacles at {w.altitude:g} m")
            if np.any(q.p[:nd] < -POSITION_TOL) or np.any(q.p[:nd] > w.extent + POSITION_TOL):
                self.err(n, "outside-world", f"item {n}: waypoint ({_xy(q.p)}) is outside the "
                         "scenario's world")
            d, node = w.nearest_occupied(q.p[:nd])
            if d < m.d_min - 1e-9:
                self.err(n, "clearance", f"item {n}: waypoint is {d:.1f} m from "
                         f"{w.obstacle_at(node)}, d_min is {m.d_min:g} m")
        for a, b, pa, pb in legs:
            d, node = w.segment_clearance(pa[:nd], pb[:nd])
            if d < m.d_min - 1e-9 and node is not None:
                seg = f"segment {a.item.seq}->{b.item.seq}"
                how = "passes through" if d <= POSITION_TOL else f"passes {d:.1f} m from"
                self.err(b.item.seq, "segment-clearance", f"item {b.item.seq}: {seg} {how} "
                         f"{w.obstacle_at(node)}, d_min is {m.d_min:g} m")
        rtl = [it for it in items if it.command == NAV_RETURN_TO_LAUNCH]
        if rtl and pts:
            self.rtl_leg(rtl[0], pts[-1])

    def rtl_leg(self, it: MissionItem, last: _Point) -> None:
        m, w = self.scn.mission, self.scn.world
        nd = w.ndim
        z = max(float(last.p[2]), RTL_RETURN_ALT + self.m.home[2] - self.origin_alt)
        home = self.geo.from_geodetic(np.array([self.m.home]))[0]
        a = np.array([last.p[0], last.p[1], z])
        b = np.array([home[0], home[1], z])
        what = (f"item {it.seq}: the return to launch (straight home at {z:g} m, PX4's "
                f"RTL_RETURN_ALT {RTL_RETURN_ALT:g} m by default)")
        if z > m.h_max + 1e-6:
            self.warn(it.seq, "rtl-path", f"{what} is above h_max {m.h_max:g} m")
        d, node = w.segment_clearance(a[:nd], b[:nd])
        if d < m.d_min - 1e-9 and node is not None:
            self.warn(it.seq, "rtl-path", f"{what} passes {d:.1f} m from "
                      f"{w.obstacle_at(node)}, d_min is {m.d_min:g} m")

    def fixed_wing(self, pts: list[_Point], legs: list) -> None:
        air = [lg for lg in legs if lg[1].item.command not in LANDINGS]
        # climb angle of every leg
        for a, b, pa, pb in air:
            dxy = float(np.linalg.norm(pb[:2] - pa[:2]))
            dz = float(pb[2] - pa[2])
            if abs(dz) < 1e-6:
                continue
            v = b.speed
            rate, name = (FW_T_CLMB_MAX, "FW_T_CLMB_MAX") if dz > 0 else \
                (FW_T_SINK_MAX, "FW_T_SINK_MAX")
            gmax = math.degrees(math.asin(min(1.0, rate / v)))
            g = math.degrees(math.atan2(abs(dz), dxy))
            if g > gmax + 1e-6:
                verb = "climbs" if dz > 0 else "descends"
                self.err(b.item.seq, "climb-angle",
                         f"item {b.item.seq}: segment {a.item.seq}->{b.item.seq} {verb} at "
                         f"{g:.1f} deg; at {v:g} m/s the aircraft {verb} at most {gmax:.1f} deg "
                         f"({name} {rate:g} m/s)")
        self.turns(air)
        for a, b, pa, pb in legs:
            if b.item.command in LANDINGS:
                dxy = float(np.linalg.norm(pb[:2] - pa[:2]))
                h = a.z_rel - b.z_rel if math.isfinite(b.z_rel) else a.z_rel
                slope = math.degrees(math.atan2(h, dxy))
                if slope > FW_LND_ANG + 1e-6:
                    need = h / math.tan(math.radians(FW_LND_ANG))
                    self.err(b.item.seq, "landing-slope",
                             f"item {b.item.seq}: fixed-wing landing descends {h:.0f} m over "
                             f"{dxy:.0f} m from item {a.item.seq} ({slope:.0f} deg); the glide "
                             f"slope is {FW_LND_ANG:g} deg (FW_LND_ANG): the approach must "
                             f"start at least {need:.0f} m before the landing point")

    def turns(self, air: list) -> None:
        """Each turn needs R tan(theta/2) of straight leg before and after it (the fillet the
        aircraft flies); adjacent turns share their leg. The fillet also cuts the corner, so
        its arc must keep d_min too."""
        if len(air) < 2:
            return
        tangent = [0.0] * (len(air) + 1)  # per vertex between air[k-1] and air[k]
        info: dict[int, tuple[float, float, float, np.ndarray, np.ndarray, np.ndarray]] = {}
        for k in range(1, len(air)):
            _, b, pa, pv = air[k - 1]
            _, c, _, pc = air[k]
            u, w_ = pv[:2] - pa[:2], pc[:2] - pv[:2]
            lu, lw = float(np.linalg.norm(u)), float(np.linalg.norm(w_))
            if lu < 1e-6 or lw < 1e-6:
                continue
            cosang = float(np.clip(u @ w_ / (lu * lw), -1.0, 1.0))
            theta = math.acos(cosang)  # heading change
            if theta < math.radians(1.0):
                continue
            r = turn_radius(c.speed, self.bank)
            t = math.inf if theta > math.radians(179.0) else r * math.tan(theta / 2)
            tangent[k] = t
            info[k] = (theta, r, t, pv, u / lu, w_ / lw)
        for k, (theta, r, t, pv, du, dw) in info.items():
            vertex = air[k - 1][1].item.seq
            v = air[k][1].speed
            for j in (k - 1, k):  # the legs into and out of the turn
                a, b, pa, pb = air[j]
                length = float(np.linalg.norm(pb[:2] - pa[:2]))
                other = tangent[j] if j == k - 1 else tangent[j + 1]
                if t + other > length + 1e-6:
                    need = "cannot be flown" if math.isinf(t) else \
                        f"needs {t:.1f} m of straight leg before and after it"
                    self.err(vertex, "turn-radius",
                             f"item {vertex}: a {math.degrees(theta):.0f} deg turn at {v:g} m/s "
                             f"{need} (turn radius {r:.1f} m at {self.bank:g} deg bank), but "
                             f"segment {a.item.seq}->{b.item.seq} is only {length:.1f} m long")
                    break
            else:
                if self.scn is not None:
                    self.fillet_clearance(vertex, theta, r, pv, du, dw)

    def fillet_clearance(self, vertex: int, theta: float, r: float, pv: np.ndarray,
                         du: np.ndarray, dw: np.ndarray) -> None:
        m, w = self.scn.mission, self.scn.world
        nd = w.ndim
        t = r * math.tan(theta / 2)
        p0 = pv[:2] - du * t  # where the arc starts
        left = np.array([-du[1], du[0]])
        side = 1.0 if (du[0] * dw[1] - du[1] * dw[0]) > 0 else -1.0
        center = p0 + side * r * left
        a0 = math.atan2(p0[1] - center[1], p0[0] - center[0])
        angles = a0 + side * np.linspace(0.0, theta, 17)
        arc = np.column_stack([center[0] + r * np.cos(angles), center[1] + r * np.sin(angles),
                               np.full(len(angles), pv[2])])
        d = w.clearance_at(arc[:, :nd])
        i = int(np.argmin(d))
        if d[i] < m.d_min - 1e-9:
            _, node = w.nearest_occupied(arc[i, :nd])
            cut = r * (1 / math.cos(theta / 2) - 1)
            self.err(vertex, "turn-clearance",
                     f"item {vertex}: the fixed-wing turn (radius {r:.1f} m) cuts the corner by "
                     f"{cut:.1f} m and passes {d[i]:.1f} m from {w.obstacle_at(node)}, d_min "
                     f"is {m.d_min:g} m")


def _xy(p: np.ndarray) -> str:
    return ", ".join(f"{v:.1f}" for v in p)


def check(mission: Mission, scenario=None, vehicle: str | None = None, *,
          bank_deg: float = FW_BANK_DEG) -> Report:
    """The feasibility report of ``mission`` (against ``scenario`` when given).

    ``vehicle`` overrides the scenario's, which overrides the mission's.
    """
    v = vehicle or (scenario.mission.vehicle if scenario is not None else mission.vehicle)
    if v not in tuple(VehicleKind):
        raise UserError(f"unknown vehicle {v!r} (expected one of: {', '.join(VehicleKind)})")
    return Report(_Checker(mission, scenario, v, bank_deg).run(), v)


# -- as the vehicle's upload validator ---------------------------------------------------------
_RESULT = {
    "UNSUPPORTED": ("unsupported-command",),
    "UNSUPPORTED_FRAME": ("unsupported-frame",),
    "INVALID_PARAM7": ("altitude-high", "altitude-low", "altitude-unknown", "takeoff-altitude"),
    "INVALID_PARAM2": ("speed", "speed-stall"),
    "INVALID_PARAM5_X": ("bad-position", "outside-world"),
    "INVALID": ("mission-type", "invalid-value"),
    # safety breaches: the vehicle refuses to fly them
    "DENIED": ("clearance", "segment-clearance", "turn-clearance", "geofence"),
}
RESULT_OF_CODE = {code: getattr(mavlink, f"MAV_MISSION_{name}")
                  for name, codes in _RESULT.items() for code in codes}


def validator(home: tuple[float, float, float], scenario=None, vehicle: str | None = None
              ) -> Callable[[int, tuple[MissionItem, ...]], tuple[int, str]]:
    """A :class:`flight.mission_protocol.MissionServer` validator: a mission upload is refused
    with the first error's MAV_MISSION_RESULT (MAV_MISSION_INVALID by default) and message."""
    def validate(mission_type: int, items: tuple[MissionItem, ...]) -> tuple[int, str]:
        if not items:
            return mavlink.MAV_MISSION_ACCEPTED, ""
        for it in items:
            why = wire_problem(it)
            if why:
                kind = MISSION_TYPE_NAMES.get(mission_type, "mission")
                return mavlink.MAV_MISSION_INVALID, f"{kind} item {it.seq}: {why}"
        if mission_type == MISSION:
            report = check(Mission(home, items), scenario, vehicle)
            if report.errors:
                e = report.errors[0]
                return RESULT_OF_CODE.get(e.code, mavlink.MAV_MISSION_INVALID), e.message
        elif mission_type == FENCE:
            geo = scenario.world if scenario is not None else \
                World(np.zeros((1, 1), dtype=bool), 1.0, Origin(*home))
            try:
                fence_zones(items, geo.from_geodetic)
            except ValueError as e:
                return mavlink.MAV_MISSION_INVALID, str(e)
        elif mission_type == RALLY:
            for it in items:
                if it.command != NAV_RALLY_POINT or it.frame not in RELATIVE_FRAMES | AMSL_FRAMES:
                    return mavlink.MAV_MISSION_UNSUPPORTED, f"rally item {it.seq}: command " \
                        f"{it.command} in frame {it.frame} is not a rally point"
        return mavlink.MAV_MISSION_ACCEPTED, ""
    return validate
