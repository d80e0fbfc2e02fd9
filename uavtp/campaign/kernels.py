"""How many of our numba kernels a process has loaded from numba's cache and compiled so far:
the evidence that a worker pays for its kernels once (its warm-up) and a cell never does.

Every ``@njit(cache=True)`` kernel of ours (a dispatcher in a loaded module of ``planner``,
``flight`` or ``sim``) counts, per signature, its loads from the cache files (hits) and its
compiles (misses: no usable file, e.g. the first process on a new machine).
"""

from __future__ import annotations

import sys

PACKAGES = ("planner", "flight", "sim")


def _dispatchers() -> list:
    from numba.core.registry import CPUDispatcher

    out, seen = [], set()
    for name, mod in list(sys.modules.items()):
        if mod is None or name.split(".")[0] not in PACKAGES:
            continue
        for v in list(vars(mod).values()):
            if isinstance(v, CPUDispatcher) and id(v) not in seen:
                seen.add(id(v))
                out.append(v)
    return out


def counts() -> dict[str, int]:
    """``numba_loads`` (kernels loaded from the cache) and ``numba_compiles`` in this
    process so far, over our kernels."""
    loads = compiles = 0
    for d in _dispatchers():
        st = d.stats
        loads += sum(st.cache_hits.values())
        compiles += sum(st.cache_misses.values())
    return {"numba_loads": loads, "numba_compiles": compiles}


def since(before: dict[str, int]) -> dict[str, int]:
    """What :func:`counts` grew by since ``before``, as a cell's ``cell_`` columns."""
    now = counts()
    return {f"cell_{k}": now[k] - before[k] for k in now}
