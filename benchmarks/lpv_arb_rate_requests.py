"""How fast the LPV-H-infinity law asks its ARBs to move, before the command rate limit.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/lpv_arb_rate_requests.py [artifact.npz ...]

Default: the shipped design.  Every law passes its ARB commands through
:class:`controllers.allocation.ArbRateLimit` (the actuator's 20 kN/s); this prints, per scenario and ARB, the share
of samples whose *request* (the force-limited law output, before the limiter) moves faster than that, and the 99th
percentile of the request rate, on the first 4 s of four training scenarios (closed loop with the limiter in
place).  A design that knows the actuator's rate (``LpvWeights.arb_rate_size``) asks for fewer impossible moves.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from controllers.artifact import load_artifact  # noqa: E402
from controllers.closed_loop import simulate_closed_loop  # noqa: E402
from controllers.evaluation import scenario_of  # noqa: E402
from controllers.lpv import LpvHinfController  # noqa: E402
from controllers.registry import synthesize  # noqa: E402
from plant.params import load_params  # noqa: E402

SCENARIOS = ("ramp", "two-bumps", "sine-dwell", "iso8608-d-40")


class RecordingLimit:
    """Wraps a law's ARB rate limit and keeps the requests it is given."""

    def __init__(self, limit) -> None:
        self.limit = limit
        self.requests: list[tuple[float, float]] = []

    def reset(self) -> None:
        self.limit.reset()
        self.requests.clear()

    def __call__(self, front: float, rear: float) -> list[float]:
        self.requests.append((front, rear))
        return self.limit(front, rear)


def main() -> None:
    p = load_params()
    paths = sys.argv[1:]
    arts = [load_artifact(a) for a in paths] if paths else [synthesize("lpv-hinf", p, ROOT / "build" / "cache")[0]]
    print("| design | scenario | requests above 20 kN/s (front, rear) | 99th percentile rate [kN/s] (front, rear) |")
    print("|---|---|---|---|")
    for name, art in zip(paths or ["shipped"], arts):
        for scenario in SCENARIOS:
            law = LpvHinfController(art, p)
            law._arb_limit = spy = RecordingLimit(law._arb_limit)
            simulate_closed_loop(law, scenario_of(scenario), p, stop_time=4.0)
            rate = np.abs(np.diff(np.array(spy.requests), axis=0)) / law.sample_time
            share = (rate > p.arb_force_rate_max).mean(0)
            p99 = np.percentile(rate, 99, axis=0) / 1e3
            print(f"| {Path(name).stem} | {scenario} | {100 * share[0]:.1f} %, {100 * share[1]:.1f} % | "
                  f"{p99[0]:.0f}, {p99[1]:.0f} |")


if __name__ == "__main__":
    main()
