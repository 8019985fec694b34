"""Where the LPV-H-infinity gamma comes from: the H-infinity norm of each (disturbance group -> weighted output)
channel of the design's closed loop, at the centre of the scheduling box (rho = 0) and at a vertex.

    .venv/bin/python benchmarks/lpv_gamma_channels.py [artifact.npz ...]

Default: the shipped design.  The rows are the weighted outputs z of :func:`controllers.lpv_model.
lpv_generalized_plant` (W_k heave acceleration, W_roll roll, roll rate, roll acceleration, pitch, [pitch
acceleration, pitch rate, deflections], damper and ARB effort, [ARB rate]); the columns the normalised
disturbances (road heights, a_x, a_y, measurement noise).  The output whose channel is close to gamma is the
one that sets it; every output far below gamma is slack in the synthesis (the gamma-optimal controller gains
nothing by improving it), which is the evidence for why the LPV dampers stay at c^0 (issue 11).
"""
from __future__ import annotations

import sys
from pathlib import Path

import control
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from controllers import lpv  # noqa: E402
from controllers.artifact import load_artifact  # noqa: E402
from controllers.lpv_model import LpvWeights, performance_output_names  # noqa: E402
from controllers.registry import synthesize  # noqa: E402
from plant.params import load_params  # noqa: E402

GROUPS = {"road": range(0, 4), "a_x": [4], "a_y": [5], "noise": range(6, 20)}
HEAVE_ROAD = {"heave road": [20]}  # the 21st input of a plant with LpvWeights.heave_road_size > 0


def groups(cl: control.StateSpace) -> dict:
    """The disturbance groups of a closed loop (with the heave road's column when the plant has one)."""
    return {**GROUPS, **HEAVE_ROAD} if cl.B.shape[1] > 20 else GROUPS


def channel_norms(cl: control.StateSpace) -> np.ndarray:
    """H-infinity norm of each (output row, disturbance group) sub-channel."""
    out = np.zeros((cl.C.shape[0], len(groups(cl))))
    for i in range(cl.C.shape[0]):
        for j, cols in enumerate(groups(cl).values()):
            cols = list(cols)
            sub = control.ss(cl.A, cl.B[:, cols], cl.C[[i]], cl.D[[i]][:, cols])
            out[i, j] = float(control.norm(sub, p="inf"))
    return out


def main() -> None:
    p = load_params()
    paths = sys.argv[1:]
    arts = [load_artifact(a) for a in paths] if paths else [synthesize("lpv-hinf", p, ROOT / "build" / "cache")[0]]
    for name, art in zip(paths or ["shipped"], arts):
        w = LpvWeights(**{k: v for k, v in art.info["weights"].items() if k in LpvWeights.__dataclass_fields__})
        print(f"\n## {name}: gamma {art.info['gamma']:.2f}")
        rows = performance_output_names(w)
        for rho in ([0.0] * 4, [art.info["rho_max"]] * 4):
            cl = lpv.linear_closed_loop(art, p, rho)
            norms = channel_norms(cl)
            total = float(control.norm(cl, p="inf"))
            print(f"\nrho = {rho} m/s, closed-loop norm {total:.2f}\n")
            print("| output | " + " | ".join(groups(cl)) + " |")
            print("|---|" + "---|" * len(groups(cl)))
            for r, vals in zip(rows, norms):
                print(f"| {r} | " + " | ".join(f"{v:.2f}" for v in vals) + " |")


if __name__ == "__main__":
    main()
