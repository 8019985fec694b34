"""Observers: record values after every communication step without touching the run.

An observer names the variables it wants (:meth:`Observer.variables`); the
algorithm then fetches them together with the connected outputs -- one FMI
get per component and type -- and publishes them on its
:class:`~cosim.master.algorithm.ValueBoard`, from which the observer copies after each
step (:meth:`Observer.record`). Recording costs no extra FMI calls.

* :class:`TimeSeriesObserver` -- every sample into a pre-allocated array;
  :meth:`~TimeSeriesObserver.result` gives an FMPy-style numpy structured array
  (``time`` first, then one field per variable).
* :class:`LastValueObserver` -- only the latest sample.

A run that stopped early (FMU error, Ctrl-C) still yields a well-formed
result with the rows recorded so far; :mod:`cosim.master.results` writes it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Iterable, Sequence

import numpy as np

from .errors import ConfigurationError

if TYPE_CHECKING:  # pragma: no cover
    from .algorithm import ValueBoard
    from .system import System

__all__ = ["Observer", "TimeSeriesObserver", "LastValueObserver", "parse_variable_list"]

_RECORDABLE = ("Real", "Integer", "Boolean")
_DTYPES = {"Real": np.float64, "Integer": np.int32, "Boolean": np.bool_}

VariableRef = tuple[str, str]


def parse_variable_list(variables: Iterable[str | VariableRef] | None) -> list[VariableRef] | None:
    """Normalise ``["comp.var", ("comp", "var"), ...]`` to a list of tuples (None stays None)."""
    if variables is None:
        return None
    out: list[VariableRef] = []
    for v in variables:
        if isinstance(v, str):
            comp, dot, var = v.partition(".")
            if not dot or not comp or not var:
                raise ConfigurationError(f"'{v}' is not of the form component.variable")
            out.append((comp, var))
        else:
            comp, var = v
            out.append((str(comp), str(var)))
    return out


def all_outputs(system: "System") -> list[VariableRef]:
    """All Real/Integer/Boolean outputs of all components, in listing and modelDescription order."""
    return [(c.name, v.name) for c in system.components
            for v in system.variables(c.name).values()
            if v.causality == "output" and v.type in _RECORDABLE]


class Observer:
    """Base class: an observer sees the values after each step and changes nothing.

    The execution calls :meth:`variables` once, then :meth:`start`, then
    :meth:`record` for the initial sample (``k = 0``) and after every macro
    step ``k``, and finally :meth:`stop` -- also when the run ends early.
    """

    def variables(self, system: "System") -> list[VariableRef]:
        """The (component, variable) pairs this observer needs on the board."""
        return []

    def start(self, board: "ValueBoard", n_steps: int, start_time: float, step_size: float) -> None:
        """Bind to the board before the initial sample; ``n_steps`` macro steps will follow."""

    def record(self, k: int, time: float) -> None:
        """Sample ``k`` (0 = after initialization) at ``time``."""

    def stop(self, n_samples: int) -> None:
        """The run is over; ``n_samples`` samples were recorded."""


class _RowCopy:
    """Copies a list of board variables into a row, grouped by board array."""

    def __init__(self, board: "ValueBoard", refs: Sequence[VariableRef]) -> None:
        groups: dict[tuple[str, str], list[tuple[int, int]]] = {}
        for j, (comp, var) in enumerate(refs):
            key, i = board.locate(comp, var)
            groups.setdefault(key, []).append((i, j))
        # contiguous runs are copied from fixed views of the board arrays, others picked by index
        self.views: list[tuple[np.ndarray, int, int]] = []
        self.picks: list[tuple[np.ndarray, np.ndarray, int, int]] = []
        self.column_of = np.empty(len(refs), dtype=np.intp)  # user column -> internal column
        col = 0
        for key, pairs in groups.items():
            arr = board.arrays[key]
            idx = [i for i, _ in pairs]
            if idx == list(range(idx[0], idx[0] + len(idx))):
                self.views.append((arr[idx[0]:idx[0] + len(idx)], col, col + len(idx)))
            else:
                self.picks.append((arr, np.asarray(idx, dtype=np.intp), col, col + len(idx)))
            for n, (_, j) in enumerate(pairs):
                self.column_of[j] = col + n
            col += len(idx)

    def copy_into(self, row: np.ndarray) -> None:
        for src, a, b in self.views:
            row[a:b] = src
        for arr, index, a, b in self.picks:
            row[a:b] = arr[index]


class TimeSeriesObserver(Observer):
    """Record every sample of chosen variables into a pre-allocated array.

    Parameters
    ----------
    variables : list of (component, variable) or "component.variable", optional
        What to record; None records all Real/Integer/Boolean outputs of all
        components.
    names : {"prefixed", "flat"}
        Field names ``component.variable`` or just ``variable``; flat names
        must be unique.

    Notes
    -----
    Values are stored as float64 (exact for FMI Integer and Boolean);
    :meth:`result` restores int32 and bool fields.
    """

    def __init__(self, variables: Iterable[str | VariableRef] | None = None, names: str = "prefixed") -> None:
        if names not in ("prefixed", "flat"):
            raise ConfigurationError(f"names must be 'prefixed' or 'flat', got '{names}'")
        self._requested = parse_variable_list(variables)
        self.names_style = names
        self.refs: list[VariableRef] = []
        self.field_names: list[str] = []
        self.types: list[str] = []
        self._copy: _RowCopy | None = None
        self._data = np.zeros((0, 0))
        self._time = np.zeros(0)
        self._rows = 0

    def variables(self, system: "System") -> list[VariableRef]:
        refs = all_outputs(system) if self._requested is None else list(self._requested)
        types = []
        for comp, var in refs:
            if comp not in system.names:
                raise ConfigurationError(f"cannot record {comp}.{var}: unknown component '{comp}'")
            info = system.variable(comp, var)
            if info.type not in _RECORDABLE:
                raise ConfigurationError(f"cannot record {comp}.{var}: {info.type} variables are not recorded")
            types.append(info.type)
        fields = [f"{c}.{v}" for c, v in refs] if self.names_style == "prefixed" else [v for _, v in refs]
        seen: dict[str, VariableRef] = {}
        for ref, name in zip(refs, fields):
            if name == "time":
                raise ConfigurationError(f"cannot record {ref[0]}.{ref[1]} as '{name}': the name is taken by time")
            if name in seen:
                first = seen[name]
                raise ConfigurationError(
                    f"recorded name '{name}' is used by {first[0]}.{first[1]} and {ref[0]}.{ref[1]}; "
                    f"use names='prefixed'")
            seen[name] = ref
        self.refs, self.field_names, self.types = refs, fields, types
        return refs

    def start(self, board: "ValueBoard", n_steps: int, start_time: float, step_size: float) -> None:
        self._copy = _RowCopy(board, self.refs)
        self._views, self._picks = self._copy.views, self._copy.picks
        self._data = np.zeros((n_steps + 1, len(self.refs)))
        self._time = np.zeros(n_steps + 1)
        self._rows = 0

    def record(self, k: int, time: float) -> None:
        row = self._data[k]
        for src, a, b in self._views:
            row[a:b] = src
        for arr, index, a, b in self._picks:
            row[a:b] = arr[index]
        self._time[k] = time
        self._rows = k + 1

    @property
    def n_samples(self) -> int:
        """Samples recorded so far."""
        return self._rows

    def result(self) -> np.ndarray:
        """The samples so far as a structured array: ``time`` then one field per variable."""
        dtype = [("time", np.float64)] + [(n, _DTYPES[t]) for n, t in zip(self.field_names, self.types)]
        out = np.empty(self._rows, dtype=dtype)
        out["time"] = self._time[: self._rows]
        if self._copy is not None:
            data = self._data[: self._rows]
            for j, name in enumerate(self.field_names):
                out[name] = data[:, self._copy.column_of[j]]
        return out


class LastValueObserver(Observer):
    """Keep only the latest sample of chosen variables (default: all outputs).

    Parameters
    ----------
    variables : list of (component, variable) or "component.variable", optional
    """

    def __init__(self, variables: Iterable[str | VariableRef] | None = None) -> None:
        self._series = TimeSeriesObserver(variables, names="prefixed")
        self._row = np.zeros(0)
        self.time: float | None = None

    def variables(self, system: "System") -> list[VariableRef]:
        return self._series.variables(system)

    def start(self, board: "ValueBoard", n_steps: int, start_time: float, step_size: float) -> None:
        self._copy = _RowCopy(board, self._series.refs)
        self._row = np.zeros(len(self._series.refs))

    def record(self, k: int, time: float) -> None:
        self._copy.copy_into(self._row)
        self.time = time

    def value(self, component: str, variable: str):
        """Latest value of one variable (float, int or bool by its type)."""
        try:
            j = self._series.refs.index((component, variable))
        except ValueError:
            raise ConfigurationError(f"{component}.{variable} is not observed") from None
        return _typed(self._row[self._copy.column_of[j]], self._series.types[j])

    def values(self) -> dict[str, object]:
        """Latest values by ``component.variable``."""
        return {f"{c}.{v}": _typed(self._row[self._copy.column_of[j]], self._series.types[j])
                for j, (c, v) in enumerate(self._series.refs)}


def _typed(x: float, vtype: str):
    return float(x) if vtype == "Real" else bool(x) if vtype == "Boolean" else int(x)
