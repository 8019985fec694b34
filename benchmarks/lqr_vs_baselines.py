"""How far LQR + CA is from the best semi-active baseline on the ISO 2631 metrics, for trial weight sets.

    .venv/bin/python benchmarks/lqr_vs_baselines.py [--comparison out/comparison.json] [--trials default,sky,...]

Prints, per scenario, LQR value / best baseline value for W_k vertical, W_e roll and W_e pitch (below 1: the
LQR beats every baseline) and the roll RMS improvement over passive.  The baselines' values are read from a
``cosim compare`` run (``make report`` writes ``out/comparison.json``); the LQR runs in process
(controllers.closed_loop, identical to the FMU run).  One weight set is evaluated on every scenario, never tuned
per scenario.  Findings (2026-12-13) are in the issue-4 closing note: no set tried beats the baselines everywhere.
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from controllers import lqr  # noqa: E402
from controllers.catalogue import baselines  # noqa: E402
from controllers.closed_loop import simulate_closed_loop  # noqa: E402
from cosim.study.metrics import compute_metrics  # noqa: E402
from plant.params import load_params  # noqa: E402
from plant.scenarios import resolve_scenario  # noqa: E402

SCENARIOS = ["ramp", "two-bumps", "iso8608-a-100", "iso8608-c-60", "iso8608-e-20", "sine-dwell", "turn-180"]
KEYS = ["vertical_acc_wk_m_s2", "roll_acc_we_rad_s2", "pitch_acc_we_rad_s2"]
BASELINES = baselines()
D = math.pi / 180.0
_SKY = {"q1.pitch_acc": (3.0, 1.0), "q2.heave_rate": (5.0, 0.5), "q2.pitch_rate": (3.0, 5.0 * D)}
TRIALS = {
    "default": {},
    "pitch_acc3": {"q1.pitch_acc": (3.0, 1.0)},
    "sky": _SKY,
    "sky_rollrate10": {**_SKY, "q2.roll_rate": (10.0, 5.0 * D)},
    "sky_roll3": {**_SKY, "q2.roll": (3.0, 1.0 * D)},
    "sky_arb5": {**_SKY, "r.arb": (5.0, 3095.0)},
}


def weights(mods: dict) -> dict:
    w = copy.deepcopy(lqr.DEFAULT_WEIGHTS)
    for path, value in mods.items():
        group, key = path.split(".")
        w[group][key] = value
    return w


def evaluate(name: str, mods: dict, reference: dict, p) -> None:
    law = lqr.LqrCaController(lqr.design(p, weights=weights(mods)), p)
    ratios, lines = [], []
    for s in SCENARIOS:
        sc = resolve_scenario(s)
        m = compute_metrics(simulate_closed_loop(law, sc, p, active_arb=True), scenario=s, controller="lqr-ca",
                            step_size_s=1e-3, stop_time_s=sc.duration_s, c_min=p.damper_c_min,
                            c_max=p.damper_c_max, arb_force_limit=p.arb_force_max, wall_time_s=1.0, partial=False)
        runs = reference[s]["runs"]
        cells = []
        for k in KEYS:
            best = min(runs[b]["metrics"]["iso2631"][k] for b in BASELINES)
            if best < 1e-6:
                continue
            ratios.append(m["iso2631"][k] / best)
            cells.append(f"{k.split('_')[0]} {ratios[-1]:.2f}")
        roll = 100.0 * (1.0 - m["rms"]["roll_deg"] / runs["passive"]["metrics"]["rms"]["roll_deg"])
        lines.append(f"  {s:14s} " + "  ".join(cells) + f"  roll RMS {roll:.0f} % better than passive")
    print(f"{name}: worst ratio {max(ratios):.2f}, mean {np.mean(ratios):.2f}, "
          f"beats every baseline in {sum(r < 1 for r in ratios)}/{len(ratios)}")
    print("\n".join(lines), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--comparison", default="out/comparison.json", help="comparison.json of a cosim compare run")
    ap.add_argument("--trials", default=",".join(TRIALS), help="comma-separated trial names")
    args = ap.parse_args()
    reference = json.loads(Path(args.comparison).read_text())["scenarios"]
    p = load_params()
    for name in args.trials.split(","):
        evaluate(name, TRIALS[name], reference, p)


if __name__ == "__main__":
    main()
