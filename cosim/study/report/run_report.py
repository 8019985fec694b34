"""The Markdown report of one run (``OUT/report.md`` of ``cosim run``)."""
from __future__ import annotations

import os
from pathlib import Path

from . import handling
from .common import (
    ISO_METRICS,
    RMS_METRICS,
    RunRecord,
    figure_lines,
    fmt,
    get,
    md_label,
    md_table,
    partial_banner,
    ref,
    scenario_title,
    status,
)
from .figures import run_figures
from .tables import metric


def write_run_report(run: RunRecord, out_dir: str | os.PathLike[str]) -> Path:
    """Write ``out_dir/report.md`` for one run with its figures in ``out_dir/figures/``.

    Sections: run info (status, times, step, real-time factor), RMS values, ISO 2631 weighted RMS values (with
    the thesis's value where it has one), damper constraint, figures (:func:`plot_run`).

    Parameters
    ----------
    run : RunRecord
        The run.
    out_dir : path-like
        Output directory (created).

    Returns
    -------
    pathlib.Path
        The report file.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    figs = run_figures(run, out_dir / "figures")
    m = run.metrics
    lines = [f"# {run.scenario} — {md_label(run.controller)}", ""]
    lines += partial_banner([run])
    lines += ["## Run", ""]
    lines += md_table(["Item", "Value"], [
        ["Scenario", scenario_title(run.scenario)],
        ["Controller", md_label(run.controller)],
        ["Status", status(run)],
        ["Simulated time [s]", fmt(run.simulated_time_s)],
        ["Stop time [s]", fmt(get(m, "stop_time_s"))],
        ["Step size [s]", fmt(get(m, "step_size_s"))],
        ["Wall time [s]", fmt(get(m, "run", "wall_time_s"))],
        ["Real-time factor", fmt(get(m, "run", "real_time_factor"))],
    ])
    lines += ["## RMS values", ""]
    lines += md_table(["Metric", "Value"], [[f"{lab} [{u}]", fmt(metric(run, "rms", k))]
                                             for k, lab, u in RMS_METRICS])
    lines += ["## ISO 2631-1 frequency-weighted RMS", ""]
    lines += md_table(["Metric", "Value", "Thesis"], [
        [f"{lab} [{u}]", fmt(metric(run, "iso2631", k), 3),
         fmt(ref.thesis_iso2631(run.scenario, run.controller, k), 3)]
        for k, lab, u in ISO_METRICS])
    lines += ["## Actuator constraints", "",
              "Commands are checked against the actuator limits (thesis 5.3, 2.1) and the ARB rate limit; the "
              "shortfall is the commanded force (c_cmd · zdef', ARB command) minus the force the vehicle "
              "delivered.", ""]
    lines += md_table(["Item", "Value"], [
        ["c_min [N·s/m]", fmt(get(m, "constraint", "damper_c_min"))],
        ["c_max [N·s/m]", fmt(get(m, "constraint", "damper_c_max"))],
        ["Samples with a command outside the limits or rates", fmt(get(m, "constraint", "violations"), 6)],
        ["… damping command outside [c_min, c_max]", fmt(get(m, "constraint", "c_command_violations"), 6)],
        ["… ARB force command above its limit", fmt(get(m, "constraint", "arb_command_violations"), 6)],
        ["… ARB command faster than its rate limit", fmt(get(m, "constraint", "arb_rate_violations"), 6)],
        ["Samples where the vehicle delivered a violating value (physics check)",
         fmt(get(m, "constraint", "delivered_violations"), 6)],
        ["Damper force shortfall, RMS / peak [N]", f"{fmt(get(m, 'constraint', 'shortfall', 'damper_rms_n'))} / "
                                                   f"{fmt(get(m, 'constraint', 'shortfall', 'damper_peak_n'))}"],
        ["ARB force shortfall, RMS / peak [N]", f"{fmt(get(m, 'constraint', 'shortfall', 'arb_rms_n'))} / "
                                                f"{fmt(get(m, 'constraint', 'shortfall', 'arb_peak_n'))}"],
    ])
    lines += handling.handling_section({run.scenario: {run.controller: run}})
    lines += ["## Figures", ""]
    lines += figure_lines(figs, out_dir) if figs else ["No recorded signals to plot.", ""]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path
