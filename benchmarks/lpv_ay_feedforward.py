"""The shipped LPV-H-inf law with a static a_y feed-forward on its ARB requests, added at run time (issue 11).

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/lpv_ay_feedforward.py [--gains 0,0.25,0.5,1]
        [--scenarios turn-180,turn-180-steer,sine-dwell,ramp] [--processes 2]

LQR + CA wins the manoeuvres' W_e roll with its a_y feed-forward (0.74 x the best baseline in turn-180), LPV-H-inf
loses them at 2.5-3 x.  Each row adds k U_y a_y to the LPV law's ARB requests (``LpvHinfController(...,
ay_feedforward=k)``; U_y the LQR's steady-turn ARB force per m/s^2), the synthesised controller unchanged.  The
figures in benchmarks/results/lpv-variants-rate-limited.md are of the design shipped before, which had no
feed-forward of its own; the shipped design has k = 0.5 designed in (``LpvWeights.ay_feedforward``,
benchmarks/results/lpv-ay-feedforward.md), and a row's k adds to it.
Printed: W_k vertical / W_e roll / W_e pitch over the best of the four baselines (- where passive is not excited).
"""
from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from controllers import evaluation as ev  # noqa: E402


def _run(task: tuple[float, str]) -> tuple[float, str, dict]:
    from controllers.lpv import LpvHinfController
    from controllers.registry import shipped_design
    from plant.params import load_params

    gain, scenario = task
    params = load_params()
    law = LpvHinfController(shipped_design("lpv-hinf", params), params, ay_feedforward=gain)
    m = ev.run_metrics(law, ev.scenario_of(scenario), params, controller="lpv-hinf")
    return gain, scenario, m["iso2631"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gains", default="0,0.25,0.5,1")
    ap.add_argument("--scenarios", default="turn-180,turn-180-steer,sine-dwell,ramp")
    ap.add_argument("--processes", type=int, default=2)
    args = ap.parse_args()
    gains = [float(g) for g in args.gains.split(",")]
    scenarios = args.scenarios.split(",")
    ref = ev.reference(ev.TRAINING_SCENARIOS, cache_dir=ROOT / "build" / "comfort", processes=args.processes)
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.processes) as pool:
        rows = list(pool.map(_run, [(g, s) for g in gains for s in scenarios]))
    cells = {}
    for gain, scenario, iso in rows:
        parts = []
        for key in ev.ISO_KEYS:
            parts.append(f"{iso[key] / ev.best_baseline(ref, scenario, key)[1]:.3f}"
                         if ev.excited(ref, scenario, key) else "-")
        cells[gain, scenario] = " / ".join(parts)
    print("| a_y feed-forward k | " + " | ".join(scenarios) + " |")
    print("|---|" + "---|" * len(scenarios))
    for g in gains:
        print(f"| {g:g} | " + " | ".join(cells[g, s] for s in scenarios) + " |")
    print(f"\n(W_k vertical / W_e roll / W_e pitch over the best baseline; {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
