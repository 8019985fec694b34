"""The FMI 3.0 adapter of :class:`~cosim.master.simulator.Simulator`, over ``fmpy.fmi3.FMU3Slave``.

``Simulator(name, fmu)`` of an FMI 3.0 FMU returns an :class:`Fmi3Simulator`.  It runs the FMU as the FMI 2.0
adapter runs an FMI 2.0 one, in the master's vocabulary:

* types: ``Float64`` is Real, ``Int32`` Integer, ``Boolean`` Boolean (a C ``bool``: the value block's numpy
  view is ``bool``; the algorithm's transfers cast to and from the FMI 2.0 ``int`` Booleans), ``String``
  String; :func:`~cosim.master.model_description.check_fmi3_support` has rejected everything else;
* life cycle: ``fmi3InstantiateCoSimulation`` with ``eventModeUsed`` and ``earlyReturnAllowed`` false (so the
  FMU is in step mode after initialization and finishes every step); :meth:`Fmi3Simulator.setup_experiment`
  only keeps start, stop and tolerance, which ``fmi3EnterInitializationMode`` takes; ``fmi3DoStep`` with the
  four output flags in pre-allocated buffers; a step that asks to terminate or returns early stops the run;
* logging: FMI 3.0 passes a formatted message and the instance environment (no instance name), so one
  process-wide callback routes messages by an environment key per simulator -- FMPy's FMI 2.0 logger proxy is
  not involved.
"""

from __future__ import annotations

import ctypes
import os
import weakref

from fmpy.fmi3 import (
    FMU3Slave,
    fmi3Boolean,
    fmi3Float64,
    fmi3Int32,
    fmi3IntermediateUpdateCallback,
    fmi3LogMessageCallback,
    fmi3ValueReference,
)

from .errors import ConfigurationError, SimulationError
from .simulator import _ERROR, _OK_STATUS, Simulator, ValueBlock

__all__ = ["Fmi3Simulator", "Fmi3ValueBlock"]

_CTYPES = {"Real": fmi3Float64, "Integer": fmi3Int32, "Boolean": fmi3Boolean}
#: fmi3DoStep(instance, t, h, noSetFMUStatePriorToCurrentPoint, *eventHandlingNeeded, *terminateSimulation,
#: *earlyReturn, *lastSuccessfulTime)
#: fmi3Get/Set<Type>(instance, valueReferences, nValueReferences, values, nValues), arrays by address
_GET_SET = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p,
                            ctypes.c_size_t)
_DO_STEP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool,
                            ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p)
_ACCESSORS = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}


class Fmi3ValueBlock(ValueBlock):
    """:class:`~cosim.master.simulator.ValueBlock` with FMI 3.0 calls (``nValues`` = the number of scalars).

    The get and set functions are called through a prototype of their own with the buffers' addresses (``void
    *``): FMPy's typed-pointer prototypes cost about 1.7 us more per call of 20 values.
    """

    __slots__ = ("_get", "_set", "_vr_address", "_buf_address")

    def __init__(self, simulator: "Fmi3Simulator", vtype: str, names) -> None:
        super().__init__(simulator, vtype, names)
        self._get = _GET_SET(ctypes.cast(self.get_fn, ctypes.c_void_p).value)
        self._set = _GET_SET(ctypes.cast(self.set_fn, ctypes.c_void_p).value)
        self._vr_address = ctypes.addressof(self.vr)
        self._buf_address = ctypes.addressof(self.buf)

    def read(self):
        """Fetch the current values from the FMU into :attr:`values` and return it."""
        status = self._get(self.simulator.handle, self._vr_address, self.n, self._buf_address, self.n)
        if status > _OK_STATUS:
            raise self.simulator.error(self.get_call, status)
        return self.values

    def write(self) -> None:
        """Send :attr:`values` to the FMU."""
        status = self._set(self.simulator.handle, self._vr_address, self.n, self._buf_address, self.n)
        if status > _OK_STATUS:
            raise self.simulator.error(self.set_call, status)


# --- logging: one callback, routed by instance environment ----------------------------------------

class _LogRouter3:
    def __init__(self) -> None:
        self.by_key: dict[int, weakref.ref] = {}
        self.callback = fmi3LogMessageCallback(self._log)
        self._next = 1

    def register(self, sim: "Fmi3Simulator") -> int:
        key, self._next = self._next, self._next + 1
        self.by_key[key] = weakref.ref(sim)
        return key

    def unregister(self, key: int) -> None:
        self.by_key.pop(key, None)

    def _log(self, env, status, category, message) -> None:
        try:
            ref = self.by_key.get(env or 0)
            sim = ref() if ref is not None else None
            if sim is not None:
                sim._on_log(status, category, message)
        except Exception:  # noqa: BLE001 -- never raise through C
            pass


_ROUTER3: _LogRouter3 | None = None


def _router3() -> _LogRouter3:
    global _ROUTER3
    if _ROUTER3 is None:
        _ROUTER3 = _LogRouter3()
    return _ROUTER3


class Fmi3Simulator(Simulator):
    """One instance of an FMI 3.0 co-simulation FMU (see :class:`~cosim.master.simulator.Simulator`)."""

    CTYPES = _CTYPES
    FMI_VERSION = 3
    BLOCK = Fmi3ValueBlock

    def _load_library(self):
        md = self.model_description
        fmu = FMU3Slave(guid=md.guid, unzipDirectory=str(self.unzip_dir),
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName=self.name)
        # fmi3DoStep through a prototype of its own: the four output arguments are buffers allocated once and
        # passed by address (void *), which halves the ctypes cost of the call against FMPy's typed pointers
        self._do_step_fn = _DO_STEP(ctypes.cast(fmu._functions["fmi3DoStep"], ctypes.c_void_p).value)
        self._event, self._stop, self._early, self._last = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(),
                                                            fmi3Float64())
        self._step_outputs = tuple(ctypes.addressof(x) for x in (self._event, self._stop, self._early, self._last))
        self._experiment: tuple[float, float | None, float | None] = (0.0, None, None)
        self._log_key: int | None = None
        return fmu

    def accessors(self, vtype: str) -> tuple[str, str]:
        if vtype not in _ACCESSORS:
            raise ConfigurationError(f"{self.name}: {vtype} variables cannot be read or set")
        return f"fmi3Get{_ACCESSORS[vtype]}", f"fmi3Set{_ACCESSORS[vtype]}"

    def _scalar_call(self, call: str, vr, buf) -> None:
        self._call(call, vr, 1, buf, 1)

    # -- life cycle --------------------------------------------------------------------------------

    def instantiate(self, visible: bool = False, logging_on: bool = True) -> None:
        """``fmi3InstantiateCoSimulation`` without event mode or early return, with the FMU's logging on."""
        router = _router3()
        self._log_key = router.register(self)
        self._instance_name = self.name
        resources = os.path.join(str(self.unzip_dir), "resources") + os.path.sep
        handle = self._raw["fmi3InstantiateCoSimulation"](
            self.name.encode("utf-8"), self.model_description.guid.encode("utf-8"), resources.encode("utf-8"),
            bool(visible), bool(logging_on), False, False, (fmi3ValueReference * 0)(), 0,
            ctypes.c_void_p(self._log_key), router.callback, fmi3IntermediateUpdateCallback())
        if not handle:
            raise SimulationError(self.name, "fmi3InstantiateCoSimulation", None, None,
                                  self.last_messages(None) or ["the FMU returned NULL"])
        self.handle = handle
        self._fmu.component = handle  # fmpy's own methods (FMU state, tests) work on this instance

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        """Keep start time, stop time and tolerance for ``fmi3EnterInitializationMode`` (FMI 3.0 has no
        separate call)."""
        self.time = start_time
        self._experiment = (start_time, stop_time, tolerance)

    def enter_initialization_mode(self) -> None:
        """``fmi3EnterInitializationMode`` with the experiment of :meth:`setup_experiment`."""
        start, stop, tolerance = self._experiment
        self._call("fmi3EnterInitializationMode", tolerance is not None, tolerance or 0.0, start,
                   stop is not None, stop if stop is not None else 0.0)

    def exit_initialization_mode(self) -> None:
        """``fmi3ExitInitializationMode``; the FMU is then in step mode (no event mode)."""
        self._call("fmi3ExitInitializationMode")

    def do_step(self, t: float, h: float) -> None:
        """``fmi3DoStep`` from ``t`` over ``h``; raises on discard or worse, on a request to terminate and on an
        early return."""
        self.time = t
        status = self._do_step_fn(self.handle, t, h, True, *self._step_outputs)
        if status > _OK_STATUS:
            raise self.error("fmi3DoStep", status, t)
        if self._stop.value or self._early.value:
            raise self.stopped_error(t)
        self.time = t + h

    def stopped_error(self, t: float) -> SimulationError:
        """The error of a step from ``t`` that asked to terminate or returned early (after its output flags)."""
        what = ("the FMU asked to terminate the simulation (terminateSimulation)" if self._stop.value else
                f"the FMU returned early at t={self._last.value!r} s (earlyReturn), which the master does "
                f"not allow")
        return SimulationError(self.name, "fmi3DoStep", t, None, self.last_messages(t) + [what])

    def terminate(self) -> None:
        """``fmi3Terminate``; skipped after fmi3Error/fmi3Fatal."""
        if self.handle is None or self._failed_status >= _ERROR or self._terminated:
            return
        self._terminated = True
        self._call("fmi3Terminate")

    def _free(self) -> None:
        self._fmu.freeInstance()  # fmi3FreeInstance + unload the library

    def _release(self) -> None:
        if self._log_key is not None:
            _router3().unregister(self._log_key)
            self._log_key = None
        super()._release()
