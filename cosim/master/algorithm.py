"""The fixed-step co-simulation algorithm: who steps when, and how values move.

:class:`FixedStepAlgorithm` (after libcosim's ``fixed_step_algorithm``) steps
every simulator with one communication step ``h`` -- or, with per-simulator
decimation ``n``, every ``n``-th macro step with ``n*h`` -- and moves values
along the connections:

* **Gauss--Seidel**: the simulators step one after another in an order derived
  from the connection graph (:func:`gauss_seidel_order`); each takes its inputs
  from the newest outputs available, so a value travels along an acyclic chain
  within one step, and a cycle has one step of delay where it is cut.
* **Jacobi**: all inputs are taken from the outputs at the start of the step,
  then all simulators step; every connection has one step of delay.

After each macro step the outputs the system needs (connected or recorded)
sit on the :class:`ValueBoard`, where observers read them without further FMI
calls.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from time import perf_counter
from typing import Iterable, Mapping, Sequence

import numpy as np

from .errors import ConfigurationError
from .simulator import Simulator, ValueBlock
from .system import System

__all__ = ["FixedStepAlgorithm", "ValueBoard", "gauss_seidel_order", "METHODS"]

METHODS = ("gauss-seidel", "jacobi")
_BULK_TYPES = ("Real", "Integer", "Boolean")


def gauss_seidel_order(system: System) -> list[str]:
    """Stepping order for Gauss--Seidel: a topological order of the connection graph.

    Kahn's algorithm; among the components that are ready, the one listed
    first in the system goes first, and when only cycles remain the first
    listed component that is not placed yet goes next (its cycle is cut at
    its inputs from later components).

    The ready components wait in a heap of listing positions: O((n + c) log n)
    for n components and c connections.

    Parameters
    ----------
    system : System

    Returns
    -------
    list of str
        Component names.

    Examples
    --------
    For ``[road, vehicle, controller]`` with road -> vehicle and
    vehicle <-> controller the order is road, vehicle, controller.
    """
    names = system.names
    index = {n: i for i, n in enumerate(names)}
    # feeders[i]: the distinct components feeding component i (self-connections do not count); a feeder that
    # is not in the system is never placed, so its target only goes by the cycle rule
    feeders: list[set[str]] = [set() for _ in names]
    for con in system.connections:
        if con.source_component != con.target_component:
            feeders[index[con.target_component]].add(con.source_component)
    consumers: dict[str, list[int]] = {}
    for i, fed_by in enumerate(feeders):
        for source in fed_by:
            consumers.setdefault(source, []).append(i)
    missing = [len(f) for f in feeders]  # feeders not placed yet
    ready = [i for i, m in enumerate(missing) if m == 0]  # a heap of listing positions
    heapq.heapify(ready)
    placed = [False] * len(names)
    order: list[str] = []
    first_left = 0
    while len(order) < len(names):
        while ready and placed[ready[0]]:
            heapq.heappop(ready)
        if ready:
            nxt = heapq.heappop(ready)
        else:  # only cycles left: the first listed component not placed yet
            while placed[first_left]:
                first_left += 1
            nxt = first_left
        placed[nxt] = True
        order.append(names[nxt])
        for i in consumers.get(names[nxt], ()):
            missing[i] -= 1
            if missing[i] == 0 and not placed[i]:
                heapq.heappush(ready, i)
    return order


class ValueBoard:
    """The published values of the system after each macro step.

    One numpy array per (component, type) holds the values of that
    component's connected and recorded variables; observers keep references
    to these arrays and copy from them after each step.
    """

    def __init__(self) -> None:
        self.arrays: dict[tuple[str, str], np.ndarray] = {}
        self._where: dict[tuple[str, str], tuple[tuple[str, str], int]] = {}
        self.types: dict[tuple[str, str], str] = {}

    def _add(self, component: str, vtype: str, names: Sequence[str], array: np.ndarray) -> None:
        key = (component, vtype)
        self.arrays[key] = array
        for i, name in enumerate(names):
            self._where[(component, name)] = (key, i)
            self.types[(component, name)] = vtype

    def locate(self, component: str, variable: str) -> tuple[tuple[str, str], int]:
        """``(array_key, index)`` of a variable on the board."""
        try:
            return self._where[(component, variable)]
        except KeyError:
            raise ConfigurationError(f"{component}.{variable} is not on the value board") from None

    def value(self, component: str, variable: str) -> float:
        """Current published value of one variable (as stored: float or int)."""
        key, i = self.locate(component, variable)
        return self.arrays[key][i].item()

    def __contains__(self, item: tuple[str, str]) -> bool:
        return item in self._where


class _Stage:
    """Everything one simulator does in a macro step, pre-resolved for speed."""

    __slots__ = ("name", "sim", "decimation", "copies", "picks", "writes", "reads",
                 "publish", "fmu_time", "do_step")

    def __init__(self, name: str, sim: Simulator, decimation: int) -> None:
        self.name = name
        self.sim = sim
        self.decimation = decimation
        self.copies: list[tuple[np.ndarray, np.ndarray]] = []  # (src view, dst view): contiguous runs
        self.picks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # (src, index, dst view)
        self.writes: list[ValueBlock] = []
        self.reads: list[ValueBlock] = []
        self.publish: list[tuple[np.ndarray, np.ndarray]] = []  # (board array, read buffer), decimation > 1
        self.fmu_time = 0.0
        self.do_step = sim.do_step


@dataclass
class FixedStepAlgorithm:
    """Fixed communication step, Gauss--Seidel or Jacobi, optional decimation.

    Parameters
    ----------
    step_size : float
        The base communication step ``h`` in seconds.
    method : {"gauss-seidel", "jacobi"}
    decimation : dict of str to int, optional
        Component name -> factor ``n``: that simulator steps every ``n``-th
        macro step with ``n*h`` (its last step is shortened to end at the stop
        time); its outputs reach the others when its step has ended.

    Notes
    -----
    Use one instance per :class:`~cosim.master.execution.Execution`: :meth:`setup`
    binds it to the simulators.
    """

    step_size: float
    method: str = "gauss-seidel"
    decimation: Mapping[str, int] | None = None

    def __post_init__(self) -> None:
        if not (self.step_size > 0.0):
            raise ConfigurationError(f"step_size must be positive, got {self.step_size!r}")
        if self.method not in METHODS:
            raise ConfigurationError(f"unknown algorithm method '{self.method}' (use one of {', '.join(METHODS)})")
        for name, n in (self.decimation or {}).items():
            if not isinstance(n, int) or isinstance(n, bool) or n < 1:
                raise ConfigurationError(f"decimation of '{name}' must be an integer >= 1, got {n!r}")
        self._stages: list[_Stage] = []
        self._n_steps = 0
        self._all_unit = True

    # -- set-up ------------------------------------------------------------------------------------

    def order(self, system: System) -> list[str]:
        """The order in which simulators are initialized and (for Gauss--Seidel) stepped."""
        return gauss_seidel_order(system) if self.method == "gauss-seidel" else list(system.names)

    def setup(
        self,
        system: System,
        simulators: Mapping[str, Simulator],
        observed: Iterable[tuple[str, str]] = (),
        n_steps: int = 0,
    ) -> ValueBoard:
        """Build the per-step transfer plan and the value board.

        Parameters
        ----------
        system : System
            A validated system.
        simulators : mapping of str to Simulator
            One loaded simulator per component.
        observed : iterable of (component, variable)
            Variables observers want on the board besides the connected outputs.
        n_steps : int
            Number of macro steps of the run (to shorten a last decimated step).

        Returns
        -------
        ValueBoard
        """
        for name in self.decimation or {}:
            if name not in system.names:
                raise ConfigurationError(f"decimation given for unknown component '{name}'")
        self._n_steps = n_steps
        wanted: dict[str, set[str]] = {n: set() for n in system.names}
        for con in system.connections:
            wanted[con.source_component].add(con.source_variable)
        for comp, var in observed:
            info = system.variable(comp, var)
            if info.type not in _BULK_TYPES:
                raise ConfigurationError(f"{comp}.{var} is a {info.type} variable and cannot be recorded")
            wanted[comp].add(var)

        board = ValueBoard()
        stages: dict[str, _Stage] = {}
        for name in system.names:
            sim = simulators[name]
            st = _Stage(name, sim, int((self.decimation or {}).get(name, 1)))
            for vtype in _BULK_TYPES:
                names = [v for v in sim.names(types=(vtype,)) if v in wanted[name]]
                if not names:
                    continue
                block = sim.block(vtype, names)
                st.reads.append(block)
                published = block.values if st.decimation == 1 else block.values.copy()
                if st.decimation > 1:
                    st.publish.append((published, block.values))
                board._add(name, vtype, names, published)
            stages[name] = st

        listing = {n: i for i, n in enumerate(system.names)}
        incoming_of: dict[str, list] = {n: [] for n in system.names}
        for con in system.connections:
            incoming_of[con.target_component].append(con)
        for name in system.names:
            st = stages[name]
            incoming = incoming_of[name]
            for vtype in _BULK_TYPES:
                cons = [c for c in incoming if board.types[(c.source_component, c.source_variable)] == vtype]
                if not cons:
                    continue
                cons.sort(key=lambda c: (listing[c.source_component],
                                         board.locate(c.source_component, c.source_variable)[1]))
                block = simulators[name].block(vtype, [c.target_variable for c in cons])
                st.writes.append(block)
                start = 0
                while start < len(cons):
                    src_comp = cons[start].source_component
                    stop = start
                    while stop < len(cons) and cons[stop].source_component == src_comp:
                        stop += 1
                    idx = [board.locate(c.source_component, c.source_variable)[1] for c in cons[start:stop]]
                    src, dst = board.arrays[(src_comp, vtype)], block.values[start:stop]
                    if idx == list(range(idx[0], idx[0] + len(idx))):
                        st.copies.append((src[idx[0]:idx[0] + len(idx)], dst))
                    else:
                        st.picks.append((src, np.asarray(idx, dtype=np.intp), dst))
                    start = stop
        self._stages = [stages[n] for n in self.order(system)]
        self._all_unit = all(st.decimation == 1 for st in self._stages)
        return board

    @property
    def stages(self) -> tuple[_Stage, ...]:
        """The pre-resolved per-simulator plans, in stepping order (after :meth:`setup`)."""
        return tuple(self._stages)

    # -- initialization ----------------------------------------------------------------------------

    def initialize(self, passes: int = 2) -> None:
        """Propagate initial values in initialization mode: outputs to inputs, ``passes`` times."""
        for _ in range(passes):
            for st in self._stages:
                self._transfer_in(st)
                self._read_out(st)

    def read_initial_outputs(self) -> None:
        """Fetch all board values after ``fmi2ExitInitializationMode`` (the t0 sample)."""
        for st in self._stages:
            self._read_out(st)

    @staticmethod
    def _transfer_in(st: _Stage) -> None:
        for src, dst in st.copies:
            dst[...] = src
        for src, index, dst in st.picks:
            dst[...] = src[index]
        for block in st.writes:
            block.write()

    @staticmethod
    def _read_out(st: _Stage) -> None:
        for block in st.reads:
            block.read()
        for published, buf in st.publish:
            published[...] = buf

    # -- stepping ----------------------------------------------------------------------------------

    def step(self, k: int, t: float) -> None:
        """Macro step ``k`` from communication point ``t`` to ``t + h``.

        Raises
        ------
        SimulationError
            From the first FMI call that fails; the board then holds a mix of
            old and new values and the run must stop.
        """
        if self.method == "gauss-seidel":
            if self._all_unit:
                self._gs_step(t)
            else:
                self._gs_step_decimated(k, t)
        else:
            self._jacobi_step(k, t)

    @staticmethod
    def _gather_inputs(st: _Stage) -> None:
        """Move the connected values into the stage's input buffers (no FMU call)."""
        for src, dst in st.copies:
            dst[...] = src
        for src, index, dst in st.picks:
            dst[...] = src[index]

    @staticmethod
    def _set_step_get(st: _Stage, t: float, h: float) -> None:
        """Set the inputs, step, read the outputs: the FMU calls of one stage, timed."""
        t0 = perf_counter()
        for block in st.writes:
            block.write()
        st.do_step(t, h)
        for block in st.reads:
            block.read()
        st.fmu_time += perf_counter() - t0

    def _gs_step(self, t: float) -> None:
        h = self.step_size
        for st in self._stages:
            self._gather_inputs(st)
            self._set_step_get(st, t, h)

    def _substep(self, st: _Stage, k: int) -> float:
        n = st.decimation
        return (min(k + n, self._n_steps or k + n) - k) * self.step_size if n > 1 else self.step_size

    def _publishes(self, st: _Stage, k: int) -> bool:
        n = st.decimation
        return n == 1 or (k + 1) % n == 0 or k + 1 == self._n_steps

    def _gs_step_decimated(self, k: int, t: float) -> None:
        for st in self._stages:
            n = st.decimation
            if n == 1 or k % n == 0:
                self._gather_inputs(st)
                self._set_step_get(st, t, self._substep(st, k))
            if n > 1 and self._publishes(st, k):
                for published, buf in st.publish:
                    published[...] = buf

    def _jacobi_step(self, k: int, t: float) -> None:
        active = self._stages if self._all_unit else [st for st in self._stages if k % st.decimation == 0]
        for st in active:
            self._gather_inputs(st)
            t0 = perf_counter()
            for block in st.writes:
                block.write()
            st.fmu_time += perf_counter() - t0
        for st in active:
            t0 = perf_counter()
            st.do_step(t, self._substep(st, k))
            for block in st.reads:
                block.read()
            st.fmu_time += perf_counter() - t0
        if not self._all_unit:
            for st in self._stages:
                if st.decimation > 1 and self._publishes(st, k):
                    for published, buf in st.publish:
                        published[...] = buf

    # -- accounting --------------------------------------------------------------------------------

    def fmu_times(self) -> dict[str, float]:
        """Seconds spent inside FMU calls during stepping, per component."""
        return {st.name: st.fmu_time for st in self._stages}
