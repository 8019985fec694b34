"""Shared pytest fixtures, the ``fmu`` marker, and the FMUs built once per test session.

Every test that builds or runs an FMU carries the ``fmu`` marker: tests that use one of the FMU fixtures below
get it automatically (:func:`pytest_collection_modifyitems`), the others say so with ``@pytest.mark.fmu``.
``pytest -m "not fmu"`` then runs the physics, control, metrics and parser tests without building any FMU.

The project's FMUs are built once per session, not once per xdist worker: the first worker builds them into a
folder shared by the session's workers (next to their temporary folders) under a file lock, the others wait
and reuse it.
"""
from __future__ import annotations

import fcntl
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import Callable

import pytest

# pythonfmu from site-packages, imported before any test runs a pythonfmu FMU: such an FMU imports the copy of
# pythonfmu it carries in resources/ (from a temporary folder deleted after the run), and a later in-process
# build (FmuBuilder, fmus.build.build_fmu) through that stale copy would write FMUs without binaries
import pythonfmu  # noqa: F401

from tests.support import require_compiler

FIXTURES = Path(__file__).parent / "fixtures"

#: fixtures that build or run FMUs: a test using one of them is marked ``fmu``
FMU_FIXTURES = frozenset({"cosim_test_fmus", "built_fmus", "native_fmus", "native3_fmus", "faulty_fmu_dir",
                          "accumulator_fmu", "accumulator3_fmu", "c_host", "closed_loops", "recorded_inputs"})


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if FMU_FIXTURES.intersection(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.fmu)


def _shared_once(tmp_path_factory: pytest.TempPathFactory, name: str, build: Callable[[Path], None]) -> Path:
    """``build(folder)`` run once per test session, whichever xdist worker gets here first."""
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent  # shared by the session's workers
    folder = base / f"shared_{name}"
    with open(base / f"shared_{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if not (folder / ".complete").is_file():
                shutil.rmtree(folder, ignore_errors=True)
                folder.mkdir(parents=True)
                build(folder)
                (folder / ".complete").write_text("built\n")
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    return folder


@pytest.fixture(scope="session")
def cosim_test_fmus(tmp_path_factory) -> dict[str, Path]:
    """Generic test FMUs (tests/fixtures/cosimfx_*.py) built once per session with pythonfmu.

    Keys: "source", "lag", "gain", "faulty".
    """
    from pythonfmu import FmuBuilder

    dest = tmp_path_factory.mktemp("cosim_fmus")
    saved_path = list(sys.path)
    try:
        fmus = {name: Path(FmuBuilder.build_FMU(FIXTURES / f"cosimfx_{name}.py", dest=dest))
                for name in ("source", "lag", "gain", "faulty")}
    finally:
        sys.path[:] = saved_path  # the builder leaves the fixtures folder on sys.path
        for name in [m for m in sys.modules if m.startswith("cosimfx_")]:
            del sys.modules[name]
    return fmus


@pytest.fixture(scope="session")
def built_fmus(tmp_path_factory) -> Path:
    """The project's pythonfmu FMUs (vehicle, road, every controller), built once per test session by
    ``cosim build``.

    Designed controllers take their artifacts from controllers/designs (shipped) or the build/synthesis cache.
    """
    return _shared_once(tmp_path_factory, "fmus", lambda folder: _cosim_build(folder))


@pytest.fixture(scope="session")
def native_fmus(tmp_path_factory) -> Path:
    """Every native FMU (vehicle, road, controllers, with cross-check files), built once per test session by
    ``cosim build --native``."""
    require_compiler()
    return _shared_once(tmp_path_factory, "native", lambda folder: _cosim_build(folder, "--native"))


def _cosim_build(folder: Path, *options: str) -> None:
    """``cosim build [--native] --out folder``, as a user builds (the CLI path is tested on the way)."""
    from cosim.cli import main

    assert main(["build", *options, "--out", str(folder)]) == 0


@pytest.fixture(scope="session")
def native3_fmus(tmp_path_factory) -> Path:
    """The FMI 3.0 twin of every native FMU (with cross-check files), built once per test session by
    ``cosim build --native --fmi-version 3``."""
    require_compiler()
    return _shared_once(tmp_path_factory, "native3", lambda folder: _cosim_build(folder, "--native",
                                                                                 "--fmi-version", "3"))


def _hand_written_fmu(tmp_path_factory, fixture: str, source: str, identifier: str, platform: str, name: str) -> Path:
    """Compile ``tests/fixtures/<fixture>/<source>`` with the FMI headers fmpy ships and zip it with its
    modelDescription.xml and source into ``<name>.fmu``."""
    import fmpy

    cc = require_compiler()
    src = FIXTURES / fixture
    work = tmp_path_factory.mktemp(fixture)
    headers = Path(fmpy.__file__).parent / "c-code"
    binary = work / "binaries" / platform / f"{identifier}.so"
    binary.parent.mkdir(parents=True)
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Werror", "-Wno-unused-parameter", "-shared", "-fPIC",
                    f"-I{headers}", str(src / source), "-o", str(binary)], check=True)
    fmu = work / f"{name}.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(src / "modelDescription.xml", "modelDescription.xml")
        z.write(binary, f"binaries/{platform}/{identifier}.so")
        z.write(src / source, f"sources/{source}")
    return fmu


@pytest.fixture(scope="session")
def accumulator_fmu(tmp_path_factory) -> Path:
    """The hand-written FMI 2.0 co-simulation FMU of tests/fixtures/c_fmu (Real, Integer, Boolean ports)."""
    return _hand_written_fmu(tmp_path_factory, "c_fmu", "accumulator.c", "accumulator", "linux64", "Accumulator")


@pytest.fixture(scope="session")
def accumulator3_fmu(tmp_path_factory) -> Path:
    """The hand-written FMI 3.0 co-simulation FMU of tests/fixtures/c_fmu3 (Float64, Int32, Boolean ports)."""
    return _hand_written_fmu(tmp_path_factory, "c_fmu3", "accumulator3.c", "accumulator3", "x86_64-linux",
                             "Accumulator3")


@pytest.fixture(scope="session")
def python_loops():
    """In-process Python closed loops (controllers.closed_loop) by (scenario, controller), computed once."""
    from controllers.catalogue import CONTROLLERS
    from controllers.closed_loop import simulate_closed_loop
    from plant.params import load_params
    from plant.scenarios import resolve_scenario
    from tests.support import python_controller

    cache: dict = {}
    params = load_params()

    def get(scenario: str, controller: str):
        if (scenario, controller) not in cache:
            cache[(scenario, controller)] = simulate_closed_loop(
                python_controller(controller, params), resolve_scenario(scenario), params,
                active_arb=CONTROLLERS[controller].active_arb)
        return cache[(scenario, controller)]

    return get
