"""The execution: owns time and the simulators, runs the algorithm, feeds observers.

:class:`Execution` (libcosim's vocabulary) loads every component of a
:class:`~cosim.master.system.System`, initializes them, steps them with a
:class:`~cosim.master.algorithm.FixedStepAlgorithm` from ``start_time`` to
``stop_time`` and lets observers record after every step. An FMU error or
Ctrl-C puts it into the error state: the run stops, every FMU is terminated
and freed, and :meth:`Execution.run` returns a :class:`RunResult` with
``partial=True``, the one-line error and the samples recorded so far.

:func:`simulate_system` is the FMPy-style one-call form.
"""

from __future__ import annotations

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

__all__ = ["Execution", "RunResult", "Timing", "simulate_system", "ProgressCallback"]

#: ``progress(time, stop_time)``: called after initialization, about 200 times during the run, and at the end.
ProgressCallback = Callable[[float, float], None]

_PROGRESS_CALLS = 200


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
        Time inside FMU calls (set inputs, ``fmi2DoStep``, get outputs) in the loop.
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

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second of the whole run."""
        return self.simulated_time_s / self.wall_time_s if self.wall_time_s > 0 else float("inf")


def _step_count(start_time: float, stop_time: float, h: float) -> int:
    span = stop_time - start_time
    if span < 0:
        raise ConfigurationError(f"stop_time {stop_time!r} is before start_time {start_time!r}")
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

    Attributes
    ----------
    state : str
        ``"created"``, ``"running"``, ``"finished"`` or ``"error"``.
    error : str or None
        The error line once in the error state.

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
    ) -> None:
        self.system = system
        self.algorithm = algorithm
        self.start_time = float(start_time)
        self.stop_time = float(stop_time)
        self.observers = list(observers)
        self.progress = progress
        self.tolerance = tolerance
        self.n_steps = _step_count(self.start_time, self.stop_time, algorithm.step_size)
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

    Returns
    -------
    RunResult
        ``samples`` holds the recorded time series.

    Examples
    --------
    >>> result = simulate_system(system, stop_time=10.0, step_size=1e-3)  # doctest: +SKIP
    >>> result.samples["vehicle.z_s"]  # doctest: +SKIP
    """
    observer = TimeSeriesObserver(record, names=names)
    execution = Execution(
        system,
        FixedStepAlgorithm(step_size, method=algorithm, decimation=decimation),
        start_time=start_time,
        stop_time=stop_time,
        observers=[observer],
        progress=progress,
        tolerance=tolerance,
        unpacked=unpacked,
    )
    return execution.run()
