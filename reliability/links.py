"""Mission transfers over lossy links: upload and download success and time for MAVSDK 4 and
our pymavlink client, through :class:`reliability.relay.Relay` dropping datagrams both ways,
with the vehicle's side checked after every upload.

For each client, mission size (50 and 500 items) and loss rate (0, 10, 20, 30 % each way) one
endpoint and one relay run; the client connects once and uploads ``--trials`` missions in a
row, each different from the one before (its altitude changes), then downloads what it
uploaded. After every upload the endpoint's stored list is compared with the new and the
previous mission:

* ``ok``: the client says done and the vehicle stores the new mission;
* ``kept``: the client failed and the vehicle still stores the previous one (as it must);
* ``late``: the client failed but the vehicle stored the new mission whole (its final ACK
  was lost three times over);
* ``lost``: anything else (a partial list, a mix, nothing, or a client that says done for a
  list the vehicle does not have): must be 0.

    python -m reliability.links [--trials 20] [--loss 0,10,20,30] [--sizes 50,500]
                          [--clients mavsdk,pymavlink] [--seed 1] [--workers 4] [--json FILE]

Configurations run in parallel worker processes (the time is mostly waiting for lost
datagrams); each has its own endpoint, relay and client on free loopback ports.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from multiprocessing import get_context

from planner.files import write_json

CLIENTS = ("mavsdk", "pymavlink")
SETTLE_S = 8.0  # after a failed upload: time for the vehicle to finish or give up


def survey_scenario():
    """An open 500 m x 500 m x 60 m world at 10 m nodes: room for a 500-item survey (and a
    day's flight for the longest)."""
    from planner.scenario import parse_scenario

    return parse_scenario({
        "world": {"size": [51, 51, 7], "resolution": 10.0},
        "mission": {"start": [10, 10, 20], "goal": [480, 480, 20], "h_min": 5.0,
                    "h_max": 60.0, "v_max": 12.0, "d_min": 0.0, "cruise_speed": 8.0,
                    "max_duration": 86400.0}},  # a long survey is allowed to take long
        "<reliability.links>")


def survey(scn, n: int, altitude: float = 20.0):
    """An ``n``-item lawnmower survey: takeoff, speed, ``n - 3`` waypoints (rows 20 m apart,
    points 25 m apart), land."""
    from flight import mission as fm
    from sim.vehicle import GeoFrame

    geo = GeoFrame(scn.world.origin)

    def at(cmd: int, x: float, y: float, z: float, **kw) -> fm.MissionItem:
        lat, lon, _ = geo.geodetic(x, y, 0.0)
        return fm.MissionItem(0, fm.FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, x=round(lat * 1e7),
                              y=round(lon * 1e7), z=z, **kw)

    pts = []
    for k in range(n - 3):
        row, col = divmod(k, 20)
        x = 10.0 + 25.0 * (col if row % 2 == 0 else 19 - col)
        pts.append((x, 10.0 + 20.0 * row))
    items = [at(fm.NAV_TAKEOFF, 10.0, 10.0, altitude),
             fm.MissionItem(0, fm.FRAME_MISSION, fm.DO_CHANGE_SPEED, param1=1.0, param2=8.0,
                            param3=-1.0)]
    items += [at(fm.NAV_WAYPOINT, x, y, altitude, param2=2.0) for x, y in pts]
    items.append(at(fm.NAV_LAND, *pts[-1], 0.0))
    o = scn.world.origin
    return fm.Mission((o.lat, o.lon, o.alt), fm.resequence(items, fm.MISSION))


@dataclass
class Config:
    client: str
    items: int
    loss: float  # per direction
    trials: int
    seed: int


@dataclass
class Result:
    config: Config
    upload_s: list[float] = field(default_factory=list)  # successful uploads
    download_s: list[float] = field(default_factory=list)  # successful downloads
    outcomes: dict[str, int] = field(default_factory=lambda: {"ok": 0, "kept": 0, "late": 0,
                                                              "lost": 0})
    downloads_ok: int = 0
    errors: list[str] = field(default_factory=list)
    wall_s: float = 0.0

    def to_json(self) -> dict:
        c = self.config
        return {"client": c.client, "items": c.items, "loss": c.loss, "trials": c.trials,
                "seed": c.seed, "uploads_ok": self.outcomes["ok"], **self.outcomes,
                "upload_s": _stats(self.upload_s), "downloads_ok": self.downloads_ok,
                "download_s": _stats(self.download_s), "errors": self.errors[:5],
                "wall_s": round(self.wall_s, 1)}


def _stats(xs: list[float]) -> dict:
    if not xs:
        return {"median": None, "max": None}
    return {"median": round(statistics.median(xs), 3), "max": round(max(xs), 3)}


def _same(a, b) -> bool:
    from flight import mission as fm

    return len(a) == len(b) and all(fm.same_on_wire(x, y, ignore_current=True)
                                    for x, y in zip(a, b, strict=True))


def _settle(ep, timeout: float = SETTLE_S) -> None:
    """Wait until the vehicle is not in the middle of an upload (it finishes or gives up)."""
    deadline = time.monotonic() + timeout
    while ep.autopilot.server.upload is not None and time.monotonic() < deadline:
        time.sleep(0.05)


def run_config(c: Config) -> Result:
    """All the trials of one client, mission size and loss rate."""
    from flight import link as fl
    from flight import mission as fm
    from flight.errors import LinkError
    from reliability.relay import Faults, Relay
    from sim.px4.endpoint import Endpoint

    fl.quiet_mavsdk_logs()
    res = Result(c)
    t_start = time.perf_counter()
    scn = survey_scenario()
    missions = [survey(scn, c.items, 20.0 + (k % 10)) for k in range(c.trials + 1)]
    faults = Faults(drop=c.loss)
    with Endpoint(scn) as ep:
        server = ep.autopilot.server
        direct = fl.open_link(ep.url, "pymavlink", timeout_s=10)  # the previous mission
        try:
            direct.upload(fm.MISSION, missions[0].items)
        finally:
            direct.close()
        seed = c.seed * 1000 + int(round(c.loss * 100)) * 10 + c.items
        with Relay(("127.0.0.1", ep.port), up=faults, down=faults, seed=seed) as relay:
            link = fl.open_link(relay.url, c.client, timeout_s=30)
            try:
                for k in range(1, c.trials + 1):
                    _trial(link, ep, server, missions[k], res, LinkError)
            finally:
                link.close()
    res.wall_s = time.perf_counter() - t_start
    return res


def _trial(link, ep, server, new, res: Result, LinkError) -> None:
    from flight import mission as fm

    prev = server.items(fm.MISSION)
    t0 = time.perf_counter()
    try:
        link.upload(fm.MISSION, new.items)
        ok, why = True, ""
    except LinkError as e:
        ok, why = False, str(e)
    dt = time.perf_counter() - t0
    if not ok:
        _settle(ep)
    now = server.items(fm.MISSION)
    if ok and _same(now, new.items):
        res.outcomes["ok"] += 1
        res.upload_s.append(dt)
    elif not ok and _same(now, prev):
        res.outcomes["kept"] += 1
    elif not ok and _same(now, new.items):
        res.outcomes["late"] += 1
    else:
        res.outcomes["lost"] += 1
        res.errors.append(f"lost: client {'ok' if ok else why}; vehicle has {len(now)} items")
    if why and len(res.errors) < 5:
        res.errors.append(why)
    t0 = time.perf_counter()
    try:
        got = link.download(fm.MISSION)
    except LinkError as e:
        if len(res.errors) < 5:
            res.errors.append(str(e))
        return
    dt = time.perf_counter() - t0
    if _same(got, server.items(fm.MISSION)):
        res.downloads_ok += 1
        res.download_s.append(dt)


def table(results: list[Result]) -> list[str]:
    head = (f"{'client':<10} {'items':>5} {'loss':>5} {'upload ok':>10} {'median s':>9} "
            f"{'max s':>7} {'download ok':>12} {'median s':>9} {'max s':>7} "
            f"{'kept':>5} {'late':>5} {'lost':>5}")
    rows = [head, "-" * len(head)]
    for r in results:
        c, o = r.config, r.outcomes
        up, down = _stats(r.upload_s), _stats(r.download_s)
        rows.append(f"{c.client:<10} {c.items:>5} {c.loss * 100:>4.0f}% "
                    f"{o['ok']:>4}/{c.trials:<5} {_f(up['median']):>9} {_f(up['max']):>7} "
                    f"{r.downloads_ok:>6}/{c.trials:<5} {_f(down['median']):>9} "
                    f"{_f(down['max']):>7} {o['kept']:>5} {o['late']:>5} {o['lost']:>5}")
    return rows


def _f(v: float | None) -> str:
    return "-" if v is None else f"{v:.2f}"


def _floats(text: str, scale: float = 1.0) -> list[float]:
    try:
        return [float(v) * scale for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}"
                                         ) from None


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m reliability.links",
                                description=__doc__.split("\n")[0])
    p.add_argument("--trials", type=int, default=20)
    p.add_argument("--loss", type=lambda s: _floats(s, 0.01), default=[0.0, 0.1, 0.2, 0.3],
                   help="per-direction loss in %% (default 0,10,20,30)")
    p.add_argument("--sizes", type=lambda s: [int(v) for v in _floats(s)], default=[50, 500])
    p.add_argument("--clients", default=",".join(CLIENTS))
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--workers", type=int, default=4)
    p.add_argument("--json", metavar="FILE", help="write the results as JSON ('-': stdout)")
    a = p.parse_args(argv)
    clients = [c.strip() for c in a.clients.split(",") if c.strip()]
    bad = [c for c in clients if c not in CLIENTS]
    if bad or a.trials < 1 or a.workers < 1 or any(not 0 <= x < 1 for x in a.loss) or \
            any(n < 4 for n in a.sizes):
        print("python -m reliability.links: bad arguments (clients mavsdk,pymavlink; trials and "
              "workers >= 1; loss in [0, 100); sizes >= 4)", file=sys.stderr)
        return 2
    configs = [Config(c, n, x, a.trials, a.seed) for c in clients for n in a.sizes
               for x in a.loss]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=a.workers, mp_context=get_context("spawn")) as pool:
        results = list(pool.map(run_config, configs))
    wall = time.perf_counter() - t0
    out = sys.stderr if a.json == "-" else sys.stdout
    print(f"mission transfers through a lossy relay, {a.trials} trials each, seed {a.seed}, "
          f"{wall:.0f} s", file=out)
    print("\n".join(table(results)), file=out)
    lost = sum(r.outcomes["lost"] for r in results)
    failed = sum(r.outcomes["kept"] + r.outcomes["late"] for r in results)
    print(f"failed uploads: {failed}; the vehicle kept the previous mission or stored the new "
          f"one whole after each; lost missions: {lost}", file=out)
    if a.json:
        write_json({"seed": a.seed, "wall_s": round(wall, 1),
                    "results": [r.to_json() for r in results]}, a.json)
    return 1 if lost else 0


if __name__ == "__main__":
    sys.exit(main())
