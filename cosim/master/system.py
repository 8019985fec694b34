"""The system description: components (FMU instances), their parameters, connections.

Plain dataclasses; :meth:`System.validate` checks them against the FMUs'
model descriptions and raises :class:`~cosim.master.errors.ConfigurationError` with
one line naming what is wrong.

Examples
--------
>>> system = System(
...     components=[Component("road", "road.fmu"), Component("vehicle", "vehicle.fmu", {"m_s": 1500.0})],
...     connections=[connect("road.road_z_fl", "vehicle.road_z_fl")],
... )
>>> system.validate()  # doctest: +SKIP
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Union

from .errors import ConfigurationError
from .model_description import (
    VariableInfo,
    coerce_value,
    load_model_description,
    read_variables,
)

__all__ = ["Component", "Connection", "System", "connect", "ParameterValue"]

ParameterValue = Union[float, int, bool, str]

#: Variable types a connection can carry.
CONNECTABLE_TYPES = ("Real", "Integer", "Boolean")


@dataclass
class Component:
    """One FMU instance in a system.

    Parameters
    ----------
    name : str
        Unique name in the system; no ``"."`` (it prefixes variable names).
    fmu : Path
        The ``.fmu`` file.
    parameters : dict
        Start values applied before initialization, by variable name; the
        variables must have causality parameter or input, or initial
        exact/approx, and a matching type (Real: float/int, Integer: int,
        Boolean: bool, String: str).
    """

    name: str
    fmu: Path
    parameters: dict[str, ParameterValue] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.fmu = Path(self.fmu)


@dataclass(frozen=True)
class Connection:
    """A directed value transfer from an output to an input, once per communication step."""

    source_component: str
    source_variable: str
    target_component: str
    target_variable: str

    @property
    def source(self) -> str:
        """``"component.variable"`` of the output."""
        return f"{self.source_component}.{self.source_variable}"

    @property
    def target(self) -> str:
        """``"component.variable"`` of the input."""
        return f"{self.target_component}.{self.target_variable}"

    def __str__(self) -> str:
        return f"{self.source} -> {self.target}"


def _split(ref: str) -> tuple[str, str]:
    comp, dot, var = ref.partition(".")
    if not dot or not comp or not var:
        raise ConfigurationError(f"'{ref}' is not of the form component.variable")
    return comp, var


def connect(source: str, target: str) -> Connection:
    """Build a :class:`Connection` from ``"component.variable"`` strings.

    The component name ends at the first dot, so variable names may contain
    dots (``connect("a.bus.x", "b.u")``).

    Examples
    --------
    >>> connect("road.road_z_fl", "vehicle.road_z_fl")  # doctest: +NORMALIZE_WHITESPACE
    Connection(source_component='road', source_variable='road_z_fl',
               target_component='vehicle', target_variable='road_z_fl')
    """
    return Connection(*_split(source), *_split(target))


# model descriptions are parsed once per FMU file version
_MD_CACHE: dict[tuple[str, int, int], tuple[object, dict[str, VariableInfo]]] = {}


def _read(fmu: Path):
    try:
        st = fmu.stat()
    except OSError:
        raise ConfigurationError(f"FMU file not found: {fmu}") from None
    key = (str(fmu.resolve()), st.st_mtime_ns, st.st_size)
    if key not in _MD_CACHE:
        md = load_model_description(fmu)
        _MD_CACHE[key] = (md, read_variables(md))
    return _MD_CACHE[key]


def _pythonfmu_module_in_zip(fmu: Path) -> str | None:
    try:
        with zipfile.ZipFile(fmu) as zf:
            return zf.read("resources/slavemodule.txt").decode().strip() or None
    except (KeyError, OSError, zipfile.BadZipFile):
        return None


@dataclass
class System:
    """Components and the connections between them.

    Parameters
    ----------
    components : list of Component
        In the order that breaks Gauss--Seidel cycles (see
        :class:`cosim.master.algorithm.FixedStepAlgorithm`).
    connections : list of Connection
    """

    components: list[Component]
    connections: list[Connection] = field(default_factory=list)

    def component(self, name: str) -> Component:
        """The component called ``name``; ConfigurationError if there is none."""
        for c in self.components:
            if c.name == name:
                return c
        raise ConfigurationError(f"unknown component '{name}'")

    @property
    def names(self) -> list[str]:
        """Component names in listing order."""
        return [c.name for c in self.components]

    def model_description(self, name: str):
        """The (cached) fmpy ModelDescription of component ``name``."""
        return _read(self.component(name).fmu)[0]

    def variables(self, name: str) -> dict[str, VariableInfo]:
        """Variables of component ``name`` by variable name."""
        return _read(self.component(name).fmu)[1]

    def variable(self, name: str, variable: str) -> VariableInfo:
        """One variable of one component; ConfigurationError naming it if unknown."""
        variables = self.variables(name)
        if variable not in variables:
            raise ConfigurationError(
                f"FMU '{name}' ({self.component(name).fmu.name}) has no variable '{variable}'")
        return variables[variable]

    def validate(self) -> None:
        """Check the system against the FMUs' model descriptions.

        Checks: component names unique and without dots, FMU files readable
        FMI 2.0 or 3.0 co-simulation FMUs, parameters exist / may be set / have the
        right type, connections go from an output to an input of the same
        (Real, Integer or Boolean) type, every input is fed at most once, and
        no two different pythonfmu FMUs carry the same Python module name.

        Raises
        ------
        ConfigurationError
            At the first problem, naming it.
        """
        seen: set[str] = set()
        for c in self.components:
            if not c.name or "." in c.name:
                raise ConfigurationError(f"component name '{c.name}' must be non-empty and contain no '.'")
            if c.name in seen:
                raise ConfigurationError(f"duplicate component name '{c.name}'")
            seen.add(c.name)
            _read(c.fmu)
        for c in self.components:
            for pname, value in c.parameters.items():
                info = self.variable(c.name, pname)
                if not info.settable_before_init:
                    raise ConfigurationError(
                        f"{c.name}.{pname} ({info.causality}, variability {info.variability}) "
                        f"cannot be given a start value")
                coerce_value(c.name, info, value)
        fed: dict[str, Connection] = {}
        for con in self.connections:
            self._check_connection(con)
            if con.target in fed:
                raise ConfigurationError(
                    f"input {con.target} is connected twice (from {fed[con.target].source} and {con.source})")
            fed[con.target] = con
        self._check_python_modules()

    def _check_connection(self, con: Connection) -> None:
        for comp in (con.source_component, con.target_component):
            if comp not in self.names:
                raise ConfigurationError(f"connection {con}: unknown component '{comp}'")
        try:
            src = self.variable(con.source_component, con.source_variable)
            dst = self.variable(con.target_component, con.target_variable)
        except ConfigurationError as exc:
            raise ConfigurationError(f"connection {con}: {exc}") from None
        if src.causality != "output":
            raise ConfigurationError(
                f"connection {con}: source {con.source} is {_a(src.causality)}, a connection starts at an output")
        if dst.causality != "input":
            raise ConfigurationError(
                f"connection {con}: target {con.target} is {_a(dst.causality)}, a connection ends at an input")
        if src.type != dst.type:
            raise ConfigurationError(
                f"connection {con}: type mismatch, {con.source} is {src.type} and {con.target} is {dst.type}")
        if src.type not in CONNECTABLE_TYPES:
            raise ConfigurationError(f"connection {con}: {src.type} variables cannot be connected")

    def _check_python_modules(self) -> None:
        owners: dict[str, Component] = {}
        for c in self.components:
            md = self.model_description(c.name)
            if not (md.generationTool or "").startswith("PythonFMU"):
                continue
            module = _pythonfmu_module_in_zip(c.fmu)
            if module is None:
                continue
            other = owners.setdefault(module, c)
            if other is not c and self.model_description(other.name).guid != md.guid:
                raise ConfigurationError(
                    f"components '{other.name}' ({other.fmu.name}) and '{c.name}' ({c.fmu.name}) are different "
                    f"pythonfmu FMUs with the same Python module '{module}'; they cannot share one process")


def _a(causality: str) -> str:
    return f"an {causality}" if causality[0] in "aeiou" else f"a {causality}"
