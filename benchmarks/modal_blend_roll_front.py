"""The road-roll / W_k trade-off of the H-inf + CA modal blend, from the candidates of a roll-held search.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/modal_blend_roll_front.py \
        build/tune-hinf-modal-blend-roll-hold/tune-state.json \
        --targets build/comfort/targets-hinf-modal-blend-travel.json [--out benchmarks/results/modal-blend-roll-front]

Every candidate of a ``cosim tune --roll-hold W --hold-at shipped`` search was scored against the shipped design's
W_e roll ratios on the same training samples, so its ``roll_rise`` term / W is the summed rise of its W_e roll
ratios above the shipped design's.  This script plots, per candidate, that rise against the mean W_k ratio over
the five ISO 8608 training roads (the shipped design: rise 0 by definition, its mean W_k read from the training
set of a ``comfort_targets.py --samples 3`` JSON, ``--targets``), marks the candidates with a hard penalty (a
bump-stop contact), and prints the table.  The front is the evidence of
benchmarks/results/hinf-modal-blend-roll-hold.md: what the blend gains in W_k it pays for in road roll, along the
heave half's damper effort.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from controllers.tuning import VERTICAL  # noqa: E402


def candidate_points(record: dict) -> list[dict]:
    """Per scored candidate: the parameter moves from the first candidate, the roll rise, the mean road W_k."""
    names = [p["name"] for p in record["parameters"]]
    hold = float(record["roll_hold"])
    x0 = record["candidates"][0]["x"]
    out = []
    for c in record["candidates"]:
        b = c["breakdown"]
        if "terms" not in b:  # a failed synthesis or run: no ratios
            continue
        roads = [v for k, v in b["ratios"].items() if k.startswith("iso8608") and k.endswith(f"|{VERTICAL}")]
        moves = [f"{names[i]} {c['x'][i] - x0[i]:+.2f}" for i in range(len(x0)) if abs(c["x"][i] - x0[i]) > 1e-9]
        out.append({"moves": ", ".join(moves) or "start", "roll_rise": b["terms"]["roll_rise"] / hold,
                    "road_wk": sum(roads) / len(roads), "hard": sorted(b["hard"]), "score": c["score"]})
    return out


def shipped_road_wk(targets: dict, label: str = "hinf-ca") -> float:
    """Mean W_k ratio of column ``label`` over the training set's ISO 8608 roads in a ``comfort_targets.py`` JSON."""
    pairs = targets["sets"]["training"][label]["pairs"]
    roads = [p["ratio"] for p in pairs if p["scenario"].startswith("iso8608") and p["metric"] == VERTICAL]
    if not roads:
        raise KeyError(f"no ISO 8608 W_k pairs of {label!r} in the training set")
    return sum(roads) / len(roads)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("state", help="tune-state.json of a --roll-hold --hold-at shipped search")
    ap.add_argument("--targets", required=True,
                    help="a comfort_targets.py JSON with the shipped hinf-ca column on the training set, judged with "
                         "the search's --samples (its mean road W_k is the shipped point)")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "modal-blend-roll-front"))
    args = ap.parse_args()
    record = json.loads(Path(args.state).read_text(encoding="utf-8"))["record"]
    if record.get("hold_at") != "shipped" or not record.get("roll_hold"):
        raise SystemExit(f"{args.state}: not a search with --roll-hold and --hold-at shipped")
    points = candidate_points(record)
    shipped_wk = shipped_road_wk(json.loads(Path(args.targets).read_text(encoding="utf-8")))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    ok = [p for p in points if not p["hard"]]
    bad = [p for p in points if p["hard"]]
    ax.plot([p["road_wk"] for p in ok], [p["roll_rise"] for p in ok], "o", color="tab:blue", ms=4,
            label="blend candidates")
    ax.plot([p["road_wk"] for p in bad], [p["roll_rise"] for p in bad], "x", color="tab:red", ms=5,
            label="with a bump-stop contact")
    ax.plot([shipped_wk], [0.0], "s", color="black", label="shipped H∞ + CA")
    ax.axhline(0.0, color="0.7", lw=0.8)
    ax.set_xlabel("mean W_k ratio to the best baseline, five ISO 8608 training roads")
    ax.set_ylabel("summed W_e roll ratio rise above the shipped design")
    ax.set_title("H∞ + CA modal blend: road W_k against road roll (training, 3 samples)", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out.with_suffix(".png"), dpi=120)
    lines = ["| candidate (moves in log10 units from the start) | road W_k mean | roll rise | hard |",
             "|---|---|---|---|"]
    lines += [f"| {p['moves']} | {p['road_wk']:.3f} | {p['roll_rise']:.3f} | {', '.join(p['hard']) or '-'} |"
              for p in sorted(points, key=lambda p: p["road_wk"])]
    lines.append(f"| shipped H∞ + CA | {shipped_wk:.3f} | 0 | - |")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    print(f"\n{len(points)} candidates -> {out.with_suffix('.png')}, {out.with_suffix('.md')}")


if __name__ == "__main__":
    main()
