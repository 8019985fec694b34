"""Tune / evaluate the semi-active baselines (controllers.baselines) on the four scenarios against the passive car.

    .venv/bin/python benchmarks/tune_baselines.py                 # table with DEFAULT_GAINS
    .venv/bin/python benchmarks/tune_baselines.py --grid           # the one-off gain search (all scenarios at once)

The score of a gain set is the mean over the four scenarios and the four baselines of the relative roll, roll
rate, W_k vertical and W_e roll values (controlled / passive); one gain set for every scenario.
"""
from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from controllers import baselines  # noqa: E402
from controllers.closed_loop import simulate_closed_loop  # noqa: E402
from controllers.passive import PassiveController  # noqa: E402
from cosim.study.metrics import compute_metrics  # noqa: E402
from plant.params import load_params  # noqa: E402
from plant.scenario import load_scenario  # noqa: E402
from plant.scenarios import SCENARIO_DIR  # noqa: E402

SCENARIOS = ["turn-180", "ramp", "two-bumps", "sine-dwell"]
KEYS = [("rms", "roll_deg"), ("rms", "roll_rate_deg_s"), ("iso2631", "vertical_acc_wk_m_s2"),
        ("iso2631", "roll_acc_we_rad_s2")]
LAWS = {"skyhook": {}, "skyhook-onoff": {"on_off": True}, "groundhook": {}, "add": {}, "sh-add": {}}


def metrics(result, scen, name, p):
    return compute_metrics(result, scenario=scen.name, controller=name, step_size_s=1e-3,
                           stop_time_s=scen.duration_s, c_min=p.damper_c_min, c_max=p.damper_c_max,
                           arb_force_limit=p.arb_force_max, wall_time_s=1.0, partial=False)


def values(m):
    return [m[a][b] for a, b in KEYS]


def passive(p):
    out = {}
    for s in SCENARIOS:
        scen = load_scenario(SCENARIO_DIR / f"{s}.toml")
        out[s] = values(metrics(simulate_closed_loop(PassiveController(p), scen, p, active_arb=False), scen,
                                "passive", p))
    return out


def run(law, gains, p, scenarios=SCENARIOS):
    name = "skyhook" if law.startswith("skyhook") else law
    out = {}
    for s in scenarios:
        scen = load_scenario(SCENARIO_DIR / f"{s}.toml")
        ctrl = baselines.make_baseline(name, p, gains=gains, **LAWS[law])
        m = metrics(simulate_closed_loop(ctrl, scen, p, active_arb=True), scen, law, p)
        out[s] = values(m) + [m["constraint"]["violations"]]
    return out


def table(gains, p, ref):
    print("| law | scenario | roll deg | roll rate deg/s | W_k vert m/s2 | W_e roll rad/s2 | violations |")
    print("|---|---|---|---|---|---|---|")
    for s in SCENARIOS:
        print(f"| passive | {s} | " + " | ".join(f"{v:.4g}" for v in ref[s]) + " | 0 |")
    for law in LAWS:
        res = run(law, gains, p)
        for s in SCENARIOS:
            v = res[s]
            cells = [f"{x:.4g} ({100 * (1 - x / r):+.1f} %)" if r > 1e-9 else f"{x:.2g} (passive ~0)"
                     for x, r in zip(v[:4], ref[s])]
            print(f"| {law} | {s} | " + " | ".join(cells) + f" | {v[4]} |")


def score(gains, p, ref, laws=("skyhook", "sh-add")):
    rel = []
    for law in laws:
        res = run(law, gains, p)
        rel += [x / r for s in SCENARIOS for x, r in zip(res[s][:4], ref[s]) if r > 1e-9]  # W_k ~ 0 on flat road
    return float(np.mean(rel)), float(np.max(rel))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--grid", action="store_true")
    ap.add_argument("--kf", type=float, nargs="+", default=[1.0, 2.0, 3.0], help="k_theta / passive bars")
    ap.add_argument("--kd", type=float, nargs="+", default=[2000.0, 4000.0, 8000.0], help="k_theta_dot [N s/rad]")
    ap.add_argument("--ff", type=float, nargs="+", default=[0.5, 1.0], help="a_y feed-forward fraction")
    ap.add_argument("--csky", type=float, nargs="+", default=[2000.0, 4000.0], help="c_sky [N s/m]")
    args = ap.parse_args()
    p = load_params()
    ref = passive(p)
    if args.grid:
        rows = []
        for kf, kd, ff, cs in itertools.product(args.kf, args.kd, args.ff, args.csky):
            g = baselines.with_gains(arb_stiffness_factor=kf, arb_roll_rate_gain=kd, arb_feedforward=ff, c_sky=cs)
            mean, worst = score(g, p, ref)
            rows.append((mean, worst, kf, kd, ff, cs))
            print(f"k_theta x{kf:.1f} k_theta_dot {kd:6.0f} ff {ff:.1f} c_sky {cs:5.0f}: mean rel {mean:.3f} "
                  f"worst {worst:.3f}", flush=True)
        print(json.dumps(sorted(rows)[:5]))
        return
    table(baselines.DEFAULT_GAINS, p, ref)


if __name__ == "__main__":
    main()
