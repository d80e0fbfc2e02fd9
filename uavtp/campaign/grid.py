"""The cells of a campaign: every scenario x algorithm x seed x wind, in that order, each
with a name that says what it is and a digest of all that makes its result (so a rerun finds
it in the store, and a changed campaign never takes another cell's result for its own)."""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from uavtp.campaign.spec import Campaign


@dataclass(frozen=True)
class Cell:
    """One task: ``scenario`` is an index into the campaign's scenarios (its loaded
    :class:`planner.scenario.Scenario` travels beside the cell, once per scenario)."""

    index: int
    scenario: int
    scenario_name: str
    algorithm: str
    seed: int
    wind: str
    vehicle: str
    link: str
    stages: tuple[str, ...]

    @property
    def key(self) -> dict[str, Any]:
        """What the cell's result depends on."""
        return {"scenario": self.scenario_name, "algorithm": self.algorithm, "seed": self.seed,
                "wind": self.wind, "vehicle": self.vehicle, "link": self.link,
                "stages": list(self.stages)}

    @property
    def id(self) -> str:
        """A file name: ``SCENARIO-ALGORITHM-sSEED-wWIND-DIGEST``."""
        digest = hashlib.sha256(json.dumps(self.key, sort_keys=True).encode()).hexdigest()[:8]
        stem = re.sub(r"[^A-Za-z0-9._-]+", "_", Path(self.scenario_name).stem)[:40]
        wind = re.sub(r"[^A-Za-z0-9.]+", "_", self.wind)
        return f"{stem}-{self.algorithm}-s{self.seed}-w{wind}-{digest}"


def cells(campaign: Campaign) -> list[Cell]:
    """The grid in its fixed order (scenario, algorithm, seed, wind)."""
    out = []
    folder = Path(campaign.source).resolve().parent
    for si, path in enumerate(campaign.scenarios):
        name = _relative(Path(path), folder)
        for algorithm in campaign.algorithms:
            for seed in campaign.seeds:
                for wind in campaign.winds:
                    out.append(Cell(len(out), si, name, algorithm, seed, wind,
                                    campaign.vehicle, campaign.link, campaign.stages))
    return out


def run_order(cells: list[Cell]) -> list[Cell]:
    """The order the cells run in: seed by seed, wind by wind (every scenario x algorithm's
    first seed under the first wind, then under the second, ...), so that a campaign stopped
    early holds a share of every scenario and algorithm, not all of the first scenario, and
    the slow scenarios' cells are spread over the run instead of bunched. The table keeps
    the grid's order."""
    seeds = {s: i for i, s in enumerate(dict.fromkeys(c.seed for c in cells))}
    winds = {w: i for i, w in enumerate(dict.fromkeys(c.wind for c in cells))}
    return sorted(cells, key=lambda c: (seeds[c.seed], winds[c.wind], c.index))


def _relative(path: Path, folder: Path) -> str:
    try:
        return path.relative_to(folder).as_posix()
    except ValueError:
        return path.as_posix()


def cell_scenario(scenario, vehicle: str, wind: str, seed: int):
    """The scenario as the cell flies it: the campaign's wind (its turbulence seeded with
    the cell's seed) in place of the file's, and the campaign's vehicle unless it is
    ``"scenario"``; the planner's margin, the check and the flight all take these."""
    from planner.scenario import VehicleKind
    from planner.wind import Wind

    m = scenario.mission
    kind = m.vehicle if vehicle == "scenario" else VehicleKind(vehicle)
    m = replace(m, wind=Wind.parse(wind, seed), vehicle=kind)
    return replace(scenario, mission=m)
