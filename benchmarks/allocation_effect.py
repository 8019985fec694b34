"""Effect of the damper allocation on one LQR design: the thesis's CA1/CA2 against the semi-active QP allocation.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/allocation_effect.py [--weights thesis|tuned]
        [--scenarios ...] [--processes 2]

For one LQR gain (``thesis``: the thesis-structure weights ``controllers.lqr.THESIS_WEIGHTS``; ``tuned``: the
shipped default) it runs every allocation variant on the scenarios and prints, per variant,

* the damper request the allocation receives, F* = c^0 zdef' + g u_d: the share of samples where it is active
  (F* zdef' < 0, not deliverable by a semi-active damper), and the gap RMS(F* - c_cmd zdef') / RMS(F*) of what
  the commanded coefficients deliver at the measured zdef' (summed over the four corners);
* the ISO 2631 values over the best of the four baselines (W_k vertical / W_e roll / W_e pitch).

Variants: ``thesis`` (CA1 + CA2), ``qp`` (dampers in the R~ metric, ARB = LQR request, dampers make up the
ARB lag), ``qp-joint`` (dampers and ARBs in one R~-metric box QP), each with damper_boost 1 and 2.
"""
from __future__ import annotations

import argparse
import copy
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from controllers import evaluation as ev  # noqa: E402
from controllers import lqr
from controllers.tuning import ISO_KEYS  # noqa: E402
from plant.params import load_params  # noqa: E402

VARIANTS = [("thesis", 1.0), ("qp", 1.0), ("qp-joint", 1.0), ("thesis", 2.0), ("qp", 2.0), ("qp-joint", 2.0)]


class TracingLaw(lqr.LqrCaController):
    """The LQR law, recording the damper request F* it hands to the allocation and the commanded forces."""

    def reset(self) -> None:
        super().reset()
        self.trace: list[tuple[np.ndarray, np.ndarray]] = []

    def step(self, measurements):
        v = np.asarray(measurements, dtype=float)[14:18]
        cmd = super().step(measurements)
        request = self._c0 * v + self.gain_request
        self.trace.append((request * v, np.stack([request, np.asarray(cmd[:4]) * v])))
        return cmd


def job(task):
    weights, scenario = task
    p = load_params()
    law = TracingLaw(lqr.design(p, weights=weights), p)
    m = ev.run_metrics(law, ev.scenario_of(scenario), p, controller="lqr-ca")
    power = np.array([t[0] for t in law.trace])
    req = np.array([t[1][0] for t in law.trace])
    deliv = np.array([t[1][1] for t in law.trace])
    return {"iso": m["iso2631"], "active_share": float(np.mean(power < 0.0)),
            "gap": float(np.sqrt(np.mean((req - deliv) ** 2)) / max(1e-12, np.sqrt(np.mean(req ** 2)))),
            "hard": {"commands": m["extra"]["command_violations"],
                     "bump": m["extra"]["max_compression_m"] > m["extra"]["bump_gap_compression_m"]}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", default="thesis", choices=["thesis", "tuned"])
    ap.add_argument("--scenarios", default=",".join(ev.TRAINING_SCENARIOS))
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    scenarios = args.scenarios.split(",")
    base = copy.deepcopy(lqr.THESIS_WEIGHTS if args.weights == "thesis" else lqr.DEFAULT_WEIGHTS)
    ref = ev.reference(scenarios, processes=args.processes)
    tasks = []
    for alloc, boost in VARIANTS:
        w = copy.deepcopy(base)
        w["allocation"], w["damper_boost"] = alloc, boost
        tasks += [(w, s) for s in scenarios]
    if args.processes > 1:
        import multiprocessing as mp

        with mp.get_context("fork").Pool(min(2, args.processes)) as pool:
            results = pool.map(job, tasks, chunksize=1)
    else:
        results = [job(t) for t in tasks]
    out = {}
    print(f"LQR weights: {args.weights}; ratio to the best baseline W_k vertical / W_e roll / W_e pitch "
          f"(- where passive < 1e-3)\n")
    print("| allocation | boost | " + " | ".join(scenarios) + " | active share | gap / request | wins (vert+roll) |")
    print("|---|---|" + "---|" * (len(scenarios) + 3))
    k = 0
    for alloc, boost in VARIANTS:
        cells, act, gap, wins, n = [], [], [], 0, 0
        for s in scenarios:
            r = results[k]
            k += 1
            parts = []
            for key in ISO_KEYS:
                if ref["passive"][s]["iso2631"][key] < 1e-3:
                    parts.append("-")
                    continue
                ratio = r["iso"][key] / ev.best_baseline(ref, s, key)[1]
                parts.append(f"{ratio:.2f}")
                if key != ISO_KEYS[2]:
                    n += 1
                    wins += ratio <= 1.0
            cells.append("/".join(parts) + (" !" if r["hard"]["commands"] or r["hard"]["bump"] else ""))
            act.append(r["active_share"])
            gap.append(r["gap"])
            out.setdefault(f"{alloc} x{boost}", {})[s] = r
        print(f"| {alloc} | {boost:g} | " + " | ".join(cells) + f" | {100 * min(act):.0f}-{100 * max(act):.0f} % | "
              f"{100 * min(gap):.0f}-{100 * max(gap):.0f} % | {wins}/{n} |")
    print("\n(! = a command outside the limits or bump-stop contact)")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
