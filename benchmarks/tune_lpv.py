"""Rank LPV-H-infinity weight sets on a (reduced) design: gamma, synthesis time and the improvement over the
passive car on the four scenarios (nonlinear evaluation vehicle).

    .venv/bin/python benchmarks/tune_lpv.py '{"roll_rate_size": 0.02, "defl_size": 0.015}' --sched 0 [--save x.npz]

One weight set for all scenarios (the scenario name is never read by the controller).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

from controllers import lpv
from controllers.closed_loop import simulate_closed_loop
from controllers.passive import PassiveController
from cosim.study.metrics import compute_metrics, improvements
from plant.params import load_params
from plant.scenario import load_scenario
from plant.scenarios import SCENARIO_DIR

NAMES = ["turn-180", "ramp", "two-bumps", "sine-dwell"]
PASSIVE_CACHE = Path("/tmp/lpv_tune_passive.json")


def metrics(result, name, ctrl, p, stop):
    return compute_metrics(result, scenario=name, controller=ctrl, step_size_s=1e-3, stop_time_s=stop,
                           c_min=p.damper_c_min, c_max=p.damper_c_max, arb_force_limit=p.arb_force_max,
                           wall_time_s=1.0, partial=False)


def passive_metrics(p) -> dict:
    if PASSIVE_CACHE.is_file():
        return json.loads(PASSIVE_CACHE.read_text())
    out = {}
    for name in NAMES:
        sc = load_scenario(SCENARIO_DIR / f"{name}.toml")
        out[name] = metrics(simulate_closed_loop(PassiveController(p), sc, p, active_arb=False), name, "passive",
                            p, sc.duration_s)
    PASSIVE_CACHE.write_text(json.dumps(out, default=float))
    return out


def evaluate(art, p) -> dict:
    mp = passive_metrics(p)
    out = {}
    for name in NAMES:
        sc = load_scenario(SCENARIO_DIR / f"{name}.toml")
        r = simulate_closed_loop(lpv.LpvHinfController(art, p), sc, p, active_arb=True)
        mc = metrics(r, name, "lpv-hinf", p, sc.duration_s)
        imp = improvements(mp[name], mc)
        out[name] = {**{k: round(v, 1) for k, v in imp["rms"].items()},
                     **{"iso_" + k: round(v, 1) for k, v in imp["iso2631"].items()},
                     "viol": mc["constraint"]["violations"]}
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("weights", nargs="?", default="{}")
    ap.add_argument("--sched", default="0,1,2,3")
    ap.add_argument("--save")
    a = ap.parse_args()
    p = load_params()
    wt = dataclasses.replace(lpv.WEIGHTS, **json.loads(a.weights))
    sched = tuple(int(i) for i in a.sched.split(","))
    t = time.perf_counter()
    art = lpv.design(p, weights=wt, scheduled=sched)
    syn = time.perf_counter() - t
    if a.save:
        art.save(a.save)
    res = evaluate(art, p)
    print(json.dumps({"weights": a.weights, "sched": a.sched, "gamma": round(art.info["gamma"], 3),
                      "syn_s": round(syn, 1), "res": art.info["lmi_residuals"], "eval": res}))


if __name__ == "__main__":
    main()
