"""The layers import one way: uavtp (the command line) -> sim -> flight -> planner, and the
benchmarks and reliability campaigns stand on the library without the command line. Every
import statement counts, the ones inside functions too (parsed, not imported)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
OURS = {"planner", "flight", "sim", "uavtp", "bench", "reliability", "missions"}
# package -> the packages of ours it must not import
FORBIDDEN = {
    "planner": {"flight", "sim", "uavtp", "bench", "reliability"},
    "flight": {"sim", "uavtp", "bench", "reliability"},
    "sim": {"uavtp", "bench", "reliability"},
    # bench is installed, reliability is run from a checkout: bench cannot lean on it
    "bench": {"uavtp", "reliability"},
    "reliability": {"uavtp"},
}


def imported_packages(path: Path) -> dict[str, int]:
    """Our top-level packages a module imports, each with the line of its first import."""
    tree = ast.parse(path.read_text(), filename=str(path))
    out: dict[str, int] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            # a relative import stays in its own package
            names = [node.module or ""] if node.level == 0 else []
        else:
            continue
        for name in names:
            top = name.split(".")[0]
            if top in OURS:
                out.setdefault(top, node.lineno)
    return out


def modules(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


@pytest.mark.parametrize("package", list(FORBIDDEN))
def test_no_import_points_up_the_layers(package):
    assert modules(package), package
    bad = [f"{path.relative_to(ROOT)}:{line} imports {top}"
           for path in modules(package)
           for top, line in imported_packages(path).items() if top in FORBIDDEN[package]]
    assert bad == []


def test_the_check_sees_imports_inside_functions(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("import os\n\ndef run():\n    from uavtp.output import write_json\n"
                 "    import sim.fdm\n    from . import near\n")
    assert imported_packages(f) == {"uavtp": 4, "sim": 5}


def test_bench_and_reliability_load_without_the_command_line():
    # what the modules pull in when imported, through every package in between
    code = ("import importlib, pkgutil, sys\n"
            "import bench, reliability\n"
            "for pkg in (bench, reliability):\n"
            "    for m in pkgutil.iter_modules(pkg.__path__):\n"
            "        importlib.import_module(f'{pkg.__name__}.{m.name}')\n"
            "print(sorted(n for n in sys.modules if n.split('.')[0] == 'uavtp'))\n")
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "[]"
