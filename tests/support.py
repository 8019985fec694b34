"""Helpers the tests share (fixtures live in conftest.py)."""
from __future__ import annotations

import os
import shutil

import pytest

CC = shutil.which("cc") or shutil.which("gcc")


def require_compiler() -> str:
    """The C compiler; skips the test where there is none, but fails in CI (``CI`` set), which has one."""
    if CC is None:
        if os.environ.get("CI"):
            pytest.fail("no C compiler (cc or gcc) on PATH: CI must run the native FMU tests")
        pytest.skip("no C compiler on this machine")
    return CC
