"""Moving AI benchmark formats: ``.map``/``.3dmap`` occupancy, ``.scen``/``.3dscen`` problems.

* ``.map`` (2-D octile maps): ``type``, ``height H``, ``width W``, ``map``, then H rows of W
  characters; ``.``, ``G`` and ``S`` are passable, everything else (``@ O T W``) blocked.
  Column x, row y becomes node (x, y).
* ``.3dmap`` (voxel maps): ``voxel W H D`` then one occupied ``x y z`` per line
  (``rev_voxel``: the listed voxels are the free ones).
* ``.scen``: ``version 1`` then ``bucket map W H sx sy gx gy optimal`` per line.
* ``.3dscen``: ``version 1|2``, the map name, then ``sx sy sz gx gy gz optimal ratio [...]``.

Errors are ``ScenarioError`` naming the file and the line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planner import files
from planner.errors import ScenarioError
from planner.files import write_text

PASSABLE = frozenset(".GS")
MAX_CELLS = 2_000_000_000


@dataclass(frozen=True)
class Problem:
    """One benchmark problem: start and goal nodes and the optimal length in cell units."""

    start: tuple[int, ...]
    goal: tuple[int, ...]
    optimal: float
    map_name: str = ""
    bucket: int = 0


def _read_text(path: Path) -> list[str]:
    return files.read_user_text(path, files.MAP, ScenarioError, encoding="ascii").splitlines()


def declared_shape(path: str | Path) -> tuple[int, ...] | None:
    """The size a ``.map`` (width, height) or ``.3dmap`` (W, H, D) header declares, from the
    first few kilobytes only, so that a world too large is refused before it is read or
    allocated; None when there is no readable header (the readers then say why)."""
    try:
        head = files.read_head(path, 4096, files.MAP, ScenarioError)
    except ScenarioError:
        return None
    head = head.decode("ascii", errors="replace").splitlines()
    words = [line.split() for line in head]
    try:
        if Path(path).suffix == ".3dmap":
            w = words[0] if words else []
            ok = len(w) == 4 and w[0] in ("voxel", "rev_voxel")
            return tuple(int(v) for v in w[1:]) if ok else None
        header = {}
        for w in words:
            if w and w[0] == "map":
                break
            if len(w) == 2:
                header[w[0]] = w[1]
        return int(header["width"]), int(header["height"])
    except (KeyError, ValueError):
        return None


def read_map(path: str | Path) -> np.ndarray:
    """Read a 2-D ``.map``; returns ``occupied`` with shape (width, height), indexed [x, y]."""
    src = str(path)
    lines = _read_text(Path(path))
    header: dict[str, str] = {}
    row0 = None
    for n, line in enumerate(lines):
        word = line.strip().split()
        if not word:
            continue
        if word[0] == "map":
            row0 = n + 1
            break
        if len(word) != 2:
            raise ScenarioError(src, f"line {n + 1}", f"bad header line {line.strip()!r}")
        header[word[0]] = word[1]
    if row0 is None:
        raise ScenarioError(src, "", "no 'map' line: not a Moving AI .map file")
    try:
        w, h = int(header["width"]), int(header["height"])
    except KeyError as e:
        raise ScenarioError(src, "header", f"missing {e.args[0]!r}") from None
    except ValueError:
        raise ScenarioError(src, "header", "width and height must be integers") from None
    if not (0 < w and 0 < h and w * h <= MAX_CELLS):
        raise ScenarioError(src, "header", f"bad size {w} x {h}")
    rows = lines[row0 : row0 + h]
    if len(rows) < h:
        raise ScenarioError(src, "map", f"{len(rows)} rows, header says {h}")
    for y, row in enumerate(rows):
        if len(row.rstrip("\r")) != w:
            raise ScenarioError(src, f"line {row0 + y + 1}", f"{len(row)} columns, header says {w}")
    grid = np.frombuffer("".join(r.rstrip("\r") for r in rows).encode(), dtype=np.uint8)
    passable = np.isin(grid, np.frombuffer("".join(sorted(PASSABLE)).encode(), dtype=np.uint8))
    return ~passable.reshape(h, w).T.copy()


def read_3dmap(path: str | Path) -> np.ndarray:
    """Read a ``.3dmap``; returns ``occupied`` with shape (W, H, D), indexed [x, y, z]."""
    src = str(path)
    lines = _read_text(Path(path))
    if not lines:
        raise ScenarioError(src, "", "empty file")
    head = lines[0].split()
    if len(head) != 4 or head[0] not in ("voxel", "rev_voxel"):
        raise ScenarioError(src, "line 1", "expected 'voxel W H D' (or 'rev_voxel W H D')")
    try:
        shape = tuple(int(v) for v in head[1:])
    except ValueError:
        raise ScenarioError(src, "line 1", "W H D must be integers") from None
    if min(shape) <= 0 or math.prod(shape) > MAX_CELLS:  # Python ints: no overflow
        raise ScenarioError(src, "line 1", f"bad size {shape}")
    body = "\n".join(lines[1:])
    try:
        xyz = np.array(body.split(), dtype=np.int64).reshape(-1, 3) if body.strip() else (
            np.zeros((0, 3), dtype=np.int64))
    except (ValueError, OverflowError):  # not integers, or beyond 64 bits
        raise ScenarioError(src, "voxels", "each voxel line must be 3 integers 'x y z'") from None
    bad = np.any((xyz < 0) | (xyz >= np.array(shape)), axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise ScenarioError(src, "voxels", f"voxel {tuple(xyz[i])} lies outside {shape}")
    listed = np.zeros(shape, dtype=bool)
    listed[xyz[:, 0], xyz[:, 1], xyz[:, 2]] = True
    return listed if head[0] == "voxel" else ~listed


def read_scen(path: str | Path) -> list[Problem]:
    """Read a 2-D ``.scen`` problem list."""
    src = str(path)
    out = []
    for n, line in enumerate(_read_text(Path(path))):
        f = line.split()
        if not f or (n == 0 and f[0] == "version"):
            continue
        if len(f) != 9:
            raise ScenarioError(src, f"line {n + 1}",
                                "expected 'bucket map W H sx sy gx gy optimal'")
        try:
            b, sx, sy, gx, gy = int(f[0]), int(f[4]), int(f[5]), int(f[6]), int(f[7])
            out.append(Problem((sx, sy), (gx, gy), float(f[8]), f[1], b))
        except ValueError:
            raise ScenarioError(src, f"line {n + 1}", "non-numeric field") from None
    return out


def read_3dscen(path: str | Path) -> list[Problem]:
    """Read a ``.3dscen`` problem list."""
    src = str(path)
    lines = _read_text(Path(path))
    if len(lines) < 2 or not lines[0].startswith("version"):
        raise ScenarioError(src, "line 1", "expected 'version N' then the map name")
    map_name = lines[1].strip()
    out = []
    for n, line in enumerate(lines[2:], start=3):
        f = line.split()
        if not f:
            continue
        if len(f) < 7:
            raise ScenarioError(src, f"line {n}", "expected 'sx sy sz gx gy gz optimal ...'")
        try:
            v = [int(x) for x in f[:6]]
            out.append(Problem(tuple(v[:3]), tuple(v[3:]), float(f[6]), map_name))
        except ValueError:
            raise ScenarioError(src, f"line {n}", "non-numeric field") from None
    return out


def write_map(path: str | Path, occupied: np.ndarray) -> None:
    """Write a 2-D occupancy [x, y] as an octile ``.map`` (``@`` blocked, ``.`` free)."""
    w, h = occupied.shape
    rows = ["".join("@" if c else "." for c in occupied[:, y]) for y in range(h)]
    write_text(path, f"type octile\nheight {h}\nwidth {w}\nmap\n" + "\n".join(rows) + "\n")


def write_3dmap(path: str | Path, occupied: np.ndarray) -> None:
    """Write a 3-D occupancy [x, y, z] as a ``.3dmap`` voxel list."""
    xyz = np.argwhere(occupied)
    body = "\n".join(f"{x} {y} {z}" for x, y, z in xyz)
    write_text(path, f"voxel {' '.join(map(str, occupied.shape))}\n{body}\n")
