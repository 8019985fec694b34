"""Helpers the tests share (fixtures live in conftest.py)."""
from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

CC = shutil.which("cc") or shutil.which("gcc")


def require_compiler() -> str:
    """The C compiler; skips the test where there is none, but fails in CI (``CI`` set), which has one."""
    if CC is None:
        if os.environ.get("CI"):
            pytest.fail("no C compiler (cc or gcc) on PATH: CI must run the native FMU tests")
        pytest.skip("no C compiler on this machine")
    return CC


def relative_error(result: np.ndarray, reference: np.ndarray) -> float:
    """Largest |result - reference| relative to each column's peak |reference| (absolute where the peak is 0)."""
    peak = np.abs(reference).max(axis=0)
    return float(np.max(np.abs(result - reference) / np.where(peak > 0, peak, 1.0)))


def python_controller(name: str, params=None):
    """The Python run-time law of a catalogued controller (a designed one from its shipped or cached artifact)."""
    from controllers.catalogue import CONTROLLERS
    from controllers.registry import make_law, synthesize
    from plant.params import load_params

    params = params or load_params()
    artifact = None
    if CONTROLLERS[name].kind == "designed":
        artifact, _, _ = synthesize(name, params, Path(__file__).resolve().parents[1] / "build" / "synthesis")
    return make_law(name, params, artifact)
