"""What a modelDescription says: the variables of an FMI 2.0 or 3.0 co-simulation FMU, read once, and typed values.

FMPy's ``read_model_description`` does the parsing; this module checks what the master relies on (FMI 2.0 or
3.0, a CoSimulation interface, and for FMI 3.0 none of the features in :func:`check_fmi3_support`), maps names
to :class:`VariableInfo` and converts start values to the FMI types.

The master speaks one vocabulary of types, FMI 2.0's: ``Real``, ``Integer``, ``Boolean``, ``String``.  FMI 3.0
``Float64``, ``Int32``, ``Boolean`` and ``String`` variables are those (:data:`FMI3_TYPES`); the FMI 3.0 adapter
(:mod:`cosim.master.fmi3_simulator`) calls the FMI 3.0 functions of the same name.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import read_model_description

from .errors import ConfigurationError, one_line

__all__ = ["VARIABLE_TYPES", "FMI3_TYPES", "VariableInfo", "load_model_description", "read_variables", "coerce_value",
           "fmi_major", "check_fmi3_support"]

#: The FMI 2.0 scalar types the master handles (Enumeration is read as Integer).
VARIABLE_TYPES = ("Real", "Integer", "Boolean", "String")
#: FMI 3.0 variable types the master handles, and their name in the master's (FMI 2.0) vocabulary
FMI3_TYPES = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean", "String": "String"}

@dataclass(frozen=True)
class VariableInfo:
    """What the modelDescription says about one scalar variable.

    Attributes
    ----------
    name, value_reference, type, causality, variability, initial, start, description
        As in ``modelDescription.xml``; ``type`` is one of
        :data:`VARIABLE_TYPES`, ``start`` the raw start attribute (or None).
    """

    name: str
    value_reference: int
    type: str
    causality: str
    variability: str
    initial: str | None
    start: str | None
    description: str | None = None

    @property
    def settable_before_init(self) -> bool:
        """True if FMI allows setting a start value before initialization (FMI 3.0 structural parameters need
        configuration mode, which the master does not use)."""
        if self.variability == "constant" or self.causality == "structuralParameter":
            return False
        return self.causality in ("parameter", "input") or self.initial in ("exact", "approx")


def fmi_major(model_description) -> int:
    """2 or 3: the major FMI version of a model description."""
    return 3 if str(model_description.fmiVersion).startswith("3.") else 2


def load_model_description(fmu: str | Path):
    """Read ``modelDescription.xml`` of an FMI 2.0 or 3.0 co-simulation FMU.

    Parameters
    ----------
    fmu : str or Path
        The ``.fmu`` file (or an extracted FMU directory).

    Returns
    -------
    fmpy.model_description.ModelDescription

    Raises
    ------
    ConfigurationError
        The file is missing or unreadable, not FMI 2.0 or 3.0 co-simulation, or an FMI 3.0 FMU that needs a
        feature the master does not support (:func:`check_fmi3_support`).

    Notes
    -----
    FMPy's schema/consistency validation is off: FMUs from pythonfmu fail it on
    details (``ModelStructure``, variabilities) that do not matter to a
    fixed-step master, and the master checks what it relies on itself.
    """
    path = Path(fmu)
    if not path.exists():
        raise ConfigurationError(f"FMU file not found: {path}")
    try:
        md = read_model_description(str(path), validate=False)
    except Exception as exc:  # noqa: BLE001 -- any parse error becomes one line
        raise ConfigurationError(f"cannot read modelDescription.xml of {path}: {one_line(exc)}") from exc
    if md.fmiVersion != "2.0" and not str(md.fmiVersion).startswith("3."):
        raise ConfigurationError(f"{path} is FMI {md.fmiVersion}, the master runs FMI 2.0 and 3.0 FMUs")
    if fmi_major(md) == 3:
        check_fmi3_support(md, path)
    if md.coSimulation is None:
        raise ConfigurationError(f"{path} has no CoSimulation interface")
    return md


def check_fmi3_support(model_description, path: str | Path) -> None:
    """Raise a one-line :class:`ConfigurationError` naming the FMU and the first FMI 3.0 feature it needs that the
    master does not support.

    Supported: a CoSimulation interface used without event mode and without early return (the master calls
    ``fmi3InstantiateCoSimulation`` with ``eventModeUsed`` and ``earlyReturnAllowed`` false), scalar
    ``Float64``, ``Int32``, ``Boolean`` and ``String`` variables.  Not supported: model exchange or scheduled
    execution only, clocks and clocked variables (they need event mode), arrays (``<Dimension>``), and every
    other type (``Float32``, ``Int8`` ... ``UInt64``, ``Enumeration``, ``Binary``) as an input, output or
    parameter; local variables of those types are ignored (they cannot be recorded).
    """
    md = model_description
    where = Path(path).name
    if md.coSimulation is None:
        kinds = [k for k, v in (("model exchange", md.modelExchange), ("scheduled execution", md.scheduledExecution))
                 if v is not None]
        raise ConfigurationError(f"{where}: FMI 3.0 {' and '.join(kinds) or 'FMU without an interface'} only: "
                                 f"the cosim master runs co-simulation FMUs")
    for v in md.modelVariables:
        role = f"variable '{v.name}' ({v.causality})"
        if v.type == "Clock" or v.clocks:
            raise ConfigurationError(f"{where}: FMI 3.0 clocks ({role}) need event mode, which the cosim master "
                                     f"does not support")
        if v.causality == "local":
            continue
        if v.dimensions:
            raise ConfigurationError(f"{where}: FMI 3.0 array {role} is not supported by the cosim master "
                                     f"(scalar variables only)")
        if v.type not in FMI3_TYPES:
            raise ConfigurationError(f"{where}: FMI 3.0 {v.type} {role} is not supported by the cosim master "
                                     f"(it moves {', '.join(FMI3_TYPES)})")


def read_variables(model_description) -> dict[str, VariableInfo]:
    """Map variable names to :class:`VariableInfo` for a model description."""
    out: dict[str, VariableInfo] = {}
    fmi3 = fmi_major(model_description) == 3
    for v in model_description.modelVariables:
        if fmi3:  # FMI 3.0 types in the master's vocabulary; others (locals only) keep their name, as do arrays
            vtype = FMI3_TYPES.get(v.type, v.type) if not v.dimensions else f"{v.type} array"
        else:
            vtype = "Integer" if v.type == "Enumeration" else v.type
        out[v.name] = VariableInfo(
            name=v.name,
            value_reference=int(v.valueReference),
            type=vtype,
            causality=v.causality,
            variability=v.variability,
            initial=v.initial,
            start=v.start,
            description=v.description,
        )
    return out


def coerce_value(component: str, info: VariableInfo, value: Any) -> Any:
    """Check ``value`` against the type of ``info`` and convert it for FMI.

    Real takes int or float, Integer takes int, Boolean takes bool (stored as
    0/1), String takes str. numpy scalars are accepted.

    Raises
    ------
    ConfigurationError
        Naming ``component.variable`` and both types.
    """
    if isinstance(value, np.generic):
        value = value.item()
    t = info.type
    ok = (
        (t == "Real" and isinstance(value, (int, float)) and not isinstance(value, bool))
        or (t == "Integer" and isinstance(value, int) and not isinstance(value, bool))
        or (t == "Boolean" and isinstance(value, bool))
        or (t == "String" and isinstance(value, str))
    )
    if not ok:
        raise ConfigurationError(
            f"{component}.{info.name} is {t}, got {type(value).__name__} {value!r}")
    if t == "Real":
        return float(value)
    if t == "Boolean":
        return 1 if value else 0
    return value
