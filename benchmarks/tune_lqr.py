"""Print the LQR + CA design's metrics on the four scenarios against the passive car.

    .venv/bin/python benchmarks/tune_lqr.py [--model thesis|actuator] [--no-actuators]

``--no-actuators`` evaluates on a vehicle with (nearly) ideal actuators (damper and ARB bandwidth 200 Hz, no rate
limit), the thesis's "without actuator dynamics" case.  Also prints the linear closed-loop analysis (max real
part of the poles without and with the actuator lags).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from controllers import lqr  # noqa: E402
from controllers.closed_loop import simulate_closed_loop  # noqa: E402
from controllers.passive import PassiveController  # noqa: E402
from cosim.study.metrics import compute_metrics, improvements  # noqa: E402
from plant.params import load_params  # noqa: E402
from plant.scenario import load_scenario  # noqa: E402
from plant.scenarios import SCENARIO_DIR  # noqa: E402

SCENARIOS = ["turn-180", "ramp", "two-bumps", "sine-dwell"]
KEYS = [("rms", "roll_deg"), ("rms", "roll_rate_deg_s"), ("rms", "pitch_deg"), ("rms", "pitch_rate_deg_s"),
        ("iso2631", "vertical_acc_wk_m_s2"), ("iso2631", "roll_acc_we_rad_s2")]


def metrics(result, scen, name, p):
    return compute_metrics(result, scenario=scen.name, controller=name, step_size_s=1e-3,
                           stop_time_s=scen.duration_s, c_min=p.damper_c_min, c_max=p.damper_c_max,
                           arb_force_limit=p.arb_force_max, wall_time_s=1.0, partial=False)


def passive_metrics(p, cache=Path("/tmp/lqr_passive_metrics.json")):
    if cache.is_file():
        return json.loads(cache.read_text())
    out = {}
    for s in SCENARIOS:
        scen = load_scenario(SCENARIO_DIR / f"{s}.toml")
        res = simulate_closed_loop(PassiveController(p), scen, p, active_arb=False)
        out[s] = metrics(res, scen, "passive", p)
    cache.write_text(json.dumps(out))
    return out


def evaluate(weights=None, *, ideal_actuators=False, scenarios=SCENARIOS, verbose=True):
    p = load_params()
    pv = p
    if ideal_actuators:
        pv = load_params(overrides={"damper_bandwidth_hz": 200.0, "arb_bandwidth_hz": 200.0,
                                    "arb_force_rate_max": 1e9})
    art = lqr.design(p, weights=weights)
    ref = passive_metrics(p)
    rows = {}
    for s in scenarios:
        scen = load_scenario(SCENARIO_DIR / f"{s}.toml")
        ctrl = lqr.LqrCaController(art, pv)
        t0 = time.perf_counter()
        res = simulate_closed_loop(ctrl, scen, pv, active_arb=True)
        m = metrics(res, scen, "lqr-ca", pv)
        imp = improvements(ref[s], m)
        rows[s] = (m, imp, float(np.max(np.abs(res["arb_f_front"]))), time.perf_counter() - t0)
        if verbose:
            vals = [m[a][b] for a, b in KEYS]
            pas = [ref[s][a][b] for a, b in KEYS]
            ims = [imp[a][b] if isinstance(imp.get(a), dict) and b in imp[a] else float("nan") for a, b in KEYS]
            print(f"{s:11s} " + " ".join(f"{v:8.4f}({pv_:7.4f},{i:+6.1f}%)" for v, pv_, i in zip(vals, pas, ims))
                  + f" viol={m['constraint']['violations']}")
    return art, rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", default=None)
    ap.add_argument("--no-actuators", action="store_true")
    ap.add_argument("--weights", default=None, help="JSON overrides of DEFAULT_WEIGHTS")
    a = ap.parse_args()
    w = json.loads(a.weights) if a.weights else {}
    if a.model:
        w["model"] = a.model
    print("columns: roll deg, roll rate deg/s, pitch deg, pitch rate deg/s, W_k vert m/s2, W_e roll rad/s2 "
          "as value(passive, improvement)")
    art, _ = evaluate(w, ideal_actuators=a.no_actuators)
    p = load_params()
    s = lqr.summary(art)
    ideal = float(np.max(np.linalg.eigvals(lqr.ideal_closed_loop(art, p)).real))
    print(f"model={s['design_model']} synthesis {s['synthesis_time_s']:.3f} s, |K|={s['gain_norm']:.3g}, "
          f"max Re pole: design {s['max_real_pole_design']:.3f}, car without lags {ideal:.3f}, "
          f"with lags {s['max_real_pole_with_actuators']:.3f}")


if __name__ == "__main__":
    main()
