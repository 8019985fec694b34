"""How much a comfort ratio moves with the road seed alone: the sampling noise under the ship rules' worst ratio.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/ratio_seed_spread.py [--controller lqr-ca]
        [--seeds 8] [--first-seed 101] [--processes 2] [--heavy] [--record OUT/tuning.json]

The ship rules of issue 11 compare a candidate's worst W_k vertical / W_e roll ratio (to the best of the four
baselines) with the shipped design's, with no tolerance, and its worst W_e pitch ratio within 0.005.  This script
measures the shipped design (its artifact, no candidate) on the hold-out set's ISO 8608 road cases (class and
speed of ``controllers.evaluation.HOLDOUT_VARIANTS``) with ``--seeds`` other road seeds each, starting at
``--first-seed`` (seeds no set uses), and prints per (road, metric) the mean, the standard deviation and the
range of the ratio over the seeds.  The spread is what the same design on the same kind of road gives from a
different 10 s sample of it; a worst-ratio difference well inside it says nothing about which design is better.

``--record`` also runs a tuning record's weights on the same samples and prints the paired comparison: per
(road, metric) the mean of the record's ratio minus the shipped design's over the seeds, with its standard error
(the seed noise mostly cancels in a difference taken on the same road sample).
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from controllers import evaluation as ev  # noqa: E402
from controllers.tuning import EXCITED, PITCH, ROLL, VERTICAL  # noqa: E402

SHORT = {VERTICAL: "W_k vert", ROLL: "W_e roll", PITCH: "W_e pitch"}


def road_cases() -> list[tuple[str, float]]:
    """(built-in road, speed km/h) of every random-road case of the hold-out set."""
    return [(base, kw["speed_kmh"]) for base, _, kw in ev.HOLDOUT_VARIANTS if base.startswith("iso8608")]


def seeded_scenarios(seeds: list[int]) -> list[tuple[str, list[dict]]]:
    """Per road case its variants, one per seed (names ``spread-<class>-<speed>-s<seed>``)."""
    out = []
    for base, speed in road_cases():
        label = f"{base.split('-')[1]}-{speed:g}"
        out.append((label, [ev.variant(base, f"spread-{label}-s{s}", speed_kmh=speed, seed=s, role="seed-spread")
                            for s in seeds]))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="lqr-ca")
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--first-seed", type=int, default=101)
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("--heavy", action="store_true", help="the heavier car (mass, Ixx, Iyy x 1.15)")
    ap.add_argument("--record", help="a tuning record whose weights are compared with the shipped design, paired")
    args = ap.parse_args()
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    cases = seeded_scenarios(seeds)
    scenarios = [s for _, group in cases for s in group]
    car = ev.heavy_car() if args.heavy else {}
    t0 = time.perf_counter()
    ref = ev.reference(scenarios, car, processes=args.processes)
    specs = [{"controller": args.controller, "weights": None, "scenarios": scenarios, "params": car, "grid": False}]
    if args.record:
        record = json.loads(Path(args.record).read_text())
        specs.append(dict(specs[0], weights=record["best"]["weights"]))
    results = ev.evaluate_batch(specs, args.processes)
    runs = results[0]["runs"]
    print(f"# {args.controller} (shipped artifact): ratio to the best baseline over {len(seeds)} road seeds "
          f"({seeds[0]}-{seeds[-1]}), {'heavier' if car else 'nominal'} car\n")
    print("| road | metric | mean | std | min | max | max - min |")
    print("|---|---|---|---|---|---|---|")
    spans = []
    for label, group in cases:
        for k in (VERTICAL, ROLL, PITCH):
            ratios = []
            for s in group:
                name = s["name"]
                if ref["passive"][name]["iso2631"][k] < EXCITED:
                    continue
                ratios.append(ratio(runs, ref, name, k))
            if len(ratios) < 2:
                continue
            spans.append(max(ratios) - min(ratios))
            print(f"| {label} | {SHORT[k]} | {statistics.mean(ratios):.4f} | {statistics.stdev(ratios):.4f} | "
                  f"{min(ratios):.4f} | {max(ratios):.4f} | {spans[-1]:.4f} |")
    print(f"\nmedian range over the (road, metric) pairs: {statistics.median(spans):.4f}; smallest "
          f"{min(spans):.4f}; {len(scenarios)} scenarios in {time.perf_counter() - t0:.0f} s")
    if args.record:
        print_paired(cases, ref, runs, results[1]["runs"], Path(args.record).name)


def ratio(runs: dict, ref: dict, name: str, key: str) -> float:
    """A run's ISO value over the best baseline's on the same sample."""
    return runs[name]["iso2631"][key] / ev.best_baseline(ref, name, key)[1]


def print_paired(cases, ref: dict, shipped: dict, candidate: dict, label: str) -> None:
    """Per (road, metric): mean ratios of both designs and the mean paired difference with its standard error."""
    print(f"\n## {label} against the shipped design, paired on the same samples\n")
    print("| road | metric | shipped | candidate | candidate - shipped | standard error | candidate better on |")
    print("|---|---|---|---|---|---|---|")
    for label_, group in cases:
        for k in (VERTICAL, ROLL, PITCH):
            names = [s["name"] for s in group if ref["passive"][s["name"]]["iso2631"][k] >= EXCITED]
            if len(names) < 2:
                continue
            a = [ratio(shipped, ref, n, k) for n in names]
            b = [ratio(candidate, ref, n, k) for n in names]
            d = [y - x for x, y in zip(a, b)]
            se = statistics.stdev(d) / len(d) ** 0.5
            print(f"| {label_} | {SHORT[k]} | {statistics.mean(a):.4f} | {statistics.mean(b):.4f} | "
                  f"{statistics.mean(d):+.4f} | {se:.4f} | {sum(x < 0 for x in d)}/{len(d)} |")


if __name__ == "__main__":
    main()
