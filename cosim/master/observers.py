"""Observers: record values after every communication step without touching the run.

An observer names the variables it wants (:meth:`Observer.variables`); the
algorithm then fetches them together with the connected outputs -- one FMI
get per component and type -- and publishes them on its
:class:`~cosim.master.algorithm.ValueBoard`, from which the observer copies after each
step (:meth:`Observer.record`). Recording costs no extra FMI calls.

* :class:`TimeSeriesObserver` -- every sample, in fixed-size chunks of rows;
  :meth:`~TimeSeriesObserver.result` gives an FMPy-style numpy structured array
  (``time`` first, then one field per variable). Given a CSV path it streams
  the finished chunks to the file while the run goes (and, with
  ``keep=False``, keeps only one chunk in memory).
* :class:`LastValueObserver` -- only the latest sample.

Both can be filled by the compiled inner loop (:mod:`cosim.master.fastloop`)
instead of :meth:`Observer.record`: they describe their row
(:meth:`Observer.sample_layout`) and hand out the buffer for the next rows
(:meth:`Observer.window`); after the loop has written rows it calls
:meth:`Observer.recorded`. An observer that only overrides :meth:`record`
runs the whole execution on the Python loop.

A run that stopped early (FMU error, Ctrl-C) still yields a well-formed
result with the rows recorded so far; :mod:`cosim.master.results` writes it.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Iterable, Sequence

import numpy as np

from .errors import ConfigurationError

if TYPE_CHECKING:  # pragma: no cover
    from .algorithm import ValueBoard
    from .results import CsvWriter
    from .system import System

__all__ = ["Observer", "TimeSeriesObserver", "LastValueObserver", "parse_variable_list", "CHUNK_ROWS"]

_RECORDABLE = ("Real", "Integer", "Boolean")
_DTYPES = {"Real": np.float64, "Integer": np.int32, "Boolean": np.bool_}
#: rows per chunk of a :class:`TimeSeriesObserver` (a multiple of the compiled loop's chunk of steps)
CHUNK_ROWS = 4096
_NO_LIMIT = 1 << 62

VariableRef = tuple[str, str]
#: one column of a sample row: ``None`` for the time, else ``(component, variable)`` on the board
Column = VariableRef | None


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
    step ``k`` -- or, on the compiled loop, :meth:`window` and
    :meth:`recorded` around each chunk of steps -- and finally :meth:`stop`
    and :meth:`finish`, also when the run ends early.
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

    def finish(self, error: str | None) -> None:
        """After :meth:`stop`: ``error`` is the line that stopped the run early, None for a complete run."""

    def memory_need(self, n_steps: int) -> int:
        """Bytes this observer will hold for a run of ``n_steps`` macro steps (checked before the run)."""
        return 0

    # -- the compiled loop's protocol ---------------------------------------------------------------

    def sample_layout(self) -> list[Column] | None:
        """The float64 row the compiled loop writes per sample, after :meth:`start`.

        Returns
        -------
        list or None
            One entry per column: ``None`` = the sample time, ``(component,
            variable)`` = that board value. ``[]``: nothing to record (the
            default when :meth:`record` is not overridden). ``None``: this
            observer must see every step in Python (the default when it is),
            so the execution runs on the Python loop.
        """
        return [] if type(self).record is Observer.record else None

    def window(self, first: int) -> tuple[np.ndarray, int, int]:
        """Where samples ``first``, ``first + 1``, ... go: ``(buffer, row0, room)``.

        ``buffer`` is a 2-D float64 array whose row ``r - row0`` receives
        sample ``r`` (its row stride may be 0: one row, overwritten), with
        C-contiguous columns in :meth:`sample_layout` order; ``room`` samples
        from ``first`` on fit.
        """
        raise NotImplementedError

    def recorded(self, last: int, time: float) -> None:
        """The compiled loop has written samples up to ``last`` (at ``time``) into the windows."""


class _RowCopy:
    """Copies board variables into a float64 row in the given column order.

    Consecutive columns from consecutive elements of one board array are
    copied as one slice; the others are picked by index.
    """

    def __init__(self, board: "ValueBoard", refs: Sequence[VariableRef], first_column: int = 0) -> None:
        located = [board.locate(comp, var) for comp, var in refs]
        self.views: list[tuple[np.ndarray, int, int]] = []
        self.picks: list[tuple[np.ndarray, np.ndarray, int, int]] = []
        j = 0
        while j < len(located):
            key, i = located[j]
            stop = j + 1
            while stop < len(located) and located[stop][0] == key:
                stop += 1
            idx = [located[m][1] for m in range(j, stop)]
            arr, a, b = board.arrays[key], first_column + j, first_column + stop
            if idx == list(range(i, i + len(idx))):
                self.views.append((arr[i:i + len(idx)], a, b))
            else:
                self.picks.append((arr, np.asarray(idx, dtype=np.intp), a, b))
            j = stop

    def copy_into(self, row: np.ndarray) -> None:
        for src, a, b in self.views:
            row[a:b] = src
        for arr, index, a, b in self.picks:
            row[a:b] = arr[index]


class TimeSeriesObserver(Observer):
    """Record every sample of chosen variables, in chunks of rows.

    Parameters
    ----------
    variables : list of (component, variable) or "component.variable", optional
        What to record; None records all Real/Integer/Boolean outputs of all
        components.
    names : {"prefixed", "flat"}
        Field names ``component.variable`` or just ``variable``; flat names
        must be unique.
    csv : str or Path, optional
        Stream the samples to this CSV file (as :func:`~cosim.master.results.write_csv`
        writes them, byte for byte): each chunk is appended to ``<csv>.tmp``
        when it is full, and :meth:`finish` renames the file to ``csv`` (and
        writes or removes the ``.partial`` sidecar).
    keep : bool
        Keep all samples in memory for :meth:`result` (default). ``False``
        (needs ``csv``) keeps only the current chunk: memory stays flat
        whatever the duration, and :meth:`result` returns None.
    chunk_rows : int
        Rows per chunk.

    Notes
    -----
    Values are stored as float64 (exact for FMI Integer and Boolean), in
    chunks of ``chunk_rows`` rows of ``1 + len(variables)`` columns, time
    first. :meth:`result` after :meth:`stop` moves the chunks into the
    structured array one by one (peak: the samples plus one chunk) and
    restores int32 and bool fields.
    """

    def __init__(self, variables: Iterable[str | VariableRef] | None = None, names: str = "prefixed", *,
                 csv: str | Path | None = None, keep: bool = True, chunk_rows: int = CHUNK_ROWS) -> None:
        if names not in ("prefixed", "flat"):
            raise ConfigurationError(f"names must be 'prefixed' or 'flat', got '{names}'")
        if not keep and csv is None:
            raise ConfigurationError("a TimeSeriesObserver with keep=False needs a csv file to stream to")
        if not isinstance(chunk_rows, int) or chunk_rows < 1:
            raise ConfigurationError(f"chunk_rows must be a positive integer, got {chunk_rows!r}")
        self._requested = parse_variable_list(variables)
        self.names_style = names
        self.csv = Path(csv) if csv is not None else None
        self.keep = keep
        self.chunk_rows = chunk_rows
        self.refs: list[VariableRef] = []
        self.field_names: list[str] = []
        self.types: list[str] = []
        self._copy: _RowCopy | None = None
        self._chunks: list[np.ndarray] = []
        self._rows = 0
        self._stopped = False
        self._final: np.ndarray | None = None
        self._writer: CsvWriter | None = None
        self._written = 0  # rows already streamed to the CSV file
        self._cur = np.zeros((0, 1))
        self._cur_start = self._cur_end = 0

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

    def memory_need(self, n_steps: int) -> int:
        rows = n_steps + 1 if self.keep else min(n_steps + 1, self.chunk_rows)
        return 8 * rows * (1 + len(self.refs))

    def start(self, board: "ValueBoard", n_steps: int, start_time: float, step_size: float) -> None:
        self._copy = _RowCopy(board, self.refs, first_column=1)
        self._views, self._picks = self._copy.views, self._copy.picks
        self._chunks, self._rows, self._written = [], 0, 0
        self._stopped, self._final = False, None
        self._cur, self._cur_start, self._cur_end = np.zeros((0, 1 + len(self.refs))), 0, 0
        if self.csv is not None:
            from .results import CsvWriter

            self._writer = CsvWriter(self.csv, ["time", *self.field_names],
                                     [True] + [t == "Real" for t in self.types])

    def _chunk_for(self, k: int) -> None:
        """Make the chunk holding sample ``k`` current; the rows recorded so far are streamed first."""
        self._flush()
        index = k // self.chunk_rows
        width = 1 + len(self.refs)
        if self.keep:
            while len(self._chunks) <= index:
                self._chunks.append(np.zeros((self.chunk_rows, width)))
            self._cur = self._chunks[index]
        else:  # one buffer, reused: its rows are in the CSV file
            if not self._chunks:
                self._chunks.append(np.zeros((self.chunk_rows, width)))
            self._cur = self._chunks[0]
        self._cur_start = index * self.chunk_rows
        self._cur_end = self._cur_start + self.chunk_rows

    def _flush(self) -> None:
        """Stream the recorded rows not yet in the CSV file (all of them lie in the current chunk)."""
        if self._writer is None or self._written >= self._rows:
            return
        a, b = self._written - self._cur_start, self._rows - self._cur_start
        self._writer.write_block(self._cur[a:b])
        self._written = self._rows

    def record(self, k: int, time: float) -> None:
        if k >= self._cur_end or k < self._cur_start:
            self._chunk_for(k)
        row = self._cur[k - self._cur_start]
        row[0] = time
        for src, a, b in self._views:
            row[a:b] = src
        for arr, index, a, b in self._picks:
            row[a:b] = arr[index]
        self._rows = k + 1

    # -- compiled loop ------------------------------------------------------------------------------

    def sample_layout(self) -> list[Column]:
        return [None, *self.refs]

    def window(self, first: int) -> tuple[np.ndarray, int, int]:
        if first >= self._cur_end or first < self._cur_start:
            self._chunk_for(first)
        return self._cur, self._cur_start, self._cur_end - first

    def recorded(self, last: int, time: float) -> None:
        self._rows = last + 1

    # -- end of the run -----------------------------------------------------------------------------

    def stop(self, n_samples: int) -> None:
        self._rows = min(self._rows, n_samples)
        self._flush()
        self._stopped = True

    def finish(self, error: str | None) -> None:
        if self._writer is not None:
            self._writer.close(partial=error is not None, error=error)
            self._writer = None

    @property
    def n_samples(self) -> int:
        """Samples recorded so far."""
        return self._rows

    def result(self) -> np.ndarray | None:
        """The samples so far as a structured array: ``time`` then one field per variable.

        None when the observer does not keep its samples (``keep=False``).
        After :meth:`stop` the chunks are moved into the result (and dropped
        one by one) and later calls return the same array.
        """
        if not self.keep:
            return None
        if self._final is not None:
            return self._final
        dtype = np.dtype([("time", np.float64)] + [(n, _DTYPES[t]) for n, t in zip(self.field_names, self.types)])
        rows = self._rows
        out = np.empty(rows, dtype=dtype)
        flat = out.view(np.float64).reshape(rows, 1 + len(self.types)) if all(t == "Real" for t in self.types) else None
        chunks = self._chunks
        for i in range((rows + self.chunk_rows - 1) // self.chunk_rows):
            a = i * self.chunk_rows
            b = min(rows, a + self.chunk_rows)
            block = chunks[i][: b - a]
            if flat is not None:
                flat[a:b] = block
            else:
                for j, name in enumerate(dtype.names):
                    out[name][a:b] = block[:, j]
            if self._stopped:
                chunks[i] = None  # the samples now live in `out` only
        if self._stopped:
            self._chunks, self._cur = [], np.zeros((0, 1 + len(self.refs)))
            self._cur_start = self._cur_end = 0
            self._final = out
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

    def sample_layout(self) -> list[Column]:
        return list(self._series.refs)

    def window(self, first: int) -> tuple[np.ndarray, int, int]:
        one_row = np.lib.stride_tricks.as_strided(self._row, shape=(1, len(self._row)),
                                                  strides=(0, self._row.itemsize))
        return one_row, first, _NO_LIMIT

    def recorded(self, last: int, time: float) -> None:
        self.time = time

    def value(self, component: str, variable: str):
        """Latest value of one variable (float, int or bool by its type)."""
        try:
            j = self._series.refs.index((component, variable))
        except ValueError:
            raise ConfigurationError(f"{component}.{variable} is not observed") from None
        return _typed(self._row[j], self._series.types[j])

    def values(self) -> dict[str, object]:
        """Latest values by ``component.variable``."""
        return {f"{c}.{v}": _typed(self._row[j], self._series.types[j])
                for j, (c, v) in enumerate(self._series.refs)}


def _typed(x: float, vtype: str):
    return float(x) if vtype == "Real" else bool(x) if vtype == "Boolean" else int(x)
