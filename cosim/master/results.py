"""Result I/O: a recorded run as CSV (write and read) and strict JSON.

Side by side, as FMPy keeps ``read_csv`` and ``write_csv`` together.

Partial results
---------------
A run that stopped early (FMU error, Ctrl-C) still yields a well-formed result with the rows recorded so far.
The CSV itself carries no marker (a comment line would break ``fmpy.util.read_csv`` and plain numpy readers):
:func:`write_csv` with ``partial=True`` writes a sidecar file ``<name>.csv.partial`` holding the error line next
to it, and removes a stale sidecar when a complete result is written.  Run metadata (``RunResult.partial``, and
whatever metrics.json the caller writes) is the primary record.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from .errors import CosimError

__all__ = ["write_csv", "CsvWriter", "read_csv", "to_json", "write_json", "write_text_atomic"]


#: rows formatted at a time by :func:`write_csv` and :class:`CsvWriter` (bounds the text held in memory)
CSV_BLOCK_ROWS = 1024


def _row_format(is_float: Sequence[bool]) -> str:
    """``"%r,%d,...\\n"``: ``repr`` of each float (the shortest text that reads back to the same double),
    integers and Booleans as integers."""
    return ",".join("%r" if f else "%d" for f in is_float) + "\n"


def _check_names(names: Sequence[str]) -> None:
    if not names or names[0] != "time":
        raise CosimError("a result to write as CSV needs 'time' as its first field")
    for n in names:
        if any(ch in n for ch in ',"\n\r'):
            raise CosimError(f"variable name {n!r} cannot be a CSV column name")


def _finish_csv(tmp: Path, path: Path, partial: bool, error: str | None) -> None:
    """Rename the written ``tmp`` to ``path`` and write (or remove) the ``.partial`` sidecar."""
    os.replace(tmp, path)
    sidecar = path.with_name(path.name + ".partial")
    if partial:
        write_text_atomic(sidecar, (error or "the run stopped early") + "\n")
    elif sidecar.exists():
        sidecar.unlink()


def write_csv(path: str | Path, result: np.ndarray, partial: bool = False, error: str | None = None) -> Path:
    """Write a structured result array as CSV readable by ``fmpy.util.read_csv``.

    Parameters
    ----------
    path : str or Path
    result : numpy structured array
        ``time`` first, then scalar fields (as from :meth:`TimeSeriesObserver.result`).
    partial : bool
        The run stopped early: also write ``<path>.partial`` with ``error``
        (see the module notes); a complete result removes that sidecar.
    error : str, optional
        The error line for the sidecar.

    Returns
    -------
    Path
        The CSV path.

    Notes
    -----
    Header ``time,a,b,...`` without quotes; floats are written with
    ``repr`` (shortest text that reads back to the same double), Integer as
    integers, Boolean as 0/1. The text is made :data:`CSV_BLOCK_ROWS` rows at
    a time into ``<path>.tmp``, which is renamed to ``path`` at the end: memory
    stays bounded whatever the length, and a reader never sees half a file.
    """
    path = Path(path)
    names = result.dtype.names or ()
    _check_names(names)
    is_float = [result.dtype[n].kind == "f" for n in names]
    fmt = _row_format(is_float)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as fh:
        fh.write(",".join(names) + "\n")
        for a in range(0, len(result), CSV_BLOCK_ROWS):
            block = result[a:a + CSV_BLOCK_ROWS]
            columns = [block[n].astype(np.float64).tolist() if f else block[n].tolist()
                       for n, f in zip(names, is_float)]
            fh.write("".join([fmt % row for row in zip(*columns)]))
    _finish_csv(tmp, path, partial, error)
    return path


class CsvWriter:
    """Write a result CSV block by block while a run goes, as :func:`write_csv` writes it (byte for byte).

    Parameters
    ----------
    path : str or Path
        The final file; the rows go to ``<path>.tmp`` until :meth:`close`.
    names : sequence of str
        Column names, ``time`` first.
    is_float : sequence of bool
        Per column: True for a Real column (``repr``), False for Integer and Boolean (integers).
    """

    def __init__(self, path: str | Path, names: Sequence[str], is_float: Sequence[bool]) -> None:
        _check_names(names)
        self.path = Path(path)
        self._tmp = self.path.with_name(self.path.name + ".tmp")
        self._fmt = _row_format(is_float)
        self._fh = open(self._tmp, "w")
        self._fh.write(",".join(names) + "\n")

    def write_block(self, rows: np.ndarray) -> None:
        """Append rows of a 2-D float64 array (one column per name; Integer/Boolean columns hold whole
        numbers)."""
        fmt = self._fmt
        for a in range(0, len(rows), CSV_BLOCK_ROWS):
            columns = rows[a:a + CSV_BLOCK_ROWS].T.tolist()
            self._fh.write("".join([fmt % row for row in zip(*columns)]))

    def close(self, partial: bool = False, error: str | None = None) -> Path:
        """Close the file, rename it to :attr:`path` and write or remove the ``.partial`` sidecar."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None
            _finish_csv(self._tmp, self.path, partial, error)
        return self.path


def read_csv(path: str | os.PathLike, required: Sequence[str] = ()) -> np.ndarray:
    """Read a recorded ``result.csv`` into a numpy structured array.

    The first line holds the column names (optionally double-quoted, as ``fmpy.util.write_csv``
    writes them), the first column is ``time``; every other line is one sample of floats.

    Parameters
    ----------
    path : str or os.PathLike
        CSV file.
    required : sequence of str, optional
        Columns that must be present.

    Returns
    -------
    numpy structured array
        One float64 field per column.

    Raises
    ------
    ValueError
        If the file has no data rows, the first column is not ``time``, or a required column
        is absent (the message names the missing columns).
    """
    with open(path, "r", encoding="utf-8") as fh:
        header = fh.readline()
    names = [n.strip().strip('"').strip() for n in header.rstrip("\r\n").split(",")]
    if not names or names[0] != "time":
        raise ValueError(f"{os.fspath(path)}: first column must be 'time', got {names[:1]}")
    missing = [c for c in required if c not in names]
    if missing:
        raise ValueError(f"{os.fspath(path)} lacks required column(s): {', '.join(missing)}")
    with open(path, "r", encoding="utf-8") as fh:
        fh.readline()
        if not any(line.strip() for line in fh):  # before numpy, which warns on an empty table
            raise ValueError(f"{os.fspath(path)}: no data rows")
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, dtype=float)
    except ValueError as exc:
        raise ValueError(f"{os.fspath(path)}: not a table of numbers ({str(exc).splitlines()[0]})") from None
    if data.shape[1] != len(names):
        raise ValueError(
            f"{os.fspath(path)}: {data.shape[1]} values per row but {len(names)} column names"
        )
    out = np.empty(data.shape[0], dtype=[(n, np.float64) for n in names])
    for i, n in enumerate(names):
        out[n] = data[:, i]
    return out


def to_json(value: Any) -> Any:
    """``value`` as plain JSON types: mappings, sequences, numpy scalars and arrays converted; NaN and inf as None.

    The result is strict JSON for ``json.dumps`` (which would otherwise write ``NaN``).
    """
    if isinstance(value, Mapping):
        return {str(k): to_json(x) for k, x in value.items()}
    if isinstance(value, (list, tuple, set)):
        return [to_json(x) for x in value]
    if isinstance(value, np.ndarray):
        return to_json(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        x = float(value)
        return x if math.isfinite(x) else None
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return str(value)


def write_json(path: str | os.PathLike, data: Mapping) -> Path:
    """Write ``data`` as strict JSON (:func:`to_json`), indented, with a final newline."""
    path = Path(path)
    write_text_atomic(path, json.dumps(to_json(data), indent=2) + "\n")
    return path


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename, so that a reader (or
    a full disk, or an interrupt) never leaves a file cut in the middle: either the old file or the new one.

    Raises
    ------
    OSError
        The write failed; the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path
