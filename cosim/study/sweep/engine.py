"""The engine of sweeps and tuning: run many run specifications on a Dask cluster and stream their metrics.

One function does the work for ``cosim sweep`` and for the tuning to come (``cosim tune``)::

    evaluate(requests: Iterable[RunRequest], *, client: distributed.Client,
             max_in_flight: int | None = None, retries: int = 1
             ) -> Iterator[tuple[RunRequest, RunOutcome]]

It submits each :class:`~cosim.study.sweep.request.RunRequest` (plain data: scenario text, controller name,
FMU paths, parameter values, step, stop time — never an FMU object) as one task
(:func:`~cosim.study.sweep.worker.run_request`) and yields ``(request, outcome)`` pairs in the order the runs
finish.  At most ``max_in_flight`` tasks are submitted at a time (default: twice the cluster's threads), so the
client's memory does not grow with the number of requests, which may be a lazy iterator (a tuner can make
the next requests from the outcomes so far).  Build requests with
:meth:`RunRequest.from_spec(make_run_spec(...)) <cosim.study.sweep.request.RunRequest.from_spec>`.

Robustness: a task's key is its run key, and the task is pure, so a worker that dies has its tasks run again
elsewhere by the scheduler (up to ``distributed.scheduler.allowed-failures`` times, then the outcome is
``failed`` with the reason); ``retries`` re-runs a task that raised (a worker that cannot read or extract the
FMU files) — a run that *fails* (bad parameter value, FMU error) returns a ``failed``/``partial`` outcome and
is not retried, it would fail the same way.  An outcome with status ``interrupted`` (a worker stopped by
SIGINT, a cancelled task) is no result: callers must not record it.

Clients: :func:`local_client` (a ``LocalCluster`` of worker processes, one thread each) and
:func:`remote_client` (an existing cluster: ``dask scheduler`` and ``dask worker``).

Examples
--------
>>> with local_client(2) as client:  # doctest: +SKIP
...     for request, outcome in evaluate(requests, client=client):
...         print(request.controller, outcome.status, outcome.metrics["rms"]["roll_deg"])
"""
from __future__ import annotations

import logging
import sys
from collections import defaultdict
from contextlib import contextmanager
from pathlib import Path
from typing import Iterable, Iterator

from distributed import Client, LocalCluster, as_completed

from cosim.master.errors import ConfigurationError, one_line

from .request import RunRequest
from .worker import IgnoreInterrupts, RunInterrupted, RunOutcome, run_request

__all__ = ["evaluate", "local_client", "remote_client", "cluster_threads"]

#: how long to wait for a scheduler to answer [s]
CONNECT_TIMEOUT_S = 5.0


def cluster_threads(client: Client) -> int:
    """Worker threads of the cluster now (at least 1)."""
    try:
        return max(1, sum(client.nthreads().values()))
    except Exception:  # noqa: BLE001 -- a cluster without workers yet
        return 1


def _outcome(future, request: RunRequest) -> RunOutcome:
    status = future.status
    if status == "finished":
        return future.result()
    if status == "cancelled":
        return RunOutcome(request.key, "interrupted", "the task was cancelled", 0.0)
    exc = future.exception()
    if isinstance(exc, RunInterrupted):
        return RunOutcome(request.key, "interrupted", one_line(str(exc)), 0.0)
    name = type(exc).__name__
    if name == "KilledWorker":
        return RunOutcome(request.key, "failed", f"the worker running it died, each time it was tried ({name})", 0.0)
    return RunOutcome(request.key, "failed", one_line(f"{name}: {exc}"), 0.0)


def evaluate(requests: Iterable[RunRequest], *, client: Client, max_in_flight: int | None = None,
             retries: int = 1) -> Iterator[tuple[RunRequest, RunOutcome]]:
    """Run every request on the cluster of ``client``; yield ``(request, outcome)`` as runs finish.

    Parameters
    ----------
    requests
        The runs (may be a lazy iterator; it is read as slots free up).
    client
        A Dask client (:func:`local_client`, :func:`remote_client`).
    max_in_flight
        Tasks submitted at a time; default twice the cluster's threads (at least 2).
    retries
        Re-runs of a task that raised (not of a run that failed).

    Yields
    ------
    tuple of RunRequest and RunOutcome
        Each request once (requests with the same key run once and are yielded once each).

    Notes
    -----
    Closing the generator (or Ctrl-C in the caller) cancels the tasks still in flight.
    """
    source = iter(requests)
    window = max_in_flight or max(2, 2 * cluster_threads(client))
    futures: dict[str, object] = {}  # run key -> future
    waiting: dict[str, list[RunRequest]] = defaultdict(list)  # run key -> its requests
    done = as_completed(loop=client.loop)

    def submit_next() -> bool:
        request = next(source, None)
        if request is None:
            return False
        waiting[request.key].append(request)
        if request.key not in futures:
            future = client.submit(run_request, request, key=f"cosim-run-{request.key}", retries=retries,
                                   pure=True)
            futures[request.key] = future
            done.add(future)
        return True

    try:
        while len(futures) < window and submit_next():
            pass
        for future in done:
            key = future.key.removeprefix("cosim-run-")
            futures.pop(key, None)
            for request in waiting.pop(key, []):
                outcome = _outcome(future, request)
                yield request, outcome
            del future
            while len(futures) < window and submit_next():
                pass
    finally:
        if futures:
            try:
                client.cancel(list(futures.values()), force=True)
            except Exception:  # noqa: BLE001 -- the cluster may be gone already
                pass


@contextmanager
def local_client(workers: int, *, scratch: Path | None = None) -> Iterator[Client]:
    """A client of a new ``LocalCluster``: ``workers`` worker processes of one thread each.

    Parameters
    ----------
    workers
        Number of worker processes.
    scratch
        The workers' local directory (their FMU caches live there); default Dask's.

    Notes
    -----
    The workers ignore SIGINT (:class:`~cosim.study.sweep.worker.IgnoreInterrupts`): Ctrl-C in the terminal
    stops the sweep, which then closes the cluster.  No dashboard is started.
    """
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR, local_directory=str(scratch) if scratch else None)
    try:
        client = Client(cluster)
        try:
            client.register_plugin(IgnoreInterrupts())
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


@contextmanager
def remote_client(address: str, *, timeout_s: float = CONNECT_TIMEOUT_S) -> Iterator[Client]:
    """A client of an existing cluster (``dask scheduler`` + ``dask worker``) at ``address``.

    Raises
    ------
    ConfigurationError
        The scheduler does not answer within ``timeout_s`` (or the address is malformed).
    """
    try:
        client = Client(address, timeout=f"{timeout_s}s", set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConfigurationError(f"cannot reach the Dask scheduler at {address} within {timeout_s:g} s "
                                 f"({one_line(str(exc)) or type(exc).__name__})") from None
    try:
        if not client.nthreads():
            print(f"cosim sweep: no Dask worker at {address} yet; the runs wait for one "
                  f"('dask worker {address} --nthreads 1')", file=sys.stderr)
        yield client
    finally:
        client.close()
