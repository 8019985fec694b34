"""Which FMU files a car run uses, and building them when they are missing or out of date.

Two kinds of the same FMUs exist: the pythonfmu builds (``cosim build``, default ``build/fmus``; they need a
CPython with numpy and scipy in the host) and the native C builds (``cosim build --native``, default
``build/native``; no Python at run time).  The native ones give the same results (the Vehicle and Road bit for
bit, the controllers to <= 3e-12 of each command's peak, README "Native FMUs") and run several times faster, so
``--fmu-kind auto`` (the default) takes them whenever a C compiler is there to build them.

The native Road holds the built-in scenarios; a scenario file of the user's, or a run that changes
``contact_length`` (the road grids are computed for it), gets a native Road of its own, built once into
``<native dir>/roads/<scenario>-<digest>/``.

The builds run in a subprocess (``python -m fmus.build``): the car study does not import pythonfmu or the
compiler tool chain.
"""
from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path
from typing import Mapping, Sequence

from controllers.catalogue import CONTROLLERS
from cosim.master.errors import ConfigurationError
from plant.scenarios import builtin_scenarios

from .car import ROAD_FMU, VEHICLE_FMU, CarFmus, fmu_kind
from .spec import ScenarioSource

__all__ = ["FMU_KINDS", "resolve_kind", "prepare", "build", "car_fmus", "fmu_kind", "folder_kind", "default_folder",
           "DEFAULT_FMU_DIR", "DEFAULT_NATIVE_DIR", "DEFAULT_NATIVE3_DIR", "DEFAULT_CACHE_DIR"]

FMU_KINDS = ("auto", "native", "pythonfmu")
DEFAULT_FMU_DIR = Path("build") / "fmus"
DEFAULT_NATIVE_DIR = Path("build") / "native"
DEFAULT_NATIVE3_DIR = Path("build") / "native3"  # the FMI 3.0 twins of the native FMUs (same file names)
DEFAULT_CACHE_DIR = Path("build") / "synthesis"
MANIFEST = "manifest.json"


def resolve_kind(requested: str) -> str:
    """``native`` or ``pythonfmu`` for ``--fmu-kind`` ``auto`` (native when a C compiler is on PATH)."""
    if requested not in FMU_KINDS:
        raise ConfigurationError(f"unknown FMU kind '{requested}' (known: {', '.join(FMU_KINDS)})")
    if requested != "auto":
        return requested
    return "native" if (shutil.which("cc") or shutil.which("gcc")) else "pythonfmu"


def default_folder(kind: str, fmi_version: int = 2) -> Path:
    """The default folder of a kind: ``build/fmus``, ``build/native`` or, for the FMI 3.0 twins, ``build/native3``."""
    if kind != "native":
        return DEFAULT_FMU_DIR
    return DEFAULT_NATIVE3_DIR if fmi_version == 3 else DEFAULT_NATIVE_DIR


def _build(folder: Path | None, *, native: bool, if_stale: bool, cache_dir: Path = DEFAULT_CACHE_DIR,
           fmi_version: int | str = 2) -> list[Path]:
    command = [sys.executable, "-m", "fmus.build", "--cache-dir", str(cache_dir)]
    command += ["--out", str(folder)] if folder is not None else []
    command += (["--native", "--fmi-version", str(fmi_version)] if native else [])
    command += ["--if-stale"] if if_stale else []
    return _subprocess(command, folder or default_folder("native" if native else "pythonfmu"), native)


def _subprocess(command: list[str], folder: Path, native: bool) -> list[Path]:
    proc = subprocess.run(command, capture_output=True, text=True)
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["unknown error"])[-1]
        raise ConfigurationError(f"building the {'native ' if native else ''}FMUs into {folder} failed: {last}")
    return [Path(line) for line in proc.stdout.split()]


def build(folder: Path | None, *, native: bool, cache_dir: Path = DEFAULT_CACHE_DIR, if_stale: bool = False,
          fmi_version: int | str = 2) -> list[Path]:
    """Build every FMU of one kind into ``folder`` (default by kind and FMI version) — ``cosim build [--native
    [--fmi-version 2|3|both]]``; return their paths."""
    return _build(folder, native=native, if_stale=if_stale, cache_dir=cache_dir, fmi_version=fmi_version)


def folder_kind(folder: Path) -> tuple[str, int] | None:
    """The kind and FMI version of the FMUs a folder made by ``cosim build`` holds (its manifest), None for
    another folder."""
    try:
        manifest = json.loads((folder / MANIFEST).read_text())
    except (OSError, ValueError):
        return None
    return ("native" if manifest.get("native", False) else "pythonfmu"), int(manifest.get("fmi_version", 2))


def prepare(requested: str, folder: Path | None, controllers: Sequence[str],
            cache_dir: Path = DEFAULT_CACHE_DIR, fmi_version: int = 2) -> tuple[Path, str]:
    """The folder and kind of a run's FMUs, with what the run needs built from the current sources.

    ``folder`` None takes the default folder of the kind (``auto``: native when a C compiler is there) and FMI
    version (``fmi_version`` 3: the FMI 3.0 twins of the native FMUs).  A folder made by ``cosim build`` keeps
    the kind and version its manifest says (``--fmu-kind`` must not contradict it) and is rebuilt when the
    sources changed; a folder of FMUs from elsewhere (no manifest) is used as it is; missing FMUs are built.

    Raises
    ------
    ConfigurationError
        A kind that contradicts the folder's, or a failed build (one line).
    """
    kind = resolve_kind(requested)
    if fmi_version == 3 and kind != "native":
        raise ConfigurationError("--fmi-version 3 needs the native FMUs (the pythonfmu FMUs are FMI 2.0)")
    if folder is None:
        folder = default_folder(kind, fmi_version)
    has = folder_kind(folder)
    if has is not None:
        if requested != "auto" and has[0] != kind:
            raise ConfigurationError(f"{folder} holds {has[0]} FMUs, not {kind} ones (give another --fmu-dir)")
        kind, fmi_version = has
        _build(folder, native=kind == "native", if_stale=True, cache_dir=cache_dir, fmi_version=fmi_version)
    elif (folder / f"{VEHICLE_FMU}.fmu").is_file():  # FMUs from elsewhere: their kind is what the files are
        found = fmu_kind(folder / f"{VEHICLE_FMU}.fmu")
        if requested != "auto" and found != kind:
            raise ConfigurationError(f"{folder} holds {found} FMUs, not {kind} ones (give another --fmu-dir)")
        kind = found
    wanted = [ROAD_FMU, VEHICLE_FMU] + [CONTROLLERS[c].model_identifier for c in controllers]
    if any(not (folder / f"{n}.fmu").is_file() for n in wanted):
        if has is None and any(folder.glob("*.fmu")):
            missing = [n for n in wanted if not (folder / f"{n}.fmu").is_file()]
            raise ConfigurationError(f"{folder} has no {missing[0]}.fmu (and no manifest.json of cosim build)")
        _build(folder, native=kind == "native", if_stale=False, cache_dir=cache_dir, fmi_version=fmi_version)
        kind = (folder_kind(folder) or (kind, fmi_version))[0]
    return folder, kind


def car_fmus(source: ScenarioSource, controller: str, *, kind: str, folder: Path,
             params: Mapping[str, str] | None = None) -> CarFmus:
    """The FMU files of one run (in the folder :func:`prepare` returned).

    Parameters
    ----------
    source
        The scenario; a native run of a scenario the shipped native Road does not hold gets a Road of its own.
    controller
        Controller CLI name.
    kind
        The folder's kind (:func:`prepare`).
    folder
        The folder of the run's FMUs.
    params
        The run's ``--param`` overrides (a ``contact_length`` change needs a native Road built for it).
    """
    fmus = CarFmus.in_folder(folder, controller)
    if kind != "native":
        return fmus
    contact = {k: v for k, v in (params or {}).items() if k.rpartition(".")[2] == "contact_length"}
    builtin = source.path is not None and source.path.resolve() in {p.resolve() for p in builtin_scenarios().values()}
    if builtin and not contact:
        return fmus
    version = (folder_kind(folder) or ("native", 2))[1]
    return replace(fmus, road=_scenario_road(source, folder, contact, version))


def _scenario_road(source: ScenarioSource, native_dir: Path, contact: Mapping[str, str], fmi_version: int) -> Path:
    """A native Road for one scenario file (and contact length), built once and kept by digest."""
    key = hashlib.sha256((source.text + json.dumps(sorted(contact.items()))).encode()).hexdigest()[:16]
    stem = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in source.name)[:40] or "scenario"
    folder = native_dir / "roads" / f"{stem}-{key}"
    road = folder / f"{ROAD_FMU}.fmu"
    if not road.is_file():
        folder.mkdir(parents=True, exist_ok=True)
        scenario_file = folder / "scenario.toml"
        scenario_file.write_text(source.text)
        command = [sys.executable, "-m", "fmus.native", "--road-scenario", str(scenario_file), "--out", str(folder),
                   "--fmi-version", str(fmi_version)]
        for value in contact.values():
            command += ["--param", f"contact_length={value}"]
        _subprocess(command, folder, native=True)
    return road
