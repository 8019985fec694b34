"""Benchmark: ``cosim sweep`` on Dask — speed-up with workers, Dask's overhead per run, the client's memory.

1. A sweep of ``--runs`` runs (two-bumps, passive and skyhook, Latin-hypercube samples of the mass,
   ``--stop-time`` s each) with a LocalCluster of 1 and of 2 worker processes, after a warm-up of every worker
   (imports, FMU extraction): wall time of :func:`cosim.study.sweep.engine.evaluate` and the speed-up
   (target >= 1.8x with 2 workers).
2. Dask's overhead per run with 1 worker: (sweep wall time - the tasks' own wall time) / runs, against the
   task time of one run (target <= 5 %); and the same runs one after the other in this process with
   ``experiment.run`` as ``cosim run`` does them (FMUs extracted per run), for comparison.
3. The peak resident memory of the client process (which holds the LocalCluster's scheduler) of a whole
   ``cosim sweep`` of ``--memory-runs`` runs of a short scenario (0.1 s), each in a fresh process: flat in the
   number of runs (rows stream to Parquet parts, at most twice the cluster's threads in flight).

The machine may be shared: the load average is printed before and after.

    python benchmarks/sweep_scaling.py [--fmu-dir build/fmus] [--runs 40] [--stop-time 1] [--repeat 3]
                                       [--memory-runs 40,400]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from cosim.study.car import CarFmus  # noqa: E402
from cosim.study.spec import load_scenario_source, make_run_spec  # noqa: E402
from cosim.study.sweep.engine import evaluate, local_client  # noqa: E402
from cosim.study.sweep.request import RunRequest  # noqa: E402

CONTROLLERS = ("passive", "skyhook")

_MEMORY_PROBE = """
import resource, sys
from cosim.cli import main
code = main(sys.argv[1:])
print("MAXRSS_KB", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, "EXIT", code)
"""


def _requests(fmu_dir: Path, runs: int, stop: float, offset: float = 0.0) -> list[RunRequest]:
    source = load_scenario_source("two-bumps")
    out = []
    for i in range(runs):
        controller = CONTROLLERS[i % len(CONTROLLERS)]
        mass = 1700.0 + offset + 400.0 * (i // len(CONTROLLERS)) / max(1, runs // len(CONTROLLERS))
        spec = make_run_spec(source, controller, CarFmus.in_folder(fmu_dir, controller), stop_time=stop,
                             params={"mass": repr(mass)})
        out.append(RunRequest.from_spec(spec))
    return out


def _sweep(workers: int, requests: list[RunRequest], warm: list[RunRequest]) -> tuple[float, list[float]]:
    with tempfile.TemporaryDirectory(prefix="cosim-bench-") as scratch, local_client(workers,
                                                                                     scratch=Path(scratch)) as client:
        from cosim.study.sweep.worker import run_request

        for address in client.nthreads():  # every worker runs each controller once: imports, FMU extraction
            client.gather([client.submit(run_request, r, workers=[address], pure=False) for r in warm])
        started = time.perf_counter()
        task_times = [outcome.wall_time_s for _, outcome in evaluate(requests, client=client)]
        return time.perf_counter() - started, task_times


def _sequential(requests: list[RunRequest]) -> float:
    from cosim.study.experiment import run

    run(requests[0].to_spec(), figures=False)  # imports
    started = time.perf_counter()
    for r in requests:
        run(r.to_spec(), figures=False)
    return time.perf_counter() - started


def _client_memory(fmu_dir: Path, runs: int) -> tuple[float, float, int]:
    with tempfile.TemporaryDirectory(prefix="cosim-bench-mem-") as tmp:
        samples = runs // len(CONTROLLERS)
        args = ["sweep", "--scenario", "two-bumps", "--controller", *CONTROLLERS, "--vary", "mass=1700:2100",
                "--samples", str(samples), "--stop-time", "0.1", "--workers", "2", "--fmu-dir", str(fmu_dir),
                "--out", str(Path(tmp) / "sweep")]
        started = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", _MEMORY_PROBE, *args], capture_output=True, text=True,
                              cwd=REPO)
        wall = time.perf_counter() - started
        line = next((ln for ln in proc.stdout.splitlines() if ln.startswith("MAXRSS_KB")), None)
        if line is None:
            raise RuntimeError(f"the sweep failed: {proc.stderr[-1000:]}")
        state = json.loads((Path(tmp) / "sweep" / "sweep.json").read_text())
        return int(line.split()[1]) / 1024.0, wall, state["runs"]


def _load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f} on {os.cpu_count()} cores"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu-dir", default=str(REPO / "build" / "fmus"))
    parser.add_argument("--runs", type=int, default=40)
    parser.add_argument("--stop-time", type=float, default=1.0)
    parser.add_argument("--memory-runs", default="40,400")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    fmu_dir = Path(args.fmu_dir)
    if not (fmu_dir / "Vehicle.fmu").exists():
        subprocess.run([sys.executable, "-m", "fmus.build", "--out", str(fmu_dir)], check=True, cwd=REPO,
                       stdout=subprocess.DEVNULL)
    print(f"before: {_load()}")
    requests = _requests(fmu_dir, args.runs, args.stop_time)
    warm = _requests(fmu_dir, len(CONTROLLERS), args.stop_time, offset=0.5)
    one, two, sequential, overheads = [], [], [], []
    for _ in range(args.repeat):  # interleaved, so a change of the machine's load hits every variant
        wall1, tasks1 = _sweep(1, requests, warm)
        wall2, tasks2 = _sweep(2, requests, warm)
        one.append(wall1)
        two.append(wall2)
        overheads.append(((wall1 - sum(tasks1)) / len(tasks1), statistics.mean(tasks1)))
        sequential.append(_sequential(requests))
    wall1, wall2, seq = statistics.median(one), statistics.median(two), statistics.median(sequential)
    print(f"{args.runs} runs of {args.stop_time:g} s (two-bumps, {' and '.join(CONTROLLERS)}), median of "
          f"{args.repeat} interleaved repeats:")
    print(f"  1 worker : {wall1:7.2f} s  ({wall1 / args.runs * 1e3:6.1f} ms per run)   all: "
          + ", ".join(f"{w:.2f}" for w in one))
    print(f"  2 workers: {wall2:7.2f} s  ({wall2 / args.runs * 1e3:6.1f} ms per run)   all: "
          + ", ".join(f"{w:.2f}" for w in two))
    print(f"  speed-up {wall1 / wall2:.2f}x (target >= 1.8x); per repeat "
          + ", ".join(f"{a / b:.2f}x" for a, b in zip(one, two)))
    print("  Dask overhead per run (1 worker; sweep wall time - the tasks' own time, per run): "
          + ", ".join(f"{o * 1e3:.1f} ms = {100 * o / t:.1f} %" for o, t in overheads)
          + f" of the task time of a {args.stop_time:g}-s run (target <= 5 %)")
    print(f"  the same runs in this process, one after the other, FMUs extracted per run as 'cosim run' does: "
          f"{seq:.2f} s ({seq / args.runs * 1e3:.1f} ms per run)   all: " + ", ".join(f"{w:.2f}" for w in sequential))
    print("client peak memory (whole 'cosim sweep' process, LocalCluster scheduler included, 2 workers, 0.1-s runs):")
    for n in (int(x) for x in args.memory_runs.split(",")):
        rss, wall, runs = _client_memory(fmu_dir, n)
        print(f"  {runs:5d} runs: {rss:7.1f} MiB peak RSS  ({wall:.1f} s wall)")
    print(f"after: {_load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
