"""Build the project's FMUs with pythonfmu, each carrying the project sources it needs in ``resources/``.

Every FMU holds copies of ``plant/``, ``controllers/`` and ``fmus/`` (and the built-in scenario files), so a
host needs only Python with numpy and scipy installed, not this repository.
"""
from __future__ import annotations

import contextlib
import io
import json
import shutil
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from pythonfmu import FmuBuilder

import controllers
import plant
from controllers.registry import available, synthesize
from fmus.cross_check import write_cross_checks
from plant.params import load_params

FMU_DIR = Path(__file__).resolve().parent
REPO_ROOT = FMU_DIR.parent
SCENARIO_DIR = REPO_ROOT / "cosim" / "scenarios"


@dataclass(frozen=True)
class FmuSpec:
    """One FMU this project builds: its model identifier, slave script and what it is."""

    model_identifier: str
    script: Path
    kind: str  # "vehicle", "road" or "controller"
    cli_name: str  # name on the command line (controllers) or the component name


FMUS: tuple[FmuSpec, ...] = (
    FmuSpec("Vehicle", FMU_DIR / "vehicle_fmu.py", "vehicle", "vehicle"),
    FmuSpec("Road", FMU_DIR / "road_fmu.py", "road", "road"),
    FmuSpec("Passive", FMU_DIR / "passive_fmu.py", "controller", "passive"),
) + tuple(
    FmuSpec(entry.model_identifier, FMU_DIR / f"{entry.name.replace('-', '_')}_fmu.py", "designed", entry.name)
    for entry in available().values()
) + (  # the semi-active baselines (controllers.baselines): no design artifact
    FmuSpec("Skyhook", FMU_DIR / "skyhook_fmu.py", "controller", "skyhook"),
    FmuSpec("Groundhook", FMU_DIR / "groundhook_fmu.py", "controller", "groundhook"),
    FmuSpec("Add", FMU_DIR / "add_fmu.py", "controller", "add"),
    FmuSpec("ShAdd", FMU_DIR / "sh_add_fmu.py", "controller", "sh-add"),
)
DEFAULT_CACHE_DIR = Path("build") / "synthesis"


def controller_specs() -> dict[str, FmuSpec]:
    """Controller FMUs by CLI name."""
    return {s.cli_name: s for s in FMUS if s.kind == "controller"}


def fmu_path(out_dir: str | Path, spec: FmuSpec) -> Path:
    """Where ``build_fmu`` puts the FMU of ``spec``."""
    return Path(out_dir) / f"{spec.model_identifier}.fmu"


def build_fmu(spec: FmuSpec, out_dir: str | Path, *, cache_dir: str | Path = DEFAULT_CACHE_DIR) -> Path:
    """Build one FMU into ``out_dir`` and return its path.

    A designed controller's artifact is taken from the synthesis cache (synthesised if missing) and packaged
    as ``resources/artifacts/<name>.npz``; its ``info`` is also written next to the FMU as
    ``<ModelIdentifier>.design.json``.

    Parameters
    ----------
    spec
        Which FMU.
    out_dir
        Destination folder (created if missing).
    cache_dir
        Synthesis cache.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    project_files = [Path(plant.__file__).parent, Path(controllers.__file__).parent, FMU_DIR]
    if SCENARIO_DIR.is_dir():
        project_files.append(SCENARIO_DIR)
    if str(REPO_ROOT) not in sys.path:  # the slave scripts import fmus.*, plant.*, controllers.*
        sys.path.insert(0, str(REPO_ROOT))
    with tempfile.TemporaryDirectory(prefix="fmu_artifacts_") as tmp:
        if spec.kind == "designed":
            artifact, path, _ = synthesize(spec.cli_name, load_params(), cache_dir)
            artifacts = Path(tmp) / "artifacts"
            artifacts.mkdir()
            shutil.copy(path, artifacts / f"{spec.cli_name}.npz")
            project_files.append(artifacts)
            (out_dir / f"{spec.model_identifier}.design.json").write_text(
                json.dumps({"controller": artifact.controller, **artifact.info}, indent=2, default=str) + "\n")
        with contextlib.redirect_stdout(io.StringIO()):
            return Path(FmuBuilder.build_FMU(spec.script, dest=fmu_path(out_dir, spec),
                                             project_files=project_files, canGetAndSetFMUstate=True,
                                             canSerializeFMUstate=True))


MANIFEST = "manifest.json"


def sources_digest() -> str:
    """SHA-256 of every source and data file the FMUs carry (plant, controllers, fmus, scenario files)."""
    import hashlib

    digest = hashlib.sha256()
    roots = [Path(plant.__file__).parent, Path(controllers.__file__).parent, FMU_DIR, SCENARIO_DIR]
    for root in roots:
        for path in sorted(p for p in root.rglob("*") if p.suffix in (".py", ".toml", ".npz") and p.is_file()):
            digest.update(f"{root.name}/{path.relative_to(root)}\0".encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def build_all(out_dir: str | Path, *, cache_dir: str | Path = DEFAULT_CACHE_DIR) -> list[Path]:
    """Build every FMU of the project into ``out_dir`` (synthesising designs missing from the cache).

    Also writes ``manifest.json`` (the sources' digest and the FMU list) so that a later run can tell
    whether the folder is out of date (:func:`is_up_to_date`).
    """
    paths = [build_fmu(spec, out_dir, cache_dir=cache_dir) for spec in FMUS]
    write_cross_checks(paths, out_dir)  # <Name>_in.csv, _ref.csv, _ref.opt, _ReadMe.md next to each FMU
    (Path(out_dir) / MANIFEST).write_text(json.dumps(
        {"sources_digest": sources_digest(), "fmus": [p.name for p in paths]}, indent=2) + "\n")
    return paths


def is_up_to_date(out_dir: str | Path) -> bool:
    """True when ``out_dir`` holds every FMU, built from the current sources (its manifest's digest)."""
    out_dir = Path(out_dir)
    try:
        manifest = json.loads((out_dir / MANIFEST).read_text())
    except (OSError, ValueError):
        return False
    return manifest.get("sources_digest") == sources_digest() and all(
        fmu_path(out_dir, spec).is_file() for spec in FMUS)


def main(argv: list[str] | None = None) -> int:
    """``python -m fmus.build --out DIR``: build every FMU, print their paths (``--native``: the native
    controller FMUs, see :mod:`fmus.native`)."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m fmus.build", description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="build/fmus", help="output folder")
    parser.add_argument("--cache-dir", default=str(DEFAULT_CACHE_DIR), help="synthesis cache folder")
    parser.add_argument("--if-stale", action="store_true",
                        help="build only if the folder's manifest is missing or older than the sources")
    parser.add_argument("--native", action="store_true",
                        help="build the native (C, Python-free) FMUs instead: every controller, Vehicle and Road "
                             "(fmus.native; default folder build/native)")
    args = parser.parse_args(argv)
    if args.native:
        from fmus.native.__main__ import main as native_main

        out = args.out if args.out != "build/fmus" else "build/native"
        return native_main(["--out", out, "--cache-dir", args.cache_dir] + (["--if-stale"] if args.if_stale else []))
    if args.if_stale and is_up_to_date(args.out):
        paths = [fmu_path(args.out, spec) for spec in FMUS]
    else:
        paths = build_all(args.out, cache_dir=args.cache_dir)
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
