"""Feasibility: H-inf + CA as two designs, one per modal half of the car (heave / pitch and roll / warp).

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/hinf_modal_blend.py \
        [--heave benchmarks/results/tune-hinf-ca-heave-road-ff.json] [--sets training] [--processes 2]

One H-inf design has one gamma over every channel, so heave and roll take turns being slack
(benchmarks/results/design-delivery-gap.md): the shipped weights give the dampers nothing to do for heave, the
heave-road weights (``--heave``, a tuning record) make them work for heave and lose the roll.  The linear car is
left-right symmetric, so its heave / pitch half (damper force mean per axle, road mean per axle, a_x) and its
roll / warp half (damper force half-difference per axle, the ARBs, road difference, a_y) do not interact.  This
script composes one controller from the two designs: the *symmetric* part of the heave-road design's damper
requests (each axle's left-right mean) and the *antisymmetric* part of the shipped design's (each axle's
half-difference) plus the shipped design's ARB requests, each design's damper boost folded into its rows.  The
composite is one LTI controller (block-diagonal A, stacked B, projected C and D), run by the unchanged
``HinfCaController`` with the shipped design's allocation metric and ARB-lag parameters.  It prints the
comfort_targets tables (shipped against composite) on ``--sets``.  A prototype: no artifact ships from it.  The
composition is ``controllers.hinf.modal_blend`` (``HinfWeights.modal_heave`` makes it a design of its own, tuned by
``cosim tune --design-model modal-blend``: benchmarks/results/hinf-modal-blend-tuned.md).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from multiprocessing import Pool
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from comfort_targets import case_sets, check, print_set  # noqa: E402

from controllers import evaluation as ev  # noqa: E402
from controllers import hinf  # noqa: E402
from controllers.registry import shipped_design  # noqa: E402
from plant.params import load_params  # noqa: E402


def _run(task):
    return ev.run_spec(*task)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--heave", default=str(ROOT / "benchmarks/results/tune-hinf-ca-heave-road-ff.json"))
    ap.add_argument("--sets", default="training")
    ap.add_argument("--processes", type=int, default=2)
    args = ap.parse_args()
    p = load_params()
    t0 = time.perf_counter()
    roll = shipped_design("hinf-ca", p)
    heave = hinf.design_with(p, json.loads(Path(args.heave).read_text())["best"]["weights"])
    blend = hinf.modal_blend(heave, roll)
    poles = np.abs(np.linalg.eigvals(blend.matrices["Ak"]))
    print(f"# H-inf + CA, modal blend: heave half of {Path(args.heave).name}, roll half of the shipped design\n")
    print(f"composite order {blend.matrices['Ak'].shape[0]}, controller spectral radius {poles.max():.6f}")
    labels = ["hinf-ca", "hinf-ca (modal blend)"]
    for set_name, (scenarios, car) in case_sets(args.sets.split(",")).items():
        ref = ev.reference(scenarios, car, processes=args.processes)
        tasks = [({"controller": "hinf-ca", "scenarios": [s], "params": car}, art)
                 for art in (roll, blend) for s in scenarios]
        with Pool(args.processes) as pool:
            out = pool.map(_run, tasks)
        n = len(scenarios)
        runs = {lab: {k: v for r in out[i * n:(i + 1) * n] for k, v in r.items()} for i, lab in enumerate(labels)}
        checks = {lab: check(runs[lab], ref, scenarios) for lab in labels}
        print_set(f"{set_name} ({n} scenarios" + (", car mass/Ixx/Iyy x 1.15)" if car else ")"), checks, ref,
                  scenarios, labels, runs)
    print(f"\n(wall {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
