"""SSP 1.0: export a :class:`~cosim.master.system.System` as an ``.ssp`` archive and load one back.

An archive written by :func:`export_ssp` holds

* ``SystemStructure.ssd`` -- one ``ssd:System`` with an ``ssd:Component`` per component (source
  ``resources/<file>.fmu``), its inputs, outputs and parameters as ``ssd:Connectors`` with their
  ``ssc`` type (Real with unit, Integer, Boolean, String), every connection, the component's start
  values as an *inline* ``ssd:ParameterBindings/ssd:ParameterValues/ssv:ParameterSet`` (inline, so the
  whole system description is one file a reader can check at a glance; :func:`load_ssp` reads ``.ssv``
  files as well), the units the connectors use, and ``ssd:DefaultExperiment`` with start and stop time;
  SSP 1.0 has no element for a master's communication step, so the step is in an annotation of the
  default experiment (type :data:`STEP_ANNOTATION`, ``<cosim:FixedStepMaster stepSize="..."/>``);
* ``resources/`` -- the FMU files.

Floats are written with ``repr`` (the shortest text that reads back to the same double), so an exported
system runs bit for bit like the original.

:func:`load_ssp` reads any SSP 1.0 archive of one flat system of FMI 2.0 and 3.0 co-simulation FMUs (not only
ours) into a :class:`System`, parameter bindings included (inline and ``.ssv``, applied in document order,
later ones winning, system-level bindings over component-level ones, as SSP 1.0 says). What the master
cannot do -- nested systems, signal dictionaries, parameter mappings, connection transformations, unit
conversion, system connectors, components that are not FMUs -- fails with one
:class:`~cosim.master.errors.ConfigurationError` line naming the element.
"""
from __future__ import annotations

import os
import tempfile
import zipfile
from pathlib import Path, PurePosixPath

from lxml import etree

from .errors import ConfigurationError, one_line
from .system import Component, Connection, System

__all__ = ["export_ssp", "load_ssp", "STEP_ANNOTATION", "NS"]

NS = {
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
    "ssb": "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary",
}
#: annotation type (and namespace) carrying the communication step
STEP_ANNOTATION = "org.cosim.fixed-step-master"
_COSIM_NS = "urn:cosim:ssp-annotations"
_SSD_FILE = "SystemStructure.ssd"
_FMU_TYPE = "application/x-fmu-sharedlibrary"
_SSV_TYPE = "application/x-ssp-parameter-set"
_KINDS = {"input": "input", "output": "output", "parameter": "parameter", "calculatedParameter": "calculatedParameter"}
_BASE_UNIT_ATTRS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _schema_dir() -> Path:
    import fmpy.ssp

    return Path(fmpy.ssp.__file__).parent / "schema"


def _validate(root, schema_file: str, what: str) -> None:
    schema = etree.XMLSchema(file=str(_schema_dir() / schema_file))
    if not schema.validate(root):
        e = schema.error_log[0]
        raise ConfigurationError(
            f"{what} does not validate against the SSP 1.0 schema: line {e.line}: {one_line(e.message)}")


# ---------------------------------------------------------------------------------------------------------------
def export_ssp(system: System, out_path: str | Path, *, step_size: float, stop_time: float,
               start_time: float = 0.0, name: str = "system") -> Path:
    """Write ``system`` as an SSP 1.0 archive.

    Parameters
    ----------
    system : System
        Validated first (ConfigurationError on a bad system).
    out_path : str or Path
        The ``.ssp`` file to write (replaced if it exists).
    step_size : float
        Communication step [s], stored in the :data:`STEP_ANNOTATION` annotation.
    stop_time, start_time : float
        ``ssd:DefaultExperiment`` times [s].
    name : str
        Name of the SSD and its system.

    Returns
    -------
    Path
        ``out_path``.
    """
    system.validate()
    out_path = Path(out_path)
    # one archive entry per FMU file; different files with the same name get a suffix
    entries: dict[Path, str] = {}
    for c in system.components:
        key = c.fmu.resolve()
        if key not in entries:
            stem, n, entry = c.fmu.stem, 1, f"resources/{c.fmu.name}"
            while entry in entries.values():
                n += 1
                entry = f"resources/{stem}_{n}.fmu"
            entries[key] = entry

    root = etree.Element(_q("ssd", "SystemStructureDescription"), nsmap={k: NS[k] for k in ("ssc", "ssd", "ssv")},
                         version="1.0", name=name, generationTool="cosim")
    sys_el = etree.SubElement(root, _q("ssd", "System"), name=name)
    elements = etree.SubElement(sys_el, _q("ssd", "Elements"))
    units: dict[str, object] = {}
    for c in system.components:
        md = system.model_description(c.name)
        unit_defs = {u.name: u for u in (md.unitDefinitions or [])}
        comp = etree.SubElement(elements, _q("ssd", "Component"), name=c.name, type=_FMU_TYPE,
                                source=entries[c.fmu.resolve()], implementation="CoSimulation")
        connectors = etree.SubElement(comp, _q("ssd", "Connectors"))
        infos = system.variables(c.name)  # types in the master's (SSP's) vocabulary, FMI 3.0 Float64 = Real
        for v in md.modelVariables:
            kind = _KINDS.get(v.causality)
            if kind is None or infos[v.name].type not in ("Real", "Integer", "Boolean", "String"):
                continue
            con = etree.SubElement(connectors, _q("ssd", "Connector"), name=v.name, kind=kind)
            vtype = infos[v.name].type
            t = etree.SubElement(con, _q("ssc", vtype))
            if vtype == "Real" and v.unit and v.unit in unit_defs and unit_defs[v.unit].baseUnit is not None:
                t.set("unit", v.unit)
                units.setdefault(v.unit, unit_defs[v.unit].baseUnit)
        if not len(connectors):
            comp.remove(connectors)
        if c.parameters:
            variables = system.variables(c.name)
            bindings = etree.SubElement(comp, _q("ssd", "ParameterBindings"))
            binding = etree.SubElement(bindings, _q("ssd", "ParameterBinding"))
            values = etree.SubElement(binding, _q("ssd", "ParameterValues"))
            pset = etree.SubElement(values, _q("ssv", "ParameterSet"), version="1.0", name=c.name)
            params = etree.SubElement(pset, _q("ssv", "Parameters"))
            for pname, value in c.parameters.items():
                vtype = variables[pname].type
                if vtype == "Real":
                    value = float(value)
                p = etree.SubElement(params, _q("ssv", "Parameter"), name=pname)
                etree.SubElement(p, _q("ssv", vtype), value=_text(value))
    if system.connections:
        cons = etree.SubElement(sys_el, _q("ssd", "Connections"))
        for con in system.connections:
            etree.SubElement(cons, _q("ssd", "Connection"), startElement=con.source_component,
                             startConnector=con.source_variable, endElement=con.target_component,
                             endConnector=con.target_variable)
    if units:
        units_el = etree.SubElement(root, _q("ssd", "Units"))
        for uname, base in units.items():
            u = etree.SubElement(units_el, _q("ssc", "Unit"), name=uname)
            b = etree.SubElement(u, _q("ssc", "BaseUnit"))
            for attr in _BASE_UNIT_ATTRS:
                if getattr(base, attr, 0):
                    b.set(attr, str(int(getattr(base, attr))))
            if float(getattr(base, "factor", 1.0)) != 1.0:
                b.set("factor", repr(float(base.factor)))
            if float(getattr(base, "offset", 0.0)) != 0.0:
                b.set("offset", repr(float(base.offset)))
    exp = etree.SubElement(root, _q("ssd", "DefaultExperiment"), startTime=repr(float(start_time)),
                           stopTime=repr(float(stop_time)))
    ann = etree.SubElement(etree.SubElement(exp, _q("ssd", "Annotations")), _q("ssc", "Annotation"),
                           type=STEP_ANNOTATION)
    etree.SubElement(ann, f"{{{_COSIM_NS}}}FixedStepMaster", nsmap={"cosim": _COSIM_NS},
                     stepSize=repr(float(step_size)))
    _validate(root, "SystemStructureDescription.xsd", "the exported SystemStructure.ssd")

    out_path.parent.mkdir(parents=True, exist_ok=True)
    tmp = out_path.with_name(out_path.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(_SSD_FILE, etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True))
        for fmu, entry in entries.items():
            zf.write(fmu, entry)
    os.replace(tmp, out_path)
    return out_path


# ---------------------------------------------------------------------------------------------------------------
def _where(el) -> str:
    """``ssd:Tag 'name'`` of an element, for messages."""
    tag = etree.QName(el)
    prefix = next((p for p, uri in NS.items() if uri == tag.namespace), "")
    name = el.get("name")
    return f"{prefix}:{tag.localname}" + (f" '{name}'" if name else "") + f" (line {el.sourceline})"


def _unsupported(el, what: str) -> ConfigurationError:
    return ConfigurationError(f"{_SSD_FILE}: {_where(el)}: {what} is not supported by the cosim master")


def _archive_entry(ref: str, el, names: set[str]) -> str:
    if ":" in ref.split("/")[0] or ref.startswith("/"):
        raise _unsupported(el, f"source '{ref}' outside the archive")
    entry = str(PurePosixPath(*[p for p in PurePosixPath(ref).parts if p != "."]))
    if entry not in names:
        raise ConfigurationError(f"{_SSD_FILE}: {_where(el)}: source '{ref}' is not in the archive")
    return entry


def _parameter_value(p, where: str):
    for vtype in ("Real", "Integer", "Boolean", "String"):
        v = p.find(f"ssv:{vtype}", NS)
        if v is None:
            continue
        raw = v.get("value")
        try:
            if vtype == "Real":
                return float(raw)
            if vtype == "Integer":
                return int(raw)
            if vtype == "Boolean":
                if raw.strip() in ("true", "1"):
                    return True
                if raw.strip() in ("false", "0"):
                    return False
                raise ValueError(raw)
            return raw
        except (TypeError, ValueError):
            raise ConfigurationError(f"{where}: parameter '{p.get('name')}': bad {vtype} value {raw!r}") from None
    other = next(iter(p), None)
    kind = etree.QName(other).localname if other is not None else "untyped"
    raise ConfigurationError(f"{where}: parameter '{p.get('name')}': {kind} parameter values are not supported "
                             f"by the cosim master")


def _bindings(el, zf: zipfile.ZipFile, names: set[str]) -> list[tuple[str, object]]:
    """(name, value) of every parameter of the ParameterBindings of ``el``, in document order, prefixes removed."""
    out: list[tuple[str, object]] = []
    for b in el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        if b.get("type", _SSV_TYPE) != _SSV_TYPE:
            raise _unsupported(b, f"parameter binding of type '{b.get('type')}'")
        if b.find("ssd:ParameterMapping", NS) is not None:
            raise _unsupported(b.find("ssd:ParameterMapping", NS), "parameter mapping")
        if b.get("sourceBase", "SSD") != "SSD":
            raise _unsupported(b, f"sourceBase '{b.get('sourceBase')}'")
        source = b.get("source")
        inline = b.find("ssd:ParameterValues", NS)
        if source is not None:
            entry = _archive_entry(source, b, names)
            try:
                pset = etree.fromstring(zf.read(entry))
            except etree.XMLSyntaxError as exc:
                raise ConfigurationError(f"{entry}: not well-formed XML: {one_line(exc)}") from None
            _validate(pset, "SystemStructureParameterValues.xsd", entry)
            where = entry
        elif inline is not None:
            pset = inline.find("ssv:ParameterSet", NS)
            if pset is None:
                raise _unsupported(inline, "parameter values that are not an ssv:ParameterSet")
            where = f"{_SSD_FILE}: {_where(pset)}"
        else:
            continue
        prefix = b.get("prefix", "")
        for p in pset.findall("ssv:Parameters/ssv:Parameter", NS):
            pname = p.get("name")
            if not pname.startswith(prefix):
                continue
            out.append((pname[len(prefix):], _parameter_value(p, where)))
    return out


def _connector_info(comp_el) -> dict[str, tuple[str, str | None, str | None]]:
    """Connector name -> (kind, type, unit) of a component."""
    out = {}
    for c in comp_el.findall("ssd:Connectors/ssd:Connector", NS):
        t = next((x for x in c if etree.QName(x).namespace == NS["ssc"]), None)
        out[c.get("name")] = (c.get("kind"), etree.QName(t).localname if t is not None else None,
                              t.get("unit") if t is not None else None)
    return out


def _units(root) -> dict[str, tuple]:
    out = {}
    for u in root.findall("ssd:Units/ssc:Unit", NS):
        b = u.find("ssc:BaseUnit", NS)
        out[u.get("name")] = tuple(int(b.get(a, 0)) for a in _BASE_UNIT_ATTRS) + (
            float(b.get("factor", 1.0)), float(b.get("offset", 0.0)))
    return out


def load_ssp(path: str | Path, *, unpack_dir: str | Path | None = None) -> tuple[System, float | None, float | None]:
    """Read an SSP 1.0 archive of FMI 2.0 and 3.0 co-simulation FMUs into a :class:`System`.

    Parameters
    ----------
    path : str or Path
        The ``.ssp`` file.
    unpack_dir : str or Path, optional
        Where the FMUs are extracted to (the System refers to them there); default a new temporary
        directory that the caller may delete once done.

    Returns
    -------
    system : System
        Components in the order of ``ssd:Elements``, connections, and the bound parameter values.
    step_size : float or None
        From the :data:`STEP_ANNOTATION` annotation, None if the archive has none.
    stop_time : float or None
        ``ssd:DefaultExperiment/@stopTime``, None if absent.

    Raises
    ------
    ConfigurationError
        One line naming the file or element: not an SSP, schema violation, or a feature the master does not
        support.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigurationError(f"SSP file not found: {path}")
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise ConfigurationError(f"{path} is not an SSP archive: {one_line(exc)}") from None
    with zf:
        names = set(zf.namelist())
        if _SSD_FILE not in names:
            raise ConfigurationError(f"{path} is not an SSP archive: it has no {_SSD_FILE}")
        try:
            root = etree.fromstring(zf.read(_SSD_FILE))
        except etree.XMLSyntaxError as exc:
            raise ConfigurationError(f"{path}: {_SSD_FILE} is not well-formed XML: {one_line(exc)}") from None
        if root.tag != _q("ssd", "SystemStructureDescription"):
            raise ConfigurationError(f"{path}: {_SSD_FILE} is not an SSP 1.0 system structure description "
                                     f"(root element {etree.QName(root).localname} in {etree.QName(root).namespace})")
        _validate(root, "SystemStructureDescription.xsd", f"{path}: {_SSD_FILE}")
        sys_el = root.find("ssd:System", NS)
        system, step, stop = _read_system(root, sys_el, zf, names, Path(unpack_dir) if unpack_dir else None)
    return system, step, stop


def _read_system(root, sys_el, zf, names, unpack_dir):
    for xpath, what in (("ssd:Elements/ssd:System", "nested system"),
                        ("ssd:Elements/ssd:SignalDictionaryReference", "signal dictionary reference"),
                        ("ssd:SignalDictionaries", "signal dictionaries"),
                        ("ssd:Connectors", "system connectors (connections to the outside)"),
                        ("ssd:Elements/ssd:Component/ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterMapping",
                         "parameter mapping"),
                        ("ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterMapping", "parameter mapping")):
        found = sys_el.find(xpath, NS)
        if found is not None:
            raise _unsupported(found, what)
    exp = root.find("ssd:DefaultExperiment", NS)
    if exp is not None and float(exp.get("startTime", 0.0)) != 0.0:
        raise _unsupported(exp, f"startTime {exp.get('startTime')} (runs start at 0)")
    stop = float(exp.get("stopTime")) if exp is not None and exp.get("stopTime") is not None else None
    step = None
    if exp is not None:
        for ann in exp.findall("ssd:Annotations/ssc:Annotation", NS):
            m = ann.find(f"{{{_COSIM_NS}}}FixedStepMaster")
            if ann.get("type") == STEP_ANNOTATION and m is not None:
                try:
                    step = float(m.get("stepSize"))
                except (TypeError, ValueError):
                    raise ConfigurationError(
                        f"{_SSD_FILE}: {_where(ann)}: bad stepSize {m.get('stepSize')!r}") from None

    if unpack_dir is None:
        unpack_dir = Path(tempfile.mkdtemp(prefix="cosim_ssp_"))
    unpack_dir.mkdir(parents=True, exist_ok=True)
    extracted: dict[str, Path] = {}
    components: list[Component] = []
    connectors: dict[str, dict] = {}
    for el in sys_el.findall("ssd:Elements/ssd:Component", NS):
        cname = el.get("name")
        if el.get("type", _FMU_TYPE) != _FMU_TYPE:
            raise _unsupported(el, f"component type '{el.get('type')}' (only FMUs)")
        if el.get("implementation", "any") not in ("any", "CoSimulation"):
            raise _unsupported(el, f"implementation '{el.get('implementation')}'")
        entry = _archive_entry(el.get("source"), el, names)
        if entry not in extracted:
            target = unpack_dir / f"{len(extracted):02d}" / PurePosixPath(entry).name
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(zf.read(entry))
            extracted[entry] = target
        params = dict(_bindings(el, zf, names))
        components.append(Component(cname, extracted[entry], params))
        connectors[cname] = _connector_info(el)
    by_name = {c.name: c for c in components}
    # system-level bindings use hierarchical names "component.variable" and take precedence
    for hname, value in _bindings(sys_el, zf, names):
        cname, dot, var = hname.partition(".")
        if dot and cname in by_name:
            by_name[cname].parameters[var] = value
    system = System(components)
    _check_connectors(system, sys_el, connectors)
    for c in components:  # SSP 1.0: names without a matching variable are ignored
        variables = system.variables(c.name)
        c.parameters = {k: v for k, v in c.parameters.items() if k in variables}

    units = _units(root)
    for con in sys_el.findall("ssd:Connections/ssd:Connection", NS):
        if con.get("startElement") is None or con.get("endElement") is None:
            raise _unsupported(con, "connection to a system connector")
        t = next((x for x in con if etree.QName(x).localname.endswith("Transformation")), None)
        if t is not None:
            raise _unsupported(t, "connection transformation")
        a, b = con.get("startElement"), con.get("endElement")
        ca, cb = con.get("startConnector"), con.get("endConnector")
        for e, c in ((a, ca), (b, cb)):
            if e not in by_name:
                raise ConfigurationError(f"{_SSD_FILE}: {_where(con)}: unknown element '{e}'")
            if c not in connectors[e]:
                raise ConfigurationError(f"{_SSD_FILE}: {_where(con)}: element '{e}' has no connector '{c}'")
        ua, ub = (connectors[e][c][2] or _fmu_unit(system, e, c)[0] for e, c in ((a, ca), (b, cb)))
        if ua and ub and ua != ub and con.get("suppressUnitConversion") not in ("true", "1"):
            base_a = units.get(ua) or _fmu_unit(system, a, ca, ua)[1]
            base_b = units.get(ub) or _fmu_unit(system, b, cb, ub)[1]
            if base_a is None or base_a != base_b:
                raise _unsupported(con, f"unit conversion from {ua} to {ub}")
        system.connections.append(Connection(a, ca, b, cb))
    system.validate()
    return system, step, stop


def _fmu_unit(system: System, component: str, variable: str, name: str | None = None):
    """(unit name, base-unit tuple or None) of a variable from its FMU's modelDescription."""
    md = system.model_description(component)
    if name is None:
        v = next((v for v in md.modelVariables if v.name == variable), None)
        name = getattr(v, "unit", None) if v is not None else None
    u = next((u for u in (md.unitDefinitions or []) if u.name == name), None)
    b = getattr(u, "baseUnit", None)
    base = None if b is None else tuple(int(getattr(b, a, 0)) for a in _BASE_UNIT_ATTRS) + (
        float(b.factor), float(b.offset))
    return name, base


def _check_connectors(system: System, sys_el, connectors: dict[str, dict]) -> None:
    """Connectors must name FMU variables of the same type and matching causality."""
    for el in sys_el.findall("ssd:Elements/ssd:Component", NS):
        cname = el.get("name")
        try:
            variables = system.variables(cname)
        except ConfigurationError as exc:
            raise ConfigurationError(f"{_SSD_FILE}: {_where(el)}: {exc}") from None
        for con in el.findall("ssd:Connectors/ssd:Connector", NS):
            kind, ctype, _ = connectors[cname][con.get("name")]
            v = variables.get(con.get("name"))
            if v is None:
                raise ConfigurationError(
                    f"{_SSD_FILE}: {_where(con)} of component '{cname}': the FMU has no such variable")
            if ctype is not None and ctype != v.type and not (ctype == "Enumeration" and v.type == "Integer"):
                raise ConfigurationError(f"{_SSD_FILE}: {_where(con)} of component '{cname}': type {ctype}, "
                                         f"the FMU variable is {v.type}")
            if kind in ("input", "output") and v.causality != kind:
                raise ConfigurationError(f"{_SSD_FILE}: {_where(con)} of component '{cname}': kind {kind}, "
                                         f"the FMU variable has causality {v.causality}")
            if kind == "inout":
                raise _unsupported(con, "inout connector")
