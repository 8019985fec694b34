"""The execution: owns time and the simulators, runs the algorithm, feeds observers.

:class:`Execution` (libcosim's vocabulary) loads every component of a
:class:`~cosim.master.system.System`, initializes them, steps them with a
:class:`~cosim.master.algorithm.FixedStepAlgorithm` from ``start_time`` to
``stop_time`` and lets observers record after every step. An FMU error or
Ctrl-C puts it into the error state: the run stops, every FMU is terminated
and freed, and :meth:`Execution.run` returns a :class:`RunResult` with
``partial=True``, the one-line error and the samples recorded so far.

The step loop runs in C (:mod:`cosim.master.fastloop`) when it can, else in
Python; ``loop="compiled"`` or ``"python"`` forces one (the results are
bit-identical). Before anything is loaded, a run of more than ``max_steps``
macro steps, a step lost in the rounding of the times, or recording that
needs more than ``max_record_bytes`` is refused with a
:class:`~cosim.master.errors.ConfigurationError`.

:func:`simulate_system` is the FMPy-style one-call form.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from time import perf_counter
from typing import Callable, Iterable, Mapping, Sequence

import numpy as np
from fmpy import extract

from .algorithm import FixedStepAlgorithm
from .errors import (
    ConfigurationError,
    CosimError,
    SimulationError,
    format_time,
    one_line,
)
from .observers import Observer, TimeSeriesObserver
from .simulator import Simulator, forget_python_path
from .system import System

__all__ = ["Execution", "RunResult", "Timing", "simulate_system", "ProgressCallback", "LOOPS", "MAX_STEPS",
           "MAX_RECORD_BYTES"]

#: ``progress(time, stop_time)``: called after initialization, about 200 times during the run, and at the end.
ProgressCallback = Callable[[float, float], None]

_PROGRESS_CALLS = 200

#: the step loops: ``auto`` = compiled when it can run (a C compiler, FMUs and observers it handles), else python
LOOPS = ("auto", "compiled", "python")
#: default limit on the macro steps of one run (``max_steps=`` overrides it)
MAX_STEPS = 100_000_000
#: default limit on what the observers hold in memory (``max_record_bytes=`` overrides it)
MAX_RECORD_BYTES = 2 * 1024**3


@dataclass
class Timing:
    """Where the wall-clock time of a run went.

    Attributes
    ----------
    total_s : float
        Whole :meth:`Execution.run`, loading and clean-up included.
    init_s : float
        Loading, instantiation and initialization up to the first sample.
    loop_s : float
        The step loop (stepping, transfers, recording, progress).
    fmu_s : float
        Time inside FMU calls (set inputs, ``fmi2DoStep``, get outputs) in the loop; on the compiled loop also
        the few copies that gather each stage's inputs (one clock reading per stage and phase).
    master_s : float
        ``loop_s - fmu_s``: the master's own share of the loop.
    steps : int
        Completed macro steps.
    per_component_fmu_s : dict of str to float
        ``fmu_s`` per component.
    """

    total_s: float = 0.0
    init_s: float = 0.0
    loop_s: float = 0.0
    fmu_s: float = 0.0
    master_s: float = 0.0
    steps: int = 0
    per_component_fmu_s: dict[str, float] = field(default_factory=dict)

    @property
    def master_per_step_us(self) -> float:
        """Master overhead per macro step in microseconds."""
        return 1e6 * self.master_s / self.steps if self.steps else 0.0

    @property
    def master_fraction(self) -> float:
        """Share of the step loop spent in the master (not in FMU calls)."""
        return self.master_s / self.loop_s if self.loop_s > 0 else 0.0

    def as_dict(self) -> dict:
        """Plain dict for JSON (with the derived figures)."""
        return {
            "total_s": self.total_s, "init_s": self.init_s, "loop_s": self.loop_s,
            "fmu_s": self.fmu_s, "master_s": self.master_s, "steps": self.steps,
            "master_per_step_us": self.master_per_step_us, "master_fraction": self.master_fraction,
            "per_component_fmu_s": dict(self.per_component_fmu_s),
        }


@dataclass
class RunResult:
    """Outcome of one run.

    Attributes
    ----------
    samples : numpy structured array or None
        From the first :class:`TimeSeriesObserver` (``time`` first); the rows
        recorded so far when the run stopped early.
    partial : bool
        True if the run did not reach ``stop_time``.
    error : str or None
        The one-line error that stopped the run.
    wall_time_s : float
    simulated_time_s : float
        Simulated time actually covered (last sample time - start time).
    start_time, stop_time, step_size : float
    timing : Timing
    warnings : list of str
        Problems that did not stop the run (e.g. a failing ``fmi2Terminate``).
    loop : str
        The step loop that ran: ``"compiled"`` or ``"python"``.
    """

    samples: np.ndarray | None
    partial: bool
    error: str | None
    wall_time_s: float
    simulated_time_s: float
    start_time: float
    stop_time: float
    step_size: float
    timing: Timing
    warnings: list[str] = field(default_factory=list)
    loop: str = "python"

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second of the whole run."""
        return self.simulated_time_s / self.wall_time_s if self.wall_time_s > 0 else float("inf")


def _step_count(start_time: float, stop_time: float, h: float, max_steps: int = MAX_STEPS) -> int:
    for name, value in (("start_time", start_time), ("stop_time", stop_time), ("step_size", h)):
        if not math.isfinite(value):
            raise ConfigurationError(f"{name} must be a finite number, got {value!r}")
    span = stop_time - start_time
    if span < 0:
        raise ConfigurationError(f"stop_time {stop_time!r} is before start_time {start_time!r}")
    latest = max(abs(start_time), abs(stop_time))
    if not math.isfinite(span) or latest + h == latest:
        raise ConfigurationError(
            f"step_size {h!r} s is too small for times up to {latest!r} s: t + h == t in double precision")
    if span / h > max_steps + 0.5:
        raise ConfigurationError(
            f"{span!r} s in steps of {h!r} s are {span / h:.4g} steps, more than max_steps={max_steps} "
            f"(pass a larger max_steps to allow it)")
    n = round(span / h)
    if abs(n * h - span) > 1e-9 * max(1.0, abs(span)) + 1e-6 * h:
        raise ConfigurationError(
            f"stop_time - start_time = {span!r} s is not a whole number of steps of {h!r} s")
    return int(n)


class Execution:
    """Run a system from ``start_time`` to ``stop_time``.

    Parameters
    ----------
    system : System
    algorithm : FixedStepAlgorithm
        Bound to this execution by :meth:`run` (use a fresh one per execution).
    start_time : float
    stop_time : float
        Must be a whole number of steps after ``start_time``.
    observers : iterable of Observer
    progress : callable, optional
        ``progress(time, stop_time)``, see :data:`ProgressCallback`.
    tolerance : float, optional
        Passed to ``fmi2SetupExperiment``.
    unpacked : mapping of FMU file to folder, optional
        Already extracted copies of FMU files (e.g. a sweep worker's cache, which extracts each FMU once for
        many runs): a component whose ``.fmu`` is a key runs from that folder, which is neither written to
        by the extraction nor deleted afterwards. FMUs not in the mapping (and FMUs that may be instantiated
        only once per process) are extracted into the run's temporary directory as usual.
    loop : {"auto", "compiled", "python"}
        The step loop (see the module notes); ``auto`` takes the environment variable ``COSIM_LOOP`` when it
        is set. ``compiled`` fails with a ConfigurationError saying why when the compiled loop cannot run.
    max_steps : int
        Refuse runs of more macro steps (ConfigurationError, raised here).
    max_record_bytes : int
        Refuse runs whose observers would hold more bytes (:meth:`Observer.memory_need`; checked by
        :meth:`run` before any FMU is loaded).

    Attributes
    ----------
    state : str
        ``"created"``, ``"running"``, ``"finished"`` or ``"error"``.
    error : str or None
        The error line once in the error state.
    loop_used : str or None
        ``"compiled"`` or ``"python"`` once the step loop has started.

    Notes
    -----
    Sequence: validate; extract each FMU file once into a temporary
    directory; instantiate all; ``fmi2SetupExperiment``; apply parameters;
    ``fmi2EnterInitializationMode``; propagate initial values along the
    connections in algorithm order, twice; ``fmi2ExitInitializationMode``;
    sample 0; then ``round((stop - start)/h)`` steps at ``t_k = start + k*h``
    (not accumulated), a sample after each; terminate and free all (also on
    error); delete the temporary directory.
    """

    def __init__(
        self,
        system: System,
        algorithm: FixedStepAlgorithm,
        *,
        start_time: float = 0.0,
        stop_time: float,
        observers: Iterable[Observer] = (),
        progress: ProgressCallback | None = None,
        tolerance: float | None = None,
        unpacked: Mapping[str | Path, str | Path] | None = None,
        loop: str = "auto",
        max_steps: int = MAX_STEPS,
        max_record_bytes: int = MAX_RECORD_BYTES,
    ) -> None:
        if loop not in LOOPS:
            raise ConfigurationError(f"unknown loop '{loop}' (use one of {', '.join(LOOPS)})")
        if loop == "auto":
            loop = os.environ.get("COSIM_LOOP", "auto") or "auto"
            if loop not in LOOPS:
                raise ConfigurationError(f"COSIM_LOOP={loop!r} is not one of {', '.join(LOOPS)}")
        self.loop = loop
        self.max_record_bytes = max_record_bytes
        self.loop_used: str | None = None
        self.system = system
        self.algorithm = algorithm
        self.start_time = float(start_time)
        self.stop_time = float(stop_time)
        self.observers = list(observers)
        self.progress = progress
        self.tolerance = tolerance
        self.n_steps = _step_count(self.start_time, self.stop_time, algorithm.step_size, max_steps)
        self.state = "created"
        self.error: str | None = None
        self.simulators: dict[str, Simulator] = {}
        self._samples = 0
        self._warnings: list[str] = []
        self._pre_extracted = {str(Path(f).resolve()): Path(d) for f, d in (unpacked or {}).items()}

    def time_of(self, k: int) -> float:
        """Communication point ``k``: ``start_time + k*h``."""
        return self.start_time + k * self.algorithm.step_size

    # -- run ---------------------------------------------------------------------------------------

    def run(self) -> RunResult:
        """Initialize, step to ``stop_time`` (or the first error), clean up.

        Returns
        -------
        RunResult

        Raises
        ------
        ConfigurationError
            For a bad system description (before any FMU is instantiated).
        """
        if self.state != "created":
            raise CosimError("an Execution runs once; create a new one")
        t_begin = perf_counter()
        self.system.validate()
        observed: list[tuple[str, str]] = []
        for obs in self.observers:
            observed.extend(obs.variables(self.system))
        self._check_memory()
        lib = self._kernel()
        self.state = "running"
        workdir = tempfile.mkdtemp(prefix="cosim_run_")
        t_loop = None
        try:
            self._load(Path(workdir))
            board = self.algorithm.setup(self.system, self.simulators, observed, self.n_steps)
            for obs in self.observers:
                obs.start(board, self.n_steps, self.start_time, self.algorithm.step_size)
            self._initialize()
            self._record(0)
            t_loop = perf_counter()
            if lib is not None and self._compilable():
                self.loop_used = "compiled"
                self._compiled_loop(lib, board)
            else:
                self.loop_used = "python"
                self._loop()
        except SimulationError as exc:
            self._fail(str(exc))
        except KeyboardInterrupt:
            self._fail(f"interrupted by the user at t={format_time(self.time_of(self._steps_done()))} s")
        except BaseException:
            self.state = "error"
            raise
        finally:
            t_end_loop = perf_counter()
            self._close_all()
            shutil.rmtree(workdir, ignore_errors=True)
            for obs in self.observers:
                obs.stop(self._samples)
            for obs in self.observers:
                obs.finish((self.error or "the run stopped early") if self.state == "error" else None)
        if self.state == "running":
            self.state = "finished"
        t_done = perf_counter()
        if t_loop is None:
            t_loop = t_end_loop
        timing = Timing(init_s=t_loop - t_begin, loop_s=t_end_loop - t_loop, steps=self._steps_done())
        timing.per_component_fmu_s = self.algorithm.fmu_times()
        timing.fmu_s = sum(timing.per_component_fmu_s.values())
        timing.master_s = max(timing.loop_s - timing.fmu_s, 0.0)
        timing.total_s = t_done - t_begin
        series = next((o for o in self.observers if isinstance(o, TimeSeriesObserver)), None)
        covered = self.time_of(self._samples - 1) - self.start_time if self._samples else 0.0
        return RunResult(
            samples=series.result() if series is not None else None,
            partial=self.state == "error",
            error=self.error,
            wall_time_s=timing.total_s,
            simulated_time_s=covered,
            start_time=self.start_time,
            stop_time=self.stop_time,
            step_size=self.algorithm.step_size,
            timing=timing,
            warnings=list(self._warnings),
            loop=self.loop_used or "python",
        )

    def _steps_done(self) -> int:
        return max(self._samples - 1, 0)

    def _fail(self, message: str) -> None:
        self.state = "error"
        self.error = one_line(message, max_length=500)

    def _load(self, workdir: Path) -> None:
        unpacked: dict[str, Path] = {}
        for i, comp in enumerate(self.system.components):
            md = self.system.model_description(comp.name)
            key = str(comp.fmu.resolve())
            if md.coSimulation.canBeInstantiatedOnlyOncePerProcess:
                key = f"{key}#{comp.name}"  # a separate copy of the library per instance
            if key not in unpacked and key in self._pre_extracted:
                unpacked[key] = self._pre_extracted[key]
            if key not in unpacked:
                target = workdir / f"{len(unpacked):02d}_{comp.fmu.stem}"
                try:
                    extract(str(comp.fmu), unzipdir=str(target))
                except Exception as exc:  # noqa: BLE001
                    raise ConfigurationError(f"cannot extract {comp.fmu}: {one_line(exc)}") from exc
                unpacked[key] = target
            self.simulators[comp.name] = Simulator(
                comp.name, comp.fmu, unzip_dir=unpacked[key], model_description=md)
        self._unpacked = list(unpacked.values())

    def _initialize(self) -> None:
        order = [self.simulators[n] for n in self.algorithm.order(self.system)]
        for sim in order:
            sim.instantiate()
        for sim in order:
            sim.setup_experiment(self.start_time, self.stop_time, self.tolerance)
        for sim in order:
            params = self.system.component(sim.name).parameters
            if params:
                sim.set_start_values(params)
        for sim in order:
            sim.enter_initialization_mode()
        self.algorithm.initialize(passes=2)
        for sim in order:
            sim.exit_initialization_mode()
        self.algorithm.read_initial_outputs()

    def _record(self, k: int) -> None:
        t = self.time_of(k)
        for obs in self.observers:
            obs.record(k, t)
        self._samples = k + 1

    def _loop(self) -> None:
        alg_step = self.algorithm.step
        start, h, n = self.start_time, self.algorithm.step_size, self.n_steps
        observers = [o.record for o in self.observers]
        progress = self.progress
        stride = max(1, n // _PROGRESS_CALLS)
        if progress is not None:
            progress(start, self.stop_time)
        for k in range(n):
            alg_step(k, start + k * h)
            t_next = start + (k + 1) * h
            for rec in observers:
                rec(k + 1, t_next)
            self._samples = k + 2
            if progress is not None and (k + 1) % stride == 0:
                progress(t_next, self.stop_time)
        if progress is not None and n % stride:
            progress(self.time_of(n), self.stop_time)

    # -- the compiled loop (cosim.master.fastloop) ----------------------------------------------------------

    def _check_memory(self) -> None:
        need = sum(obs.memory_need(self.n_steps) for obs in self.observers)
        if need > self.max_record_bytes:
            raise ConfigurationError(
                f"recording {self.n_steps + 1} samples needs {need / 2**20:.0f} MiB, more than "
                f"max_record_bytes={self.max_record_bytes} ({self.max_record_bytes / 2**20:.0f} MiB): record fewer "
                f"variables, stream them to a CSV file (TimeSeriesObserver(csv=..., keep=False)) or allow more")

    def _kernel(self):
        """The compiled kernel for ``loop`` auto/compiled (None for python, or for auto without one)."""
        if self.loop == "python":
            return None
        from . import fastloop

        lib = fastloop.kernel()
        if lib is None and self.loop == "compiled":
            raise ConfigurationError(f"loop='compiled': {fastloop.unavailable_reason()}")
        return lib

    def _compilable(self) -> bool:
        from .fastloop import why_not_compiled

        reason = why_not_compiled(self.algorithm.stages, self.observers)
        if reason is not None and self.loop == "compiled":
            raise ConfigurationError(f"loop='compiled' cannot run this execution: {reason}")
        return reason is None

    def _compiled_loop(self, lib, board) -> None:
        """:meth:`_loop` in C, in chunks: progress at the same points, samples counted after each chunk."""
        from .fastloop import MAX_CHUNK_STEPS, CompiledLoop

        fast = CompiledLoop(lib, self.algorithm, board, self.observers, self.start_time, self.n_steps)
        n, progress = self.n_steps, self.progress
        stride = max(1, n // _PROGRESS_CALLS)
        try:
            if progress is not None:
                progress(self.start_time, self.stop_time)
            k = 0
            while k < n:
                end = min(n, k + MAX_CHUNK_STEPS)
                if progress is not None:
                    end = min(end, (k // stride + 1) * stride)
                k, error = fast.run(k, end)
                self._samples = k + 1
                if error is not None:
                    raise error
                if progress is not None and k % stride == 0:
                    progress(self.time_of(k), self.stop_time)
        finally:
            fast.close()
        if progress is not None and n % stride:
            progress(self.time_of(n), self.stop_time)

    # -- clean-up ------------------------------------------------------------------------------------------

    def _close_all(self) -> None:
        # after Fatal no function of any instance of that FMU may be called (FMI 2.0 2.1.3, FMI 3.0 2.2.3)
        dead = {sim.fmu_path.resolve() for sim in self.simulators.values() if sim.fatal}
        for sim in self.simulators.values():
            if sim.fmu_path.resolve() in dead:
                sim.abandon()
        for sim in self.simulators.values():
            try:
                sim.terminate()
            except SimulationError as exc:
                if self.state != "error":
                    self._warnings.append(str(exc))
            except KeyboardInterrupt:  # noqa: PERF203 -- finish cleaning up regardless
                pass
        for sim in self.simulators.values():
            try:
                sim.close()
            except KeyboardInterrupt:
                pass
        for d in getattr(self, "_unpacked", []):
            forget_python_path(d)


def simulate_system(
    system: System,
    stop_time: float,
    step_size: float = 1e-3,
    algorithm: str = "gauss-seidel",
    record: Sequence[str | tuple[str, str]] | None = None,
    progress: ProgressCallback | None = None,
    *,
    start_time: float = 0.0,
    names: str = "prefixed",
    decimation: dict[str, int] | None = None,
    tolerance: float | None = None,
    unpacked: Mapping[str | Path, str | Path] | None = None,
    loop: str = "auto",
    max_steps: int = MAX_STEPS,
    max_record_bytes: int = MAX_RECORD_BYTES,
    csv: str | Path | None = None,
    keep_samples: bool = True,
) -> RunResult:
    """Simulate a system with a fixed step and record a time series.

    Parameters
    ----------
    system : System
    stop_time : float
    step_size : float
        Communication step in seconds.
    algorithm : {"gauss-seidel", "jacobi"}
    record : list of "component.variable" or (component, variable), optional
        What to record; None records every output of every component.
    progress : callable, optional
        ``progress(time, stop_time)``.
    start_time : float
    names : {"prefixed", "flat"}
        Field names of ``samples``.
    decimation : dict of str to int, optional
        Per-component step multiples (see :class:`FixedStepAlgorithm`).
    tolerance : float, optional
    unpacked : mapping of FMU file to folder, optional
        Already extracted FMUs (see :class:`Execution`).
    loop : {"auto", "compiled", "python"}
        The step loop (see :class:`Execution`); the samples are the same bit for bit.
    max_steps, max_record_bytes : int
        Limits checked before the run (see :class:`Execution`).
    csv : str or Path, optional
        Also stream the samples to this CSV file while the run goes (see :class:`TimeSeriesObserver`).
    keep_samples : bool
        False (with ``csv``): keep only one chunk of samples in memory; ``samples`` is then None.

    Returns
    -------
    RunResult
        ``samples`` holds the recorded time series.

    Examples
    --------
    >>> result = simulate_system(system, stop_time=10.0, step_size=1e-3)  # doctest: +SKIP
    >>> result.samples["vehicle.z_s"]  # doctest: +SKIP
    """
    observer = TimeSeriesObserver(record, names=names, csv=csv, keep=keep_samples)
    execution = Execution(
        system,
        FixedStepAlgorithm(step_size, method=algorithm, decimation=decimation),
        start_time=start_time,
        stop_time=stop_time,
        observers=[observer],
        progress=progress,
        tolerance=tolerance,
        unpacked=unpacked,
        loop=loop,
        max_steps=max_steps,
        max_record_bytes=max_record_bytes,
    )
    return execution.run()
