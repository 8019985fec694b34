"""Native (C, Python-free) Vehicle and Road FMUs: generate the configuration, compile, package.

The plant's C (``fmus/native/plant_c/``) is the model of ``plant/vehicle.py`` and ``plant/road.py`` /
``plant/manoeuvre.py`` written by hand in the Python operation order; this module adds what is data:

* ``plant_params.h``: the vehicle parameter names in :func:`plant.params.parameter_names` order and their
  validation classes (``plant.params._MAY_BE_ZERO``, ``_SIGNED``);
* ``fmu_config.h`` per FMU: the variable layout (the pythonfmu FMU's value references, start values, names);
* ``modelDescription.xml`` with the same variables (names, value references, causality, variability, units,
  start values) as the pythonfmu Vehicle / Road FMU, ``needsExecutionTool="false"``;
* for the Road, ``resources/roads/``: per scenario its TOML text and its data file
  (:mod:`fmus.native.road_tables`: the enveloped road grids and the scenario's numbers), and ``index.txt``.

Each FMU holds ``binaries/linux64/<Id>.so`` (``cc -std=c99 -O2 -fPIC -shared -Wall -Wextra -Werror
-ffp-contract=off -fvisibility=hidden``, the native controllers' flags) and ``sources/`` with
``buildDescription.xml``, so it can be rebuilt for another platform.  The archives are deterministic (sorted
entries, fixed timestamps, a GUID derived from the sources and data).

Build: :func:`build_native_plant` writes ``Vehicle.fmu`` and ``Road.fmu`` (the same file names as the pythonfmu
FMUs) into a folder; ``python -m fmus.native --plant`` / ``--road-scenario FILE.toml`` from the command line.
"""
from __future__ import annotations

import hashlib
import os
import subprocess
import tempfile
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping, Sequence
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from plant.params import VehicleParams, load_params, parameter_names, parameter_units
from plant.scenario import Scenario, load_scenario
from plant.signals import ROAD_INPUTS, ROAD_OUTPUTS, SIGNAL_UNITS, VEHICLE_INPUTS, VEHICLE_OUTPUTS

from .package import CFLAGS, FMI_HEADERS, LOG_CATEGORIES, PLATFORM, _zip, find_compiler, fmi_headers_dir
from .road_tables import safe_name, scenario_data

C_DIR = Path(__file__).resolve().parent / "plant_c"
VEHICLE_ID = "Vehicle"
ROAD_ID = "Road"
#: the C sources of each FMU (compiled together) and the headers they include
FMI2_GLUE = "plant_fmi2.c"  # the FMI 2.0 implementation; an FMI 3.0 twin wraps it (fmus.native.fmi3)
VEHICLE_SOURCES = ("plant_fmi2.c", "vehicle_fmu.c", "vehicle_model.c")
ROAD_SOURCES = ("plant_fmi2.c", "road_fmu.c", "road_model.c", "vehicle_model.c")
VEHICLE_HEADERS = ("plant_fmu.h", "vehicle_fmu.h", "vehicle_model.h")
ROAD_HEADERS = ("plant_fmu.h", "road_fmu.h", "road_model.h", "vehicle_model.h")
DEFAULT_SCENARIO = "two-bumps"  # the pythonfmu Road's default scenario text
VEHICLE_DESCRIPTION = ("7-DOF nonlinear full car with semi-active dampers and (passive or active) anti-roll bars; "
                       "optional two-track lateral/yaw model with Magic Formula tyres (native C, no Python)")
ROAD_DESCRIPTION = ("Road profile (4 wheels, rear delayed by wheelbase/speed) and manoeuvre (a_x, a_y, steer) of a "
                    "scenario (native C, no Python)")
SCENARIO_DESCRIPTION = ("Scenario: its name or its TOML text (plant.scenario schema); one of the scenarios this native "
                        "Road was built for (resources/roads/index.txt)")


@dataclass(frozen=True)
class Variable:
    """One variable of a native plant FMU (what its modelDescription and fmu_config.h say)."""

    name: str
    value_reference: int
    type: str            # "Real", "Boolean" or "String"
    causality: str       # "input", "output" or "parameter"
    unit: str = "1"
    start: object = None
    description: str | None = None


def _reals(names: Sequence[str], causality: str, first: int, starts: Sequence[float] | None = None,
           units: Sequence[str] | None = None) -> list[Variable]:
    return [Variable(n, first + k, "Real", causality, units[k] if units else SIGNAL_UNITS[n],
                     None if starts is None else float(starts[k])) for k, n in enumerate(names)]


def vehicle_variables(params: VehicleParams) -> list[Variable]:
    """The Vehicle FMU's variables in value-reference order (those of ``fmus/vehicle_fmu.py``)."""
    names = parameter_names()
    c0 = params.damper_c_min / 2 + params.damper_c_max / 2     # the pythonfmu Vehicle's start of c_cmd_*
    out = _reals(VEHICLE_INPUTS, "input", 0, [c0] * 4 + [0.0] * (len(VEHICLE_INPUTS) - 4))
    out += _reals(VEHICLE_OUTPUTS, "output", len(out))
    out += _reals(names + ["max_step"], "parameter", len(out), [getattr(params, n) for n in names] + [1e-3],
                  list(parameter_units().values()) + ["s"])
    out.append(Variable("active_arb", len(out), "Boolean", "parameter", start=False,
                        description="True: active ARB actuators replace the passive torsion bars"))
    out.append(Variable("two_track", len(out), "Boolean", "parameter", start=False,
                        description="True: steering-driven two-track lateral/yaw model (a_y is an output); False: "
                                    "prescribed a_x, a_y (thesis 7-DOF)"))
    return out


def road_variables(params: VehicleParams, default_scenario_text: str) -> list[Variable]:
    """The Road FMU's variables in value-reference order (those of ``fmus/road_fmu.py``)."""
    names = parameter_names()
    out = _reals(ROAD_OUTPUTS, "output", 0)
    out += _reals(ROAD_INPUTS, "input", len(out), [0.0] * len(ROAD_INPUTS))
    out += _reals(names, "parameter", len(out), [getattr(params, n) for n in names],
                  list(parameter_units().values()))
    out.append(Variable("scenario", len(out), "String", "parameter", start=default_scenario_text,
                        description=SCENARIO_DESCRIPTION))
    return out


# ---- generated C ---------------------------------------------------------------------------------------
def c_string(text: str) -> str:
    """A C string literal of ``text`` (UTF-8; one literal per line, concatenated)."""
    data = text.encode("utf-8")
    pieces, line = [], []
    for byte in data:
        ch = chr(byte)
        if ch == "\\":
            line.append("\\\\")
        elif ch == '"':
            line.append('\\"')
        elif ch == "\n":
            line.append("\\n")
            pieces.append("".join(line))
            line = []
        elif ch == "\t":
            line.append("\\t")
        elif 32 <= byte < 127:
            line.append(ch)
        else:
            line.append(f"\\{byte:03o}")
    if line or not pieces:
        pieces.append("".join(line))
    return " \\\n    ".join(f'"{p}"' for p in pieces)


def _num(x: float) -> str:
    from .codegen import num

    return num(x)


def plant_params_header() -> str:
    """``plant_params.h``: the parameter list and validation classes of :mod:`plant.params`."""
    from plant import params as pp

    names = parameter_names()
    flags = [(1 if n in pp._MAY_BE_ZERO else 0) | (2 if n in pp._SIGNED else 0) for n in names]
    return ("/* plant_params.h -- the vehicle parameters of plant/vehicle.toml in plant.params.parameter_names()\n"
            " * order.\n"
            " * Generated by fmus.native.plant_package; do not edit. */\n"
            "#ifndef PLANT_PARAMS_H\n#define PLANT_PARAMS_H\n\n"
            f"#define PLANT_N_PARAMS {len(names)}\n"
            "#define PLANT_PARAM_MAY_BE_ZERO 1 /* plant.params._MAY_BE_ZERO */\n"
            "#define PLANT_PARAM_SIGNED 2      /* plant.params._SIGNED */\n"
            "#define PLANT_PARAMS(X) \\\n" + " \\\n".join(f"    X({n})" for n in names) + "\n"
            "#define PLANT_PARAM_NAMES {" + ", ".join(f'"{n}"' for n in names) + "}\n"
            "#define PLANT_PARAM_FLAGS {" + ", ".join(map(str, flags)) + "}\n\n#endif\n")


def fmu_config_header(identifier: str, guid: str, variables: Sequence[Variable], extra: Mapping[str, int],
                      adapter: str) -> str:
    """``fmu_config.h``: the layout the generic glue (``plant_fmi2.c``) and the adapter read."""
    reals = [v for v in variables if v.type == "Real"]
    booleans = [v for v in variables if v.type == "Boolean"]
    strings = [v for v in variables if v.type == "String"]
    assert [v.value_reference for v in reals] == list(range(len(reals)))
    kind = {"input": "FMU_INPUT", "output": "FMU_OUTPUT", "parameter": "FMU_PARAMETER"}
    lines = [f"/* fmu_config.h -- {identifier}: the variable layout of the native {identifier} FMU (the pythonfmu "
             f"FMU's value references).", " * Generated by fmus.native.plant_package; do not edit. */",
             "#ifndef FMU_CONFIG_H", "#define FMU_CONFIG_H", "",
             f'#define FMU_MODEL_IDENTIFIER "{identifier}"', f'#define FMU_GUID "{guid}"',
             f"#define FMU_N_REALS {len(reals)}", f"#define FMU_N_BOOLEANS {len(booleans)}",
             f"#define FMU_N_STRINGS {len(strings)}",
             f"#define FMU_BOOLEAN_VR0 {booleans[0].value_reference if booleans else len(reals)}",
             f"#define FMU_STRING_VR0 {strings[0].value_reference if strings else len(reals) + len(booleans)}",
             "#define FMU_START_REAL {" + ", ".join(_num(v.start if v.start is not None else 0.0) for v in reals) + "}",
             "#define FMU_REAL_KIND {" + ", ".join(kind[v.causality] for v in reals) + "}",
             "#define FMU_REAL_NAMES {" + ", ".join(f'"{v.name}"' for v in reals) + "}",
             "#define FMU_START_BOOLEAN {" + (", ".join("1" if v.start else "0" for v in booleans) or "0") + "}",
             "#define FMU_START_STRING {" + (", ".join(c_string(str(v.start)) for v in strings) or '""') + "}", ""]
    lines += [f"#define {k} {v}" for k, v in extra.items()]
    lines += ["", f'#include "{adapter}"', "", "#endif", ""]
    return "\n".join(lines)


# ---- modelDescription.xml, buildDescription.xml ---------------------------------------------------------
def model_description(identifier: str, description: str, variables: Sequence[Variable], guid: str) -> str:
    """``modelDescription.xml``: the pythonfmu FMU's variables, native capabilities."""
    from fmus.fmu_base import UNITS

    root = Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": identifier, "guid": guid, "description": description,
        "author": "semiactive-cosim", "generationTool": "semiactive-cosim fmus.native.plant_package",
        "variableNamingConvention": "structured", "numberOfEventIndicators": "0"})
    SubElement(root, "CoSimulation", {
        "modelIdentifier": identifier, "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": "true", "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0", "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false", "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true",
        "providesDirectionalDerivative": "false"})
    units = SubElement(root, "UnitDefinitions")
    for u in sorted({v.unit for v in variables if v.type == "Real" and v.unit != "1"}):
        SubElement(SubElement(units, "Unit", name=u), "BaseUnit", {k: str(e) for k, e in UNITS[u].items()})
    cats = SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES:
        SubElement(cats, "Category", name=name, description=text)
    SubElement(root, "DefaultExperiment", startTime="0.0", stepSize="0.001")
    model_variables = SubElement(root, "ModelVariables")
    for v in variables:
        attrs = {"name": v.name, "valueReference": str(v.value_reference)}
        if v.description:
            attrs["description"] = v.description
        attrs["causality"] = v.causality
        attrs["variability"] = "fixed" if v.causality == "parameter" else "continuous"
        if v.causality == "output":
            attrs["initial"] = "calculated"
        sv = SubElement(model_variables, "ScalarVariable", attrs)
        if v.type == "Real":
            real = {} if v.start is None else {"start": repr(float(v.start))}
            if v.unit != "1":
                real["unit"] = v.unit
            SubElement(sv, "Real", real)
        elif v.type == "Boolean":
            SubElement(sv, "Boolean", start="true" if v.start else "false")
        else:
            SubElement(sv, "String", start=str(v.start))
    structure = SubElement(root, "ModelStructure")
    outputs = [k + 1 for k, v in enumerate(variables) if v.causality == "output"]
    for tag in ("Outputs", "InitialUnknowns"):
        node = SubElement(structure, tag)
        for k in outputs:
            SubElement(node, "Unknown", index=str(k))
    indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="unicode") + "\n"


def build_description(identifier: str, sources: Sequence[str]) -> str:
    """``sources/buildDescription.xml`` (the FMI 2.0.4 build description, FMI 3.0 schema)."""
    files = "\n".join(f'      <SourceFile name="{f}"/>' for f in sources)
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n<fmiBuildDescription fmiVersion="3.0">\n'
            f'  <BuildConfiguration modelIdentifier="{identifier}">\n'
            f'    <SourceFileSet language="C99" compiler="cc" compilerOptions="-O2 -ffp-contract=off">\n'
            f'{files}\n    </SourceFileSet>\n    <Library name="m" description="the C math library (-lm)"/>\n'
            f'  </BuildConfiguration>\n</fmiBuildDescription>\n')


# ---- compile and package ----------------------------------------------------------------------------------
def compile_sources(sources: Path, files: Sequence[str], binary: Path, *, cc: str | None = None,
                    extra_flags: Sequence[str] = ()) -> None:
    """Compile ``files`` of the folder ``sources`` into the shared library ``binary`` (warnings are errors)."""
    binary.parent.mkdir(parents=True, exist_ok=True)
    command = [cc or find_compiler(), *CFLAGS, *extra_flags, f"-I{sources}", *(str(sources / f) for f in files),
               "-lm", "-o", str(binary)]
    proc = subprocess.run(command, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling {binary.name} failed:\n{' '.join(command)}\n{proc.stderr.strip()}")


def _guid(*parts: bytes) -> str:
    digest = hashlib.sha256(b"\0".join(parts)).hexdigest()
    return "{" + str(uuid.UUID(digest[:32])) + "}"


def _c_files(names: Iterable[str]) -> dict[str, bytes]:
    return {f"sources/{n}": (C_DIR / n).read_bytes() for n in names}


def _package(identifier: str, description: str, variables: list[Variable], sources: Sequence[str],
             headers: Sequence[str], extra: Mapping[str, int], adapter: str, resources: Mapping[str, bytes],
             out_dir: Path, cc: str | None, fmi_version: int = 2) -> Path:
    files = _c_files((*sources, *headers))
    files["sources/plant_params.h"] = plant_params_header().encode()
    data_digest = hashlib.sha256(b"".join(hashlib.sha256(resources[k]).digest() + k.encode()
                                          for k in sorted(resources))).digest()
    layout = fmu_config_header(identifier, "{guid}", variables, extra, adapter).encode()
    guid = _guid(*(files[k] for k in sorted(files)), layout, data_digest)
    files["sources/fmu_config.h"] = fmu_config_header(identifier, guid, variables, extra, adapter).encode()
    files["sources/buildDescription.xml"] = build_description(identifier, sources).encode()
    files["modelDescription.xml"] = model_description(identifier, description, variables, guid).encode()
    for header in FMI_HEADERS:
        files[f"sources/{header}"] = (fmi_headers_dir() / header).read_bytes()
    files.update({f"resources/{k}": v for k, v in resources.items()})
    with tempfile.TemporaryDirectory(prefix="native_plant_") as tmp:
        work = Path(tmp)
        for name, data in files.items():
            if name.startswith("sources/"):
                path = work / name
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(data)
        compiled, platform = tuple(sources), PLATFORM
        if fmi_version == 3:  # the FMI 3.0 twin: the FMI 2.0 implementation wrapped (fmus.native.fmi3)
            from .package import PLATFORM3, _fmi3_twin

            files, compiled = _fmi3_twin(files, identifier, work, wrapped_sources=tuple(sources),
                                         wrapped_glue=FMI2_GLUE)
            platform = PLATFORM3
        binary = work / "binaries" / platform / f"{identifier}.so"
        compile_sources(work / "sources", compiled, binary, cc=cc)
        files[f"binaries/{platform}/{binary.name}"] = binary.read_bytes()
    out_dir.mkdir(parents=True, exist_ok=True)
    dest = out_dir / f"{identifier}.fmu"
    _zip(dest, files)
    return dest


def build_vehicle_fmu(out_dir: str | Path, *, params: VehicleParams | None = None, cc: str | None = None,
                      fmi_version: int = 2) -> Path:
    """Compile and package the native Vehicle FMU; return ``out_dir/Vehicle.fmu``.

    Parameters
    ----------
    out_dir
        Destination folder (created if missing).
    params
        The parameters' start values (default ``plant/vehicle.toml``); every parameter stays settable.
    cc
        C compiler (default ``cc`` or ``gcc`` on PATH).
    fmi_version
        2, or 3 for the FMI 3.0 twin (the same C, wrapped by ``templates/fmi3_glue.c``).
    """
    params = params or load_params()
    variables = vehicle_variables(params)
    index = {v.name: v.value_reference for v in variables}
    booleans = [v.name for v in variables if v.type == "Boolean"]
    extra = {"VEHICLE_VR_INPUTS": index[VEHICLE_INPUTS[0]], "VEHICLE_VR_OUTPUTS": index[VEHICLE_OUTPUTS[0]],
             "VEHICLE_VR_PARAMS": index[parameter_names()[0]], "VEHICLE_VR_MAX_STEP": index["max_step"],
             "VEHICLE_B_ACTIVE_ARB": booleans.index("active_arb"), "VEHICLE_B_TWO_TRACK": booleans.index("two_track")}
    return _package(VEHICLE_ID, VEHICLE_DESCRIPTION, variables, VEHICLE_SOURCES, VEHICLE_HEADERS, extra,
                    "vehicle_fmu.h", {}, Path(out_dir), cc, fmi_version)


def _builtin_scenarios() -> dict[str, Path]:
    """The built-in scenario files by name (the catalogue's function: the one place that knows where they are)."""
    from plant.scenarios import builtin_scenarios

    return dict(builtin_scenarios())


def _scenario_path(item: str | os.PathLike[str]) -> Path:
    """A built-in scenario's file by name, or a scenario file's path (the catalogue's lookup and messages)."""
    from plant.scenarios import scenario_path

    return Path(scenario_path(item))


def scenario_files(scenarios: Iterable[str | os.PathLike[str]] | None = None) -> dict[str, Path]:
    """Scenario files by name: built-in names and/or paths of scenario files (default: every built-in).

    A file's name is its stem (as the catalogue names the built-ins), made file-name safe.
    """
    if scenarios is None:
        return _builtin_scenarios()
    out: dict[str, Path] = {}
    for item in scenarios:
        path = _scenario_path(item)
        name = safe_name(path.stem)
        if name in out and out[name] != path:
            raise ValueError(f"two scenario files named '{name}': {out[name]} and {path}")
        out[name] = path
    return out


def road_resources(files: Mapping[str, Path], params: VehicleParams) -> tuple[dict[str, bytes], str]:
    """``resources/roads/*`` of a native Road for scenario files by name, and the default scenario text."""
    resources: dict[str, bytes] = {}
    texts: dict[str, str] = {}
    for name, path in files.items():
        scenario: Scenario = load_scenario(path)             # malformed files fail here, naming the key
        texts[name] = Path(path).read_text(encoding="utf-8")
        resources[f"roads/{name}.toml"] = texts[name].encode("utf-8")
        resources[f"roads/{name}.road"] = scenario_data(scenario, params)
    resources["roads/index.txt"] = "".join(f"{n}\n" for n in files).encode()
    default = DEFAULT_SCENARIO if DEFAULT_SCENARIO in texts else next(iter(texts))
    return resources, texts[default]


def build_road_fmu(out_dir: str | Path, scenarios: Iterable[str | os.PathLike[str]] | None = None, *,
                   params: VehicleParams | None = None, cc: str | None = None, fmi_version: int = 2) -> Path:
    """Compile and package the native Road FMU for some scenarios; return ``out_dir/Road.fmu``.

    Parameters
    ----------
    out_dir
        Destination folder (created if missing).
    scenarios
        Built-in scenario names and/or scenario file paths (default: every built-in scenario).  The FMU's
        ``scenario`` parameter selects one of them by name or by TOML text; its default is the two-bumps text
        (as in the pythonfmu Road) when two-bumps is among them, else the first scenario's text.
    params
        The parameters' start values (default ``plant/vehicle.toml``); the road grids are computed for its
        ``contact_length``, which the FMU then requires.
    cc
        C compiler.
    fmi_version
        2, or 3 for the FMI 3.0 twin.
    """
    params = params or load_params()
    files = scenario_files(scenarios)
    if not files:
        raise ValueError("a native Road needs at least one scenario")
    resources, default_text = road_resources(files, params)
    variables = road_variables(params, default_text)
    index = {v.name: v.value_reference for v in variables}
    extra = {"ROAD_VR_OUTPUTS": index[ROAD_OUTPUTS[0]], "ROAD_VR_YAW_RATE": index["yaw_rate"],
             "ROAD_VR_PARAMS": index[parameter_names()[0]]}
    return _package(ROAD_ID, ROAD_DESCRIPTION, variables, ROAD_SOURCES, ROAD_HEADERS, extra, "road_fmu.h",
                    resources, Path(out_dir), cc, fmi_version)


def build_native_plant(out_dir: str | Path, scenarios: Iterable[str | os.PathLike[str]] | None = None, *,
                       params: VehicleParams | None = None, cross_check: bool = True,
                       cc: str | None = None, fmi_version: int = 2) -> list[Path]:
    """Build the native ``Vehicle.fmu`` and ``Road.fmu`` into ``out_dir`` (the pythonfmu FMUs' file names).

    Parameters
    ----------
    out_dir
        Destination folder.
    scenarios
        The Road's scenarios (built-in names and/or files; default every built-in).
    params
        Start values of the vehicle parameters (default ``plant/vehicle.toml``).
    cross_check
        Also write the FMI cross-check files (``<Name>_in.csv``, ``_ref.csv``, ``_ref.opt``, ``_ReadMe.md``).
    fmi_version
        2, or 3 for the FMI 3.0 twins.

    Returns
    -------
    list of Path
        ``[out_dir/Vehicle.fmu, out_dir/Road.fmu]``.
    """
    paths = [build_vehicle_fmu(out_dir, params=params, cc=cc, fmi_version=fmi_version),
             build_road_fmu(out_dir, scenarios, params=params, cc=cc, fmi_version=fmi_version)]
    if cross_check:
        from fmus.cross_check import write_cross_checks

        write_cross_checks(paths, out_dir)
    return paths


__all__ = ["build_native_plant", "build_vehicle_fmu", "build_road_fmu", "vehicle_variables", "road_variables",
           "scenario_files", "road_resources", "plant_params_header", "fmu_config_header", "model_description",
           "compile_sources", "c_string", "C_DIR", "VEHICLE_SOURCES", "ROAD_SOURCES", "Variable"]
