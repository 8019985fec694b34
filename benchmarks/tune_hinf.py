"""Evaluate the H-inf + CA weight set on the nonlinear vehicle over the four thesis scenarios (prints a table).

    .venv/bin/python benchmarks/tune_hinf.py [--ca2] [--set field=value ...]

``--set roll.low_gain=1e-3`` overrides a weight (dotted for the FirstOrderSpec fields).  Prints gamma, synthesis
time and, per scenario, RMS improvements vs the passive car and the ISO 2631 values (passive / H-inf+CA).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from controllers.closed_loop import simulate_closed_loop  # noqa: E402
from controllers.generalized_plant import HinfWeights  # noqa: E402
from controllers.hinf import WEIGHTS, HinfCaController, design  # noqa: E402
from controllers.passive import PassiveController  # noqa: E402
from cosim.study.metrics import compute_metrics, improvements  # noqa: E402
from plant.params import load_params  # noqa: E402
from plant.scenario import load_scenario  # noqa: E402
from plant.scenarios import SCENARIO_DIR  # noqa: E402

SCENARIOS = ["turn-180", "ramp", "two-bumps", "sine-dwell"]
ROOT = Path(__file__).resolve().parents[1]


def metrics(result, name, p, duration):
    return compute_metrics(result, scenario=name, controller="x", step_size_s=1e-3, stop_time_s=duration,
                           c_min=p.damper_c_min, c_max=p.damper_c_max, arb_force_limit=p.arb_force_max,
                           wall_time_s=1.0, partial=False)


def with_overrides(w: HinfWeights, sets: list[str]) -> HinfWeights:
    for s in sets:
        key, val = s.split("=")
        if "." in key:
            a, b = key.split(".")
            w = replace(w, **{a: replace(getattr(w, a), **{b: float(val)})})
        else:
            w = replace(w, **{key: float(val)})
    return w


def evaluate(w: HinfWeights, reallocate: bool, p=None, passive_cache=None, anti_windup: bool = True) -> dict:
    p = p or load_params()
    art = design(p, weights=w)
    out = {"gamma": art.info["gamma"], "synthesis_time_s": art.info["synthesis_time_s"], "scenarios": {}}
    for name in SCENARIOS:
        sc = load_scenario(SCENARIO_DIR / f"{name}.toml")
        if passive_cache is not None and name in passive_cache:
            mp = passive_cache[name]
        else:
            mp = metrics(simulate_closed_loop(PassiveController(p), sc, p, active_arb=False), name, p, sc.duration_s)
            if passive_cache is not None:
                passive_cache[name] = mp
        ctrl = HinfCaController(art, p, reallocate=reallocate, anti_windup=anti_windup)
        mc = metrics(simulate_closed_loop(ctrl, sc, p, active_arb=True), name, p, sc.duration_s)
        out["scenarios"][name] = {"passive": mp, "hinf": mc, "improvement": improvements(mp, mc)}
    return out


def print_table(res: dict) -> None:
    print(f"gamma = {res['gamma']:.4g}, synthesis {res['synthesis_time_s']:.2f} s")
    print(f"{'scenario':11s} {'roll%':>7s} {'rate%':>7s} {'pitch%':>7s} {'prate%':>7s} | "
          f"{'Wk pas':>8s} {'Wk hinf':>8s} | {'We pas':>8s} {'We hinf':>8s} | viol")
    for name, r in res["scenarios"].items():
        imp = r["improvement"]["rms"]
        ip, ic = r["passive"]["iso2631"], r["hinf"]["iso2631"]
        print(f"{name:11s} {imp['roll_deg']:7.2f} {imp['roll_rate_deg_s']:7.2f} {imp['pitch_deg']:7.2f} "
              f"{imp['pitch_rate_deg_s']:7.2f} | {ip['vertical_acc_wk_m_s2']:8.4f} {ic['vertical_acc_wk_m_s2']:8.4f} | "
              f"{ip['roll_acc_we_rad_s2']:8.4f} {ic['roll_acc_we_rad_s2']:8.4f} | "
              f"{r['hinf']['constraint']['violations']}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ca2", action="store_true", help="CA1 + CA2 (reallocate) instead of CA1 + saturation")
    ap.add_argument("--no-aw", action="store_true", help="without the ARB anti-windup")
    ap.add_argument("--set", nargs="*", default=[])
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    w = with_overrides(WEIGHTS, args.set)
    cache_file = Path("/tmp/hinf_passive_metrics.json")
    cache = json.loads(cache_file.read_text()) if cache_file.is_file() else {}
    t = time.time()
    res = evaluate(w, args.ca2, passive_cache=cache, anti_windup=not args.no_aw)
    cache_file.write_text(json.dumps(cache))
    print_table(res)
    print(f"(wall {time.time() - t:.1f} s)")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1, default=float))


if __name__ == "__main__":
    main()
