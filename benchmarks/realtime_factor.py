"""Benchmark: real-time factor of road + vehicle + passive controller through the master at 1 ms.

Prints the real-time factor of the 10 s two-bumps run and the wall time per master step split into the
time inside FMU calls (per component) and the master's own overhead.  Targets (issue 2): >= 20x real time,
master overhead under a third of the total.

    python benchmarks/realtime_factor.py [--fmu-dir build/fmus] [--repeat 3] [--scenario two-bumps]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from cosim.master.execution import simulate_system  # noqa: E402
from cosim.study.car import car_system  # noqa: E402
from cosim.study.experiment import RESULT_COLUMNS  # noqa: E402
from cosim.study.spec import load_scenario_source  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu-dir", default=str(REPO / "build" / "fmus"))
    parser.add_argument("--scenario", default="two-bumps")
    parser.add_argument("--controller", default="passive")
    parser.add_argument("--step-size", type=float, default=1e-3)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    fmu_dir = Path(args.fmu_dir)
    if not (fmu_dir / "Vehicle.fmu").exists():
        import subprocess
        subprocess.run([sys.executable, "-m", "fmus.build", "--out", str(fmu_dir)], check=True, cwd=REPO,
                       stdout=subprocess.DEVNULL)
    source = load_scenario_source(args.scenario)
    rows = []
    for _ in range(args.repeat):
        system = car_system(fmu_dir, args.controller, scenario_text=source.text)
        started = time.perf_counter()
        run = simulate_system(system, stop_time=source.scenario.duration_s, step_size=args.step_size,
                              record=RESULT_COLUMNS, names="flat")
        wall = time.perf_counter() - started
        assert not run.partial, run.error
        rows.append((wall, run.timing))
    best_wall, timing = min(rows, key=lambda r: r[0])
    steps = timing.steps
    print(f"scenario {args.scenario}, controller {args.controller}, step {args.step_size * 1e3:g} ms, "
          f"{source.scenario.duration_s:g} s simulated, best of {args.repeat}")
    print(f"real-time factor (whole run, incl. loading)  : {source.scenario.duration_s / best_wall:7.1f} x"
          f"   (median {source.scenario.duration_s / statistics.median(r[0] for r in rows):.1f} x)")
    print(f"real-time factor (step loop only)            : {source.scenario.duration_s / timing.loop_s:7.1f} x")
    print(f"initialisation (load, instantiate, init)     : {timing.init_s * 1e3:7.1f} ms")
    print(f"wall time per master step                    : {timing.loop_s / steps * 1e6:7.1f} us")
    for name, seconds in timing.per_component_fmu_s.items():
        print(f"  inside FMU '{name}' calls{'':<{18 - len(name)}}: {seconds / steps * 1e6:7.1f} us")
    print(f"  master overhead (transfers, recording)     : {timing.master_per_step_us:7.1f} us"
          f"  = {100 * timing.master_fraction:.0f} % of the loop")
    print(f"targets: >= 20x real time -> {'met' if source.scenario.duration_s / best_wall >= 20 else 'NOT met'}; "
          f"master overhead < 1/3 -> {'met' if timing.master_fraction < 1 / 3 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
