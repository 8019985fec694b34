"""The designs behind a comparison: synthesis summary and robust-stability grid per designed controller, and
the report's one-line note of each."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

__all__ = ["design_summaries", "design_note"]


def design_summaries(controllers: Sequence[str], cache_dir: str | Path) -> dict[str, dict]:
    """Synthesis summary and robust-stability grid of each designed controller in ``controllers``.

    The artifacts are looked up (shipped, then ``cache_dir``) or synthesised into ``cache_dir``.
    """
    from controllers.catalogue import designed
    from controllers.registry import design_module, robust_stability_grid, synthesize
    from plant.params import load_params

    p = load_params()
    out = {}
    for name in controllers:
        if name not in designed():
            continue
        artifact, path, _ = synthesize(name, p, cache_dir)
        summary = design_module(name).summary(artifact)
        grid = robust_stability_grid(name, artifact, p)
        out[name] = {"gamma": summary.get("gamma"), "synthesis_time_s": summary.get("synthesis_time_s"),
                     "status": summary.get("status"), "artifact": path.name,
                     "robust_stable_points": sum(r["stable"] for r in grid), "robust_points": len(grid),
                     "robust_worst_pole": max(r["worst_pole"] for r in grid)}
    return out


def design_note(name: str, d: dict) -> str:
    """One report note of a design summary (gamma, synthesis time, status, grid, artifact)."""
    gamma = f"gamma = {d['gamma']:.4g}, " if isinstance(d.get("gamma"), (int, float)) else ""
    t = d.get("synthesis_time_s")
    return (f"Design `{name}`: {gamma}synthesis {t:.2f} s" if isinstance(t, (int, float)) else f"Design `{name}`: ") + (
        f", status {d.get('status')}; linear closed loop stable at {d['robust_stable_points']}/{d['robust_points']} "
        f"points of the sprung mass / Ixx / Iyy +-20 % grid (worst pole real part {d['robust_worst_pole']:.3g})"
        f"; artifact {d['artifact']}.")
