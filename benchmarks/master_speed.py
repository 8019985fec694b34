"""Benchmark: the master's step loop (compiled and Python) against libcosim, and `cosim run --native`'s speed.

Both masters run the all-native car SSP (two-bumps / lqr-ca, exported by ``cosim export-ssp --native``) with a
1 ms step for 10 s; the repetitions are interleaved (ours compiled, ours Python, libcosim, ...) and the medians
compared.  Timed: the step loop only -- ours ``RunResult.timing.loop_s`` (10,000 steps after initialization,
recording every output of every FMU), libcosim ``simulate_until(10 s)`` after a first ``step()`` (which
initializes the FMUs), no observer, per step.  Then the step loop of the run ``cosim run --native --scenario
two-bumps --controller lqr-ca`` makes (the same spec and call as ``cosim.study.experiment.run``: Gauss-Seidel,
the result columns), and the whole ``cosim run`` command for reference.

    .venv/bin/python benchmarks/master_speed.py [--repeat 7] [--fmu-dir build/native] [--no-libcosim]

Targets (issue 12 part 5): ``cosim run --native`` of two-bumps >= 100x real time in its step loop; our master
>= 1.0x libcosim's speed on the same SSP and step (stretch 2x).
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from cosim.master.execution import simulate_system  # noqa: E402
from cosim.master.ssp import load_ssp  # noqa: E402

STEP, STOP = 1e-3, 10.0
STEPS = round(STOP / STEP)


def load() -> str:
    one, five, _ = os.getloadavg()
    return f"load average {one:.2f} (1 min), {five:.2f} (5 min) on {os.cpu_count()} cores"


def ensure_native(fmu_dir: Path) -> None:
    if not (fmu_dir / "Vehicle.fmu").is_file():
        subprocess.run([sys.executable, "-m", "cosim", "build", "--native", "--out", str(fmu_dir)], cwd=REPO,
                       check=True, stdout=subprocess.DEVNULL)


def ours(system, loop: str, algorithm: str = "jacobi"):
    run = simulate_system(system, stop_time=STOP, step_size=STEP, algorithm=algorithm, loop=loop)
    assert not run.partial and run.loop == loop, (run.error, run.loop)
    return run.timing


def libcosim(archive: Path) -> float:
    """Seconds per step of libcosim's step loop (after the first, initializing step)."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)  # its debug messages (set-up, tear-down) would flood the terminal
    execution = CosimExecution.from_ssp_file(str(archive), step_size=round(STEP * 1e9))
    assert execution.step()  # initializes the FMUs
    started = time.perf_counter()
    assert execution.simulate_until(round(STOP * 1e9))
    return (time.perf_counter() - started) / (STEPS - 1)


def cli_step_loop(fmu_dir: Path, loop: str):
    """The step loop of ``cosim run --native --scenario two-bumps --controller lqr-ca`` (its spec and call)."""
    from cosim.study.car import CarFmus
    from cosim.study.experiment import RESULT_COLUMNS
    from cosim.study.spec import load_scenario_source, make_run_spec

    spec = make_run_spec(load_scenario_source("two-bumps"), "lqr-ca", CarFmus.in_folder(fmu_dir, "lqr-ca"))
    run = simulate_system(spec.system(), stop_time=spec.stop_time, step_size=spec.step_size,
                          algorithm=spec.algorithm, record=RESULT_COLUMNS, names="flat", loop=loop,
                          progress=lambda t, stop: None)
    assert not run.partial and run.loop == loop
    return spec.stop_time, run.timing


def us(seconds_per_step: float) -> str:
    return f"{seconds_per_step * 1e6:6.2f} us/step"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu-dir", default=str(REPO / "build" / "native"))
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--no-libcosim", action="store_true")
    args = parser.parse_args()
    fmu_dir = Path(args.fmu_dir)
    ensure_native(fmu_dir)
    work = Path(tempfile.mkdtemp(prefix="master_speed_"))
    archive = work / "car.ssp"
    subprocess.run([sys.executable, "-m", "cosim", "export-ssp", "--native", "--fmu-dir", str(fmu_dir), "--scenario",
                    "two-bumps", "--controller", "lqr-ca", str(archive)], cwd=REPO, check=True,
                   stdout=subprocess.DEVNULL)
    system, _, _ = load_ssp(archive, unpack_dir=work / "unpacked")
    use_libcosim = not args.no_libcosim
    if use_libcosim:
        try:
            import libcosimpy  # noqa: F401
        except ImportError:
            print("libcosimpy is not installed (pip install libcosimpy): comparing without it")
            use_libcosim = False

    print(f"all-native car SSP, two-bumps / lqr-ca, {STOP:g} s at {STEP * 1e3:g} ms ({STEPS} steps), Jacobi; "
          f"{args.repeat} interleaved repetitions, medians")
    print(f"before: {load()}")
    compiled, python, theirs = [], [], []
    for _ in range(args.repeat):
        compiled.append(ours(system, "compiled"))
        python.append(ours(system, "python"))
        if use_libcosim:
            theirs.append(libcosim(archive))
    print(f"after : {load()}")

    def report(name: str, timings) -> float:
        per_step = statistics.median(t.loop_s for t in timings) / STEPS
        fmu = statistics.median(t.fmu_s for t in timings) / STEPS
        low, high = (f(t.loop_s for t in timings) / STEPS * 1e6 for f in (min, max))
        print(f"  {name:<26}: {us(per_step)}  = FMU calls {us(fmu)} + master {us(per_step - fmu)}"
              f"   ({STOP / (per_step * STEPS):6.0f}x real time; min {low:.2f}, max {high:.2f} us/step)")
        return per_step

    fast = report("ours, compiled loop", compiled)
    slow = report("ours, Python loop", python)
    if theirs:
        lib = statistics.median(theirs)
        print(f"  {'libcosim (libcosimpy)':<26}: {us(lib)}{'':<38}   ({STOP / (lib * STEPS):6.0f}x real time; "
              f"min {min(theirs) * 1e6:.2f}, max {max(theirs) * 1e6:.2f} us/step)")
        verdict = "stretch met" if lib / fast >= 2 else "goal met" if lib / fast >= 1 else "NOT met"
        print(f"  speed vs libcosim: compiled {lib / fast:.2f}x, Python {lib / slow:.2f}x "
              f"(goal >= 1.0x, stretch 2x: {verdict})")

    print("\ncosim run --native --scenario two-bumps --controller lqr-ca (Gauss-Seidel, 71 result columns):")
    runs = {"compiled": [], "python": []}
    for _ in range(args.repeat):
        for loop in runs:
            runs[loop].append(cli_step_loop(fmu_dir, loop))
    for loop, results in runs.items():
        duration = results[0][0]
        loop_s = statistics.median(t.loop_s for _, t in results)
        fmu_s = statistics.median(t.fmu_s for _, t in results)
        steps = results[0][1].steps
        print(f"  step loop, {loop:<8}: {duration / loop_s:6.0f}x real time ({loop_s * 1e3:.1f} ms: FMU calls "
              f"{fmu_s / steps * 1e6:.2f} + master {(loop_s - fmu_s) / steps * 1e6:.2f} us/step)")
    rtf = duration / statistics.median(t.loop_s for _, t in runs["compiled"])
    print(f"  target >= 100x real time in the step loop: {'met' if rtf >= 100 else 'NOT met'}")
    out = work / "cli"
    started = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "cosim", "run", "--native", "--fmu-dir", str(fmu_dir), "--scenario",
                           "two-bumps", "--controller", "lqr-ca", "--out", str(out)], cwd=REPO, capture_output=True,
                          text=True)
    wall = time.perf_counter() - started
    line = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else proc.stderr.strip()
    print(f"  the whole command (start-up, loading, run, metrics, figures, files): {wall:.1f} s; it prints: {line}")
    print(f"done: {load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
