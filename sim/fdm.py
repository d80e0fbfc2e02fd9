"""JSBSim, silenced: the package's own aircraft, no banner, no CSV or socket output, no files.

JSBSim logs through a per-thread logger object, so :func:`quiet` installs a null logger in the
calling thread; ``set_debug_level(0)`` alone still lets load-time messages through. Aircraft
such as the c172x declare CSV and socket outputs: :func:`load_aircraft` disables them right
after the model is loaded, before the first ``run()`` could open them. ``run_ic()`` still
creates the CSV file with its header, disabled or not, in the output folder (by default the
package's own, in site-packages): that folder is set to ``os.devnull``, where no file can be,
and the error JSBSim logs for it goes to the null logger of the thread that calls
``run_ic()`` (:class:`sim.jsbsim_vehicle.JsbsimVehicle` calls :func:`quiet` there).
"""

from __future__ import annotations

import ctypes
import math
import os
import threading

import jsbsim

FT = 0.3048  # metres per foot
TURBULENCE = {"none": 0, "light": 3, "moderate": 4, "severe": 6}  # MIL-F-8785C severity index
KT = 1852.0 / 3600.0  # metres per second per knot


class _NullLogger(jsbsim.FGLogger):
    """Swallows every log record."""

    def set_level(self, level) -> None:
        pass

    def file_location(self, filename: str, line: int) -> None:
        pass

    def message(self, message: str) -> None:
        pass

    def format(self, format) -> None:
        pass

    def flush(self) -> None:
        pass


_local = threading.local()


def quiet() -> None:
    """Route this thread's JSBSim log records to a null logger (idempotent)."""
    if getattr(_local, "logger", None) is None:
        _local.logger = _NullLogger()
        _pin(_local.logger)
        jsbsim.set_logger(_local.logger)


def _pin(logger: jsbsim.FGLogger) -> None:
    """One reference more, never given back, on ``logger`` and on the level and format
    members JSBSim's wrapper of it holds. JSBSim keeps a thread's logger in C++ thread-local
    storage and drops those references when the OS thread ends: without the GIL, and for a
    thread that flew while the process exits, during the interpreter's shutdown. Freeing
    them there crashed the process at exit (SIGSEGV in 13 of 26 runs of a thread-flown
    vehicle beside two busy loops, 0 of 18 pinned): pinned, the drop frees nothing."""
    for obj in (logger, *jsbsim.LogLevel, *jsbsim.LogFormat):
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))


def load_aircraft(model: str, dt: float) -> jsbsim.FGFDMExec:
    """A fresh, silent JSBSim executive with ``model`` loaded from the package's aircraft."""
    quiet()
    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    fdm.set_debug_level(0)
    fdm.set_output_path(os.devnull)
    if not fdm.load_model(model):
        raise RuntimeError(f"JSBSim could not load the aircraft model {model!r}")
    fdm.disable_output()
    fdm.set_dt(dt)
    return fdm


class Nodes:
    """Cached JSBSim property nodes: reads and writes without a path lookup each time."""

    def __init__(self, fdm: jsbsim.FGFDMExec) -> None:
        self._pm = fdm.get_property_manager()

    def get(self, path: str):
        """The node's bound ``get_double_value``."""
        return self._node(path).get_double_value

    def set(self, path: str):
        """The node's bound ``set_double_value``."""
        return self._node(path).set_double_value

    def _node(self, path: str):
        node = self._pm.get_node(path, False)
        if node is None:
            raise KeyError(f"JSBSim has no property {path!r}")
        return node


def set_wind(fdm: jsbsim.FGFDMExec, east: float, north: float, turbulence: str, seed: int) -> None:
    """Steady wind (m/s toward east and north) plus MIL-F-8785C Dryden turbulence (JSBSim
    turb-type 3) of a severity in :data:`TURBULENCE`, from a seeded generator."""
    if turbulence not in TURBULENCE:
        raise ValueError(f"turbulence must be one of {', '.join(TURBULENCE)}")
    fdm["atmosphere/wind-east-fps"] = east / FT
    fdm["atmosphere/wind-north-fps"] = north / FT
    fdm["atmosphere/wind-down-fps"] = 0.0
    sev = TURBULENCE[turbulence]
    fdm["simulation/randomseed"] = float(seed)
    fdm["atmosphere/randomseed"] = float(seed)
    fdm["atmosphere/turb-type"] = 3.0 if sev else 0.0
    fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = math.hypot(east, north) / FT
    fdm["atmosphere/turbulence/milspec/severity"] = float(sev)
