"""Which actuator path loses the comfort: a MIMO law's damper commands or its ARB commands (issue 11)?

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/actuator_path_swap.py [--controllers lqr-ca,hinf-ca]
        [--baseline sh-add] [--scenarios iso8608-b-80,...] [--record TUNING_JSON] [--processes 2]

Each MIMO law and one semi-active baseline run on the nominal car. They also run crossed over:

* the MIMO law's four damper commands with the baseline's two ARB commands;
* the baseline's damper commands with the MIMO law's ARB commands.

Both laws of a crossed pair see the same measurements every step, and only the commands chosen are sent.  Printed:
W_k vertical, W_e roll and W_e pitch over the best of the four baselines, per scenario.

Caveat: a MIMO law's internal actuator copies (the ISO filter inputs and the QP allocation's correction for ARB
force not yet delivered) integrate the law's own commands, not the ones sent.  So in the crossed runs the MIMO law
is a little off its design, and more so where its dampers run with the baseline's ARBs.  The baseline laws have no
such model: their half of a crossing is exact.

``--record`` adds the LQR + CA design of a tuning record's chosen weights (e.g. a search not shipped).

A second table splits the damper forces of LQR + CA and the baseline on each ISO road: each axle's left-right mean
(heave and pitch) and half difference (roll and warp), the two axles' parts added, RMS over the run.  Given for the
LQR's damper request (the deviation from c^0 zdef' its allocation is handed: g u_d, and the dampers' share of the
ARB force not yet delivered, controllers.lqr) and for the deviation each law delivers, (c - c^0) zdef'.
"""
from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from controllers import evaluation as ev  # noqa: E402
from controllers.baselines import make_baseline  # noqa: E402
from controllers.tuning import ISO_KEYS  # noqa: E402
from plant.params import load_params  # noqa: E402

DEFAULT_SCENARIOS = ("iso8608-a-100", "iso8608-b-80", "iso8608-c-60", "iso8608-d-40", "iso8608-e-20", "ramp",
                     "two-bumps")


class CrossedLaw:
    """Dampers from one law, ARBs from another; both step on every measurement."""

    def __init__(self, damper_law, arb_law) -> None:
        self.damper_law, self.arb_law = damper_law, arb_law

    def reset(self) -> None:
        self.damper_law.reset()
        self.arb_law.reset()

    def step(self, measurements):
        dampers = np.asarray(self.damper_law.step(measurements), float)
        arbs = np.asarray(self.arb_law.step(measurements), float)
        return list(dampers[:4]) + list(arbs[4:6])


#: each axle's left-right mean and half difference of [fl, fr, rl, rr], summed over the two axles
AXLE_PARTS = 0.5 * np.array([[1.0, 1.0, 1.0, 1.0], [1.0, -1.0, 1.0, -1.0]])


class ForceSplit:
    """A law, recording the mean and half-difference parts of its damper request (LQR + CA) and of the force
    deviation it delivers."""

    def __init__(self, law, c_nominal: float) -> None:
        self.law, self.c_nominal = law, c_nominal
        self.gain: list[np.ndarray] = []
        self.requested: list[np.ndarray] = []
        self.delivered: list[np.ndarray] = []

    def reset(self) -> None:
        self.law.reset()
        self.gain, self.requested, self.delivered = [], [], []

    def step(self, measurements):
        v = np.asarray(measurements, dtype=float)[14:18]
        cmd = self.law.step(measurements)
        if hasattr(self.law, "damper_request"):  # LqrCaController: what its step handed the allocation
            self.gain.append(AXLE_PARTS @ self.law.gain_request)
            self.requested.append(AXLE_PARTS @ self.law.damper_request)
        self.delivered.append(AXLE_PARTS @ ((np.asarray(cmd[:4]) - self.c_nominal) * v))
        return cmd


def _split(task: tuple) -> tuple:
    name, weights, scenario = task
    p = load_params()
    law = ForceSplit(_law(name, weights, p), p.c_nominal)
    ev.run_metrics(law, ev.scenario_of(scenario), p, controller=name)
    rms = lambda rows: np.sqrt(np.mean(np.square(rows), axis=0)).tolist() if rows else None  # noqa: E731
    return name, scenario, (rms(law.gain), rms(law.requested), rms(law.delivered))


def _law(name: str, weights: dict | None, params):
    if name in ev.DESIGNED_NAMES:
        artifact, _ = ev.design_candidate(name, weights, params)
        return ev.make_law(name, artifact, params)
    return make_baseline(name, params)


def _run(task: tuple) -> tuple:
    label, dampers, arbs, scenario = task
    p = load_params()
    damper_law = _law(dampers[0], dampers[1], p)
    law = damper_law if arbs is None else CrossedLaw(damper_law, _law(arbs[0], arbs[1], p))
    m = ev.run_metrics(law, ev.scenario_of(scenario), p, controller=label)
    return label, scenario, {k: m["iso2631"][k] for k in ISO_KEYS}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", default="lqr-ca,hinf-ca")
    ap.add_argument("--baseline", default="sh-add")
    ap.add_argument("--scenarios", default=",".join(DEFAULT_SCENARIOS))
    ap.add_argument("--record", default=None, metavar="TUNING_JSON",
                    help="also the lqr-ca design of this tuning record's chosen weights")
    ap.add_argument("--processes", type=int, default=2)
    args = ap.parse_args()
    scenarios = [s for s in args.scenarios.split(",") if s]
    base = (args.baseline, None)
    mimo = [(c, (c, None)) for c in args.controllers.split(",") if c]
    if args.record:
        rec = json.loads(Path(args.record).read_text(encoding="utf-8"))
        mimo.append((f"{rec['controller']} ({Path(args.record).stem})", (rec["controller"], rec["best"]["weights"])))
    rows = [(args.baseline, base, None)]
    for label, law in mimo:
        rows += [(label, law, None), (f"{label} dampers + {args.baseline} ARBs", law, base),
                 (f"{args.baseline} dampers + {label} ARBs", base, law)]
    tasks = [(label, d, a, s) for label, d, a in rows for s in scenarios]
    ref = ev.reference(scenarios)
    with ProcessPoolExecutor(max_workers=max(1, args.processes), initializer=ev._single_thread_blas) as pool:
        results = {(label, s): iso for label, s, iso in pool.map(_run, tasks)}
        roads = [s for s in scenarios if s.startswith("iso8608")]
        splits = list(pool.map(_split, [(n, None, s) for n in ("lqr-ca", args.baseline) for s in roads]))
    short = {"vertical_acc_wk_m_s2": "W_k", "roll_acc_we_rad_s2": "W_e roll", "pitch_acc_we_rad_s2": "W_e pitch"}
    print(f"Ratios to the best of the four baselines per (scenario, metric); {', '.join(short.values())} in each "
          f"cell.\n")
    print("| law | " + " | ".join(scenarios) + " |")
    print("|---|" + "---|" * len(scenarios))
    for label, _, _ in rows:
        cells = []
        for s in scenarios:
            cells.append(" / ".join(f"{results[(label, s)][k] / ev.best_baseline(ref, s, k)[1]:.3f}" for k in short))
        print(f"| {label} | " + " | ".join(cells) + " |")
    print("\nDamper forces split per axle into the left-right mean (heave, pitch) and half difference (roll, warp), "
          "the two axles added, RMS [N], mean / half difference:\n")
    print("| law | force | " + " | ".join(roads) + " |")
    print("|---|---|" + "---|" * len(roads))
    by = {(n, s): parts for n, s, parts in splits}
    for name in ("lqr-ca", args.baseline):
        for what, i in (("request: the gain's part g u_d", 0), ("request: with the ARB-lag share", 1),
                        ("delivered (c - c^0) zdef'", 2)):
            if by[(name, roads[0])][i] is None:
                continue
            print(f"| {name} | {what} | " + " | ".join("{:.0f} / {:.0f}".format(*by[(name, s)][i]) for s in roads)
                  + " |")


if __name__ == "__main__":
    main()
