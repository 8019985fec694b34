"""Benchmark of the LPV-H-infinity design: synthesis time, gamma, residuals, verification grid, and the
improvement over the passive car on the four scenarios (nonlinear evaluation vehicle).

    .venv/bin/python benchmarks/lpv_synthesis.py [artifact.npz]
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from controllers import lpv
from controllers.artifact import load_artifact
from controllers.closed_loop import simulate_closed_loop
from controllers.passive import PassiveController
from cosim.study.metrics import compute_metrics, improvements
from plant.params import load_params
from plant.scenario import load_scenario
from plant.scenarios import SCENARIO_DIR


def metrics(result, name, ctrl, p, stop):
    return compute_metrics(result, scenario=name, controller=ctrl, step_size_s=1e-3, stop_time_s=stop,
                           c_min=p.damper_c_min, c_max=p.damper_c_max, arb_force_limit=p.arb_force_max,
                           wall_time_s=1.0, partial=False)


def main() -> None:
    p = load_params()
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("/tmp/lpv-hinf.npz")
    if path.is_file() and "--redesign" not in sys.argv:
        art = load_artifact(path)
    else:
        t = time.perf_counter()
        art = lpv.design(p)
        print(f"synthesis {time.perf_counter() - t:.1f} s")
        art.save(path)
    print(json.dumps(lpv.summary(art), indent=1))
    t = time.perf_counter()
    print("verification (5^p grid):", lpv.verify(art, p, 5 if "--full" in sys.argv else 3),
          f"{time.perf_counter() - t:.1f} s")
    for name in ["turn-180", "ramp", "two-bumps", "sine-dwell"]:
        sc = load_scenario(SCENARIO_DIR / f"{name}.toml")
        mp = metrics(simulate_closed_loop(PassiveController(p), sc, p, active_arb=False), name, "passive", p,
                     sc.duration_s)
        c = lpv.LpvHinfController(art, p)
        t = time.perf_counter()
        r = simulate_closed_loop(c, sc, p, active_arb=True)
        wall = time.perf_counter() - t
        mc = metrics(r, name, "lpv-hinf", p, sc.duration_s)
        imp = improvements(mp, mc)
        print(name, f"wall {wall:.1f} s", "violations", mc["constraint"]["violations"])
        print("  rms %:", {k: round(v, 1) for k, v in imp["rms"].items()})
        print("  iso %:", {k: round(v, 1) for k, v in imp["iso2631"].items()})


if __name__ == "__main__":
    main()
