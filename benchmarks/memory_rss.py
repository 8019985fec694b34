"""Benchmark: peak resident memory (RSS) of long runs, each in a child process of its own.

For 30, 100 and 300 simulated seconds of two-bumps / lqr-ca on the native FMUs at 1 ms, the peak RSS of:

* ``cosim run``    -- the whole command: run, metrics, figures, report, result.csv;
* ``master+csv``   -- the master alone: ``simulate_system`` recording the 71 result columns, then ``write_csv``;
* ``streamed``     -- the master streaming to result.csv while it runs
  (``simulate_system(csv=..., keep_samples=False)``): one chunk of samples in memory whatever the duration;
* ``imports``      -- the floor: the same imports, no run;

and the size of the recorded samples themselves (rows x 72 columns x 8 bytes). The peak is the child's
``ru_maxrss`` (``os.wait4``).

    .venv/bin/python benchmarks/memory_rss.py [--durations 30 100 300] [--fmu-dir build/native] [--code DIR]

``--code DIR`` runs the children on another checkout of the project (e.g. ``git archive`` of an older commit
unpacked in DIR) to measure the memory before a change; ``streamed`` is skipped where the master lacks it.
Target (issue 14 item 5): a 300 s run below 600 MB, flat in the duration beyond what the samples take.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
COLUMNS = 1 + 71

MASTER = r"""
import sys
from pathlib import Path
from cosim.master.execution import simulate_system
from cosim.master.results import write_csv
from cosim.study.car import car_system
from cosim.study.experiment import RESULT_COLUMNS
from plant.scenarios import builtin_scenarios
stop, mode, fmu_dir, out = float(sys.argv[1]), sys.argv[2], sys.argv[3], Path(sys.argv[4])
system = car_system(fmu_dir, "lqr-ca", scenario_text=Path(builtin_scenarios()["two-bumps"]).read_text())
if mode == "imports":
    sys.exit(0)
if mode == "streamed":
    run = simulate_system(system, stop_time=stop, step_size=1e-3, record=RESULT_COLUMNS, names="flat", csv=out,
                          keep_samples=False)
else:
    run = simulate_system(system, stop_time=stop, step_size=1e-3, record=RESULT_COLUMNS, names="flat")
    write_csv(out, run.samples, partial=run.partial, error=run.error)
assert not run.partial, run.error
"""


def peak_mb(command: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Peak RSS [MB] and wall time [s] of one child process (run in the checkout it imports)."""
    started = time.perf_counter()
    proc = subprocess.Popen(command, cwd=env["PYTHONPATH"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode(errors="replace")
    proc.stderr.close()
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(command[:6])} ... exited with {proc.returncode}: {err.strip()[-500:]}")
    return usage.ru_maxrss / 1024, time.perf_counter() - started


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--durations", type=float, nargs="+", default=[30.0, 100.0, 300.0])
    parser.add_argument("--fmu-dir", default=str(REPO / "build" / "native"))
    parser.add_argument("--code", default=str(REPO), help="the project checkout the children import")
    parser.add_argument("--kinds", nargs="+", default=["imports", "cosim run", "master+csv", "streamed"])
    args = parser.parse_args()
    code = Path(args.code).resolve()
    env = {**os.environ, "PYTHONPATH": str(code)}
    fmu_dir = str(Path(args.fmu_dir).resolve())
    if not Path(fmu_dir, "Vehicle.fmu").is_file():
        subprocess.run([sys.executable, "-m", "cosim", "build", "--native", "--out", fmu_dir], cwd=REPO, check=True,
                       stdout=subprocess.DEVNULL)
    has_streaming = "keep_samples" in (code / "cosim" / "master" / "execution.py").read_text()
    work = Path(tempfile.mkdtemp(prefix="memory_rss_"))
    print(f"peak RSS [MB] (wall [s]) of two-bumps / lqr-ca, native FMUs, 1 ms, code {code}; "
          f"load {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"{'duration':>9} {'samples':>9}" + "".join(f" {k:>17}" for k in args.kinds))
    for stop in args.durations:
        rows = round(stop / 1e-3) + 1
        cells = []
        for kind in args.kinds:
            out = work / f"{kind.replace(' ', '_')}_{stop:g}"
            if kind == "cosim run":
                command = [sys.executable, "-m", "cosim", "run", "--native", "--fmu-dir", fmu_dir, "--scenario",
                           "two-bumps", "--controller", "lqr-ca", "--stop-time", f"{stop:g}", "--out", str(out)]
            elif kind == "streamed" and not has_streaming:
                cells.append(f"{'-':>17}")
                continue
            else:
                mode = {"imports": "imports", "master+csv": "whole", "streamed": "streamed"}[kind]
                command = [sys.executable, "-c", MASTER, f"{stop:g}", mode, fmu_dir, str(out) + ".csv"]
            mb, wall = peak_mb(command, env)
            cells.append(f" {mb:9.0f} ({wall:5.1f})")
        print(f"{stop:8g}s {rows * COLUMNS * 8 / 1e6:7.0f}MB" + "".join(cells), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
