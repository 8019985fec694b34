"""Helpers the tests share (fixtures live in conftest.py)."""
from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

CC = shutil.which("cc") or shutil.which("gcc")


def require_compiler() -> str:
    """The C compiler; skips the test where there is none, but fails in CI (``CI`` set), which has one."""
    if CC is None:
        if os.environ.get("CI"):
            pytest.fail("no C compiler (cc or gcc) on PATH: CI must run the native FMU tests")
        pytest.skip("no C compiler on this machine")
    return CC


def relative_error(result: np.ndarray, reference: np.ndarray) -> float:
    """Largest |result - reference| relative to each column's peak |reference| (absolute where the peak is 0)."""
    peak = np.abs(reference).max(axis=0)
    return float(np.max(np.abs(result - reference) / np.where(peak > 0, peak, 1.0)))


def python_controller(name: str, params=None):
    """The Python run-time law of a catalogued controller (a designed one from its shipped or cached artifact)."""
    from controllers.catalogue import CONTROLLERS
    from controllers.registry import make_law, synthesize
    from plant.params import load_params

    params = params or load_params()
    artifact = None
    if CONTROLLERS[name].kind == "designed":
        artifact, _, _ = synthesize(name, params, Path(__file__).resolve().parents[1] / "build" / "synthesis")
    return make_law(name, params, artifact)


def fmu_state_round_trip(fmu, run, first: int, count: int, *, fmi3: bool = False):
    """Get and serialise an FMU's state, run ``count`` steps from ``first``, then the same steps again from the
    restored state and from the deserialised copy.

    Parameters
    ----------
    fmu
        fmpy's FMU2Slave or FMU3Slave of the instance.
    run
        ``run(first, count) -> array`` of the outputs of those steps.
    fmi3
        The FMI 3.0 names of the state functions.

    Returns
    -------
    tuple
        The outputs of the three runs (all equal for an FMU whose state is complete) and the serialised state
        (bytes).
    """
    names = (("getFMUState", "setFMUState", "serializeFMUState", "deserializeFMUState", "freeFMUState") if fmi3
             else ("getFMUstate", "setFMUstate", "serializeFMUstate", "deSerializeFMUstate", "freeFMUstate"))
    get, put, serialise, deserialise, free = (getattr(fmu, n) for n in names)
    state = get()
    blob = serialise(state)
    once = run(first, count)
    put(state)
    again = run(first, count)
    restored = deserialise(blob)
    put(restored)
    third = run(first, count)
    free(state)
    free(restored)
    return once, again, third, blob


def drive_fmu(fmu, inputs: np.ndarray, input_names, output_names, start: dict | None = None, *,
              name: str = "fmu", step: float = 1e-3) -> np.ndarray:
    """The outputs of an FMU stepped through ``inputs`` by the master's convention: row 0 is set before
    ``ExitInitializationMode``, row k before the step to t_k, the outputs are read after each (so replaying a
    closed loop's recorded inputs reproduces its outputs).

    Parameters
    ----------
    fmu
        FMU file (FMI 2.0 or 3.0).
    inputs
        One row of ``input_names`` values per sample.
    input_names, output_names
        The Real variables set and read.
    start
        Start values set before initialisation.
    name, step
        Instance name and communication step [s].

    Returns
    -------
    numpy.ndarray
        One row of ``output_names`` per sample, row 0 at initialisation.
    """
    from cosim.master.simulator import Simulator

    with Simulator(name, fmu) as sim:
        sim.instantiate()
        sim.setup_experiment(0.0)
        sim.set_start_values(start or {})
        sim.enter_initialization_mode()
        u, y = sim.block("Real", list(input_names)), sim.block("Real", list(output_names))
        u.values[:] = inputs[0]
        u.write()
        sim.exit_initialization_mode()
        out = [y.read().copy()]
        for k in range(1, len(inputs)):
            u.values[:] = inputs[k]
            u.write()
            sim.do_step((k - 1) * step, step)
            out.append(y.read().copy())
        sim.terminate()
    return np.array(out)
