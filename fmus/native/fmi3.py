"""FMI 3.0 twins of the native FMUs: the FMI 2.0 sources of an FMU, wrapped, with an FMI 3.0 modelDescription.

Nothing here knows the model.  :func:`fmi3_files` takes the archive files of a native FMI 2.0 co-simulation FMU
before compilation (``modelDescription.xml`` and ``sources/``: the FMI 2.0 implementation in C, e.g.
``fmi2_glue.c`` + ``law.c`` of a controller) and returns those of its FMI 3.0 twin:

* ``modelDescription.xml`` translated by :func:`fmi3_model_description`: the same variables (names, value
  references, causality, variability, initial, units, start values) as ``Float64`` / ``Int32`` / ``Boolean`` /
  ``String``, the independent variable ``time`` that FMI 3.0 requires (the next free value reference),
  ``<ModelStructure>`` outputs and initial unknowns by value reference, the co-simulation capabilities under
  their FMI 3.0 names, and an instantiation token of its own;
* ``sources/fmi3_glue.c`` (fixed, ``templates/fmi3_glue.c``): the FMI 3.0 API over the FMI 2.0 one, compiled in
  one translation unit with the wrapped FMI 2.0 glue (whose ``fmi2*`` functions it renames and hides);
* ``sources/fmi3_model.h`` (generated): the token, the wrapped GUID, the value reference of ``time``, the file
  of the wrapped glue;
* the FMI 3.0 headers fmpy ships and ``sources/buildDescription.xml`` listing ``fmi3_glue.c`` and the wrapped
  sources other than the glue.

The model's C is not touched, so an FMI 3.0 twin computes bit for bit what its FMI 2.0 FMU computes.

What the wrapped FMI 2.0 FMU must satisfy: value references unique across types (FMI 3.0 has one namespace;
pythonfmu numbers all variables in one sequence, and the native FMUs keep those numbers); scalar variables of
type Real, Integer, Boolean, String only (no Enumeration, no TypeDefinitions); the C implementation includes
``fmi2Functions.h`` and names its FMI functions through it (the standard way), logs through the FMI 2.0 logger
callback, and is a co-simulation implementation (``fmi2CoSimulation``).
"""
from __future__ import annotations

import hashlib
import uuid
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, fromstring, indent, tostring

TEMPLATES = Path(__file__).resolve().parent / "templates"
GLUE = "fmi3_glue.c"
MODEL_HEADER = "fmi3_model.h"
FMI3_HEADERS = ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")
TIME_NAME = "time"

#: FMI 2.0 scalar type -> FMI 3.0 variable element
TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
#: FMI 2.0 CoSimulation attribute -> FMI 3.0 name (None: no FMI 3.0 counterpart, dropped)
COSIMULATION = {
    "modelIdentifier": "modelIdentifier", "needsExecutionTool": "needsExecutionTool",
    "canBeInstantiatedOnlyOncePerProcess": "canBeInstantiatedOnlyOncePerProcess",
    "canGetAndSetFMUstate": "canGetAndSetFMUState", "canSerializeFMUstate": "canSerializeFMUState",
    "providesDirectionalDerivative": "providesDirectionalDerivatives",
    "canHandleVariableCommunicationStepSize": "canHandleVariableCommunicationStepSize",
    "maxOutputDerivativeOrder": "maxOutputDerivativeOrder",
    "canInterpolateInputs": None, "canRunAsynchronuously": None, "canNotUseMemoryManagementFunctions": None,
}
#: FMI 3.0 co-simulation capabilities the glue fixes (no event mode, no early return, no intermediate update)
FIXED_CAPABILITIES = {"providesAdjointDerivatives": "false", "providesIntermediateUpdate": "false",
                      "mightReturnEarlyFromDoStep": "false", "canReturnEarlyAfterIntermediateUpdate": "false",
                      "hasEventMode": "false"}
_ROOT = ("modelName", "description", "author", "version", "copyright", "license", "generationTool",
         "generationDateAndTime", "variableNamingConvention")
_VARIABLE = ("name", "valueReference", "description", "causality", "variability", "initial",
             "canHandleMultipleSetPerTimeInstant")
_VALUE = {"Real": ("start", "quantity", "unit", "displayUnit", "relativeQuantity", "min", "max", "nominal",
                   "unbounded"),
          "Integer": ("start", "quantity", "min", "max"), "Boolean": ("start",), "String": ()}


class Fmi3TranslationError(ValueError):
    """The FMI 2.0 modelDescription uses something :func:`fmi3_model_description` does not translate."""


def instantiation_token(fmi2_model_description: bytes, glue: bytes) -> str:
    """The twin's token: a UUID from the SHA-256 of the FMI 2.0 modelDescription and the FMI 3.0 glue."""
    digest = hashlib.sha256(fmi2_model_description + b"\0" + glue).hexdigest()
    return "{" + str(uuid.UUID(digest[:32])) + "}"


def fmi3_model_description(fmi2_xml: str | bytes, token: str) -> tuple[str, int]:
    """Translate an FMI 2.0 co-simulation ``modelDescription.xml`` into FMI 3.0.

    Parameters
    ----------
    fmi2_xml
        The FMI 2.0 modelDescription.
    token
        The ``instantiationToken`` of the FMI 3.0 FMU.

    Returns
    -------
    xml : str
        The FMI 3.0 modelDescription.
    time_vr : int
        Value reference of the independent variable ``time`` (one more than the largest one of the FMU).

    Raises
    ------
    Fmi3TranslationError
        For what has no translation here: model exchange, TypeDefinitions, Enumeration variables, derivatives,
        value references shared by two variables, a variable called ``time``.
    """
    src = fromstring(fmi2_xml)
    if src.get("fmiVersion") != "2.0" or src.find("CoSimulation") is None:
        raise Fmi3TranslationError("not an FMI 2.0 co-simulation modelDescription")
    for tag in ("ModelExchange", "TypeDefinitions"):
        if src.find(tag) is not None:
            raise Fmi3TranslationError(f"<{tag}> is not translated to FMI 3.0")
    variables = list(src.find("ModelVariables"))
    vrs = [int(v.get("valueReference")) for v in variables]
    if len(set(vrs)) != len(vrs):
        raise Fmi3TranslationError("value references are not unique across types (FMI 3.0 has one namespace)")
    if any(v.get("name") == TIME_NAME for v in variables):
        raise Fmi3TranslationError(f"a variable is called '{TIME_NAME}', the name of the independent variable")
    time_vr = max(vrs, default=-1) + 1

    root = Element("fmiModelDescription", {"fmiVersion": "3.0"})
    for attr in _ROOT[:1]:
        root.set(attr, src.get(attr, ""))
    root.set("instantiationToken", token)
    for attr in _ROOT[1:]:
        if src.get(attr) is not None:
            root.set(attr, src.get(attr))
    cs = SubElement(root, "CoSimulation")
    for attr, value in src.find("CoSimulation").attrib.items():
        if attr not in COSIMULATION:
            raise Fmi3TranslationError(f"CoSimulation attribute {attr} is not translated to FMI 3.0")
        if COSIMULATION[attr] is not None:
            cs.set(COSIMULATION[attr], value)
    for attr, value in FIXED_CAPABILITIES.items():
        cs.set(attr, value)
    for tag in ("UnitDefinitions", "LogCategories", "DefaultExperiment"):
        node = src.find(tag)
        if node is not None:
            root.append(node)
    for category in root.findall("LogCategories/Category"):  # "... with fmi2Error status." -> fmi3Error
        if category.get("description"):
            category.set("description", category.get("description").replace("fmi2", "fmi3"))

    out = SubElement(root, "ModelVariables")
    SubElement(out, "Float64", {"name": TIME_NAME, "valueReference": str(time_vr), "causality": "independent",
                                "variability": "continuous", "description": "Simulation time"})
    by_index = {}
    for index, sv in enumerate(variables, start=1):
        value = next(iter(sv))
        if value.tag not in TYPES:
            raise Fmi3TranslationError(f"variable {sv.get('name')}: {value.tag} is not translated to FMI 3.0")
        if value.get("declaredType") is not None or value.get("derivative") is not None:
            raise Fmi3TranslationError(f"variable {sv.get('name')}: declaredType/derivative are not translated")
        el = SubElement(out, TYPES[value.tag], {a: sv.get(a) for a in _VARIABLE if sv.get(a) is not None})
        for attr in _VALUE[value.tag]:
            if value.get(attr) is not None:
                el.set(attr, value.get(attr))
        if value.tag == "String" and value.get("start") is not None:
            SubElement(el, "Start", value=value.get("start"))
        by_index[index] = sv.get("valueReference")

    def refs(text: str | None) -> str | None:
        return None if text is None else " ".join(by_index[int(i)] for i in text.split())

    structure = SubElement(root, "ModelStructure")
    ms = src.find("ModelStructure")
    for group, tag in (("Outputs", "Output"), ("Derivatives", None), ("InitialUnknowns", "InitialUnknown")):
        for unknown in ms.findall(f"{group}/Unknown") if ms is not None else []:
            if tag is None:
                raise Fmi3TranslationError("<Derivatives> (model exchange) are not translated to FMI 3.0")
            attrs = {"valueReference": by_index[int(unknown.get("index"))]}
            deps = refs(unknown.get("dependencies"))
            if deps is not None:
                attrs["dependencies"] = deps
            if unknown.get("dependenciesKind") is not None:
                attrs["dependenciesKind"] = unknown.get("dependenciesKind")
            SubElement(structure, tag, attrs)
    indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="unicode") + "\n", time_vr


def model_header(model_identifier: str, token: str, wrapped_guid: str, time_vr: int, wrapped_glue: str) -> str:
    """``sources/fmi3_model.h``: what the fixed FMI 3.0 glue needs to know about one FMU."""
    return (f"/* fmi3_model.h -- {model_identifier}: the FMI 3.0 glue's view of the FMU.\n"
            f" * Generated by fmus.native.fmi3; do not edit.\n */\n"
            f"#ifndef FMI3_MODEL_H\n#define FMI3_MODEL_H\n\n"
            f'#define FMI3_MODEL_IDENTIFIER "{model_identifier}"\n'
            f'#define FMI3_INSTANTIATION_TOKEN "{token}" /* modelDescription.xml of this FMI 3.0 FMU */\n'
            f'#define FMI3_WRAPPED_GUID "{wrapped_guid}" /* the GUID the wrapped FMI 2.0 code expects */\n'
            f"#define FMI3_TIME_VR {time_vr}u /* value reference of the independent variable time */\n"
            f'#define FMI3_WRAPPED_GLUE "{wrapped_glue}" /* the FMI 2.0 implementation, included by fmi3_glue.c */\n'
            f"\n#endif\n")


def build_description(model_identifier: str, source_files: tuple[str, ...]) -> str:
    """``sources/buildDescription.xml`` of the FMI 3.0 twin (FMI 3.0 schema)."""
    files = "\n".join(f'      <SourceFile name="{f}"/>' for f in source_files)
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n<fmiBuildDescription fmiVersion="3.0">\n'
            f'  <BuildConfiguration modelIdentifier="{model_identifier}">\n'
            f'    <SourceFileSet language="C99" compiler="cc" compilerOptions="-O2 -ffp-contract=off">\n'
            f'{files}\n    </SourceFileSet>\n  </BuildConfiguration>\n</fmiBuildDescription>\n')


def fmi3_source_files(wrapped_sources: tuple[str, ...], wrapped_glue: str) -> tuple[str, ...]:
    """The files the compiler is given for the twin: ``fmi3_glue.c`` (which includes the wrapped glue) and the
    wrapped model's other sources."""
    return (GLUE,) + tuple(f for f in wrapped_sources if f != wrapped_glue)


def fmi3_files(files: dict[str, bytes], model_identifier: str, *, wrapped_sources: tuple[str, ...],
               wrapped_glue: str = "fmi2_glue.c", headers_dir: Path) -> dict[str, bytes]:
    """The archive files of the FMI 3.0 twin of a native FMI 2.0 FMU (before compilation).

    Parameters
    ----------
    files
        The FMI 2.0 FMU's archive files by path: ``modelDescription.xml`` and ``sources/...``.
    model_identifier
        The model identifier (kept).
    wrapped_sources
        The FMI 2.0 FMU's compiled source files (in ``sources/``).
    wrapped_glue
        Which of them implements the FMI 2.0 API (included by ``fmi3_glue.c``, not compiled on its own).
    headers_dir
        Where the FMI 3.0 headers are (fmpy's ``c-code``).

    Returns
    -------
    dict
        The twin's files; the compiler's source list is :func:`fmi3_source_files`.
    """
    fmi2_md = files["modelDescription.xml"]
    glue = (TEMPLATES / GLUE).read_bytes()
    token = instantiation_token(fmi2_md, glue)
    xml, time_vr = fmi3_model_description(fmi2_md, token)
    wrapped_guid = fromstring(fmi2_md).get("guid")
    out = {k: v for k, v in files.items() if k not in ("modelDescription.xml", "sources/buildDescription.xml")}
    out["modelDescription.xml"] = xml.encode()
    out[f"sources/{GLUE}"] = glue
    out[f"sources/{MODEL_HEADER}"] = model_header(model_identifier, token, wrapped_guid, time_vr,
                                                  wrapped_glue).encode()
    out["sources/buildDescription.xml"] = build_description(
        model_identifier, fmi3_source_files(wrapped_sources, wrapped_glue)).encode()
    for header in FMI3_HEADERS:
        out[f"sources/{header}"] = (headers_dir / header).read_bytes()
    return out


__all__ = ["fmi3_files", "fmi3_model_description", "fmi3_source_files", "model_header", "build_description",
           "instantiation_token", "Fmi3TranslationError", "TYPES", "GLUE"]
