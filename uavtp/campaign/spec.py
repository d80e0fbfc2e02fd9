"""The campaign file (docs/formats.md §1, *Campaign files*): one ``[campaign]`` table.

```toml
[campaign]
name = "nightly"
scenarios = ["missions/paper_3d.toml"]   # relative to this file
algorithms = ["aco-apf", "astar"]
seeds = 5                                # 1..5, or a list [1, 7, 9]
winds = ["0", "6@270", "10@270:moderate"]
vehicle = "scenario"                     # or "multirotor" / "fixed-wing"
link = "none"                            # or "mavsdk" / "pymavlink"
stages = ["plan", "check", "fly", "replay"]
```

Only ``scenarios`` and ``algorithms`` are required. Every error is one line naming the file,
the key and the reason or bound (``nightly.toml: campaign.seeds: must be in [1, 10000], got
0``), exit status 2.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from planner import files
from planner.errors import UserError
from planner.wind import Wind

CAMPAIGN = files.FileKind("a campaign file", 1 << 20)  # a grid of names: 1 MiB is plenty
KEYS = ("name", "scenarios", "algorithms", "seeds", "winds", "vehicle", "link", "stages")
STAGES = ("plan", "check", "fly", "replay")
# what each stage needs before it: check and fly take the planned mission, replay the flight
NEEDS = {"check": "plan", "fly": "plan", "replay": "fly"}
VEHICLES = ("scenario", "multirotor", "fixed-wing")
LINKS = ("none", "mavsdk", "pymavlink")
MAX_SEEDS = 10_000  # seeds = N runs 1..N
MAX_SEED = 2**32 - 1  # as `uavtp plan --seed`
MAX_LIST = 1_000  # scenarios, algorithms, winds
MAX_CELLS = 1_000_000
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")


@dataclass(frozen=True)
class Campaign:
    """A campaign file, checked: scenario paths resolved against the file's folder."""

    source: str
    name: str
    scenarios: tuple[str, ...]
    algorithms: tuple[str, ...]
    seeds: tuple[int, ...]
    winds: tuple[str, ...]
    vehicle: str
    link: str
    stages: tuple[str, ...]

    @property
    def size(self) -> int:
        """The number of cells of the grid."""
        return len(self.scenarios) * len(self.algorithms) * len(self.seeds) * len(self.winds)

    def to_json(self) -> dict[str, Any]:
        return {"source": self.source, "name": self.name, "scenarios": list(self.scenarios),
                "algorithms": list(self.algorithms), "seeds": list(self.seeds),
                "winds": list(self.winds), "vehicle": self.vehicle, "link": self.link,
                "stages": list(self.stages)}


class _Reader:
    def __init__(self, source: str, table: dict[str, Any]) -> None:
        self.source, self.table = source, table

    def fail(self, key: str, reason: str) -> UserError:
        return UserError(f"{self.source}: campaign.{key}: {reason}")

    def strings(self, key: str, default: list[str] | None = None) -> list[str]:
        v = self.table.get(key, default)
        if v is None:
            raise self.fail(key, "missing (a list of strings)")
        if isinstance(v, str):
            v = [v]
        if not isinstance(v, list) or not v:
            raise self.fail(key, f"must be a non-empty list of strings, got {_show(v)}")
        if len(v) > MAX_LIST:
            raise self.fail(key, f"at most {MAX_LIST} entries, got {len(v)}")
        for i, x in enumerate(v):
            if not isinstance(x, str) or not x:
                raise self.fail(f"{key}[{i}]", f"must be a non-empty string, got {_show(x)}")
        seen = set()
        for i, x in enumerate(v):
            if x in seen:
                raise self.fail(f"{key}[{i}]", f"{x[:40]!r} is given twice")
            seen.add(x)
        return list(v)

    def choice(self, key: str, allowed: tuple[str, ...], default: str) -> str:
        v = self.table.get(key, default)
        if v not in allowed:
            raise self.fail(key, f"must be one of {', '.join(map(repr, allowed))}, got "
                            f"{_show(v)}")
        return v


def _show(v: Any) -> str:
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, int | float):
        return f"{v:g}" if isinstance(v, float) or abs(v) < 10**20 else "a huge number"
    if isinstance(v, str):
        return repr(v[:40] + ("..." if len(v) > 40 else ""))
    return {list: "a list", dict: "a table"}.get(type(v), type(v).__name__)


def load_campaign(path: str | Path) -> Campaign:
    """Read and check a campaign file (scenarios are checked to exist here and loaded by
    the caller, whose errors name their own files)."""
    src = str(path)
    text = files.read_user_text(path, CAMPAIGN)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise UserError(f"{src}: invalid TOML: {e}") from None
    except ValueError as e:  # an integer of more than 4300 digits
        raise UserError(f"{src}: invalid TOML: {str(e).split(';')[0]}") from None
    extra = sorted(set(data) - {"campaign"})
    if extra:
        raise UserError(f"{src}: {extra[0]}: unknown table (a campaign file has one "
                        "[campaign] table)")
    table = data.get("campaign")
    if not isinstance(table, dict):
        raise UserError(f"{src}: campaign: missing (a campaign file has one [campaign] table)")
    rd = _Reader(src, table)
    unknown = sorted(set(table) - set(KEYS))
    if unknown:
        raise rd.fail(unknown[0], f"unknown key (expected: {', '.join(KEYS)})")
    name = table.get("name", Path(src).stem)
    if not isinstance(name, str) or not NAME.fullmatch(name):
        raise rd.fail("name", f"must be 1-64 letters, digits, '.', '_' or '-', got "
                      f"{_show(name)}")
    folder = Path(src).resolve().parent
    scenarios = []
    for i, s in enumerate(rd.strings("scenarios")):
        p = folder / s
        if not p.is_file():
            raise rd.fail(f"scenarios[{i}]", f"{s[:80]}: no such file (relative to "
                          f"{folder})")
        scenarios.append(str(p))
    if len(set(scenarios)) < len(scenarios):
        raise rd.fail("scenarios", "names the same file twice")
    algorithms = rd.strings("algorithms")
    from planner.api import ALGORITHM_MODULES

    for i, a in enumerate(algorithms):
        if a not in ALGORITHM_MODULES:
            raise rd.fail(f"algorithms[{i}]", f"unknown algorithm {a[:40]!r} (expected one "
                          f"of: {', '.join(ALGORITHM_MODULES)})")
    seeds = _seeds(rd)
    winds = rd.strings("winds", ["0"])
    for i, w in enumerate(winds):
        try:
            Wind.parse(w)
        except ValueError as e:
            raise rd.fail(f"winds[{i}]", f"{w[:40]!r}: {e}") from None
    vehicle = rd.choice("vehicle", VEHICLES, "scenario")
    link = rd.choice("link", LINKS, "none")
    stages = _stages(rd)
    out = Campaign(src, name, tuple(scenarios), tuple(algorithms), seeds, tuple(winds),
                   vehicle, link, stages)
    if out.size > MAX_CELLS:
        raise UserError(f"{src}: campaign: {out.size:,} cells is more than {MAX_CELLS:,}")
    return out


def _seeds(rd: _Reader) -> tuple[int, ...]:
    v = rd.table.get("seeds", 1)
    if isinstance(v, bool) or not isinstance(v, int | list):
        raise rd.fail("seeds", f"must be a count N (seeds 1..N) or a list of seeds, got "
                      f"{_show(v)}")
    if isinstance(v, int):
        if not 1 <= v <= MAX_SEEDS:
            raise rd.fail("seeds", f"must be in [1, {MAX_SEEDS}], got {_show(v)}")
        return tuple(range(1, v + 1))
    if not v or len(v) > MAX_SEEDS:
        raise rd.fail("seeds", f"a list of 1 to {MAX_SEEDS} seeds, got {len(v)}")
    for i, s in enumerate(v):
        if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s <= MAX_SEED:
            raise rd.fail(f"seeds[{i}]", f"must be an integer in [0, {MAX_SEED}], got "
                          f"{_show(s)}")
    if len(set(v)) < len(v):
        dup = next(s for i, s in enumerate(v) if s in v[:i])
        raise rd.fail("seeds", f"seed {dup} is given twice")
    return tuple(v)


def _stages(rd: _Reader) -> tuple[str, ...]:
    stages = rd.strings("stages", list(STAGES))
    for i, s in enumerate(stages):
        if s not in STAGES:
            raise rd.fail(f"stages[{i}]", f"unknown stage {s[:40]!r} (expected: "
                          f"{', '.join(STAGES)})")
    if list(stages) != sorted(stages, key=STAGES.index):
        raise rd.fail("stages", f"must be in the order {', '.join(STAGES)}")
    for s in stages:
        if s in NEEDS and NEEDS[s] not in stages:
            raise rd.fail("stages", f"{s!r} needs {NEEDS[s]!r} before it")
    return tuple(stages)

