"""Evidence for what the tuner could reach: the W_k / W_e trade-off of every evaluated candidate vs the baselines.

    .venv/bin/python benchmarks/comfort_pareto.py [--state build/comfort/tune-lqr-ca.json] [--out benchmarks/results]
        [--name NAME]

From a tuning state file (every candidate's ISO values on the training scenarios) it plots, for the candidates
without a hard penalty, the mean ratio to the best baseline of W_k vertical against that of W_e roll (one point
per candidate, the Pareto front joined), the four baselines' own points on the same pairs, and it prints the
front with, per candidate on it, how many vertical / roll pairs are at or below the best baseline and the worst
ratio.  A target missed everywhere on the front cannot be reached by any weight set the tuner tried.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from controllers import evaluation as ev  # noqa: E402
from controllers.tuning import BASELINES, EXCITED, HARD, ROLL, VERTICAL  # noqa: E402


def points(iso_by_scenario: dict, ref: dict, scenarios) -> tuple[float, float, list, list]:
    rv, rr = [], []
    for s in scenarios:
        for key, out in ((VERTICAL, rv), (ROLL, rr)):
            if ref["passive"][s]["iso2631"][key] < EXCITED:
                continue
            out.append(iso_by_scenario[s][key] / ev.best_baseline(ref, s, key)[1])
    return float(np.mean(rv)), float(np.mean(rr)), rv, rr


def pareto(xy: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated points (minimising both coordinates), sorted by x."""
    order = np.argsort(xy[:, 0])
    front, best_y = [], np.inf
    for i in order:
        if xy[i, 1] < best_y:
            front.append(i)
            best_y = xy[i, 1]
    return np.array(front, dtype=int)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--state", default=str(ROOT / "build" / "comfort" / "tune-lqr-ca.json"))
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    ap.add_argument("--name", default=None, help="figure OUT/pareto-NAME.png (default: the tuned controller)")
    args = ap.parse_args()
    state = json.loads(Path(args.state).read_text())["record"]
    scenarios = state["scenarios"]
    ref = ev.reference(scenarios)
    cands = [c for c in state["candidates"] if c["score"] < HARD]
    pts = [points(c["iso"], ref, scenarios) for c in cands]
    xy = np.array([[p[0], p[1]] for p in pts])
    front = pareto(xy)
    base = {b: points({s: ref[b][s]["iso2631"] for s in scenarios}, ref, scenarios) for b in BASELINES}
    print(f"{state['controller']}: {len(cands)} of {len(state['candidates'])} candidates without a hard penalty")
    print("\nPareto front (mean ratio to the best baseline; wins = pairs <= 1):\n")
    print("| mean W_k ratio | mean W_e roll ratio | W_k wins | W_e roll wins | worst W_k | worst W_e roll | score |")
    print("|---|---|---|---|---|---|---|")
    for i in front:
        mv, mr, rv, rr = pts[i]
        print(f"| {mv:.3f} | {mr:.3f} | {sum(r <= 1 for r in rv)}/{len(rv)} | {sum(r <= 1 for r in rr)}/{len(rr)} | "
              f"{max(rv):.3f} | {max(rr):.3f} | {cands[i]['score']:.3f} |")
    print("\nbaselines on the same pairs:\n")
    for b, (mv, mr, rv, rr) in base.items():
        print(f"  {b:10s} mean W_k {mv:.3f}, mean W_e roll {mr:.3f}")
    # the two T1 criteria directly: wins (vertical + roll pairs <= 1) against the worst ratio
    wins = np.array([sum(r <= 1 for r in p[2]) + sum(r <= 1 for r in p[3]) for p in pts])
    worst = np.array([max(max(p[2]), max(p[3])) for p in pts])
    n_pairs = len(pts[0][2]) + len(pts[0][3])
    print(f"\nT1 criteria over the feasible candidates ({n_pairs} vertical + roll pairs; target >= "
          f"{int(np.ceil(0.8 * n_pairs))} wins and worst <= 1.15):\n")
    print("| worst ratio at most | most wins |")
    print("|---|---|")
    for lim in (1.15, 1.2, 1.25, 1.3, 1.4, 1.6, 2.0):
        sel = worst <= lim
        print(f"| {lim:.2f} | {int(wins[sel].max()) if sel.any() else '-'} |")
    best_v = min(max(p[2]) for p in pts)
    print(f"\nsmallest worst W_k ratio of any candidate: {best_v:.3f}; "
          f"most W_k wins of any candidate: {max(sum(r <= 1 for r in p[2]) for p in pts)}/{len(pts[0][2])}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 5))
    ax.scatter(xy[:, 0], xy[:, 1], s=10, c=[c["generation"] for c in cands], cmap="viridis", label="candidates")
    ax.plot(xy[front, 0], xy[front, 1], "-o", color="tab:red", ms=4, label="Pareto front")
    for b, (mv, mr, _, _) in base.items():
        ax.plot(mv, mr, "s", color="k", ms=6)
        ax.annotate(b, (mv, mr), textcoords="offset points", xytext=(5, 3), fontsize=8)
    ax.axvline(1.0, color="0.5", lw=0.8)
    ax.axhline(1.0, color="0.5", lw=0.8)
    ax.set_xlabel("mean W_k vertical / best baseline (training pairs)")
    ax.set_ylabel("mean W_e roll / best baseline")
    ax.set_title(f"{state['controller']}: {len(cands)} feasible candidates (colour: generation)")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    ax2.scatter(worst, wins, s=12, c=[c["generation"] for c in cands], cmap="viridis")
    ax2.axvline(1.15, color="tab:red", lw=0.8)
    ax2.axhline(0.8 * n_pairs, color="tab:red", lw=0.8)
    ax2.fill_between([0.9, 1.15], 0.8 * n_pairs, n_pairs, color="tab:red", alpha=0.1, label="T1 target region")
    ax2.set_xlim(0.9, max(2.0, float(np.percentile(worst, 90))))
    ax2.set_ylim(0, n_pairs)
    ax2.set_xlabel("worst vertical/roll ratio to the best baseline")
    ax2.set_ylabel(f"pairs at or below the best baseline (of {n_pairs})")
    ax2.legend(loc="upper right", fontsize=8)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    out = Path(args.out) / f"pareto-{args.name or state['controller']}.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"\nwrote {out}")


if __name__ == "__main__":
    main()
