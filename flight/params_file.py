"""QGroundControl ``.params`` files: a vehicle's parameters as QGC saves and loads them.

The format is QGC's: text, ``#`` comment lines (QGC writes the vehicle, its firmware and a
``# Vehicle-Id Component-Id Name Value Type`` header), then one parameter a row of five
tab-separated fields, ``SYSID COMPID NAME VALUE TYPE``, TYPE being the MAV_PARAM_TYPE (6 INT32,
9 REAL32). Rows of other components (COMPID other than the autopilot's, 1) are skipped, as
are parameters the simulated vehicle does not have (a file saved from a real PX4 lists about
a thousand); what is kept must have the parameter's PX4 type and a value the vehicle stores
(:func:`flight.px4_params.value_problem`). Anything else is a one-line error naming the file
and the line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

from flight import px4_params
from flight.errors import ParamsFileError
from planner import files

# QGC writes ~60 bytes a row: a full PX4 parameter set (~1 500 rows) is under 100 kB
PARAMS = files.FileKind("a parameter file", 4 * files.MiB)
AUTOPILOT = mavlink.MAV_COMP_ID_AUTOPILOT1
TYPE_NAME = {mavlink.MAV_PARAM_TYPE_INT32: px4_params.INT32,
             mavlink.MAV_PARAM_TYPE_REAL32: px4_params.REAL32}


@dataclass
class ParamsFile:
    """The values a file sets (name -> value, INT32 as int), and the names it listed that the
    simulated vehicle does not have."""

    values: dict[str, float] = field(default_factory=dict)
    ignored: list[str] = field(default_factory=list)


def read_params(path: str | Path) -> ParamsFile:
    """Read a QGC ``.params`` file (see the module docstring)."""
    return parse_params(files.read_user_text(path, PARAMS, ParamsFileError), str(path))


def parse_params(text: str, source: str = "<params>") -> ParamsFile:
    out = ParamsFile()
    for n, line in enumerate(text.splitlines(), 1):
        row = line.strip()
        if not row or row.startswith("#"):
            continue
        where = f"line {n}"
        fields = row.split()
        if len(fields) != 5:
            raise ParamsFileError(source, where, f"expected 5 fields 'SYSID COMPID NAME VALUE "
                                  f"TYPE', got {len(fields)}")
        sysid, compid, name, value, type_ = fields
        if not (sysid.isdigit() and compid.isdigit() and type_.isdigit()):
            raise ParamsFileError(source, where, "SYSID, COMPID and TYPE must be whole numbers")
        if int(compid) != AUTOPILOT:
            continue
        p = px4_params.spec(name)
        if p is None:
            out.ignored.append(name)
            continue
        if name in out.values:
            raise ParamsFileError(source, where, f"{name} is set twice")
        if TYPE_NAME.get(int(type_)) != p.type:
            raise ParamsFileError(source, where, f"{name} has type {type_}; PX4's {name} is "
                                  f"{p.type} ({_mav_type(p.type)})")
        try:
            v = float(value)
        except ValueError:
            raise ParamsFileError(source, where, f"{name}: {value!r} is not a number") from None
        why = px4_params.value_problem(name, v) if math.isfinite(v) else \
            f"{name}: {value} is not a number"
        if why:
            raise ParamsFileError(source, where, why)
        out.values[name] = int(v) if p.type == px4_params.INT32 else v
    return out


def _mav_type(type_: str) -> int:
    return next(k for k, v in TYPE_NAME.items() if v == type_)
