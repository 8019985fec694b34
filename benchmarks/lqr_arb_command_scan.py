"""What the ARB command-rate weight alone does to the tuned LQR + CA: the shipped weights on the arb-command model.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/lqr_arb_command_scan.py [--alpha 0,0.003,0.01,0.03,0.1,0.3]
        [--processes 2]

Each alpha is a full candidate (design, +-20 % robust-stability grid, the ten training scenarios) with the
shipped weight set (``controllers/tuned/lqr-ca.json``) and ``model = "arb-command"``, ``q1.arb_rate = (alpha,
20 kN/s)``; alpha 0 is the shipped thesis-model design.  Printed per alpha: the tuning objective
(:func:`controllers.tuning.objective`), W_k + W_e roll pairs at or below the best baseline, the worst ratio and
pitch ratio, and every (scenario, metric) ratio above 1.  A second table runs the first 6 s of two-bumps (its
left bump) on the nonlinear car and through the design's linear closed loop (:func:`controllers.lqr.
linear_closed_loop`: actuator lags, dampers ideal, i.e. able to deliver any force) with the same road, and prints
roll RMS and the peak ARB commands of both: where the two part, the design leans on damper forces the semi-active
dampers cannot deliver.
"""
from __future__ import annotations

import argparse
import copy
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import control  # noqa: E402
import numpy as np  # noqa: E402

from controllers import evaluation, lqr  # noqa: E402
from controllers.closed_loop import simulate_closed_loop  # noqa: E402
from controllers.tuning import TUNED_DIR, objective  # noqa: E402
from plant.params import load_params  # noqa: E402

SHORT = {"vertical_acc_wk_m_s2": "W_k", "roll_acc_we_rad_s2": "W_e roll", "pitch_acc_we_rad_s2": "W_e pitch"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--alpha", default="0,0.003,0.01,0.03,0.1,0.3")
    ap.add_argument("--processes", type=int, default=2)
    args = ap.parse_args()
    alphas = [float(a) for a in args.alpha.split(",")]
    scenarios = list(evaluation.TRAINING_SCENARIOS)
    ref = evaluation.reference(scenarios, processes=args.processes)
    shipped = json.loads((TUNED_DIR / "lqr-ca.json").read_text())["best"]["weights"]
    specs = []
    for a in alphas:
        w = copy.deepcopy(shipped)
        if a > 0:
            w["model"] = "arb-command"
            w["q1"]["arb_rate"] = [a, 2.0e4]
        specs.append({"controller": "lqr-ca", "weights": w, "scenarios": scenarios, "params": {}, "grid": True})
    results = evaluation.evaluate_batch(specs, processes=args.processes)
    print("| alpha (Q1 ARB command rate / 20 kN/s) | objective | wins (W_k + W_e roll) | worst | worst pitch | "
          "ratios above 1 |")
    print("|---|---|---|---|---|---|")
    for a, r in zip(alphas, results):
        score, b = objective(r, ref, scenarios)
        above = ", ".join(f"{k.split('|')[0]} {SHORT[k.split('|')[1]]} {v:.3f}"
                          for k, v in b.get("ratios", {}).items() if v > 1.0)
        label = "0 (thesis model, shipped)" if a == 0 else f"{a:g}"
        hard = f" (hard: {', '.join(b['hard'])})" if b.get("hard") else ""
        print(f"| {label} | {score:.3f} | {b.get('wins')}/{b.get('pairs')} | {b.get('worst_ratio', float('nan')):.3f} "
              f"| {b.get('worst_pitch_ratio', float('nan')):.3f} | {above or 'none'}{hard} |", flush=True)


    print()
    print("| alpha | two-bumps 0-6 s: roll RMS, nonlinear car [deg] | linear loop, ideal dampers [deg] | "
          "peak ARB command front / rear, nonlinear [N] | linear [N] |")
    print("|---|---|---|---|---|")
    p = load_params()
    for a, spec in zip(alphas, specs):
        art = lqr.design(p, weights=spec["weights"])
        run = simulate_closed_loop(lqr.LqrCaController(art, p), evaluation.scenario_of("two-bumps"), p,
                                   stop_time=6.0)
        cl = lqr.linear_closed_loop(art, p)
        road = np.array([run[n] if n in run.dtype.names else np.zeros(len(run)) for n in cl.input_labels])
        y = control.forced_response(cl, T=run["time"], U=road).outputs
        o = cl.output_index

        def rms_deg(x):
            return float(np.degrees(np.sqrt(np.mean(np.square(x)))))

        print(f"| {a:g} | {rms_deg(run['roll']):.2f} | {rms_deg(y[o['roll']]):.2f} | "
              f"{np.abs(run['arb_cmd_front']).max():.0f} / {np.abs(run['arb_cmd_rear']).max():.0f} | "
              f"{np.abs(y[o['u_arb_front']]).max():.0f} / {np.abs(y[o['u_arb_rear']]).max():.0f} |", flush=True)


if __name__ == "__main__":
    main()
