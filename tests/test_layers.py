"""The layering the README's layout section promises: the master knows FMUs, not cars."""
from __future__ import annotations

import json
import pkgutil
import subprocess
import sys
from pathlib import Path

import cosim.master

ROOT = Path(__file__).resolve().parents[1]
CAR_PACKAGES = ("plant", "controllers", "fmus", "cosim.study")


def test_the_master_imports_nothing_of_the_car_study():
    """Import every module of cosim.master in a fresh interpreter: none of plant, controllers, fmus or
    cosim.study may be loaded afterwards."""
    modules = [f"cosim.master.{m.name}" for m in pkgutil.iter_modules(cosim.master.__path__)]
    assert len(modules) >= 8, modules
    code = ("import importlib, json, sys\n"
            f"for m in {modules!r}: importlib.import_module(m)\n"
            "print(json.dumps(sorted(sys.modules)))")
    loaded = json.loads(subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                                       check=True).stdout)
    leaked = [m for m in loaded if any(m == p or m.startswith(p + ".") for p in CAR_PACKAGES)]
    assert leaked == []
