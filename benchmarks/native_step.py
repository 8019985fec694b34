"""Benchmark of the native (C) controller FMUs against the pythonfmu ones (issue 6).

Prints, for every controller:

* the controller step time (fmi2SetReal of the 20 measurements + fmi2DoStep + fmi2GetReal of the 6 commands),
  median and 99th percentile over ``--steps`` steps (default 10^5), of the pythonfmu FMU and the native FMU
  through fmpy's ctypes bindings (``cosim.master.simulator``), and of the native FMU in the plain C host
  (``tests/fixtures/c_host/host.c``, no Python in the process); the inputs cycle through the controller's
  recorded closed-loop measurements (two-bumps, 4 s, pythonfmu controller);
* the largest relative difference of the native commands from the pythonfmu commands on that recording
  (relative to each command's peak) and of the closed-loop results (every recorded output, relative to its peak);
* the closed-loop real-time factor of the car (two-bumps, 10 s) with the pythonfmu and with the native controller.

    .venv/bin/python benchmarks/native_step.py [--steps N] [--fmu-dir DIR] [--native-dir DIR]

Targets (issue 6): native step <= 2 us median in the C host and <= 1/10 of the pythonfmu step through fmpy.
"""
from __future__ import annotations

import argparse
import dataclasses
import shutil
import subprocess
import tempfile
import time
import zipfile
from pathlib import Path

import fmpy
import numpy as np

from controllers.catalogue import CONTROLLERS as CATALOGUE  # noqa: E402
from cosim.master.execution import simulate_system
from cosim.master.simulator import Simulator
from cosim.study.car import car_system
from plant.scenarios import builtin_scenarios
from plant.signals import COMMANDS, MEASUREMENTS

REPO = Path(__file__).resolve().parents[1]
#: CLI name -> FMU model identifier of every catalogued controller
CONTROLLERS = {name: entry.model_identifier for name, entry in CATALOGUE.items()}
STEP = 1e-3


def ensure(out: Path, native: bool) -> None:
    command = [str(REPO / ".venv" / "bin" / "python"), "-m", "fmus.build", "--out", str(out), "--if-stale"]
    subprocess.run(command + (["--native"] if native else []), check=True, cwd=REPO, capture_output=True)


def car(fmu_dir: Path, controller: str, native: Path | None):
    text = Path(builtin_scenarios()["two-bumps"]).read_text()
    system = car_system(fmu_dir, controller, scenario_text=text)
    if native is not None:
        system = dataclasses.replace(system, components=[
            dataclasses.replace(c, fmu=native) if c.name == "controller" else c for c in system.components])
    return system


def recorded(fmu_dir: Path, controller: str) -> tuple[np.ndarray, np.ndarray]:
    run = simulate_system(car(fmu_dir, controller, None), stop_time=4.0, step_size=STEP,
                          record=[("controller", n) for n in MEASUREMENTS + COMMANDS])
    s = run.samples
    return (np.column_stack([s[f"controller.{n}"] for n in MEASUREMENTS]),
            np.column_stack([s[f"controller.{n}"] for n in COMMANDS]))


def fmpy_steps(fmu: Path, inputs: np.ndarray, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-step wall times [us] over ``steps`` steps, and the commands of the first len(inputs) rows."""
    times = np.empty(steps)
    out = []
    with Simulator("bench", fmu) as sim:
        sim.instantiate()
        sim.setup_experiment(0.0)
        sim.enter_initialization_mode()
        u, y = sim.block("Real", MEASUREMENTS), sim.block("Real", COMMANDS)
        u.values[:] = inputs[0]
        u.write()
        sim.exit_initialization_mode()
        out.append(y.read().copy())
        n = len(inputs)
        clock = time.perf_counter_ns
        for k in range(1, steps + 1):
            u.values[:] = inputs[k % n]
            t0 = clock()
            u.write()
            sim.do_step((k - 1) * STEP, STEP)
            y.read()
            times[k - 1] = (clock() - t0) * 1e-3
            if k < n:
                out.append(y.values.copy())
        sim.terminate()
    return times, np.array(out)


def c_host_steps(host: Path, fmu: Path, inputs: np.ndarray, steps: int, work: Path) -> tuple[float, float]:
    md = fmpy.read_model_description(str(fmu))
    ident = md.coSimulation.modelIdentifier
    with zipfile.ZipFile(fmu) as z:
        z.extractall(work / ident)
    in_csv = work / f"{ident}_in.csv"
    t = STEP * np.arange(len(inputs))
    in_csv.write_text("time," + ",".join(MEASUREMENTS) + "\n" + "\n".join(
        ",".join(map(repr, [float(ti), *map(float, row)])) for ti, row in zip(t, inputs)) + "\n")
    proc = subprocess.run([str(host), str(work / ident / "binaries" / "linux64" / f"{ident}.so"), md.guid,
                           str(in_csv), str(work / f"{ident}_out.csv"), "20", "6", "--bench", str(steps)],
                          capture_output=True, text=True, check=True)
    line = next(x for x in proc.stdout.splitlines() if x.startswith("bench"))
    fields = dict(f.split("=") for f in line.split()[1:])
    return float(fields["median_us"]), float(fields["p99_us"])


def closed_loop(fmu_dir: Path, controller: str, native: Path | None) -> tuple[np.ndarray, float]:
    started = time.perf_counter()
    run = simulate_system(car(fmu_dir, controller, native), stop_time=10.0, step_size=STEP)
    return run.samples, 10.0 / (time.perf_counter() - started)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--fmu-dir", default="build/fmus")
    parser.add_argument("--native-dir", default="build/native")
    args = parser.parse_args()
    fmu_dir, native_dir = Path(args.fmu_dir), Path(args.native_dir)
    ensure(fmu_dir, native=False)
    ensure(native_dir, native=True)
    work = Path(tempfile.mkdtemp(prefix="native_bench_"))
    host = work / "host"
    subprocess.run([shutil.which("cc") or "gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror",
                    f"-I{Path(fmpy.__file__).parent / 'c-code'}", str(REPO / "tests/fixtures/c_host/host.c"),
                    "-ldl", "-o", str(host)], check=True)
    print(f"controller step [us] over {args.steps} steps (median / p99); commands and closed loop: native vs pythonfmu")
    print(f"{'controller':<11} {'pythonfmu fmpy':>16} {'native fmpy':>14} {'native C host':>14} {'ratio':>6}"
          f" {'cmd rel err':>11} {'loop rel err':>12} {'RTF py':>7} {'RTF nat':>8}")
    for controller, ident in CONTROLLERS.items():
        inputs, commands = recorded(fmu_dir, controller)
        py_t, py_out = fmpy_steps(fmu_dir / f"{ident}.fmu", inputs, args.steps)
        nat_t, nat_out = fmpy_steps(native_dir / f"{ident}.fmu", inputs, args.steps)
        host_med, host_p99 = c_host_steps(host, native_dir / f"{ident}.fmu", inputs, args.steps, work)
        assert np.array_equal(py_out, commands[:len(py_out)])
        scale = np.maximum(np.abs(py_out).max(axis=0), 1.0)
        cmd_err = float(np.max(np.abs(nat_out - py_out) / scale))
        loop_py, rtf_py = closed_loop(fmu_dir, controller, None)
        loop_nat, rtf_nat = closed_loop(fmu_dir, controller, native_dir / f"{ident}.fmu")
        loop_err = max(float(np.max(np.abs(loop_nat[n] - loop_py[n]))) / max(float(np.max(np.abs(loop_py[n]))), 1e-300)
                       for n in loop_py.dtype.names[1:] if np.any(loop_py[n] != 0) or np.any(loop_nat[n] != 0))
        pm, pp = np.median(py_t), np.percentile(py_t, 99)
        nm, nq = np.median(nat_t), np.percentile(nat_t, 99)
        print(f"{controller:<11} {pm:7.2f} / {pp:6.2f} {nm:6.2f} / {nq:5.2f} {host_med:6.3f} / {host_p99:5.3f}"
              f" {pm / nm:6.1f} {cmd_err:11.2e} {loop_err:12.2e} {rtf_py:7.1f} {rtf_nat:8.1f}")
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
