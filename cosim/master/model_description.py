"""What a modelDescription says: the variables of an FMI 2.0 co-simulation FMU, read once, and typed values.

FMPy's ``read_model_description`` does the parsing; this module checks what the master relies on (FMI 2.0,
a CoSimulation interface), maps names to :class:`VariableInfo` and converts start values to the FMI types.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import read_model_description

from .errors import ConfigurationError, one_line

__all__ = ["VARIABLE_TYPES", "VariableInfo", "load_model_description", "read_variables", "coerce_value"]

#: The FMI 2.0 scalar types the master handles (Enumeration is read as Integer).
VARIABLE_TYPES = ("Real", "Integer", "Boolean", "String")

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
        """True if FMI 2.0 allows setting a start value before initialization."""
        if self.variability == "constant":
            return False
        return self.causality in ("parameter", "input") or self.initial in ("exact", "approx")


def load_model_description(fmu: str | Path):
    """Read ``modelDescription.xml`` of an FMI 2.0 co-simulation FMU.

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
        The file is missing or unreadable, or not FMI 2.0 co-simulation.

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
    if md.fmiVersion != "2.0":
        raise ConfigurationError(f"{path} is FMI {md.fmiVersion}, the master runs FMI 2.0 FMUs")
    if md.coSimulation is None:
        raise ConfigurationError(f"{path} has no CoSimulation interface")
    return md


def read_variables(model_description) -> dict[str, VariableInfo]:
    """Map variable names to :class:`VariableInfo` for a model description."""
    out: dict[str, VariableInfo] = {}
    for v in model_description.modelVariables:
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
