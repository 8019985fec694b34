"""Tune a MIMO controller's weight set for ISO comfort by closed-loop simulation (CMA-ES), issue 11.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/tune_comfort.py --controller lqr-ca [--budget 140]
        [--popsize 10] [--processes 2] [--state build/comfort/tune-lqr-ca.json] [--write]

Training: the ten built-in scenarios (thesis cases and ISO 8608 roads with their fixed seeds), one weight set for
all of them; the reference is the passive car and the four semi-active baselines on the same scenarios.  The state
file (optimiser state and every evaluated candidate) is written after each generation; rerunning the same command
resumes it.  ``--write`` stores the chosen weights and the tuning record (without the candidate list) in
``controllers/tuned/<controller>.json`` - the design module's default weight set from then on - and the
convergence figure in ``benchmarks/results/tune-<controller>.png``.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from controllers import comfort, evaluation, tuning  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="lqr-ca", choices=sorted(comfort.PROBLEMS))
    ap.add_argument("--budget", type=int, default=140)
    ap.add_argument("--popsize", type=int, default=10)
    ap.add_argument("--sigma0", type=float, default=0.25)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("--state", default=None, help="state file (default build/comfort/tune-<controller>.json)")
    ap.add_argument("--write", action="store_true", help="write controllers/tuned/<controller>.json and the figure")
    args = ap.parse_args()
    scenarios = list(evaluation.TRAINING_SCENARIOS)
    t0 = time.perf_counter()
    ref = evaluation.reference(scenarios, processes=args.processes)
    print(f"reference (passive + 4 baselines): {time.perf_counter() - t0:.0f} s", flush=True)
    prob = comfort.problem(args.controller, ref, scenarios)
    state = Path(args.state or ROOT / "build" / "comfort" / f"tune-{args.controller}.json")
    record = tuning.tune(prob, evaluate=lambda specs: evaluation.evaluate_batch(specs, args.processes),
                         budget=args.budget, popsize=args.popsize, sigma0=args.sigma0, seed=args.seed,
                         state_file=state, log=lambda s: print(s, flush=True))
    best = record["best"]
    print(json.dumps({"score": best["score"], "x": best["x"], "weights": best["weights"],
                      "breakdown": {k: v for k, v in best["breakdown"].items() if k != "ratios"}}, indent=1))
    print(f"tuning wall time {record['wall_time_s'] / 60:.1f} min over {record['evaluations']} evaluations")
    if args.write:
        out = ROOT / "controllers" / "tuned" / f"{args.controller}.json"
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(tuning.summary(record), indent=1, default=float) + "\n")
        fig = tuning.plot_convergence(record, ROOT / "benchmarks" / "results" / f"tune-{args.controller}.png")
        print(f"wrote {out.relative_to(ROOT)} and {fig.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
