"""How fast each law asks its ARBs to move, before the command rate limit.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/arb_rate_requests.py [--controller NAME ...]
        [--artifact NAME=FILE.npz ...] [--scenario NAME ...] [--seconds 4]

Default: the shipped designs of the three MIMO laws and the four semi-active baselines on four training scenarios.
Every law passes its ARB commands through :class:`controllers.allocation.ArbRateLimit` (the actuator's 20 kN/s);
this prints, per law, scenario and ARB, the share of samples whose *request* (the force-limited law output, before
the limiter) moves faster than that, and the 99th percentile of the request rate, over the first ``--seconds`` of
each scenario (closed loop with the limiter in place).  A design that knows the actuator's rate (LPV-H-infinity's
``LpvWeights.arb_rate_size``, the LQR's ``"arb-command"`` design model) asks for fewer impossible moves.
``--artifact lpv-hinf=previous.npz`` runs a design file instead of the shipped design of that controller.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from controllers.artifact import load_artifact  # noqa: E402
from controllers.catalogue import designed  # noqa: E402
from controllers.closed_loop import simulate_closed_loop  # noqa: E402
from controllers.evaluation import scenario_of  # noqa: E402
from controllers.registry import make_law, synthesize  # noqa: E402
from plant.params import load_params  # noqa: E402

SCENARIOS = ("ramp", "two-bumps", "sine-dwell", "iso8608-c-60", "iso8608-d-40")
CONTROLLERS = ("lqr-ca", "hinf-ca", "lpv-hinf", "skyhook", "groundhook", "add", "sh-add")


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


def request_rates(law, scenario: str, params, seconds: float) -> np.ndarray:
    """|d request / dt| [N/s] per sample and ARB (front, rear) of ``law`` over the first ``seconds``."""
    law._arb_limit = spy = RecordingLimit(law._arb_limit)
    simulate_closed_loop(law, scenario_of(scenario), params, stop_time=seconds)
    return np.abs(np.diff(np.array(spy.requests), axis=0)) / law.sample_time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", action="append", help=f"law (default {', '.join(CONTROLLERS)})")
    ap.add_argument("--artifact", action="append", default=[], metavar="NAME=FILE",
                    help="a design file to run as controller NAME (repeatable; NAME may repeat)")
    ap.add_argument("--scenario", action="append", help=f"scenario (default {', '.join(SCENARIOS)})")
    ap.add_argument("--seconds", type=float, default=4.0)
    args = ap.parse_args()
    p = load_params()
    designed_names = set(designed())
    runs: list[tuple[str, str, object]] = []  # (label, controller, artifact)
    for entry in args.artifact:
        name, _, path = entry.partition("=")
        runs.append((f"{name} {Path(path).stem}", name, load_artifact(path)))
    for name in args.controller or ([] if args.artifact else CONTROLLERS):
        art = synthesize(name, p, ROOT / "build" / "cache")[0] if name in designed_names else None
        runs.append((name, name, art))
    print("| law | scenario | requests above 20 kN/s (front, rear) | 99th percentile rate [kN/s] (front, rear) |")
    print("|---|---|---|---|")
    for label, name, art in runs:
        for scenario in args.scenario or SCENARIOS:
            rate = request_rates(make_law(name, p, art), scenario, p, args.seconds)
            share = (rate > p.arb_force_rate_max).mean(0)
            p99 = np.percentile(rate, 99, axis=0) / 1e3
            print(f"| {label} | {scenario} | {100 * share[0]:.1f} %, {100 * share[1]:.1f} % | "
                  f"{p99[0]:.0f}, {p99[1]:.0f} |", flush=True)


if __name__ == "__main__":
    main()
