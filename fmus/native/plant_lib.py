"""The native (C) vehicle and road in process, without FMI: fast closed-loop simulation for design and tuning code.

The same C as the native Vehicle and Road FMUs (``plant_c/vehicle_model.c``, ``road_model.c``) plus a small
exchange layer (``plant_c/plant_lib.c``), compiled once into a shared library and called through ctypes::

    from fmus.native.plant_lib import simulate_closed_loop_native
    run = simulate_closed_loop_native(controller, scenario, params)              # a Python controller object
    run = simulate_closed_loop_native("build/native/LqrCa.fmu", scenario, params)  # a native controller FMU

Both return what :func:`controllers.closed_loop.simulate_closed_loop` returns (a structured array with ``time``,
the vehicle outputs, the commands and the road signals), with the same exchange order, so the results are those
of the Python loop: bit for bit with a Python controller (the plant's C is the Python plant, bit for bit); with a
native controller FMU the commands differ from the Python law's only as that FMU's do (tests/test_native_fmu.py).

Speed (10 s two-bumps, this 2-core machine): the Python loop with the Python vehicle takes 0.7-1.1 s; with the
native plant and a Python controller the controller's own Python step dominates; with a native controller FMU the
whole loop runs in C (benchmarks/native_plant.py prints the figures).

The library is compiled on first use (``cc``, the native FMUs' flags) into ``build/native_lib/<digest>/`` of the
repository, or a temporary folder if that is not writable.
"""
from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import tempfile
from pathlib import Path
from typing import Sequence

import numpy as np

from plant.params import VehicleParams, parameter_names
from plant.scenario import Scenario
from plant.signals import COMMANDS, MEASURED_ACCELERATIONS, MEASUREMENTS, ROAD_OUTPUTS, VEHICLE_OUTPUTS

from .plant_package import C_DIR, compile_sources, plant_params_header
from .road_tables import scenario_data

LIB_SOURCES = ("plant_lib.c", "vehicle_model.c", "road_model.c")
LIB_HEADERS = ("vehicle_model.h", "road_model.h")
ROW_NAMES = ["time"] + VEHICLE_OUTPUTS + COMMANDS + ROAD_OUTPUTS
_MEAS_FROM_OUTPUTS = [VEHICLE_OUTPUTS.index(MEASURED_ACCELERATIONS.get(n, n)) for n in MEASUREMENTS]
_Y = slice(1, 1 + len(VEHICLE_OUTPUTS))                       # columns of a row (ROW_NAMES)
_U = slice(_Y.stop, _Y.stop + len(COMMANDS))
_R = slice(_U.stop, _U.stop + len(ROAD_OUTPUTS))

__all__ = ["library", "NativePlant", "simulate_closed_loop_native", "ROW_NAMES"]


class _FmiController(ctypes.Structure):
    _fields_ = [("component", ctypes.c_void_p), ("set_real", ctypes.c_void_p), ("get_real", ctypes.c_void_p),
                ("do_step", ctypes.c_void_p), ("in_vr", ctypes.c_uint * len(MEASUREMENTS)),
                ("out_vr", ctypes.c_uint * len(COMMANDS)), ("measurement_outputs", ctypes.c_int * len(MEASUREMENTS))]


def _digest() -> str:
    h = hashlib.sha256(plant_params_header().encode())
    for name in (*LIB_SOURCES, *LIB_HEADERS):
        h.update(name.encode() + b"\0" + (C_DIR / name).read_bytes())
    return h.hexdigest()[:16]


def _build_dir() -> Path:
    repo_build = Path(__file__).resolve().parents[2] / "build" / "native_lib"
    try:
        repo_build.mkdir(parents=True, exist_ok=True)
        if os.access(repo_build, os.W_OK):
            return repo_build
    except OSError:
        pass
    return Path(tempfile.gettempdir()) / "semiactive_cosim_native_lib"


@functools.lru_cache(maxsize=1)
def library() -> ctypes.CDLL:
    """The compiled plant library (compiled on first use, then loaded from its folder)."""
    folder = _build_dir() / _digest()
    lib_path = folder / "libplant.so"
    if not lib_path.is_file():
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(prefix="libplant_", dir=folder) as tmp:  # private: others may compile too
            sources = Path(tmp)
            for name in (*LIB_SOURCES, *LIB_HEADERS):
                (sources / name).write_bytes((C_DIR / name).read_bytes())
            (sources / "plant_params.h").write_text(plant_params_header())
            compile_sources(sources, LIB_SOURCES, sources / "libplant.so")
            (sources / "libplant.so").replace(lib_path)  # atomic
    lib = ctypes.CDLL(str(lib_path))
    dp = ctypes.POINTER(ctypes.c_double)
    lib.plant_new.restype = ctypes.c_void_p
    lib.plant_new.argtypes = [dp, ctypes.c_int, ctypes.c_int, ctypes.c_double, ctypes.c_char_p, ctypes.c_char_p,
                              ctypes.c_size_t]
    lib.plant_free.argtypes = [ctypes.c_void_p]
    lib.plant_start.argtypes = [ctypes.c_void_p, dp, dp]
    lib.plant_exchange.argtypes = [ctypes.c_void_p, ctypes.c_long, ctypes.c_double, dp, dp, dp]
    lib.plant_fmi_begin.argtypes = [ctypes.c_void_p, ctypes.POINTER(_FmiController), dp, dp]
    lib.plant_run_fmi.restype = ctypes.c_long
    lib.plant_run_fmi.argtypes = [ctypes.c_void_p, ctypes.POINTER(_FmiController), ctypes.c_long, ctypes.c_double, dp]
    if lib.plant_abi_version() != 1 or lib.plant_row_size() != len(ROW_NAMES):
        raise RuntimeError(f"{lib_path}: not the plant library this module expects")
    return lib


@functools.lru_cache(maxsize=32)
def _road_file(scenario: Scenario, params: VehicleParams) -> Path:
    """The scenario's road data file (fmus.native.road_tables), cached by content next to the library and by
    (scenario, parameters) in the process."""
    data = scenario_data(scenario, params)
    folder = _build_dir() / "roads"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{hashlib.sha256(data).hexdigest()[:20]}.road"
    if not path.is_file():
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_bytes(data)
        tmp.replace(path)
    return path


class NativePlant:
    """The C vehicle on the C road of one scenario, exchanging as :func:`controllers.closed_loop.simulate_closed_loop`.

    Parameters
    ----------
    scenario : Scenario
        The scenario (its road grids are computed here, once per scenario and contact length, and cached).
    params : VehicleParams
        Vehicle parameters (every one of them; the manoeuvre is derived from them as the Python does).
    active_arb : bool, default True
        Active ARB actuators (False: passive torsion bars, the passive car).
    max_step : float, default 1e-3
        Largest internal RK4 step [s].

    Notes
    -----
    :meth:`start` gives the t = 0 sample; :meth:`exchange` the sample of step k. The returned arrays are views
    on buffers that the next call overwrites (copy them to keep them).
    """

    def __init__(self, scenario: Scenario, params: VehicleParams, *, active_arb: bool = True,
                 max_step: float = 1e-3) -> None:
        lib = self._lib = library()
        values = (ctypes.c_double * len(parameter_names()))(*[getattr(params, n) for n in parameter_names()])
        message = ctypes.create_string_buffer(1024)
        handle = lib.plant_new(values, int(active_arb), int(scenario.two_track), float(max_step),
                               str(_road_file(scenario, params)).encode(), message, len(message))
        if not handle:
            raise ValueError(f"native plant: {message.value.decode(errors='replace')}")
        self._handle = ctypes.c_void_p(handle)
        self._y = (ctypes.c_double * len(VEHICLE_OUTPUTS))()
        self._road = (ctypes.c_double * len(ROAD_OUTPUTS))()
        self._u = (ctypes.c_double * len(COMMANDS))()
        self.outputs = np.ctypeslib.as_array(self._y)
        self.road_outputs = np.ctypeslib.as_array(self._road)
        self.scenario = scenario

    def start(self) -> tuple[np.ndarray, np.ndarray]:
        """Reset to t = 0: the vehicle outputs (nominal dampers) and the road signals."""
        self._lib.plant_start(self._handle, self._y, self._road)
        return self.outputs, self.road_outputs

    def exchange(self, k: int, step_size: float, commands: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """Step k >= 1: the road at k * step_size, the car over one step with ``commands`` (COMMANDS order)."""
        self._u[:] = commands
        self._lib.plant_exchange(self._handle, k, step_size, self._u, self._y, self._road)
        return self.outputs, self.road_outputs

    def close(self) -> None:
        """Free the C plant (also done when the object is collected)."""
        if getattr(self, "_handle", None) is not None:
            self._lib.plant_free(self._handle)
            self._handle = None

    def __del__(self) -> None:
        self.close()

    def __enter__(self) -> "NativePlant":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _structured(data: np.ndarray) -> np.ndarray:
    out = np.empty(len(data), dtype=[(n, float) for n in ROW_NAMES])
    for i, name in enumerate(ROW_NAMES):
        out[name] = data[:, i]
    return out


def _run_python_controller(plant: NativePlant, controller, n: int, h: float) -> np.ndarray:
    data = np.empty((n + 1, len(ROW_NAMES)))
    y, road = plant.start()
    meas = _MEAS_FROM_OUTPUTS
    controller.reset()
    u = controller.step(y[meas].tolist())
    data[0, 0] = 0.0
    data[0, _Y], data[0, _U], data[0, _R] = y, u, road
    for k in range(1, n + 1):
        y, road = plant.exchange(k, h, u)
        u = controller.step(y[meas].tolist())
        row = data[k]
        row[0] = k * h
        row[_Y], row[_U], row[_R] = y, u, road
    return data


def _run_native_controller(plant: NativePlant, fmu: Path, n: int, h: float, parameters: dict | None) -> np.ndarray:
    import shutil

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu))
    if md.coSimulation is None or md.coSimulation.needsExecutionTool:
        raise ValueError(f"{fmu}: not a native (Python-free) co-simulation FMU")
    vrs = {v.name: v for v in md.modelVariables}
    unzip = extract(str(fmu))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="controller")
    try:
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        for name, value in (parameters or {}).items():
            v = vrs[name]
            (slave.setBoolean if v.type == "Boolean" else slave.setReal)([v.valueReference], [value])
        slave.enterInitializationMode()
        lib = plant._lib
        c = _FmiController()
        c.component = slave.component
        for field in ("set_real", "get_real", "do_step"):
            call = {"set_real": "fmi2SetReal", "get_real": "fmi2GetReal", "do_step": "fmi2DoStep"}[field]
            fn = getattr(slave.dll, call)
            setattr(c, field, ctypes.cast(fn, ctypes.c_void_p).value)
        c.in_vr[:] = [vrs[m].valueReference for m in MEASUREMENTS]
        c.out_vr[:] = [vrs[m].valueReference for m in COMMANDS]
        c.measurement_outputs[:] = _MEAS_FROM_OUTPUTS
        data = np.zeros((n + 1, len(ROW_NAMES)))
        m = (ctypes.c_double * len(MEASUREMENTS))()
        dp = ctypes.POINTER(ctypes.c_double)
        lib.plant_fmi_begin(plant._handle, ctypes.byref(c), data.ctypes.data_as(dp), m)
        slave.setReal(list(c.in_vr), list(m))
        slave.exitInitializationMode()
        rows = lib.plant_run_fmi(plant._handle, ctypes.byref(c), n, h, data.ctypes.data_as(dp))
        if rows < 0:
            raise RuntimeError(f"{fmu.name}: the controller failed at step {-rows - 1}")
        slave.terminate()
    finally:
        slave.freeInstance()
        slave.freeLibrary()
        shutil.rmtree(unzip, ignore_errors=True)
    return data


def simulate_closed_loop_native(controller, scenario: Scenario, params: VehicleParams, *, active_arb: bool = True,
                                stop_time: float | None = None, step_size: float = 1e-3, max_step: float = 1e-3,
                                controller_parameters: dict | None = None) -> np.ndarray:
    """:func:`controllers.closed_loop.simulate_closed_loop` with the native (C) vehicle and road.

    Parameters
    ----------
    controller
        A controller object (``reset()``, ``step(measurements) -> commands``), or the path of a native controller
        FMU (``python -m fmus.native``): then the whole loop runs in C.
    scenario, params, active_arb, stop_time, step_size
        As for ``simulate_closed_loop``.
    max_step
        The vehicle's largest internal RK4 step [s].
    controller_parameters
        Start values of a controller FMU's parameters (e.g. ``{"on_off": True}``).

    Returns
    -------
    numpy.ndarray
        Structured array: ``time``, the vehicle outputs, the commands, the road signals (``result.csv`` columns).
    """
    stop = scenario.duration_s if stop_time is None else stop_time
    n = int(round(stop / step_size))
    with NativePlant(scenario, params, active_arb=active_arb, max_step=max_step) as plant:
        if isinstance(controller, (str, os.PathLike)):
            data = _run_native_controller(plant, Path(controller), n, step_size, controller_parameters)
        else:
            data = _run_python_controller(plant, controller, n, step_size)
    return _structured(data)
