"""The campaign's folder (``--out DIR``): what is finished stays finished.

    DIR/campaign.json     the campaign as read (its grid's size, the stages, ...)
    DIR/cells/CELL.json   one finished cell's row, written atomically the moment it is known
    DIR/cells.csv         the table: one row per finished cell of the grid, in grid order
    DIR/summary.json      the summary (also printed), DIR/summary.txt as printed
    DIR/campaign.png      the figure

A cell file is written through :mod:`planner.files` (a temporary file beside it, fsync'd and
renamed), so it is whole or absent whatever kills the campaign; a rerun with the same DIR
reads them and runs only the cells without one. The table is CSV: ``pandas.read_csv``
reads it as it is (as does every spreadsheet and Python's ``csv``), one flat row per cell
with one column per figure; the cell files keep the same rows as typed JSON.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

from planner import files
from planner.errors import UserError
from planner.files import write_text
from uavtp.campaign.grid import Cell
from uavtp.campaign.stages import LEAD

CELL_FILE = files.FileKind("a campaign cell file", 4 << 20)


class Store:
    """The folder of one campaign."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.cells_dir = self.folder / "cells"

    def open(self, campaign_json: dict[str, Any]) -> None:
        """Make the folders (a one-line error when they cannot be) and write campaign.json."""
        for d in (self.folder, self.cells_dir):
            try:
                d.mkdir(parents=True, exist_ok=True)
            except FileExistsError:
                raise UserError(f"{d}: exists and is not a folder") from None
            except OSError as e:
                raise UserError(f"{d}: cannot make the folder: {e.strerror or e}") from None
        files.output_path(self.cells_dir / "probe.json")
        files.write_json(campaign_json, str(self.folder / "campaign.json"))

    def path(self, cell: Cell) -> Path:
        return self.cells_dir / f"{cell.id}.json"

    def finished(self, cells: list[Cell]) -> dict[int, dict[str, Any]]:
        """The rows already stored, by cell index (a file that does not hold the cell's row,
        which only a hand could make, is run again)."""
        out = {}
        for cell in cells:
            p = self.path(cell)
            if not p.exists():
                continue
            try:
                row = json.loads(files.read_user_text(p, CELL_FILE))
            except (UserError, ValueError):
                continue
            if isinstance(row, dict) and row.get("cell") == cell.id:
                out[cell.index] = row
        return out

    def put(self, cell: Cell, row: dict[str, Any]) -> None:
        files.write_json(row, str(self.path(cell)))

    def write_table(self, rows: list[dict[str, Any]]) -> Path:
        target = self.folder / "cells.csv"
        write_text(target, table_csv(rows))
        return target


def columns(rows: list[dict[str, Any]]) -> list[str]:
    """The cell's identity and verdict first, then every other column in the order the
    stages give them."""
    out = list(LEAD)
    seen = set(out)
    for r in rows:
        for k in r:
            if k not in seen:
                seen.add(k)
                out.append(k)
    return out


def table_csv(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns(rows), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    return buf.getvalue()
