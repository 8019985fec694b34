"""The FMI 2.0 adapter of :class:`~cosim.master.simulator.Simulator`, over ``fmpy.fmi2.FMU2Slave``.

``Simulator(name, fmu)`` of an FMI 2.0 FMU returns an :class:`Fmi2Simulator`.  Its value blocks are the base
:class:`~cosim.master.simulator.ValueBlock` (``fmi2GetReal(c, vr, n, buf)``), its step is one raw
``fmi2DoStep`` call.  It imports a pythonfmu FMU's slave module before ``fmi2Instantiate`` (see
:meth:`Fmi2Simulator._prepare_python_module`).
"""

from __future__ import annotations

import ctypes
import importlib
import sys
import weakref
from pathlib import Path

from fmpy import calloc, free
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

from .errors import ConfigurationError, SimulationError
from .simulator import _ERROR, _OK_STATUS, Simulator, pythonfmu_module

__all__ = ["Fmi2Simulator"]

_CTYPES = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int}
_TYPES = ("Real", "Integer", "Boolean", "String")


# --- logging --------------------------------------------------------------------------------------
#
# FMPy's native logger proxy (which formats the variadic message before calling Python) keeps ONE
# Python logger for the whole process (a static pointer set by addLoggerProxy). So all simulators
# share one callbacks struct, messages are routed to the right simulator by the instance name the
# FMU passes back, and the proxy's target is set back to our logger before every instantiation:
# other FMPy users (fmpy.simulate_fmu) point it at their own logger, which is freed when they
# return -- an FMU message through the proxy would then jump into freed memory.

class _LogRouter:
    def __init__(self) -> None:
        self.by_instance: dict[bytes, weakref.ref] = {}
        self._thunk = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._thunk
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy

            self._add_proxy = addLoggerProxy
            addLoggerProxy(ctypes.byref(self.callbacks))  # callbacks.logger := proxy, proxy -> us
        except Exception:  # noqa: BLE001 -- without the proxy messages arrive unformatted
            self._add_proxy = None

    def install(self) -> None:
        """Point FMPy's proxy at our logger again (another FMPy user may have redirected it)."""
        if self._add_proxy is not None:
            probe = fmi2CallbackFunctions()
            probe.logger = self._thunk
            self._add_proxy(ctypes.byref(probe))  # sets the proxy's target; the probe is dropped

    def _log(self, env, instance_name, status, category, message) -> None:
        try:
            ref = self.by_instance.get(instance_name or b"")
            sim = ref() if ref is not None else None
            if sim is not None:
                sim._on_log(status, category, message)
        except Exception:  # noqa: BLE001 -- never raise through C
            pass

    def register(self, sim: "Fmi2Simulator", wanted: str) -> str:
        """Reserve a process-unique instance name starting with ``wanted``."""
        self._prune()
        name, i = wanted, 1
        while name.encode() in self.by_instance:
            i += 1
            name = f"{wanted}#{i}"
        self.by_instance[name.encode()] = weakref.ref(sim)
        return name

    def unregister(self, name: str) -> None:
        self.by_instance.pop(name.encode(), None)

    def _prune(self) -> None:
        for key in [k for k, r in self.by_instance.items() if r() is None]:
            del self.by_instance[key]


_ROUTER: _LogRouter | None = None


def _router() -> _LogRouter:
    global _ROUTER
    if _ROUTER is None:
        _ROUTER = _LogRouter()
    return _ROUTER


class Fmi2Simulator(Simulator):
    """One instance of an FMI 2.0 co-simulation FMU (see :class:`~cosim.master.simulator.Simulator`)."""

    CTYPES = _CTYPES
    FMI_VERSION = 2

    def _load_library(self):
        md = self.model_description
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(self.unzip_dir),
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName=self.name)
        self._do_step_fn = fmu._functions["fmi2DoStep"]
        return fmu

    def accessors(self, vtype: str) -> tuple[str, str]:
        if vtype not in _TYPES:
            raise ConfigurationError(f"{self.name}: {vtype} variables cannot be read or set")
        return f"fmi2Get{vtype}", f"fmi2Set{vtype}"

    # -- life cycle --------------------------------------------------------------------------------

    def instantiate(self, visible: bool = False, logging_on: bool = True) -> None:
        """Create the FMU instance (``fmi2Instantiate``), with the FMU's logging on."""
        router = _router()
        router.install()
        self._prepare_python_module()
        self._instance_name = router.register(self, self.name)
        self._fmu.instanceName = self._instance_name
        try:
            self._fmu.instantiate(visible=visible, callbacks=router.callbacks, loggingOn=logging_on)
        except Exception as exc:  # noqa: BLE001 -- fmpy raises a bare Exception on NULL
            raise SimulationError(self.name, "fmi2Instantiate", None, None,
                                  self.last_messages(None) or [str(exc)]) from exc
        self.handle = self._fmu.component

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        """``fmi2SetupExperiment``."""
        self.time = start_time
        self._call("fmi2SetupExperiment",
                   tolerance is not None, tolerance or 0.0,
                   start_time, stop_time is not None, stop_time if stop_time is not None else 0.0)

    def enter_initialization_mode(self) -> None:
        """``fmi2EnterInitializationMode``."""
        self._call("fmi2EnterInitializationMode")

    def exit_initialization_mode(self) -> None:
        """``fmi2ExitInitializationMode``."""
        self._call("fmi2ExitInitializationMode")

    def do_step(self, t: float, h: float) -> None:
        """``fmi2DoStep`` from communication point ``t`` over ``h``; raises on discard or worse."""
        self.time = t
        status = self._do_step_fn(self.handle, t, h, 1)
        if status > _OK_STATUS:
            raise self.error("fmi2DoStep", status, t)
        self.time = t + h

    def terminate(self) -> None:
        """``fmi2Terminate``; skipped after fmi2Error/fmi2Fatal (FMI 2.0 then allows only freeing)."""
        if self.handle is None or self._failed_status >= _ERROR or self._terminated:
            return
        self._terminated = True
        self._call("fmi2Terminate")

    def _free(self) -> None:
        self._fmu.freeInstance()  # fmi2FreeInstance + unload the library

    def _release(self) -> None:
        if self._instance_name is not None:
            _router().unregister(self._instance_name)
        super()._release()

    def _prepare_python_module(self) -> None:
        """Import a pythonfmu FMU's slave module here, before ``fmi2Instantiate`` does.

        pythonfmu imports the module *by name* into this interpreter, so first a
        module of that name loaded from another place (an older build, the
        source tree) is dropped from ``sys.modules``. Then the module is
        imported from the FMU's resources and one reference to its ``__dict__``
        is added: pythonfmu 0.7's instantiate releases a *borrowed* reference
        to that dict (``Py_DECREF`` on ``PyModule_GetDict``) once per instance,
        which frees the globals of a module whose class defines no methods of
        its own and crashes the process later. Should a pythonfmu version not
        have the bug, the cost is one module dict kept to the end.
        """
        if not (self.model_description.generationTool or "").startswith("PythonFMU"):
            return
        name = pythonfmu_module(self.unzip_dir)
        if name is None:
            return
        resources = Path(self.unzip_dir, "resources")
        old = sys.modules.get(name)
        if old is not None:
            mod_file = getattr(old, "__file__", None) or ""
            if not Path(mod_file).resolve().is_relative_to(resources.resolve()):
                del sys.modules[name]
        sys.path.insert(0, str(resources))  # as pythonfmu does; removed by forget_python_path
        try:
            module = importlib.import_module(name)
        except Exception as exc:  # noqa: BLE001 -- the FMU's own code failed to import
            raise SimulationError(self.name, "fmi2Instantiate", None, None,
                                  [f"cannot import the FMU's Python module '{name}': {exc!r}"]) from exc
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(module.__dict__))
