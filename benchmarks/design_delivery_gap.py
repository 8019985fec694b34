"""What each linear MIMO design asks for against what the semi-active car delivers, on the training roads.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/design_delivery_gap.py [--scenarios ...]
        [--hinf-weights JSON] [--processes 2]

Per design and scenario, the ISO 2631-1 values (W_k vertical, W_e roll, W_e pitch) of

* **linear**: the design's own linear closed loop (``lqr.linear_closed_loop`` / ``hinf.linear_closed_loop``: the
  linear car (4.8), the actuator lags, the continuous law; every force deliverable, i.e. the dampers act as
  force actuators), driven by the road and the a_x / a_y of the car run;
* **car**: the nonlinear evaluation vehicle with the semi-active dampers and the run-time allocation (the same
  run as ``cosim run``, :func:`controllers.closed_loop.simulate_closed_loop`);

next to the passive car and the best of the four semi-active baselines (the tuning reference).  Where *linear*
is below the best baseline but *car* is not, the loss is the semi-active constraint (requests a damper cannot
deliver); where *linear* is itself at the passive level, the design does not ask the dampers for comfort at all.

For H-inf + CA a second table locates the closed-loop peaks of the generalized plant (``hinf.channel_norms``
per output, with the frequency and the disturbance of the peak): gamma and the heave channel's floor, the latter
against the tyre-hop frequencies sqrt(k_t / m_t) of the front and rear corners.  There the body acceleration
from the road is the same for every suspension force, the invariant point of Hedrick & Butsuen (1990,
"Invariant properties of automotive suspensions", Proc. IMechE 204): a W_k weight on heave acceleration sets a
floor to gamma that no controller can lower.

``--hinf-weights`` adds an H-inf + CA design with weight overrides (JSON, e.g. ``'{"heave_acc_scale": 0.05,
"damper_force_scale": 1000}'`` for a heave-dominated design) next to the shipped one.
"""
from __future__ import annotations

import argparse
import json
import sys
from multiprocessing import Pool
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import control  # noqa: E402
import numpy as np  # noqa: E402

from controllers import evaluation, hinf, lqr  # noqa: E402
from controllers.closed_loop import simulate_closed_loop  # noqa: E402
from controllers.registry import make_law  # noqa: E402
from plant.iso2631 import weighted_rms  # noqa: E402
from plant.params import load_params  # noqa: E402

ROADS = ("ramp", "two-bumps", "iso8608-a-100", "iso8608-b-80", "iso8608-c-60", "iso8608-d-40", "iso8608-e-20")
ISO = (("vertical_acc_wk_m_s2", "heave_acc", "Wk"), ("roll_acc_we_rad_s2", "roll_acc", "We"),
       ("pitch_acc_we_rad_s2", "pitch_acc", "We"))
MODULES = {"lqr-ca": lqr, "hinf-ca": hinf}


def _designs(hinf_weights: dict | None) -> list[tuple[str, str, dict | None]]:
    """(label, controller, weight overrides or None for the shipped design)."""
    out = [("lqr-ca", "lqr-ca", None), ("hinf-ca", "hinf-ca", None)]
    if hinf_weights:
        out.append(("hinf-ca " + json.dumps(hinf_weights, separators=(",", ":")), "hinf-ca", hinf_weights))
    return out


def _artifact(controller: str, weights: dict | None, p):
    module = MODULES[controller]
    return module.design(p) if weights is None else module.design_with(p, weights)


def linear_and_car(task: tuple) -> dict:
    """ISO values of one design (controller, artifact) on one scenario: its linear closed loop and the nonlinear
    semi-active car."""
    controller, art, scenario = task
    p = load_params()
    sc = evaluation.scenario_of(scenario)
    run = simulate_closed_loop(make_law(controller, p, art), sc, p)
    cl = MODULES[controller].linear_closed_loop(art, p)
    u = np.array([run[n] for n in cl.input_labels])
    y = control.forced_response(cl, T=run["time"], U=u).outputs
    fs = 1.0 / float(run["time"][1] - run["time"][0])
    o = cl.output_index
    return {"linear": {k: weighted_rms(y[o[sig]], fs, w) for k, sig, w in ISO},
            "car": {k: weighted_rms(run[sig], fs, w) for k, sig, w in ISO}}


def hinf_peaks(weights: dict | None, n_freq: int = 600) -> tuple[float, list[tuple[str, float, float, str]]]:
    """gamma and, per performance output, (name, peak gain, frequency [Hz], disturbance of the peak)."""
    from controllers.generalized_plant import MEASURED, generalized_plant

    p = load_params()
    w = hinf.WEIGHTS if weights is None else hinf.weights_with(weights)
    P = generalized_plant(p, w)
    nw = P.ninputs - len(hinf.CONTROL_INPUTS)
    K, gamma, _ = hinf.hinfsyn(P, len(MEASURED), len(hinf.CONTROL_INPUTS))
    CL = P.lft(K)
    f = np.logspace(-1, 2, n_freq)
    H = CL.frequency_response(2 * np.pi * f).magnitude  # outputs x inputs x frequencies
    rows = []
    for i, name in enumerate(w.perf_outputs()):
        j, k = np.unravel_index(np.argmax(H[i, :nw, :]), H[i, :nw, :].shape)
        gain = float(np.max(np.linalg.svd(CL[i, :](2j * np.pi * f[k]), compute_uv=False)))
        rows.append((name, gain, float(f[k]), P.input_labels[j]))
    return float(gamma), rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", default=list(ROADS))
    ap.add_argument("--hinf-weights", type=json.loads, default=None, help="H-inf weight overrides (JSON)")
    ap.add_argument("--processes", type=int, default=2)
    args = ap.parse_args()
    designs = _designs(args.hinf_weights)
    ref = evaluation.reference(list(evaluation.TRAINING_SCENARIOS), processes=args.processes)
    p = load_params()
    artifacts = [_artifact(c, w, p) for _, c, w in designs]  # each design once, run on every scenario
    tasks = [(c, art, s) for (_, c, _), art in zip(designs, artifacts) for s in args.scenarios]
    with Pool(args.processes) as pool:
        results = pool.map(linear_and_car, tasks)
    labels = [label for label, _, _ in designs for _ in args.scenarios]
    table = {(label, t[2]): r for label, t, r in zip(labels, tasks, results)}
    for key, _, _ in ISO:
        print(f"\n### {key}: design's linear loop (any force) / semi-active car, against passive and the best "
              "baseline\n")
        print("| scenario | passive | best baseline | " + " | ".join(f"{d[0]} linear | car" for d in designs) + " |")
        print("|---|---|---|" + "---|---|" * len(designs))
        for s in args.scenarios:
            passive = ref["passive"][s]["iso2631"][key] if s in ref["passive"] else float("nan")
            name, best = evaluation.best_baseline(ref, s, key) if s in ref["passive"] else ("-", float("nan"))
            cells = " | ".join(f"{table[(d[0], s)]['linear'][key]:.4f} | {table[(d[0], s)]['car'][key]:.4f}"
                               for d in designs)
            print(f"| {s} | {passive:.4f} | {name} {best:.4f} | {cells} |", flush=True)
    hop = [float(np.sqrt(p.k_t / m) / (2 * np.pi)) for m in (p.m_t_front, p.m_t_rear)]
    for label, controller, weights in designs:
        if controller != "hinf-ca":
            continue
        gamma, rows = hinf_peaks(weights)
        print(f"\n### {label}: closed-loop peaks of the generalized plant, gamma = {gamma:.2f} "
              f"(tyre-hop frequencies {hop[0]:.1f} / {hop[1]:.1f} Hz)\n")
        print("| output | peak gain | at [Hz] | from |")
        print("|---|---|---|---|")
        for name, gain, freq, src in rows:
            if "defl" in name or name.endswith(("_fr", "_rr", "_rear")):
                continue
            print(f"| {name} | {gain:.2f} | {freq:.2f} | {src} |")


if __name__ == "__main__":
    main()
