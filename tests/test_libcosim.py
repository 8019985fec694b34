"""A third-party master runs our exported all-native SSP: libcosim (libcosimpy from PyPI, the Open Simulation
Platform's C++ co-simulation library) against our master, which must agree with it."""
from __future__ import annotations

import numpy as np
import pytest
from fmpy.util import read_csv

from cosim.cli import main

libcosim = pytest.importorskip("libcosimpy.CosimExecution", reason="libcosimpy (test extra) is not installed")

STEP_NS = 1_000_000  # libcosim counts time in nanoseconds


@pytest.mark.parametrize("scenario, controller", [("two-bumps", "lqr-ca"), ("sine-dwell", "skyhook")])
def test_libcosim_runs_the_all_native_ssp_like_our_master(native_fmus, tmp_path, scenario, controller):
    """libcosim's fixed-step algorithm steps every FMU from the same time and then moves the outputs along the
    connections, which is our Jacobi algorithm; sample k of libcosim (after its k-th step) is our row k.
    Measured: 2.8e-15 of each signal's peak on two-bumps / lqr-ca; required 1e-12."""
    from libcosimpy.CosimObserver import CosimObserver

    archive = tmp_path / "car.ssp"
    assert main(["export-ssp", "--native", "--fmu-dir", str(native_fmus), "--scenario", scenario, "--controller",
                 controller, "--stop-time", "2", str(archive)]) == 0
    assert main(["run", "--ssp", str(archive), "--algorithm", "jacobi", "--out", str(tmp_path / "ours")]) == 0
    ours = read_csv(str(tmp_path / "ours" / "result.csv"))

    execution = libcosim.CosimExecution.from_ssp_file(str(archive), step_size=STEP_NS)
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    signals = {("vehicle", n): None for n in ("roll", "heave", "pitch_rate", "damper_f_fl", "arb_f_front",
                                               "yaw_rate")} | {("controller", "c_cmd_fl"): None}
    for component, name in signals:
        refs = {v.name.decode(): v.reference for v in execution.slave_variables(index[component])}
        signals[(component, name)] = refs[name]
    theirs = {key: [] for key in signals}
    for _ in range(len(ours) - 1):
        execution.step()
        for (component, name), ref in signals.items():
            theirs[(component, name)].append(observer.last_real_values(index[component], [ref])[0])
    for (component, name), values in theirs.items():
        reference = ours[f"{component}.{name}"][1:]
        peak = float(np.max(np.abs(reference)))  # zero for the yaw rate of the 7-DOF car: then equal exactly
        assert float(np.max(np.abs(np.array(values) - reference))) <= 1e-12 * peak, (component, name)
    assert np.max(np.abs(ours["vehicle.roll"])) > 1e-3
