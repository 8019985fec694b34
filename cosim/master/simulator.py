"""One FMI 2.0 or FMI 3.0 co-simulation FMU instance, loaded with FMPy.

A :class:`Simulator` keeps the FMU's log messages for error lines, looks
variables up by name (with type and causality), offers typed get/set by name,
and builds :class:`ValueBlock` s -- pre-allocated ctypes buffers for a fixed
list of variables -- that the step loop reads and writes without per-call
conversions.  ``Simulator(name, fmu)`` returns the adapter of the FMU's FMI
version: :class:`~cosim.master.fmi2_simulator.Fmi2Simulator` (over
``fmpy.fmi2.FMU2Slave``) or :class:`~cosim.master.fmi3_simulator.Fmi3Simulator`
(over ``fmpy.fmi3.FMU3Slave``); this module holds what they share.

Both speak the master's type vocabulary (``Real``, ``Integer``, ``Boolean``,
``String``; FMI 3.0 ``Float64``, ``Int32``, ``Boolean``, ``String``), so
systems, algorithms and observers do not know which version a component is.

Every failing FMI call raises :class:`~cosim.master.errors.SimulationError` naming the
component, the call, the time and the FMU's last message; ``Discard`` is
treated as an error too (a fixed-step master cannot retry a step).

Notes
-----
FMUs made with pythonfmu (FMI 2.0) run their Python code inside this
interpreter and import their slave module *by name*
(``resources/slavemodule.txt``), so two different FMUs with the same module
name cannot share a process, and a module of that name imported earlier from
elsewhere would shadow the FMU's own code. The FMI 2.0 adapter drops such a
stale module from ``sys.modules`` before instantiating, and
:func:`cosim.master.system.System.validate` rejects systems in which two
different FMUs carry the same module name.
"""

from __future__ import annotations

import ctypes
import shutil
import sys
import tempfile
from collections import deque
from pathlib import Path
from typing import Any, ClassVar, Iterable, Mapping, Sequence

import numpy as np
from fmpy import extract

from .errors import ConfigurationError, SimulationError, one_line
from .model_description import (
    VariableInfo,
    coerce_value,
    fmi_major,
    load_model_description,
    read_variables,
)

__all__ = ["ValueBlock", "Simulator", "pythonfmu_module", "forget_python_path"]

_OK_STATUS = 1  # OK and Warning pass; Discard and worse stop the run
_ERROR = 3
_FATAL = 4


def pythonfmu_module(fmu_dir: str | Path) -> str | None:
    """Name of the Python slave module of an extracted pythonfmu FMU, else None."""
    p = Path(fmu_dir) / "resources" / "slavemodule.txt"
    try:
        return p.read_text().strip() or None
    except OSError:
        return None


# --- fast value blocks ----------------------------------------------------------------------------

class ValueBlock:
    """A fixed list of same-typed variables of one simulator with pre-built buffers.

    ``values`` is a numpy view (float64 for Real, int32 for Integer and FMI 2.0
    Boolean, bool for FMI 3.0 Boolean) on the ctypes buffer the FMI call fills
    or reads, so :meth:`read` and :meth:`write` are one raw FMI call each.
    This class makes the FMI 2.0 calls (``fmi2GetReal(c, vr, n, buf)``); the
    FMI 3.0 adapter's subclass passes ``nValues`` too.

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
        ctypes_of = simulator.CTYPES
        if vtype not in ctypes_of:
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
        self.buf = (ctypes_of[vtype] * self.n)()
        self.values = (np.ctypeslib.as_array(self.buf) if self.n
                       else np.zeros(0, np.dtype(ctypes_of[vtype])))
        self.get_call, self.set_call = simulator.accessors(vtype)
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


# --- the simulator --------------------------------------------------------------------------------

class Simulator:
    """One instance of an FMI 2.0 or 3.0 co-simulation FMU.

    ``Simulator(...)`` returns an :class:`~cosim.master.fmi2_simulator.Fmi2Simulator`
    or an :class:`~cosim.master.fmi3_simulator.Fmi3Simulator`, after the
    modelDescription's ``fmiVersion``.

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

    #: ctypes element type of each bulk-movable type, and the FMI version, set by the adapters
    CTYPES: ClassVar[dict[str, type]] = {}
    FMI_VERSION: ClassVar[int] = 0
    BLOCK: ClassVar[type[ValueBlock]] = ValueBlock

    def __new__(cls, name: str, fmu: str | Path, *, model_description=None, **kwargs):
        if cls is not Simulator:
            return super().__new__(cls)
        md = model_description or load_model_description(Path(fmu))
        if fmi_major(md) == 3:
            from .fmi3_simulator import Fmi3Simulator as adapter
        else:
            from .fmi2_simulator import Fmi2Simulator as adapter
        sim = super().__new__(adapter)
        sim._read_description = md
        return sim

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
        self.model_description = (model_description or getattr(self, "_read_description", None)
                                  or load_model_description(self.fmu_path))
        self.variables: dict[str, VariableInfo] = read_variables(self.model_description)
        self.time: float | None = None
        #: the compiled loop's copy of :attr:`time` while it runs this simulator (a ctypes double), else None
        self._clock: ctypes.c_double | None = None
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
        try:
            self._fmu = self._load_library()
        except Exception as exc:  # noqa: BLE001
            self._remove_dir()
            raise SimulationError(name, "loading the shared library", None, None, [str(exc)]) from exc
        self._raw = self._fmu._functions

    def _load_library(self):
        """The fmpy FMU object of this version (loads the shared library)."""
        raise NotImplementedError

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

    def accessors(self, vtype: str) -> tuple[str, str]:
        """Names of the get and set functions of a master type (``fmi2GetReal``, ``fmi3GetFloat64``, ...)."""
        raise NotImplementedError

    def block(self, vtype: str, names: Sequence[str]) -> ValueBlock:
        """Pre-built buffers to read/write ``names`` (all of type ``vtype``) in one call."""
        return self.BLOCK(self, vtype, names)

    # -- errors and log ----------------------------------------------------------------------------

    def _on_log(self, status: int, category: bytes | None, message: bytes | None) -> None:
        msg = message.decode("utf-8", "replace") if message else ""
        cat = category.decode("utf-8", "replace") if category else ""
        clock = self._clock
        self.log.append((int(status), cat, msg, self.time if clock is None else clock.value))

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

    # -- life cycle (the adapters implement the FMI calls) ------------------------------------------

    def instantiate(self, visible: bool = False, logging_on: bool = True) -> None:
        """Create the FMU instance, with the FMU's logging on."""
        raise NotImplementedError

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        """Start and stop time and tolerance of the experiment."""
        raise NotImplementedError

    def enter_initialization_mode(self) -> None:
        """Enter initialization mode."""
        raise NotImplementedError

    def exit_initialization_mode(self) -> None:
        """Leave initialization mode (then the FMU can step)."""
        raise NotImplementedError

    def do_step(self, t: float, h: float) -> None:
        """One communication step from ``t`` over ``h``; raises on discard or worse."""
        raise NotImplementedError

    def terminate(self) -> None:
        """Terminate; skipped after Error/Fatal (FMI then allows only freeing or resetting)."""
        raise NotImplementedError

    def _free(self) -> None:
        """Free the instance and unload the library."""
        raise NotImplementedError

    @property
    def fatal(self) -> bool:
        """True once a call returned Fatal: no FMI function may be called any more."""
        return self._failed_status >= _FATAL

    def close(self) -> None:
        """Free the instance and the library and delete the own unzip directory. Idempotent.

        After Fatal nothing is called (FMI: no further function of any
        instance of that FMU); the instance is abandoned instead (see
        :meth:`abandon`).
        """
        if self.fatal:
            self.abandon()
        if self.handle is not None:
            self.handle = None
            try:
                self._free()
            except Exception:  # noqa: BLE001 -- nothing sensible left to do
                pass
        self._release()

    def abandon(self) -> None:
        """Forget the instance without any FMI call (after Fatal of this or a sibling instance).

        The instance and its library stay in memory. Calling
        ``fmi2FreeInstance`` after a Python exception inside a pythonfmu 0.7
        FMU releases its Python objects twice and crashes the interpreter
        later, and FMI forbids the call after Fatal anyway.
        """
        self.handle = None
        self._release()

    def _release(self) -> None:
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
        return f"{type(self).__name__}({self.name!r}, {str(self.fmu_path)!r})"

    # -- typed get/set by name (slow path, for setup and tests) -------------------------------------

    def _scalar_call(self, call: str, vr, buf) -> None:
        """``fmi2GetReal(c, vr, 1, buf)`` and the like: one value (the FMI 3.0 adapter adds nValues)."""
        self._call(call, vr, 1, buf)

    def get(self, names: Sequence[str]) -> list[Any]:
        """Values of ``names``: float, int, bool or str according to the variable type."""
        out: list[Any] = []
        for name in names:
            info = self.variable(name)
            vr = (ctypes.c_uint * 1)(info.value_reference)
            getter = self.accessors(info.type)[0]
            if info.type == "String":
                buf = (ctypes.c_char_p * 1)()
                self._scalar_call(getter, vr, buf)
                out.append((buf[0] or b"").decode("utf-8"))
                continue
            buf = (self.CTYPES[info.type] * 1)()
            self._scalar_call(getter, vr, buf)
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
            setter = self.accessors(info.type)[1]
            if info.type == "String":
                buf = (ctypes.c_char_p * 1)(value.encode("utf-8"))
            else:
                buf = (self.CTYPES[info.type] * 1)(value)
            self._scalar_call(setter, vr, buf)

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
