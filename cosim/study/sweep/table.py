"""The sweep's table: one row per run, streamed to Parquet part files and merged into ``sweep.parquet``.

Rows arrive as runs finish.  :class:`PartWriter` buffers at most ``flush_rows`` of them (or ``flush_s``
seconds' worth) and writes each batch as a complete Parquet file ``parts/part-NNNNNN.parquet`` (written to a
temporary name and renamed, so a part on disk is always whole).  :func:`consolidate` merges
``sweep.parquet`` and the parts into a new ``sweep.parquet`` one row group at a time (memory bounded by a
part, not by the sweep), keeping the first row of each ``run_key``, then writes ``sweep.csv`` from it the same
way; both are replaced atomically, and the parts are deleted only after that.  A sweep killed at any point
leaves ``sweep.parquet`` and/or parts from which :func:`finished_keys` and the next ``consolidate`` recover
every finished row exactly once.

Columns: ``scenario``, ``controller``, ``sample`` (the design point, the same for every controller), one column
per varied key under its own name, ``status``, ``error``, ``wall_time_s``, ``run_key``, then every field of
metrics.json flattened with dotted names (``rms.roll_deg``, ``iso2631.vertical_acc_wk_m_s2``,
``constraint.violations``, ``run.partial``, ``handling.fmvss126_pass``, ...; the metrics' own ``scenario`` and
``controller`` are the row's).  Metrics keep their floats exactly (NaN stays NaN).  Parts may hold different
columns (a handling block only for steering-driven runs, no metrics for failed runs); the merge unifies them
and leaves a missing value null.
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, Sequence

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

__all__ = ["BASE_COLUMNS", "flatten_metrics", "make_row", "PartWriter", "consolidate", "finished_keys",
           "PARQUET_NAME", "CSV_NAME", "PARTS_DIR", "read_columns"]

PARQUET_NAME = "sweep.parquet"
CSV_NAME = "sweep.csv"
PARTS_DIR = "parts"

#: columns before the varied keys, and after them
BASE_COLUMNS = ("scenario", "controller", "sample")
RUN_COLUMNS = ("status", "error", "wall_time_s", "run_key")
_SKIPPED_METRICS = {"scenario", "controller"}


def flatten_metrics(metrics: Mapping[str, Any] | None, prefix: str = "") -> dict[str, Any]:
    """A metrics dict with nested blocks flattened to dotted keys (lists become JSON text)."""
    out: dict[str, Any] = {}
    for key, value in (metrics or {}).items():
        if not prefix and key in _SKIPPED_METRICS:
            continue
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten_metrics(value, prefix=f"{name}."))
        elif isinstance(value, (list, tuple)):
            out[name] = json.dumps(value)
        else:
            out[name] = value
    return out


def make_row(scenario: str, controller: str, sample: int, values: Mapping[str, Any], *, status: str,
             error: str | None, wall_time_s: float, run_key: str, metrics: Mapping[str, Any] | None) -> dict:
    """One row of the table."""
    row: dict[str, Any] = {"scenario": scenario, "controller": controller, "sample": int(sample)}
    row.update(values)
    row.update({"status": status, "error": error, "wall_time_s": float(wall_time_s), "run_key": run_key})
    for key, value in flatten_metrics(metrics).items():
        row.setdefault(key, value)
    return row


def _kind(value: Any) -> str:
    if isinstance(value, (bool, np.bool_)):
        return "bool"
    if isinstance(value, (int, np.integer)):
        return "int"
    if isinstance(value, (float, np.floating)):
        return "float"
    return "str"


def _arrow_type(values: Iterable[Any]) -> pa.DataType:
    kinds = {_kind(v) for v in values if v is not None}
    if not kinds:
        return pa.null()
    if kinds == {"bool"}:
        return pa.bool_()
    if kinds == {"int"}:
        return pa.int64()
    if kinds <= {"int", "float"}:
        return pa.float64()
    return pa.string()


def _table(rows: Sequence[Mapping[str, Any]]) -> pa.Table:
    names: dict[str, None] = {}
    for row in rows:
        names.update(dict.fromkeys(row))
    arrays, fields = [], []
    for name in names:
        values = [row.get(name) for row in rows]
        kind = _arrow_type(values)
        if kind == pa.string():
            values = [None if v is None else str(v) for v in values]
        elif kind == pa.float64():
            values = [None if v is None else float(v) for v in values]
        elif kind == pa.int64():
            values = [None if v is None else int(v) for v in values]
        elif kind == pa.bool_():
            values = [None if v is None else bool(v) for v in values]
        arrays.append(pa.array(values, type=kind))
        fields.append(pa.field(name, kind))
    return pa.Table.from_arrays(arrays, schema=pa.schema(fields))


def _replace(tmp: Path, target: Path) -> None:
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, target)


class PartWriter:
    """Buffers rows and writes them as Parquet part files in ``out_dir/parts``.

    Parameters
    ----------
    out_dir
        The sweep's folder.
    flush_rows
        Write a part when this many rows are buffered.
    flush_s
        ... or when the oldest buffered row is this old [s].
    """

    def __init__(self, out_dir: Path, *, flush_rows: int = 64, flush_s: float = 10.0) -> None:
        self.parts = Path(out_dir) / PARTS_DIR
        self.flush_rows = flush_rows
        self.flush_s = flush_s
        self._rows: list[dict] = []
        self._since = 0.0
        self.written = 0

    def add(self, row: dict) -> None:
        """Buffer a row; writes a part when the buffer is full or old enough."""
        if not self._rows:
            self._since = time.monotonic()
        self._rows.append(row)
        if len(self._rows) >= self.flush_rows or time.monotonic() - self._since >= self.flush_s:
            self.flush()

    def flush(self) -> Path | None:
        """Write the buffered rows as one part file (nothing when empty)."""
        if not self._rows:
            return None
        self.parts.mkdir(parents=True, exist_ok=True)
        number = 1 + max((int(p.stem.split("-")[1]) for p in self.parts.glob("part-*.parquet")), default=0)
        path = self.parts / f"part-{number:06d}.parquet"
        tmp = path.with_name(path.name + ".tmp")
        pq.write_table(_table(self._rows), tmp)
        _replace(tmp, path)
        self.written += len(self._rows)
        self._rows = []
        return path


def _sources(out_dir: Path) -> list[Path]:
    main = out_dir / PARQUET_NAME
    parts = sorted((out_dir / PARTS_DIR).glob("part-*.parquet")) if (out_dir / PARTS_DIR).is_dir() else []
    return ([main] if main.is_file() else []) + parts


def finished_keys(out_dir: Path) -> set[str]:
    """The run keys already in ``sweep.parquet`` and the part files (only that column is read)."""
    keys: set[str] = set()
    for path in _sources(Path(out_dir)):
        table = pq.read_table(path, columns=["run_key"])
        keys.update(k for k in table.column("run_key").to_pylist() if k is not None)
    return keys


def _unified_schema(schemas: Sequence[pa.Schema]) -> pa.Schema:
    unified = pa.unify_schemas(list(schemas), promote_options="permissive")
    fields = []
    for f in unified:  # a column null everywhere so far is stored as text (a type every reader knows)
        fields.append(pa.field(f.name, pa.string()) if pa.types.is_null(f.type) else f)
    return pa.schema(fields)


def _aligned(table: pa.Table, schema: pa.Schema) -> pa.Table:
    columns = []
    for f in schema:
        if f.name in table.column_names:
            columns.append(table.column(f.name).cast(f.type))
        else:
            columns.append(pa.nulls(table.num_rows, type=f.type))
    return pa.Table.from_arrays(columns, schema=schema)


def _batches(sources: Sequence[Path]) -> Iterator[pa.Table]:
    for path in sources:
        parquet = pq.ParquetFile(path)
        for i in range(parquet.num_row_groups):
            yield parquet.read_row_group(i)


def consolidate(out_dir: Path) -> int:
    """Merge ``sweep.parquet`` and the part files into ``sweep.parquet`` and write ``sweep.csv``.

    Returns
    -------
    int
        Rows in the merged table (each run key once).
    """
    out_dir = Path(out_dir)
    sources = _sources(out_dir)
    parts = [p for p in sources if p.parent.name == PARTS_DIR]
    for stale in (out_dir / PARTS_DIR).glob("*.tmp") if (out_dir / PARTS_DIR).is_dir() else []:
        stale.unlink()  # a part whose writing was cut short: its rows were never counted as finished
    if not sources:
        return 0
    schema = _unified_schema([pq.read_schema(p) for p in sources])
    target = out_dir / PARQUET_NAME
    tmp = target.with_name(target.name + ".tmp")
    seen: set[str] = set()
    rows = 0
    with pq.ParquetWriter(tmp, schema) as writer:
        for table in _batches(sources):
            keys = table.column("run_key").to_pylist()
            keep = []
            for i, key in enumerate(keys):
                if key not in seen:
                    seen.add(key)
                    keep.append(i)
            if keep:
                writer.write_table(_aligned(table.take(keep), schema))
                rows += len(keep)
    _replace(tmp, target)
    _write_csv(target, out_dir / CSV_NAME)
    for part in parts:
        part.unlink()
    try:
        (out_dir / PARTS_DIR).rmdir()
    except OSError:  # absent, or holds parts written meanwhile
        pass
    return rows


def _write_csv(parquet: Path, target: Path) -> None:
    tmp = target.with_name(target.name + ".tmp")
    source = pq.ParquetFile(parquet)
    with pacsv.CSVWriter(tmp, source.schema_arrow) as writer:
        for i in range(source.num_row_groups):
            writer.write_table(source.read_row_group(i))
    _replace(tmp, target)


def read_columns(out_dir: Path, columns: Sequence[str]) -> dict[str, list]:
    """Columns of ``sweep.parquet`` as lists (the columns it lacks are left out)."""
    path = Path(out_dir) / PARQUET_NAME
    available = set(pq.read_schema(path).names)
    wanted = [c for c in columns if c in available]
    table = pq.read_table(path, columns=wanted)
    return {c: table.column(c).to_pylist() for c in wanted}
