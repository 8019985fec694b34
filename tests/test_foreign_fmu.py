"""The master on an FMU not made with pythonfmu: a small FMI 2.0 CS FMU in C, compiled here with the system compiler.

It is connected to a pythonfmu source with Real, Integer and Boolean connections, given parameters, run as two
instances in one system, and checked against the analytic solution and an independent ``fmpy.simulate_fmu`` run.
"""
from __future__ import annotations

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from cosim.master.execution import simulate_system
from cosim.master.system import Component, System, connect


def test_the_c_fmu_validates(accumulator_fmu):
    assert validate_fmu(str(accumulator_fmu)) == []


def test_master_moves_real_integer_boolean_values_into_a_foreign_fmu(accumulator_fmu, cosim_test_fmus):
    h, stop = 0.01, 1.0
    system = System(
        [Component("src", cosim_test_fmus["source"]),
         Component("a", accumulator_fmu, {"k": 1.0, "offset": 5}),
         Component("b", accumulator_fmu, {"k": 2.0})],
        [connect("src.y_ramp", "a.u"), connect("src.count", "a.n"), connect("src.flag", "a.b"),
         connect("src.y_ramp", "b.u")])
    run = simulate_system(system, stop_time=stop, step_size=h)
    assert not run.partial, run.error
    r = run.samples
    n = np.arange(len(r))
    # Gauss-Seidel: the source steps first, so a sees u = t_{j+1} over [t_j, t_{j+1}]: x_n = k h^2 n (n+1) / 2
    np.testing.assert_allclose(r["a.x"], h * h * n * (n + 1) / 2, rtol=1e-12, atol=1e-15)
    # two instances of one FMU keep separate state and parameters
    np.testing.assert_allclose(r["b.x"], 2.0 * r["a.x"], rtol=1e-12, atol=1e-15)
    assert np.array_equal(r["a.m"], r["src.count"] + 5)  # Integer in, parameter applied, Integer out
    assert np.array_equal(r["a.c"], ~r["src.flag"].astype(bool))  # Boolean in and out


def test_master_and_fmpy_agree_on_the_foreign_fmu_alone(accumulator_fmu):
    start = {"u": 2.0, "k": 0.5, "n": 3, "offset": 4, "b": True}
    ours = simulate_system(System([Component("acc", accumulator_fmu, start)]), stop_time=1.0, step_size=0.01)
    theirs = fmpy.simulate_fmu(str(accumulator_fmu), stop_time=1.0, step_size=0.01, output_interval=0.01,
                               start_values=start, output=["x", "m", "c"])
    assert not ours.partial
    # fmpy computes its communication points differently (rounding of h), so agreement is to rounding error
    np.testing.assert_allclose(ours.samples["acc.x"], theirs["x"], rtol=1e-12, atol=1e-14)
    assert ours.samples["acc.x"][-1] == pytest.approx(1.0)  # 0.5 * 2 * 1 s
    assert set(ours.samples["acc.m"]) == {7} and not ours.samples["acc.c"].any()
