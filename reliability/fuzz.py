"""The fuzzing campaign: generated and mutated inputs fed to every way data gets into uavtp,
and the counts that prove none of them crashes it, hangs it or slips an invalid mission in.

Targets (hypothesis draws every case from the seed, so a run of the same code repeats exactly;
hypothesis also draws literals it finds in the source of our loaded modules, so editing the code
can change which cases a seed gives):

* ``scenario``: scenario TOMLs mutated from the shipped ones and from small worlds with every
  obstacle kind (values swapped for hostile ones, keys deleted or added, text bytes flipped,
  cut or inserted), read by :func:`planner.scenario.load_scenario`; the accepted ones then go
  through what ``uavtp world`` and ``uavtp plan -a astar --json --plan`` do, in process
  (:mod:`reliability.scenario_target`, :mod:`reliability.pipeline`).
* ``map``: scenarios whose Moving AI ``.map`` / ``.3dmap`` file is mutated (headers, rows,
  voxels, bytes).
* ``plan``: QGroundControl ``.plan`` files (the QGC test files and our own), mutated as JSON
  and as bytes, read by :func:`flight.plan_file.read_mission`
  (:mod:`reliability.mission_file_target`).
* ``wpl``: ``QGC WPL 110`` files, mutated field by field and as bytes.
* ``mavlink``: byte streams sent over UDP to a running :class:`sim.px4.endpoint.Endpoint`: random
  bytes, valid frames of any message with random fields, mission and command frames with
  hostile fields, truncated and bit-flipped frames, MAVLink 1 frames, and whole uploads of
  mutated missions (:mod:`reliability.mavlink_streams`). After each stream the endpoint must
  still answer a command (:mod:`reliability.endpoint_target`).
* ``mavlink-signed``: the same streams, unsigned, to an endpoint that requires signing.

Nine systematic classes enumerate their cases instead of drawing them (``--sample N`` runs a
seeded N of each; by default all):

* ``writes``: every kind of file uavtp writes, killed (at every stage, by SIGXFSZ at a byte
  and by a real SIGKILL) or failing (file size limit, a full tmpfs) mid-write, over an older
  version (:mod:`reliability.write_faults`): the old file or the whole new one must remain.
* ``devices``: devices, FIFOs, sockets, links, sparse files over the limit given to every
  reader (:mod:`reliability.special_inputs`).
* ``extremes``: every numeric field of every format set to each extreme value
  (:mod:`reliability.numeric_extremes`).
* ``permissions``: every writer and reader run as an unprivileged user against files and
  folders it may not use (:mod:`reliability.permissions`; needs root to switch users).

and five of hostile ground stations, each against a fresh endpoint:

* ``signing``: forged, replayed, future-dated and stale signed frames, on every link id
  (:mod:`reliability.signed_abuse`): none obeyed, nobody locked out.
* ``uploaders``: two stations uploading at once, same ids or not, in seeded orders
  (:mod:`reliability.concurrent_uploads`): never a mixed list.
* ``replies``: one station's answers never reach another (:mod:`reliability.addressed_replies`).
* ``large-uploads``: up to 10 000 items, and a slow check, timed against the heartbeats;
  ``floods``: the client table flooded from up to 500 addresses (:mod:`reliability.peer_load`).
* ``long-flights``: a served vehicle's memory over loiters of 1-6 simulated hours
  (:mod:`reliability.long_flight`).

Each input ends as a *clean error* (a one-line :class:`planner.errors.UserError`, or for the
endpoint a datagram dropped and counted), *accepted*, a *crash* (any other exception, a
multi-line message, or a dead endpoint), a *hang* (over the time limit, or an endpoint that
stops answering) or an *invalid mission accepted* (an accepted input that breaks an invariant
checked here independently: a mission item MAVLink cannot carry, a latitude out of range, a
file that does not read back the same, a scenario whose start is not traversable, a planned
path with an illegal move, a stored mission the vehicle never received whole or that leaves
the world, the altitude band or d_min: :mod:`reliability.invariants`).

    python -m reliability.fuzz [--seed N] [--cases N] [--sample N] [--targets a,b]
                               [--json FILE] [--save DIR]

``--cases`` is the total over the drawn targets (default 10 500); ``--save DIR`` writes the
inputs that crashed, hung or were accepted invalid (or, for ``writes``, lost a file) there.
Run from a checkout with the test extra (hypothesis; see :mod:`reliability`).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path
from typing import TextIO

import numpy as np
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import seed as hypothesis_seed

from flight.link import quiet_mavsdk_logs
from planner.files import write_bytes, write_json
from reliability import (
    addressed_replies,
    concurrent_uploads,
    long_flight,
    numeric_extremes,
    peer_load,
    permissions,
    signed_abuse,
    special_inputs,
    write_faults,
)
from reliability.endpoint_target import EndpointRunner
from reliability.mavlink_streams import stream
from reliability.mission_file_target import MissionFileRunner, plan_cases, wpl_cases
from reliability.outcomes import Tally
from reliability.scenario_target import ScenarioRunner, scenario_cases, scenario_corpus

# the share of the cases each target gets
SHARES = {"scenario": 0.27, "map": 0.08, "plan": 0.22, "wpl": 0.18, "mavlink": 0.17,
          "mavlink-signed": 0.08}

# the systematic classes: (every case, the runner of one case)
SYSTEMATIC = {
    "writes": (write_faults.cases, write_faults.WriteFaultRunner),
    "devices": (special_inputs.cases, special_inputs.SpecialInputRunner),
    "extremes": (numeric_extremes.cases, numeric_extremes.ExtremeRunner),
    "permissions": (permissions.cases, permissions.PermissionRunner),
    "signing": (signed_abuse.cases, signed_abuse.SignedAbuseRunner),
    "uploaders": (concurrent_uploads.cases, concurrent_uploads.ConcurrentUploadRunner),
    "replies": (addressed_replies.cases, addressed_replies.AddressedReplyRunner),
    "large-uploads": (peer_load.upload_cases, peer_load.LargeUploadRunner),
    "floods": (peer_load.flood_cases, peer_load.FloodRunner),
    "long-flights": (long_flight.cases, long_flight.LongFlightRunner),
}

LABELS = {"scenario": "scenario TOML", "map": "Moving AI map", "plan": ".plan file",
          "wpl": "WPL 110 file", "mavlink": "MAVLink stream", "mavlink-signed":
          "MAVLink, signing on", "writes": "kill / full disk", "devices": "devices, FIFOs",
          "extremes": "numeric extremes", "permissions": "as another user",
          "signing": "signed-frame abuse", "uploaders": "concurrent uploaders",
          "replies": "addressed replies", "large-uploads": "large uploads",
          "floods": "client-table floods", "long-flights": "long flights, memory watched"}


def split_cases(total: int, targets: list[str]) -> dict[str, int]:
    """``total`` cases shared out over the drawn ``targets`` by :data:`SHARES` (at least one
    each); the systematic ones are left out (see :func:`sample`)."""
    drawn = [t for t in targets if t in SHARES]
    share = sum(SHARES[t] for t in drawn)
    n = {t: max(1, round(total * SHARES[t] / share)) for t in drawn}
    return n


def sample(cases: list, n: int | None, seed: int) -> list:
    """``n`` of a systematic class's ``cases`` (all when ``n`` is None or not fewer), chosen
    by ``seed`` and kept in their order."""
    if n is None or n >= len(cases):
        return cases
    import random

    keep = sorted(random.Random(seed).sample(range(len(cases)), n))
    return [cases[i] for i in keep]


def run_cases(strategy, n: int, seed: int, body) -> None:
    """Draw ``n`` cases of ``strategy`` (seeded) and call ``body(case)`` on each; ``body``
    never raises (outcomes are tallied)."""
    if n <= 0:
        return

    @hypothesis_seed(seed)
    @settings(max_examples=n, database=None, deadline=None, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck), print_blob=False)
    @given(strategy)
    def drive(case):
        body(case)

    drive()


def warm_up() -> None:
    """Plan once with every algorithm in a tiny 2-D and 3-D world, so that the numba
    kernels compile before any timed case (a first compile on a fresh checkout and a busy
    machine can take longer than the per-input limit and would read as a hang)."""
    from planner import algorithms, plan
    from planner.world import World

    for shape in ((6, 6), (4, 4, 4)):
        w = World(np.zeros(shape, dtype=bool), 1.0)
        goal = tuple(n - 1 for n in shape)
        for name in algorithms():
            plan(w, (0,) * len(shape), goal, name)


def campaign(cases: dict[str, int | None], seed: int = 1) -> dict[str, Tally]:
    """Run every target for its number of cases (a systematic class: None for all of its
    cases); the tallies by target."""
    warm_up()
    out = {}
    with tempfile.TemporaryDirectory(prefix="uavtp-fuzz-") as d:
        folder = Path(d)
        for k, (name, n) in enumerate(cases.items()):
            tally = Tally(name)
            out[name] = tally
            target_seed = seed * 1000 + k
            if name in SYSTEMATIC:
                every, runner_class = SYSTEMATIC[name]
                runner = runner_class(tally, folder)
                try:
                    for case in sample(every(), n, target_seed):
                        runner(case)
                finally:
                    getattr(runner, "close", lambda: None)()
            elif name in ("scenario", "map"):
                corpus = scenario_corpus()
                run_cases(scenario_cases(corpus, name == "map"), n, target_seed,
                          ScenarioRunner(tally, folder))
            elif name == "plan":
                run_cases(plan_cases(), n, target_seed, MissionFileRunner(tally, folder,
                                                                          ".plan"))
            elif name == "wpl":
                run_cases(wpl_cases(), n, target_seed, MissionFileRunner(tally, folder,
                                                                         ".waypoints"))
            elif name in ("mavlink", "mavlink-signed"):
                runner = EndpointRunner(tally, signed=name == "mavlink-signed")
                try:
                    run_cases(stream(runner.base.items), n, target_seed, runner)
                finally:
                    runner.close()
            else:
                raise ValueError(f"unknown target {name!r}")
    return out


def table(tallies: dict[str, Tally]) -> list[str]:
    head = (f"{'target':<20} {'inputs':>7} {'clean errors':>13} {'accepted':>9} "
            f"{'crashes':>8} {'hangs':>6} {'invalid accepted':>17} {'max s':>6}")
    rows = [head, "-" * len(head)]
    total = Tally("total")
    for t in tallies.values():
        total.counts.update(t.counts)
        total.max_s = max(total.max_s, t.max_s)
        rows.append(_row(LABELS.get(t.name, t.name), t))
    rows += ["-" * len(head), _row("total", total)]
    return rows


def _row(label: str, t: Tally) -> str:
    c = t.counts
    return (f"{label:<20} {t.tried:>7} {c['clean']:>13} {c['accepted']:>9} {c['crash']:>8} "
            f"{c['hang']:>6} {c['invalid']:>17} {t.max_s:>6.2f}")


def report(tallies: dict[str, Tally], seed: int, wall: float, out: TextIO) -> None:
    """The table, each target's notes and its first failing examples."""
    print(f"uavtp fuzzing campaign, seed {seed}, {wall:.0f} s", file=out)
    print("\n".join(table(tallies)), file=out)
    for t in tallies.values():
        if t.notes:
            print(f"  {t.name}: " + ", ".join(f"{k} {v}" for k, v in sorted(t.notes.items())),
                  file=out)
        for e in t.examples[:5]:
            print(f"  {t.name} {e['outcome']}: {e['detail'][:300]}", file=out)


def save_examples(tallies: dict[str, Tally], folder: Path) -> None:
    """The inputs that crashed, hung or were accepted invalid, one file each."""
    for t in tallies.values():
        for n, e in enumerate(t.examples):
            if e["data"] is not None:
                write_bytes(folder / f"{t.name}-{e['outcome']}-{n}.bin", e["data"])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m reliability.fuzz",
                                description=__doc__.split("\n")[0])
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--cases", type=int, default=10_500, help="total over the drawn targets")
    p.add_argument("--sample", type=int, metavar="N",
                   help="cases of each systematic class (default: all of them)")
    p.add_argument("--targets", default=",".join([*SHARES, *SYSTEMATIC]),
                   help=f"comma-separated (default: {','.join([*SHARES, *SYSTEMATIC])})")
    p.add_argument("--json", metavar="FILE", help="write the counts as JSON ('-' for stdout)")
    p.add_argument("--save", metavar="DIR", help="write failing inputs to DIR")
    a = p.parse_args(argv)
    targets = [t.strip() for t in a.targets.split(",") if t.strip()]
    unknown = [t for t in targets if t not in SHARES and t not in SYSTEMATIC]
    if unknown or a.cases < 1 or (a.sample is not None and a.sample < 1):
        print(f"python -m reliability.fuzz: unknown target {unknown[0]!r}" if unknown else
              "python -m reliability.fuzz: --cases and --sample must be >= 1", file=sys.stderr)
        return 2
    if a.save and not Path(a.save).is_dir():
        print(f"python -m reliability.fuzz: --save {a.save}: not a folder", file=sys.stderr)
        return 2
    quiet_mavsdk_logs()
    t0 = time.perf_counter()
    counts: dict[str, int | None] = dict(split_cases(a.cases, targets))
    counts.update({t: a.sample for t in targets if t in SYSTEMATIC})
    tallies = campaign(counts, a.seed)
    wall = time.perf_counter() - t0
    report(tallies, a.seed, wall, sys.stderr if a.json == "-" else sys.stdout)
    if a.save:
        save_examples(tallies, Path(a.save))
    if a.json:
        doc = {"seed": a.seed, "wall_s": round(wall, 1),
               "targets": {k: v.to_json() for k, v in tallies.items()}}
        write_json(doc, a.json)
    return 1 if any(t.failures for t in tallies.values()) else 0


if __name__ == "__main__":
    sys.exit(main())
