"""Benchmark of the native (C) Vehicle and Road FMUs and the in-process native plant (issue 12).

Prints

* the native Vehicle step (fmi2SetReal of the 18 inputs + fmi2DoStep of 1 ms at the default max_step + fmi2GetReal
  of the 53 outputs) in the plain C host ``tests/fixtures/c_host/host.c`` (no Python in the process; the host sets
  no parameters: the default car, 7-DOF, passive ARBs), median and 99th percentile over ``--steps`` steps;
* the whole closed loop (native road, vehicle and controller, 1 ms Gauss-Seidel) in the C master
  ``tests/fixtures/c_host/closed_loop_host.c`` as a real-time factor (simulated time / wall time per run,
  initialisation included; also simulated / processor time, which a loaded machine does not distort) and the
  per-step time of each FMU's stage, for a 7-DOF and two two-track scenarios;
* the native and the pythonfmu Vehicle step through fmpy (``cosim.master.simulator`` blocks: one ctypes call each for
  set, step, get);
* the in-process loops of ``controllers.closed_loop.simulate_closed_loop`` (Python vehicle) and
  ``fmus.native.plant_lib.simulate_closed_loop_native`` with the Python controller and with the native controller
  FMU: wall time per run.

    .venv/bin/python benchmarks/native_plant.py [--steps N] [--repeat R] [--out DIR]

Targets (issue 12): vehicle step <= 2 us in the C host; closed loop >= 5,000x real time in the C host; the
in-process loop ~10x faster than the Python vehicle's 0.7-1.1 s per 10 s scenario.
"""
from __future__ import annotations

import argparse
import os
import re
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from controllers.catalogue import CONTROLLERS
from cosim.master.simulator import Simulator
from cosim.study.car import car_system
from plant.params import load_params
from plant.scenarios import builtin_scenarios, resolve_scenario
from plant.signals import COMMANDS, ROAD_OUTPUTS, VEHICLE_INPUTS, VEHICLE_OUTPUTS

REPO = Path(__file__).resolve().parents[1]
STEP = 1e-3
LOOPS = [("two-bumps", "passive"), ("two-bumps", "lqr-ca"), ("sine-dwell", "lqr-ca"), ("turn-180-steer", "sh-add")]


def python_controller(name: str, params):
    """The Python run-time law of a controller."""
    from controllers.catalogue import CONTROLLERS
    from controllers.registry import make_law, synthesize

    artifact = None
    if CONTROLLERS[name].kind == "designed":
        artifact, _, _ = synthesize(name, params, REPO / "build" / "synthesis")
    return make_law(name, params, artifact)


def vehicle_inputs(run: np.ndarray, params) -> np.ndarray:
    """The vehicle inputs of every exchange of an in-process closed loop (see tests/test_native_plant.py)."""
    u = np.empty((len(run), len(VEHICLE_INPUTS)))
    u[0, :6] = [params.c_nominal] * 4 + [0.0, 0.0]
    u[1:, :6] = np.column_stack([run[c] for c in COMMANDS])[:-1]
    u[:, 6:] = np.column_stack([run[c] for c in ROAD_OUTPUTS])
    return u


def fmpy_vehicle_steps(fmu: Path, inputs: np.ndarray, steps: int) -> np.ndarray:
    """Per-step wall times [us] of set inputs + fmi2DoStep + get outputs through cosim.master.simulator (fmpy)."""
    times = np.empty(steps)
    with Simulator("bench", fmu) as sim:
        sim.instantiate()
        sim.setup_experiment(0.0)
        sim.enter_initialization_mode()
        u, y = sim.block("Real", VEHICLE_INPUTS), sim.block("Real", VEHICLE_OUTPUTS)
        u.values[:] = inputs[0]
        u.write()
        sim.exit_initialization_mode()
        clock, n = time.perf_counter_ns, len(inputs)
        for k in range(steps):
            u.values[:] = inputs[k % n]
            t0 = clock()
            u.write()
            sim.do_step(k * STEP, STEP)
            y.read()
            times[k] = (clock() - t0) * 1e-3
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000, help="vehicle steps timed (default 1e5)")
    parser.add_argument("--repeat", type=int, default=20, help="closed-loop runs timed per case (default 20)")
    parser.add_argument("--out", default=None, help="work folder (default: a temporary one)")
    args = parser.parse_args()

    from controllers.closed_loop import simulate_closed_loop
    from fmus.build import build_all, is_up_to_date
    from fmus.native import build_native_fmu
    from fmus.native.c_host import CLOSED_LOOP_HOST, SINGLE_FMU_HOST, compile_host, host_config, run_host, unzip_fmu
    from fmus.native.plant_lib import simulate_closed_loop_native
    from fmus.native.plant_package import build_native_plant

    work = Path(args.out or tempfile.mkdtemp(prefix="native_plant_bench_"))
    work.mkdir(parents=True, exist_ok=True)
    params = load_params()
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} (other processes distort wall "
          "times; the processor-time figures are not)")
    native = work / "native"
    build_native_plant(native, cross_check=False)
    for controller in {c for _, c in LOOPS}:
        build_native_fmu(controller, native, cache_dir=REPO / "build" / "synthesis")
    pythonfmu = REPO / "build" / "fmus"
    if not is_up_to_date(pythonfmu):
        build_all(pythonfmu)

    # ---- vehicle step in the C host -------------------------------------------------------------------------
    run = simulate_closed_loop(python_controller("passive", params), resolve_scenario("two-bumps"), params,
                               active_arb=False)
    inputs = vehicle_inputs(run, params)
    in_csv = work / "vehicle_in.csv"
    np.savetxt(in_csv, np.column_stack([STEP * np.arange(len(inputs)), inputs]), delimiter=",",
               header="time," + ",".join(VEHICLE_INPUTS), comments="", fmt="%.17g")
    host = compile_host(SINGLE_FMU_HOST, work / "host")
    vehicle_dir = unzip_fmu(native / "Vehicle.fmu", work / "vehicle")
    import fmpy

    guid = fmpy.read_model_description(str(native / "Vehicle.fmu")).guid
    proc = subprocess.run([str(host), str(vehicle_dir / "binaries" / "linux64" / "Vehicle.so"), guid, str(in_csv),
                           str(work / "vehicle_out.csv"), str(len(VEHICLE_INPUTS)), str(len(VEHICLE_OUTPUTS)),
                           "--bench", str(args.steps)], capture_output=True, text=True, env={"PATH": "/usr/bin:/bin"},
                          check=True)
    bench = re.search(r"median_us=([\d.]+) p99_us=([\d.]+)", proc.stdout)
    print(f"\nnative Vehicle step in the C host (1 ms, max_step 1 ms, 7-DOF passive car, set 18 + step + get 53; "
          f"{args.steps} steps): median {bench.group(1)} us, p99 {bench.group(2)} us (target <= 2 us)")

    # ---- closed loops in the C host -------------------------------------------------------------------------
    exe = compile_host(CLOSED_LOOP_HOST, work / "closed_loop_host")
    record = [("vehicle", "heave")]
    print(f"\nclosed loop in the C host (1 ms Gauss-Seidel road -> vehicle -> controller, {args.repeat} runs each):")
    print(f"{'scenario':16s} {'controller':10s} {'model':9s} {'wall/run':>9s} {'RTF wall':>9s} {'RTF cpu':>9s}   "
          "per-step stage median / p99 [us]: road, vehicle, controller")
    for scenario, controller in LOOPS:
        sc = resolve_scenario(scenario)
        text = Path(builtin_scenarios()[scenario]).read_text()
        system = car_system(native, controller, scenario_text=text)
        folder = work / f"loop_{scenario}_{controller}"
        dirs = {c.name: unzip_fmu(c.fmu, folder / c.name) for c in system.components}
        config = host_config(system, dirs, record, step=STEP, stop=sc.duration_s, workdir=folder)
        out = run_host(exe, config, folder / "out.csv", repeat=args.repeat).stdout
        m = re.search(r"wall_per_run_s=([\d.]+) real_time_factor=([\d.]+) cpu_per_run_s=([\d.]+) "
                      r"cpu_real_time_factor=([\d.]+)", out)
        stages = dict(re.findall(r"stage (\w+) median_us=([\d.]+ p99_us=[\d.]+)", out))
        stage_text = ", ".join(stages[n].replace(" p99_us=", " / ") for n in ("road", "vehicle", "controller"))
        print(f"{scenario:16s} {controller:10s} {'two-track' if sc.two_track else '7-DOF':9s} "
              f"{float(m.group(1)) * 1e3:7.2f}ms {float(m.group(2)):8.0f}x {float(m.group(4)):8.0f}x   {stage_text}")
    print("target: >= 5,000x")

    # ---- the vehicle step through fmpy ------------------------------------------------------------------------
    steps = min(args.steps, 20_000)
    native_us = fmpy_vehicle_steps(native / "Vehicle.fmu", inputs, steps)
    python_us = fmpy_vehicle_steps(pythonfmu / "Vehicle.fmu", inputs, steps)
    print(f"\nVehicle step through fmpy (cosim.master.simulator blocks, 7-DOF passive car, {steps} steps): native "
          f"{np.median(native_us):.2f} / {np.percentile(native_us, 99):.2f} us, pythonfmu {np.median(python_us):.1f} / "
          f"{np.percentile(python_us, 99):.1f} us (median / p99), {np.median(python_us) / np.median(native_us):.0f}x")

    # ---- in process -------------------------------------------------------------------------------------------------
    print("\nin-process closed loop, wall time per run [s] (Python vehicle | native plant + Python controller | "
          "native plant + native controller FMU):")
    for scenario, controller in LOOPS:
        sc = resolve_scenario(scenario)
        active = controller != "passive"
        law = python_controller(controller, params)
        simulate_closed_loop_native(law, sc, params, active_arb=active, stop_time=0.01)  # compile, road grids
        simulate_closed_loop(law, sc, params, active_arb=active, stop_time=0.01)          # cached SIS test
        t0 = time.perf_counter()
        simulate_closed_loop(law, sc, params, active_arb=active)
        t1 = time.perf_counter()
        simulate_closed_loop_native(law, sc, params, active_arb=active)
        t2 = time.perf_counter()
        fmu = native / f"{CONTROLLERS[controller].model_identifier}.fmu"
        simulate_closed_loop_native(fmu, sc, params, active_arb=active)
        t3 = time.perf_counter()
        print(f"{scenario:16s} {controller:10s} {sc.duration_s:4.0f} s simulated: {t1 - t0:6.3f} | {t2 - t1:6.3f} "
              f"({(t1 - t0) / (t2 - t1):4.1f}x) | {t3 - t2:6.3f} ({(t1 - t0) / (t3 - t2):5.1f}x)")


if __name__ == "__main__":
    main()
