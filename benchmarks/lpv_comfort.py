"""LPV-H-infinity weight variants for comfort (issue 11): synthesis time, certified gamma, training objective.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/lpv_comfort.py '{"roll_acc_weighting": "we1"}' '{...}'
        [--processes 2] [--out build/comfort/lpv]

Each argument is a set of ``LpvWeights`` overrides on the thesis-structure set ``controllers.lpv.THESIS_WEIGHTS``.
Every variant is one full 16-vertex synthesis (one LMI problem certifying gamma over the whole box), so this is
a hand-picked comparison of a few weight sets, not a CMA-ES run (a synthesis takes minutes).  It prints the
synthesis time, gamma and the LMI residuals, the +-20 % grid, and the score of controllers.tuning.objective on
the ten training scenarios (the same score the LQR and H-inf tunings minimise); the artifacts are saved to
``--out`` so the chosen one can be written to ``controllers/tuned/lpv-hinf.json`` with ``--write N`` (merged into the
record there: its earlier variants and their notes are kept).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from controllers import evaluation as ev  # noqa: E402
from controllers import lpv, tuning
from controllers.artifact import load_artifact  # noqa: E402
from controllers.registry import robust_stability_grid  # noqa: E402
from plant.params import load_params  # noqa: E402


def synthesise(task):
    i, overrides, out = task
    p = load_params()
    w = dataclasses.replace(lpv.THESIS_WEIGHTS, **overrides)
    t0 = time.perf_counter()
    art = lpv.design(p, weights=w)
    art.info["synthesis_wall_s"] = time.perf_counter() - t0
    path = Path(out) / f"variant-{i}.npz"
    art.save(path)
    return str(path)


def merged_record(shipped: dict | None, chosen: dict, run: list[dict]) -> dict:
    """The LPV record after choosing ``chosen`` (a variant record of this script): the shipped record's variants
    and ``variants_tried`` kept, this run's variants appended, the shipped best moved to ``variants_tried``.

    ``run`` holds every variant record of this run (its ``variants`` list is the same in each); the wall time
    grows by the sum of their syntheses (an upper bound when they ran two at a time).
    """
    if shipped is None:
        return chosen
    rec = dict(shipped)
    before = list(shipped.get("variants", []))
    tried = list(shipped.get("variants_tried", []))
    if "chosen_index" in shipped and before:
        tried.append({"overrides": before[shipped["chosen_index"]], "score": round(shipped["best"]["score"], 3),
                      "note": "the set shipped before"})
    rec["variants"] = before + list(chosen["variants"])
    rec["variants_tried"] = tried
    rec["chosen_index"] = len(before) + chosen["chosen_index"]
    rec["budget"] = rec["evaluations"] = len(rec["variants"])
    rec["wall_time_s"] = float(shipped.get("wall_time_s") or 0.0) + sum(float(r.get("wall_time_s") or 0.0)
                                                                         for r in run)
    rec["best"] = chosen["best"]
    return rec


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("variants", nargs="*")
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "build" / "comfort" / "lpv"))
    ap.add_argument("--evaluate-only", action="store_true", help="evaluate the saved variant-*.npz again")
    ap.add_argument("--write", type=int, default=None, help="write variant N as controllers/tuned/lpv-hinf.json")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.write is not None:
        path = tuning.TUNED_DIR / "lpv-hinf.json"
        rec = merged_record(json.loads(path.read_text()) if path.exists() else None,
                            json.loads((out / f"variant-{args.write}.json").read_text()),
                            [json.loads(f.read_text()) for f in sorted(out.glob("variant-*.json"))])
        path.write_text(json.dumps(rec, indent=1, default=float) + "\n")
        print(f"wrote {path}")
        return
    variants = [json.loads(v) for v in args.variants]
    tasks = [(i, v, str(out)) for i, v in enumerate(variants)]
    if not args.evaluate_only:
        if args.processes > 1 and len(tasks) > 1:
            import multiprocessing as mp

            with mp.get_context("fork").Pool(min(2, args.processes)) as pool:
                paths = pool.map(synthesise, tasks, chunksize=1)
        else:
            paths = [synthesise(t) for t in tasks]
    else:
        paths = [str(out / f"variant-{i}.npz") for i in range(len(variants))]
    scenarios = list(ev.TRAINING_SCENARIOS)
    ref = ev.reference(scenarios, processes=args.processes)
    p = load_params()
    for i, (v, path) in enumerate(zip(variants, paths)):
        art = load_artifact(path)
        grid = robust_stability_grid("lpv-hinf", art, p)
        verify = lpv.verify(art, p, points=3, norms=True)
        runs = ev.run_spec({"controller": "lpv-hinf", "scenarios": scenarios}, art) if args.processes == 1 else {}
        if args.processes > 1:
            import multiprocessing as mp

            with mp.get_context("fork").Pool(2) as pool:
                parts = pool.map(ev._run_task, [({"controller": "lpv-hinf", "scenarios": [s]}, art)
                                                for s in scenarios], chunksize=1)
            for part in parts:
                runs.update(part)
        design = {"grid_stable": all(r["stable"] for r in grid), "grid_worst_pole": max(r["worst_pole"] for r in grid)}
        score, b = tuning.objective({"design": design, "runs": runs}, ref, scenarios)
        info = art.info
        rec = {"controller": "lpv-hinf", "method": "hand-picked weight variants (benchmarks/lpv_comfort.py), "
               "each a full 16-vertex synthesis; chosen by the training score of controllers.tuning.objective",
               "variants": variants, "chosen_index": i, "budget": len(variants), "evaluations": len(variants),
               "wall_time_s": info.get("synthesis_wall_s", info.get("synthesis_time_s")),
               "best": {"weights": dataclasses.asdict(dataclasses.replace(lpv.THESIS_WEIGHTS, **v)), "score": score,
                        "breakdown": b}, "history": [], "generations": 0, "popsize": None, "seed": None,
               "sigma0": None, "optimiser": "none (hand-picked)", "parameters": [], "scenarios": scenarios, "car": {}}
        (out / f"variant-{i}.json").write_text(json.dumps(rec, indent=1, default=float))
        print(f"\nvariant {i}: {json.dumps(v)}")
        print(f"  synthesis {info.get('synthesis_wall_s', float('nan')):.0f} s, gamma {info['gamma']:.3f} "
              f"(min {info['gamma_min']:.3f}), rho_max {info['rho_max']}, residuals {info['lmi_residuals']}")
        print(f"  frozen-rho check (3^4 grid): {verify}; +-20 % grid stable {design['grid_stable']}")
        print(f"  score {score:.3f}, wins {b.get('wins')}/{b.get('pairs')},"
              f" worst {b.get('worst_ratio', float('nan')):.3f},"
              f" pitch {b.get('worst_pitch_ratio', float('nan')):.3f}, hard {list(b['hard'])}")
        ratios = b.get("ratios", {}).items()
        print("  " + " ".join(f"{k.split('|')[0]}/{k.split('|')[1][:5]}:{r:.2f}" for k, r in ratios))


if __name__ == "__main__":
    main()
