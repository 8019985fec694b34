"""One FMI 2.0 co-simulation FMU instance, loaded with FMPy.

A :class:`Simulator` wraps ``fmpy.fmi2.FMU2Slave``: it keeps the FMU's log
messages for error lines, looks variables up by name (with type and
causality), offers typed get/set by name, and builds :class:`ValueBlock` s --
pre-allocated ctypes buffers for a fixed list of variables -- that the step
loop reads and writes without per-call conversions.

Every failing FMI call raises :class:`~cosim.master.errors.SimulationError` naming the
component, the call, the time and the FMU's last message; ``fmi2Discard`` is
treated as an error too (a fixed-step master cannot retry a step).

Notes
-----
FMUs made with pythonfmu run their Python code inside this interpreter and
import their slave module *by name* (``resources/slavemodule.txt``), so two
different FMUs with the same module name cannot share a process, and a module
of that name imported earlier from elsewhere would shadow the FMU's own code.
:class:`Simulator` drops such a stale module from ``sys.modules`` before
instantiating, and :func:`cosim.master.system.System.validate` rejects systems in
which two different FMUs carry the same module name.
"""

from __future__ import annotations

import ctypes
import importlib
import shutil
import sys
import tempfile
import weakref
from collections import deque
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
from fmpy import calloc, extract, free
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

from .errors import ConfigurationError, SimulationError, one_line
from .model_description import (
    VariableInfo,
    coerce_value,
    load_model_description,
    read_variables,
)

__all__ = ["ValueBlock", "Simulator", "pythonfmu_module"]

_CTYPES = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int}
_OK_STATUS = 1  # fmi2OK and fmi2Warning pass; fmi2Discard and worse stop the run
_ERROR = 3
_FATAL = 4


def pythonfmu_module(fmu_dir: str | Path) -> str | None:
    """Name of the Python slave module of an extracted pythonfmu FMU, else None."""
    p = Path(fmu_dir) / "resources" / "slavemodule.txt"
    try:
        return p.read_text().strip() or None
    except OSError:
        return None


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

    def register(self, sim: "Simulator", wanted: str) -> str:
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


# --- fast value blocks ----------------------------------------------------------------------------

class ValueBlock:
    """A fixed list of same-typed variables of one simulator with pre-built buffers.

    ``values`` is a numpy view (float64 for Real, int32 for Integer/Boolean) on
    the ctypes buffer the FMI call fills or reads, so :meth:`read` and
    :meth:`write` are one raw FMI call each.

    Attributes
    ----------
    simulator : Simulator
    type : str
        ``"Real"``, ``"Integer"`` or ``"Boolean"``.
    names : tuple of str
    values : numpy.ndarray
    """

    __slots__ = ("simulator", "type", "names", "n", "vr", "buf", "values",
                 "get_fn", "set_fn", "get_call", "set_call")

    def __init__(self, simulator: "Simulator", vtype: str, names: Sequence[str]) -> None:
        if vtype not in _CTYPES:
            raise ConfigurationError(f"{simulator.name}: {vtype} variables cannot be moved in bulk")
        infos = [simulator.variable(n) for n in names]
        for info in infos:
            if info.type != vtype:
                raise ConfigurationError(
                    f"variable {simulator.name}.{info.name} is {info.type}, expected {vtype}")
        self.simulator = simulator
        self.type = vtype
        self.names = tuple(names)
        self.n = len(infos)
        self.vr = (ctypes.c_uint * self.n)(*[i.value_reference for i in infos])
        self.buf = (_CTYPES[vtype] * self.n)()
        self.values = np.ctypeslib.as_array(self.buf) if self.n else np.zeros(0, _np_dtype(vtype))
        self.get_call = f"fmi2Get{vtype}"
        self.set_call = f"fmi2Set{vtype}"
        self.get_fn = simulator.raw_function(self.get_call)
        self.set_fn = simulator.raw_function(self.set_call)

    def read(self) -> np.ndarray:
        """Fetch the current values from the FMU into :attr:`values` and return it."""
        status = self.get_fn(self.simulator.handle, self.vr, self.n, self.buf)
        if status > _OK_STATUS:
            raise self.simulator.error(self.get_call, status)
        return self.values

    def write(self) -> None:
        """Send :attr:`values` to the FMU."""
        status = self.set_fn(self.simulator.handle, self.vr, self.n, self.buf)
        if status > _OK_STATUS:
            raise self.simulator.error(self.set_call, status)


def _np_dtype(vtype: str):
    return np.float64 if vtype == "Real" else np.int32


# --- the simulator --------------------------------------------------------------------------------

class Simulator:
    """One instance of an FMI 2.0 co-simulation FMU.

    Parameters
    ----------
    name : str
        The component name; used as FMU instance name (made process-unique
        with a ``#n`` suffix if another live instance has it) and in errors.
    fmu : str or Path
        The ``.fmu`` file.
    unzip_dir : str or Path, optional
        An already extracted copy of ``fmu`` to use (not deleted on close).
        If omitted the FMU is extracted into a temporary directory that
        :meth:`close` removes.
    model_description : optional
        The already read model description of ``fmu``.
    max_log_messages : int
        How many of the FMU's latest log messages to keep.

    Notes
    -----
    Life cycle: construction loads the shared library; then
    :meth:`instantiate`, :meth:`setup_experiment`, :meth:`set_start_values`,
    :meth:`enter_initialization_mode`, :meth:`exit_initialization_mode`,
    :meth:`do_step` ..., :meth:`terminate`, :meth:`close`. Use as a context
    manager to always free the instance.
    """

    def __init__(
        self,
        name: str,
        fmu: str | Path,
        *,
        unzip_dir: str | Path | None = None,
        model_description=None,
        max_log_messages: int = 20,
    ) -> None:
        self.name = name
        self.fmu_path = Path(fmu)
        self.model_description = model_description or load_model_description(self.fmu_path)
        self.variables: dict[str, VariableInfo] = read_variables(self.model_description)
        self.time: float | None = None
        self.log: deque[tuple[int, str, str, float | None]] = deque(maxlen=max_log_messages)
        self.handle = None
        self._instance_name: str | None = None
        self._failed_status = 0  # worst status an FMI call returned (0 = none failed)
        self._terminated = False
        self._own_dir: str | None = None
        if unzip_dir is None:
            self._own_dir = tempfile.mkdtemp(prefix=f"cosim_{name}_")
            try:
                extract(str(self.fmu_path), unzipdir=self._own_dir)
            except Exception as exc:  # noqa: BLE001
                shutil.rmtree(self._own_dir, ignore_errors=True)
                raise ConfigurationError(f"cannot extract {self.fmu_path}: {one_line(exc)}") from exc
            unzip_dir = self._own_dir
        self.unzip_dir = Path(unzip_dir)
        md = self.model_description
        try:
            self._fmu = FMU2Slave(
                guid=md.guid,
                unzipDirectory=str(self.unzip_dir),
                modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName=name,
            )
        except Exception as exc:  # noqa: BLE001
            self._remove_dir()
            raise SimulationError(name, "loading the shared library", None, None, [str(exc)]) from exc
        self._raw = self._fmu._functions
        self._do_step_fn = self._raw["fmi2DoStep"]

    # -- lookup ------------------------------------------------------------------------------------

    def variable(self, name: str) -> VariableInfo:
        """Look a variable up by name.

        Raises
        ------
        ConfigurationError
            If the FMU has no variable of that name.
        """
        try:
            return self.variables[name]
        except KeyError:
            raise ConfigurationError(
                f"FMU '{self.name}' ({self.fmu_path.name}) has no variable '{name}'") from None

    def names(self, causality: str | None = None, types: Iterable[str] | None = None) -> list[str]:
        """Variable names in modelDescription order, optionally filtered by causality and type."""
        types = tuple(types) if types is not None else None
        return [v.name for v in self.variables.values()
                if (causality is None or v.causality == causality) and (types is None or v.type in types)]

    def raw_function(self, call: str):
        """The ctypes function ``call`` of the FMU's shared library (argtypes set by FMPy)."""
        return self._raw[call]

    def block(self, vtype: str, names: Sequence[str]) -> ValueBlock:
        """Pre-built buffers to read/write ``names`` (all of type ``vtype``) in one call."""
        return ValueBlock(self, vtype, names)

    # -- errors and log ----------------------------------------------------------------------------

    def _on_log(self, status: int, category: bytes | None, message: bytes | None) -> None:
        msg = message.decode("utf-8", "replace") if message else ""
        cat = category.decode("utf-8", "replace") if category else ""
        self.log.append((int(status), cat, msg, self.time))

    def last_messages(self, time: float | None = None) -> list[str]:
        """The FMU's messages that explain a failure at ``time``, newest last.

        Messages logged at ``time`` with status warning or worse are preferred,
        then any message logged at ``time``; earlier messages are not blamed.
        """
        recent = [m for m in self.log if m[3] == time]
        bad = [m for m in recent if m[0] >= 1]
        chosen = bad or recent[-1:]
        return [m[2] for m in chosen[-3:]]

    def error(self, call: str, status: int | None, time: float | None = None) -> SimulationError:
        """Build the :class:`SimulationError` for a failed ``call`` (does not raise)."""
        if time is None:
            time = self.time
        if status is not None and status > self._failed_status:
            self._failed_status = status
        return SimulationError(self.name, call, time, status, self.last_messages(time))

    def _call(self, call: str, *args) -> int:
        status = self._raw[call](self.handle, *args)
        if status > _OK_STATUS:
            raise self.error(call, status)
        return status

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

    @property
    def fatal(self) -> bool:
        """True once a call returned fmi2Fatal: no FMI function may be called any more."""
        return self._failed_status >= _FATAL

    def close(self) -> None:
        """Free the instance and the library and delete the own unzip directory. Idempotent.

        After ``fmi2Fatal`` nothing is called (FMI 2.0: no further function of
        any instance of that FMU); the instance is abandoned instead (see
        :meth:`abandon`).
        """
        if self.fatal:
            self.abandon()
        if self.handle is not None:
            self.handle = None
            try:
                self._fmu.freeInstance()  # fmi2FreeInstance + unload the library
            except Exception:  # noqa: BLE001 -- nothing sensible left to do
                pass
        self._release()

    def abandon(self) -> None:
        """Forget the instance without any FMI call (after fmi2Fatal of this or a sibling instance).

        The instance and its library stay in memory. Calling
        ``fmi2FreeInstance`` after a Python exception inside a pythonfmu 0.7
        FMU releases its Python objects twice and crashes the interpreter
        later, and FMI 2.0 forbids the call after fmi2Fatal anyway.
        """
        self.handle = None
        self._release()

    def _release(self) -> None:
        if self._instance_name is not None:
            _router().unregister(self._instance_name)
            self._instance_name = None
        self._remove_dir()

    def _remove_dir(self) -> None:
        if self._own_dir is not None:
            forget_python_path(self.unzip_dir)
            shutil.rmtree(self._own_dir, ignore_errors=True)
            self._own_dir = None

    def __enter__(self) -> "Simulator":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Simulator({self.name!r}, {str(self.fmu_path)!r})"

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

    # -- typed get/set by name (slow path, for setup and tests) -------------------------------------

    def get(self, names: Sequence[str]) -> list[Any]:
        """Values of ``names``: float, int, bool or str according to the variable type."""
        out: list[Any] = []
        for name in names:
            info = self.variable(name)
            vr = (ctypes.c_uint * 1)(info.value_reference)
            if info.type == "String":
                buf = (ctypes.c_char_p * 1)()
                self._call("fmi2GetString", vr, 1, buf)
                out.append((buf[0] or b"").decode("utf-8"))
                continue
            buf = (_CTYPES[info.type] * 1)()
            self._call(f"fmi2Get{info.type}", vr, 1, buf)
            value = buf[0]
            out.append(float(value) if info.type == "Real" else
                       bool(value) if info.type == "Boolean" else int(value))
        return out

    def get_value(self, name: str) -> Any:
        """Value of one variable (see :meth:`get`)."""
        return self.get([name])[0]

    def set(self, values: Mapping[str, Any]) -> None:
        """Set variables by name; values are checked against the variable type."""
        for name, value in values.items():
            info = self.variable(name)
            value = coerce_value(self.name, info, value)
            vr = (ctypes.c_uint * 1)(info.value_reference)
            if info.type == "String":
                buf = (ctypes.c_char_p * 1)(value.encode("utf-8"))
                self._call("fmi2SetString", vr, 1, buf)
            else:
                buf = (_CTYPES[info.type] * 1)(value)
                self._call(f"fmi2Set{info.type}", vr, 1, buf)

    def set_value(self, name: str, value: Any) -> None:
        """Set one variable (see :meth:`set`)."""
        self.set({name: value})

    def set_start_values(self, values: Mapping[str, Any]) -> None:
        """Apply parameters/start values before initialization (after checking they may be set)."""
        for name in values:
            info = self.variable(name)
            if not info.settable_before_init:
                raise ConfigurationError(
                    f"{self.name}.{name} ({info.causality}, variability {info.variability}, "
                    f"initial {info.initial}) cannot be given a start value")
        self.set(values)


def forget_python_path(unzip_dir: str | Path) -> None:
    """Drop the ``resources`` entries pythonfmu put on ``sys.path`` for ``unzip_dir``."""
    res = str(Path(unzip_dir) / "resources")
    sys.path[:] = [p for p in sys.path if p != res]
