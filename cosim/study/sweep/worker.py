"""What runs on a Dask worker: the run task and the per-process FMU cache.

:func:`run_request` is the task.  It takes a plain :class:`~cosim.study.sweep.request.RunRequest`, rebuilds the
run specification (:meth:`RunRequest.to_spec`, the checks of ``cosim run``), runs it with
:func:`cosim.study.experiment.run` and returns a :class:`RunOutcome` (status, error, metrics; no time series).
It is pure: the same request gives the same metrics on any worker, so Dask may run it again after a worker
died.  A run that fails — an invalid parameter value, an FMU error — is an outcome with status ``failed`` or
``partial``, not an exception: retrying it would fail the same way.

:class:`FmuCache` extracts each FMU file once per worker process and hands the extracted folders to the
master (``unpacked=``), so the many runs a worker does reuse one extraction (and one import of a pythonfmu
FMU's Python module) instead of unzipping and deleting three FMUs per run.  It is keyed by the file's path,
modification time and size: a rebuilt FMU is extracted again.  The folders live in the Dask worker's own
``local_directory`` (removed with the worker) or, outside a worker, in a temporary directory.

Runs in one process are serialised by a lock: a pythonfmu FMU runs in the process's interpreter, and the
master's FMU log routing and module preparation are per process.  Give workers one thread each
(``--nthreads 1``); more threads would wait on the lock.
"""
from __future__ import annotations

import atexit
import shutil
import signal
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from distributed import WorkerPlugin

from cosim.master.errors import CosimError, one_line
from cosim.master.extraction import ExtractedFmus
from plant.params import ParameterError
from plant.scenario import ScenarioError

from .request import RunRequest

__all__ = ["RunOutcome", "FmuCache", "run_request", "RunInterrupted", "IgnoreInterrupts", "fmu_cache"]

#: the master's error line of a run stopped by Ctrl-C (cosim.master.execution)
_INTERRUPTED = "interrupted by the user"


class RunInterrupted(RuntimeError):
    """A run was stopped by SIGINT on the worker: not a result, never recorded."""


@dataclass
class RunOutcome:
    """What became of one run request.

    Attributes
    ----------
    key
        The request's run key.
    status
        ``ok`` (ran to its stop time), ``partial`` (an FMU stopped it: the metrics cover what was computed),
        ``failed`` (no result: invalid specification, or the run could not be done).
    error
        One line; None for ``ok``.
    wall_time_s
        Wall-clock time of the task on the worker (specification, run and metrics) [s].
    metrics
        The metrics.json dict of the run (None when ``failed``).
    worker
        Where it ran (host:pid), for diagnostics.
    """

    key: str
    status: str
    error: str | None
    wall_time_s: float
    metrics: dict[str, Any] | None = None
    worker: str = ""


class FmuCache(ExtractedFmus):
    """The extracted FMU folders of this worker process (:class:`cosim.master.extraction.ExtractedFmus`), in the
    Dask worker's local directory (a temporary directory outside a worker, removed at exit)."""

    def __init__(self, root: Path | None = None) -> None:
        super().__init__(root if root is not None else Path(tempfile.gettempdir()))
        self._chosen = root is not None

    def folder(self, fmu: str | Path) -> Path:
        if not self._chosen:
            try:
                from distributed import get_worker

                base = Path(get_worker().local_directory)
                base.mkdir(parents=True, exist_ok=True)
                self.root = Path(tempfile.mkdtemp(prefix="cosim-fmus-", dir=base))
            except (ImportError, ValueError):  # not in a Dask worker
                self.root = Path(tempfile.mkdtemp(prefix="cosim-fmus-"))
                atexit.register(shutil.rmtree, str(self.root), True)
            self._chosen = True
        return super().folder(fmu)


_CACHE = FmuCache()
_RUN_LOCK = threading.Lock()


def fmu_cache() -> FmuCache:
    """This process's FMU cache."""
    return _CACHE


def _where() -> str:
    import os
    import socket

    return f"{socket.gethostname()}:{os.getpid()}"


def run_request(request: RunRequest) -> RunOutcome:
    """Run one request on this process (the Dask task).

    Returns
    -------
    RunOutcome
        ``failed`` for a request that is not a valid run, ``partial`` for a run an FMU stopped, else ``ok``.

    Raises
    ------
    RunInterrupted
        The run was stopped by SIGINT: it has no result and must not be recorded.
    OSError
        The FMU files cannot be read or extracted here (Dask retries; the sweep then records a failed row).
    """
    from cosim.study.experiment import run

    with _RUN_LOCK:
        started = time.perf_counter()
        try:
            spec = request.to_spec()
        except (CosimError, ParameterError, ScenarioError) as exc:
            return RunOutcome(request.key, "failed", one_line(str(exc)), time.perf_counter() - started,
                              worker=_where())
        unpacked = _CACHE.folders(request.fmus)
        try:
            record = run(spec, figures=False, unpacked=unpacked)
        except (CosimError, ValueError) as exc:  # a system the master refuses, metrics of an odd record
            return RunOutcome(request.key, "failed", one_line(str(exc)), time.perf_counter() - started,
                              worker=_where())
        if record.error and _INTERRUPTED in record.error:
            raise RunInterrupted(f"{request.label}: {record.error}")
        status = "partial" if (record.error or record.partial) else "ok"
        return RunOutcome(request.key, status, record.error, time.perf_counter() - started, record.metrics,
                          worker=_where())


class IgnoreInterrupts(WorkerPlugin):
    """Dask worker plugin: SIGINT is ignored in the worker process.

    The workers of a ``LocalCluster`` share the terminal's process group with ``cosim sweep``, so Ctrl-C
    reaches them too; the sweep stops them itself after recording what has finished.
    """

    name = "cosim-ignore-sigint"

    def setup(self, worker: Any) -> None:
        """Install ``SIG_IGN`` for SIGINT (the plugin runs in the worker's main thread)."""
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        except ValueError:  # pragma: no cover - not the main thread
            pass

    def teardown(self, worker: Any) -> None:
        """Nothing to undo: the process ends with the worker."""
