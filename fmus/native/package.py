"""Package a generated controller law as a native FMI 2.0 co-simulation FMU (or its FMI 3.0 twin).

``<ModelIdentifier>.fmu`` holds

* ``modelDescription.xml`` with the same variables (names, value references, causality, variability, units,
  start values) as the pythonfmu FMU of the controller, ``needsExecutionTool="false"``;
* ``binaries/linux64/<ModelIdentifier>.so`` compiled here with the system C compiler
  (``cc -std=c99 -O2 -fPIC -shared -Wall -Wextra -Werror -ffp-contract=off -fvisibility=hidden``);
* ``sources/``: ``law.h``, ``law.c`` (generated), ``fmi2_glue.c`` (fixed), the FMI 2.0 headers that fmpy ships
  and ``buildDescription.xml`` (FMI 2.0.4 / 3.0 schema), so the binary can be rebuilt for another platform.

The archive is deterministic: sorted entries, fixed timestamps, a GUID derived from the sources.

``fmi_version=3`` builds the FMI 3.0 twin instead: the same FMI 2.0 sources wrapped by ``templates/fmi3_glue.c``
with a translated modelDescription (:mod:`fmus.native.fmi3`), default folder ``build/native3``.
"""
from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, indent, tostring

import fmpy

from controllers.catalogue import CONTROLLERS, SAMPLE_TIME_S
from plant.params import VehicleParams, load_params, parameter_units
from plant.signals import COMMANDS, MEASUREMENTS, SIGNAL_UNITS

from .codegen import GeneratedLaw, controllers, generate_law

TEMPLATES = Path(__file__).resolve().parent / "templates"
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
CFLAGS = ["-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off",
          "-fvisibility=hidden"]
SOURCE_FILES = ("fmi2_glue.c", "law.c")
PLATFORM = "linux64"
PLATFORM3 = "x86_64-linux"  # the FMI 3.0 platform tuple
DEFAULT_OUT = Path("build") / "native"
DEFAULT_OUT3 = Path("build") / "native3"  # the FMI 3.0 twins (same file names)
FMI_VERSIONS = (2, 3)
MANIFEST = "manifest.json"
LOG_CATEGORIES = (("logStatusWarning", "Log messages with fmi2Warning status."),
                  ("logStatusError", "Log messages with fmi2Error status."),
                  ("logAll", "Log all messages."))


def fmi_headers_dir() -> Path:
    """The FMI 2.0 headers fmpy ships (``fmpy/c-code``)."""
    return Path(fmpy.__file__).resolve().parent / "c-code"


def find_compiler() -> str:
    """The system C compiler (``cc``, else ``gcc``)."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise RuntimeError("no C compiler (cc or gcc) on PATH: native FMUs cannot be built")
    return cc


def model_description(law: GeneratedLaw, params: VehicleParams, guid: str) -> str:
    """``modelDescription.xml`` of the native FMU: the pythonfmu FMU's variables, native capabilities."""
    from fmus.controller_fmu import LIMIT_PARAMETERS
    from fmus.fmu_base import UNITS

    root = Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": law.model_identifier, "guid": guid,
        "description": f"{law.header.splitlines()[0].split(': ', 1)[1]} (native C, no Python)",
        "author": "semiactive-cosim", "generationTool": "semiactive-cosim fmus.native",
        "variableNamingConvention": "structured", "numberOfEventIndicators": "0"})
    SubElement(root, "CoSimulation", {
        "modelIdentifier": law.model_identifier, "needsExecutionTool": "false",
        # a sampled law runs at its design sample time only
        "canHandleVariableCommunicationStepSize": "false" if law.sample_time > 0 else "true",
        "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0", "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false", "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true",
        "providesDirectionalDerivative": "false"})
    units_of = parameter_units()
    reals = ([(n, "input", SIGNAL_UNITS[n], 0.0) for n in MEASUREMENTS]
             + [(n, "output", SIGNAL_UNITS[n], None) for n in COMMANDS]
             + [(n, "parameter", units_of[n], getattr(params, n)) for n in LIMIT_PARAMETERS])
    units = SubElement(root, "UnitDefinitions")
    for u in sorted({r[2] for r in reals if r[2] != "1"}):
        SubElement(SubElement(units, "Unit", name=u), "BaseUnit", {k: str(e) for k, e in UNITS[u].items()})
    cats = SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES:
        SubElement(cats, "Category", name=name, description=text)
    SubElement(root, "DefaultExperiment", startTime="0.0", stepSize=repr(law.sample_time or SAMPLE_TIME_S))
    variables = SubElement(root, "ModelVariables")
    for vr, (name, causality, unit, start) in enumerate(reals):
        attrs = {"name": name, "valueReference": str(vr), "causality": causality}
        attrs["variability"] = "fixed" if causality == "parameter" else "continuous"
        if causality == "output":
            attrs["initial"] = "calculated"
        sv = SubElement(variables, "ScalarVariable", attrs)
        real = {} if start is None else {"start": repr(float(start))}
        if unit != "1":
            real["unit"] = unit
        SubElement(sv, "Real", real)
    for k, (name, start, description) in enumerate(law.booleans):
        sv = SubElement(variables, "ScalarVariable", {
            "name": name, "valueReference": str(len(reals) + k), "description": description,
            "causality": "parameter", "variability": "fixed"})
        SubElement(sv, "Boolean", start="true" if start else "false")
    structure = SubElement(root, "ModelStructure")
    first_output = len(MEASUREMENTS) + 1  # 1-based index of the first output
    for tag in ("Outputs", "InitialUnknowns"):
        node = SubElement(structure, tag)
        for k in range(len(COMMANDS)):
            SubElement(node, "Unknown", index=str(first_output + k))
    indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="unicode") + "\n"


def build_description(model_identifier: str) -> str:
    """``sources/buildDescription.xml`` (the FMI 2.0.4 build description, FMI 3.0 schema)."""
    files = "\n".join(f'      <SourceFile name="{f}"/>' for f in SOURCE_FILES)
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n<fmiBuildDescription fmiVersion="3.0">\n'
            f'  <BuildConfiguration modelIdentifier="{model_identifier}">\n'
            f'    <SourceFileSet language="C99" compiler="cc" compilerOptions="-O2 -ffp-contract=off">\n'
            f'{files}\n    </SourceFileSet>\n  </BuildConfiguration>\n</fmiBuildDescription>\n')


def write_sources(law: GeneratedLaw, params: VehicleParams, dest: Path) -> tuple[str, dict[str, bytes]]:
    """The files of ``sources/`` and ``modelDescription.xml`` by archive path, and the GUID.

    The GUID is a UUID derived from the SHA-256 of the sources, so the same design gives the same FMU.
    """
    glue = (TEMPLATES / "fmi2_glue.c").read_bytes()
    digest = hashlib.sha256(law.header.encode() + b"\0" + law.source.encode() + b"\0" + glue).hexdigest()
    guid = "{" + str(uuid.UUID(digest[:32])) + "}"
    files = {
        "sources/law.h": law.header.replace("{guid}", guid).encode(),
        "sources/law.c": law.source.encode(),
        "sources/fmi2_glue.c": glue,
        "sources/buildDescription.xml": build_description(law.model_identifier).encode(),
        "modelDescription.xml": model_description(law, params, guid).encode(),
    }
    for header in FMI_HEADERS:
        files[f"sources/{header}"] = (fmi_headers_dir() / header).read_bytes()
    for name, data in files.items():
        path = dest / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    return guid, files


def compile_binary(sources: Path, binary: Path, *, cc: str | None = None,
                   source_files: tuple[str, ...] = SOURCE_FILES) -> None:
    """Compile ``source_files`` of ``sources/`` into the shared library ``binary`` (warnings are errors)."""
    binary.parent.mkdir(parents=True, exist_ok=True)
    command = [cc or find_compiler(), *CFLAGS, f"-I{sources}", *(str(sources / f) for f in source_files),
               "-o", str(binary)]
    proc = subprocess.run(command, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling {binary.name} failed:\n{' '.join(command)}\n{proc.stderr.strip()}")


def _zip(dest: Path, files: dict[str, bytes]) -> None:
    tmp = dest.with_name(dest.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for name in sorted(files):
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            z.writestr(info, files[name])
    tmp.replace(dest)


def law_for(controller: str, params: VehicleParams, cache_dir: str | Path) -> GeneratedLaw:
    """The generated law of a controller; a designed one from its artifact (shipped or cached)."""
    if CONTROLLERS[controller].kind == "designed":
        from controllers.registry import synthesize

        artifact, path, _ = synthesize(controller, params, cache_dir)
        return generate_law(controller, params, artifact, origin=f"design artifact {path.name}")
    return generate_law(controller, params)


def build_native_fmu(controller: str, out_dir: str | Path, *, cache_dir: str | Path = Path("build") / "synthesis",
                     params: VehicleParams | None = None, cc: str | None = None, fmi_version: int = 2) -> Path:
    """Generate, compile and package the native FMU of one controller; return ``out_dir/<Id>.fmu``.

    Parameters
    ----------
    controller
        CLI name (``passive``, ``lqr-ca``, ``hinf-ca``, ``lpv-hinf``, ``skyhook``, ``groundhook``, ``add``,
        ``sh-add``).
    out_dir
        Destination folder (created if missing).
    cache_dir
        Synthesis cache for designs not shipped in ``controllers/designs``.
    params
        Vehicle parameters (default: ``plant/vehicle.toml``).
    cc
        C compiler (default: ``cc`` or ``gcc`` on PATH).
    fmi_version
        2 (default) or 3: the FMI 3.0 twin, the same C law wrapped by ``templates/fmi3_glue.c``.
    """
    _check_version(fmi_version)
    params = params or load_params()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    law = law_for(controller, params, cache_dir)
    with tempfile.TemporaryDirectory(prefix="native_fmu_") as tmp:
        work = Path(tmp)
        _, files = write_sources(law, params, work)
        source_files = SOURCE_FILES
        if fmi_version == 3:  # ---- FMI 3.0 twin: the FMI 2.0 sources wrapped (fmus.native.fmi3) ----
            files, source_files = _fmi3_twin(files, law.model_identifier, work)
        platform = PLATFORM3 if fmi_version == 3 else PLATFORM
        binary = work / "binaries" / platform / f"{law.model_identifier}.so"
        compile_binary(work / "sources", binary, cc=cc, source_files=source_files)
        files[f"binaries/{platform}/{binary.name}"] = binary.read_bytes()
        dest = out_dir / f"{law.model_identifier}.fmu"
        _zip(dest, files)
    return dest


def build_native_all(out_dir: str | Path | None = None, *, cache_dir: str | Path = Path("build") / "synthesis",
                     cross_check: bool = True, plant: bool = True, fmi_version: int = 2) -> list[Path]:
    """Build the native FMU of every controller into ``out_dir`` (plus cross-check files and a manifest); with
    ``plant`` also the native ``Vehicle.fmu`` and ``Road.fmu`` (every built-in scenario, :mod:`.plant_package`).

    ``out_dir`` defaults to ``build/native`` (FMI 2.0) or ``build/native3`` (``fmi_version=3``).
    """
    from fmus.cross_check import write_cross_checks

    _check_version(fmi_version)
    out_dir = default_out(fmi_version) if out_dir is None else out_dir
    params = load_params()
    paths = [build_native_fmu(name, out_dir, cache_dir=cache_dir, params=params, fmi_version=fmi_version)
             for name in controllers()]
    if plant:
        from .plant_package import build_native_plant

        paths += build_native_plant(out_dir, params=params, cross_check=False, fmi_version=fmi_version)
    if cross_check:
        write_cross_checks(paths, out_dir)  # <Name>_in.csv, _ref.csv, _ref.opt, _ReadMe.md next to each FMU
    (Path(out_dir) / MANIFEST).write_text(json.dumps(
        {"sources_digest": native_digest(), "native": True, "fmi_version": fmi_version,
         "fmus": [p.name for p in paths]}, indent=2) + "\n")
    return paths


def native_digest() -> str:
    """The digest of the sources the native FMUs are generated from: :func:`fmus.build.sources_digest` (which
    covers the C sources of templates/ and plant_c/ too)."""
    from fmus.build import sources_digest

    return sources_digest()


def native_paths(out_dir: str | Path, *, plant: bool = True) -> list[Path]:
    """Where :func:`build_native_all` puts the FMUs."""
    plant_ids = ("Vehicle", "Road") if plant else ()
    return [Path(out_dir) / f"{ident}.fmu"
            for ident in (*(CONTROLLERS[name].model_identifier for name in controllers()), *plant_ids)]


def is_up_to_date(out_dir: str | Path, fmi_version: int = 2) -> bool:
    """True when ``out_dir`` holds every native FMU of that FMI version, built from the current sources."""
    try:
        manifest = json.loads((Path(out_dir) / MANIFEST).read_text())
    except (OSError, ValueError):
        return False
    return (manifest.get("sources_digest") == native_digest() and manifest.get("fmi_version", 2) == fmi_version
            and all(p.is_file() for p in native_paths(out_dir)))


# ---- FMI 3.0 twins (fmus.native.fmi3): the only FMI-3-specific part of the packaging ----------------------
def default_out(fmi_version: int = 2) -> Path:
    """The default folder of the native FMUs of an FMI version: ``build/native`` or ``build/native3``."""
    return DEFAULT_OUT3 if fmi_version == 3 else DEFAULT_OUT


def _check_version(fmi_version: int) -> None:
    if fmi_version not in FMI_VERSIONS:
        raise ValueError(f"fmi_version must be 2 or 3, got {fmi_version!r}")


def _fmi3_twin(files: dict[str, bytes], model_identifier: str, work: Path, *,
               wrapped_sources: tuple[str, ...] = SOURCE_FILES,
               wrapped_glue: str = "fmi2_glue.c") -> tuple[dict[str, bytes], tuple[str, ...]]:
    """Turn the FMI 2.0 file set of a native FMU into its FMI 3.0 twin's, written into ``work``; return it and the
    sources to compile.  Any native FMI 2.0 FMU (``wrapped_sources`` compiled, ``wrapped_glue`` the one of them
    that implements the FMI 2.0 API) gets its twin this way, see :mod:`fmus.native.fmi3`."""
    from .fmi3 import fmi3_files, fmi3_source_files

    twin = fmi3_files(files, model_identifier, wrapped_sources=wrapped_sources, wrapped_glue=wrapped_glue,
                      headers_dir=fmi_headers_dir())
    for name, data in twin.items():
        path = work / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    return twin, fmi3_source_files(wrapped_sources, wrapped_glue)


__all__ = ["build_native_fmu", "build_native_all", "native_paths", "is_up_to_date", "model_description",
           "build_description", "compile_binary", "write_sources", "law_for", "default_out", "CFLAGS",
           "DEFAULT_OUT", "DEFAULT_OUT3", "FMI_VERSIONS"]
