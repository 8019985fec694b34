"""Score by-hand weight trials of a tunable MIMO law on the training scenarios (issue 11), one row per trial.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/weight_trials.py '{}' \
        '{"road_bandwidth_hz": 0.5}' '{"road_bandwidth_hz": 0.5, "heave_acc_scale": 0.15}' [--processes 2]
    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/weight_trials.py --controller lqr-ca \
        '{"iso.roll_we.0": 3.0}' '{"r.arb.0": 0.3}'

Each argument is a JSON object of overrides on the shipped weight set (``controllers/tuned/<controller>.json``,
or the best point of the tuning record ``--base``).  A key is a dotted path into the weight set: ``"roll_acc.scale"``
reaches into a first-order H-inf weight, ``"iso.roll_we.0"`` into the first entry of an LQR weight pair.  ``'{}'``
is the shipped set itself.  The score is :func:`controllers.tuning.objective` (the tuner's), against the passive
car and the four baselines on the ten training scenarios; the ranges are each metric's ratio to the best baseline
over the scenarios where it is scored.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from controllers import comfort, evaluation, lqr, tuning  # noqa: E402
from controllers.generalized_plant import HinfWeights  # noqa: E402

METRICS = {"W_k vert": "vertical_acc_wk_m_s2", "W_e roll": "roll_acc_we_rad_s2", "W_e pitch": "pitch_acc_we_rad_s2"}


def weights_with(base: dict, overrides: dict, optional: frozenset = frozenset()) -> dict:
    """A copy of ``base`` (JSON form) with each override written at its dotted key path (an integer step
    indexes a list); a path that does not exist in ``base`` is an error, except a top-level key in ``optional``
    (an opt-in field: an H-inf one that ``as_dict()`` leaves out while it is off, or ``lqr.OPTIONAL_WEIGHTS``)."""
    out = json.loads(json.dumps(base))
    for key, value in overrides.items():
        *head, last = key.split(".")
        node = out
        for step in head:
            node = node[int(step)] if isinstance(node, list) else node[step]
        if isinstance(node, list):
            node[int(last)] = value
        elif last in node or (node is out and last in optional):
            node[last] = value
        else:
            raise KeyError(f"no weight {key!r}")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trials", nargs="+", type=json.loads, help="JSON weight overrides, one trial each")
    ap.add_argument("--controller", default="hinf-ca", choices=sorted(comfort.PROBLEMS))
    ap.add_argument("--base", help="tuning record whose best weights the overrides apply to "
                                   "(default: the shipped controllers/tuned/<controller>.json)")
    ap.add_argument("--processes", type=int, default=2)
    args = ap.parse_args()
    base = Path(args.base or ROOT / "controllers" / "tuned" / f"{args.controller}.json")
    shipped = json.loads(base.read_text())["best"]["weights"]
    optional = frozenset(HinfWeights.__dataclass_fields__ if args.controller == "hinf-ca" else lqr.OPTIONAL_WEIGHTS)
    trial_weights = []
    for overrides in args.trials:  # every override checked before any simulation
        try:
            trial_weights.append(weights_with(shipped, overrides, optional))
        except (KeyError, IndexError, ValueError, TypeError) as exc:
            raise SystemExit(f"weight_trials: {json.dumps(overrides)}: {exc}") from None
    scenarios = list(evaluation.TRAINING_SCENARIOS)
    ref = evaluation.reference(scenarios, processes=args.processes)
    problem = comfort.problem(args.controller, ref, scenarios)
    specs = [{**problem.spec([p.start for p in problem.parameters]), "weights": w} for w in trial_weights]
    t0 = time.perf_counter()
    results = evaluation.evaluate_batch(specs, args.processes)
    print(f"| overrides on the {args.controller} weights of `{base.name}` | score | wins | worst | worst pitch | "
          "hard penalties | " + " | ".join(f"{m} range" for m in METRICS) + " |")
    print("|---|---|---|---|---|---|" + "---|" * len(METRICS))
    for overrides, result in zip(args.trials, results):
        score, b = tuning.objective(result, ref, scenarios)
        ranges = []
        for key in METRICS.values():
            r = [v for k, v in b.get("ratios", {}).items() if k.endswith("|" + key)]
            ranges.append(f"{min(r):.2f}–{max(r):.2f}" if r else "-")
        hard = ", ".join(sorted(b["hard"])) or "none"
        if "wins" not in b:  # no run scored (the synthesis failed)
            print(f"| `{json.dumps(overrides)}` | {score:.2f} | - | - | - | {hard} | " + " | ".join(ranges) + " |")
            continue
        print(f"| `{json.dumps(overrides)}` | {score:.2f} | {b['wins']}/{b['pairs']} | {b['worst_ratio']:.3f} | "
              f"{b['worst_pitch_ratio']:.3f} | {hard} | " + " | ".join(ranges) + " |")
    print(f"\n{len(specs)} trials, {time.perf_counter() - t0:.0f} s on {args.processes} processes")


if __name__ == "__main__":
    main()
